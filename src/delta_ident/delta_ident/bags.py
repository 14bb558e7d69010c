"""Writing and reading the stack's bags with rosbags (no ROS runtime needed).

Reading returns plain numpy arrays per topic; a missing, empty, truncated or
corrupt bag, or one without the topics a tool needs, raises :class:`BagError`
with a message that says what is wrong (tools print it; no traceback).
"""
from __future__ import annotations

import dataclasses
import pathlib
import re

import numpy as np
from rosbags.rosbag2 import Reader, StoragePlugin, Writer

from .typestore import typestore

STORAGES = {'mcap': StoragePlugin.MCAP, 'sqlite3': StoragePlugin.SQLITE3}


class BagError(ValueError):
    """The bag cannot be used; the message says why."""


class BagWriter:
    """rosbag2 writer for raw CDR messages of known types."""

    def __init__(self, path: pathlib.Path, storage: str = 'mcap'):
        if storage not in STORAGES:
            raise ValueError(f'unknown storage {storage!r}; valid: {", ".join(STORAGES)}')
        path = pathlib.Path(path)
        if path.exists():
            raise FileExistsError(f'bag folder {path} already exists; choose a new one')
        if not path.parent.is_dir():
            raise FileNotFoundError(f'parent folder {path.parent} of the bag does not exist')
        self.storage = storage
        self.store = typestore()
        self._writer = Writer(path, version=9, storage_plugin=STORAGES[storage])
        try:
            self._writer.open()
        except Exception as exc:  # noqa: BLE001 - rosbags raises its own types for I/O errors
            raise OSError(f'cannot create bag {path}: {exc}') from exc
        self._connections = {}

    def add_topic(self, topic: str, msgtype: str) -> None:
        self._connections[topic] = self._writer.add_connection(topic, msgtype, typestore=self.store)

    def checkpoint(self) -> None:
        """Put everything written so far on disk, so that a killed recorder loses at most what
        came after (MCAP: close the pending chunk and flush; sqlite3: commit). The bag still
        lacks metadata.yaml until :meth:`BagWriter.close`; :func:`recover_bag` rebuilds a bag from it.
        (Reaches into rosbags' storage writers, whose version requirements.txt pins.)"""
        storage = getattr(self._writer, 'storage', None)
        try:
            if self.storage == 'mcap':
                if storage.chunk.bio.tell():
                    storage.close_chunk()
                storage.bio.flush()
            else:
                storage.conn.commit()
        except OSError:
            raise
        except Exception as exc:  # noqa: BLE001
            raise OSError(f'checkpoint failed: {exc}') from exc

    def write(self, topic: str, timestamp_ns: int, data: bytes) -> None:
        try:
            self._writer.write(self._connections[topic], timestamp_ns, bytes(data))
        except OSError:
            raise
        except Exception as exc:  # noqa: BLE001
            raise OSError(str(exc)) from exc

    def close(self) -> None:
        if self._writer is not None:
            writer, self._writer = self._writer, None
            try:
                writer.close()
            except Exception as exc:  # noqa: BLE001
                raise OSError(str(exc)) from exc


@dataclasses.dataclass
class TopicData:
    """One topic of a bag: receive times (ns), header stamps (s, NaN without a header), messages."""

    msgtype: str
    recv_ns: np.ndarray
    stamp: np.ndarray
    messages: list


def read_bag(path, topics=None) -> dict[str, TopicData]:
    """Deserialize the bag (or the given topics) into {topic: TopicData}."""
    path = pathlib.Path(path)
    if not path.exists():
        raise BagError(f'{path}: no such bag')
    if path.is_dir() and not (path / 'metadata.yaml').exists():
        hint = (f'; the recording did not end cleanly (SIGKILL?): scripts/recover_bag.py {path} NEW_BAG '
                'rebuilds a bag from what was written' if _storage_files(path) else '')
        raise BagError(f'{path}: not a rosbag2 bag (no metadata.yaml){hint}')
    store = typestore()
    out: dict[str, TopicData] = {}
    try:
        with Reader(path) as reader:
            conns = [c for c in reader.connections if topics is None or c.topic in topics]
            raw = {c.topic: ([], [], []) for c in conns}
            # (an empty connection list would mean "all" to rosbags)
            for conn, t, data in (reader.messages(connections=conns) if conns else ()):
                msg = store.deserialize_cdr(data, conn.msgtype)
                rec = raw[conn.topic]
                rec[0].append(t)
                header = getattr(msg, 'header', None)
                rec[1].append(header.stamp.sec + 1e-9 * header.stamp.nanosec if header is not None else np.nan)
                rec[2].append(msg)
            for c in conns:
                times, stamps, msgs = raw[c.topic]
                out[c.topic] = TopicData(c.msgtype, np.array(times, dtype=np.int64), np.array(stamps), msgs)
    except BagError:
        raise
    except Exception as exc:  # noqa: BLE001 - rosbags/mcap/sqlite raise many types for broken files
        raise BagError(f'{path}: cannot read the bag ({type(exc).__name__}: {exc})') from exc
    return out


def message_counts(path) -> dict[str, int]:
    """Messages per topic of a bag, from its index. BagError as :func:`read_bag`."""
    path = pathlib.Path(path)
    if not (path / 'metadata.yaml').is_file():
        raise BagError(f'{path}: not a rosbag2 bag (no metadata.yaml)')
    try:
        with Reader(path) as reader:
            return {topic: info.msgcount for topic, info in reader.topics.items()}
    except Exception as exc:  # noqa: BLE001 - rosbags/mcap/sqlite raise many types for broken files
        raise BagError(f'{path}: cannot read the bag ({type(exc).__name__}: {exc})') from exc


def raw_messages(path, topics=None) -> tuple[dict[str, str], list[tuple[int, str, bytes]]]:
    """The serialized messages of a bag as recorded: ({topic: type}, [(time ns, topic, CDR bytes)])
    in time order (for a player: no deserialization). BagError as :func:`read_bag`."""
    path = pathlib.Path(path)
    if not (path / 'metadata.yaml').is_file():
        raise BagError(f'{path}: not a rosbag2 bag (no metadata.yaml)')
    try:
        with Reader(path) as reader:
            conns = [c for c in reader.connections if topics is None or c.topic in topics]
            types = {c.topic: c.msgtype for c in conns}
            messages = [(t, conn.topic, bytes(data)) for conn, t, data in
                        (reader.messages(connections=conns) if conns else ())]
    except Exception as exc:  # noqa: BLE001 - rosbags/mcap/sqlite raise many types for broken files
        raise BagError(f'{path}: cannot read the bag ({type(exc).__name__}: {exc})') from exc
    messages.sort(key=lambda m: m[0])
    return types, messages


def chunk_series(data: dict, topic: str, layout: dict, period_ns: int | None = None):
    """The samples of a chunked topic of ``read_bag``'s result as one Series (delta_description.chunks);
    BagError when the topic is absent, a chunk is malformed or (``period_ns``) the period differs."""
    from delta_description.chunks import ChunkError, decode, join
    if topic not in data or not data[topic].messages:
        raise BagError(f'the bag has no messages on {topic}')
    try:
        out = join([decode(m, layout) for m in data[topic].messages])
    except ChunkError as exc:
        raise BagError(f'{topic}: {exc}') from None
    if period_ns is not None and out.period_ns != period_ns:
        raise BagError(f'{topic}: samples every {out.period_ns} ns, not every {period_ns} ns')
    return out


def require_topics(data: dict[str, TopicData], needed, path='bag') -> None:
    missing = [t for t in needed if t not in data or not data[t].messages]
    if missing:
        raise BagError(f'{path}: missing topics (or no messages on them): {", ".join(missing)}; '
                       f'present: {", ".join(sorted(data)) or "none"}')


# -- recovery of a bag whose recorder was killed (no metadata.yaml) ------------------------

MCAP_MAGIC = b'\x89MCAP0\r\n'


def _storage_files(folder: pathlib.Path) -> list[pathlib.Path]:
    return sorted(folder.glob('*.mcap')) + sorted(folder.glob('*.db3'))


def _u16(b, o):
    return int.from_bytes(b[o:o + 2], 'little'), o + 2


def _u32(b, o):
    return int.from_bytes(b[o:o + 4], 'little'), o + 4


def _u64(b, o):
    return int.from_bytes(b[o:o + 8], 'little'), o + 8


class _DamagedRecord(Exception):
    """A record whose length is intact but whose content does not parse (flipped or overwritten bytes)."""


# what a recorded name can be: a ROS topic and a message type; anything else in a record is damage
_TOPIC_NAME = re.compile(r'/[A-Za-z0-9_~{}/]*')
_TYPE_NAME = re.compile(r'[A-Za-z][A-Za-z0-9_]*/(msg|srv|action)/[A-Za-z][A-Za-z0-9_]*')


def _string(b, o, end, pattern):
    n, o = _u32(b, o)
    if o + n > end:
        raise _DamagedRecord('a string runs past its record')
    try:
        text = bytes(b[o:o + n]).decode()
    except UnicodeDecodeError as exc:
        raise _DamagedRecord(f'a name is not UTF-8 ({exc.reason})') from None
    if pattern is not None and not pattern.fullmatch(text):
        raise _DamagedRecord(f'{text!r} is not a valid name')
    return text, o + n


def _mcap_records(data, start, end, found):
    """Walk MCAP records in data[start:end]; stop at the first incomplete one (a truncated file).
    A record whose length fits but whose content does not parse is skipped and listed in
    found['damaged'] (the stack's recorder writes no chunk CRCs, so parsing is the only check).
    found: {'schemas': {id: name}, 'channels': {id: (topic, schema id)}, 'messages': [...],
    'damaged': [(byte offset, reason)]}."""
    o = start
    while o + 9 <= end:
        op = data[o]
        length, body = _u64(data, o + 1)
        if body + length > end:
            return False                   # truncated here
        try:
            if not _mcap_record(data, op, body, body + length, found):
                return False
        except _DamagedRecord as exc:
            found['damaged'].append((o, str(exc)))
        o = body + length
    return True


def _mcap_record(data, op, body, end, found) -> bool:
    """Read one record's content into ``found``; False when a chunk inside it is truncated."""
    if op == 0x03:                         # Schema: id, name, encoding, data
        sid, q = _u16(data, body)
        found['schemas'][sid], _ = _string(data, q, end, _TYPE_NAME)
    elif op == 0x04:                       # Channel: id, schema id, topic, encoding, metadata
        cid, q = _u16(data, body)
        sid, q = _u16(data, q)
        topic, _ = _string(data, q, end, _TOPIC_NAME)
        found['channels'][cid] = (topic, sid)
    elif op == 0x05:                       # Message: channel, sequence, log time, publish time, data
        if end - body < 22:
            raise _DamagedRecord('a message record shorter than its header')
        cid, q = _u16(data, body)
        log_time, _ = _u64(data, q + 4)
        found['messages'].append((cid, log_time, bytes(data[q + 20:end])))
    elif op == 0x06:                       # Chunk: start, end, size, crc, compression, records
        compression, q = _string(data, body + 28, end, None)
        size, q = _u64(data, q)
        if compression in ('lz4', 'zstd'):
            raise BagError(f'chunk compression {compression!r} is not supported by recovery')
        if compression:
            raise _DamagedRecord(f'a chunk with the unknown compression {compression!r}')
        if q + size > end:
            raise _DamagedRecord('a chunk whose records run past its end')
        return _mcap_records(data, q, q + size, found)
    return True


@dataclasses.dataclass
class Salvaged:
    """What a storage folder holds: {topic: msgtype}, [(topic, recv ns, CDR)] in file order, and
    [(file, byte offset or -1, reason)] for every record that was skipped as damaged (-1: a channel
    dropped because its schema record is missing)."""
    msgtypes: dict[str, str]
    records: list[tuple[str, int, bytes]]
    damaged: list[tuple[str, int, str]]


def _salvage_mcap(path: pathlib.Path):
    data = memoryview(path.read_bytes())
    if bytes(data[:8]) != MCAP_MAGIC:
        raise BagError(f'{path}: not an MCAP file')
    found = {'schemas': {}, 'channels': {}, 'messages': [], 'damaged': []}
    _mcap_records(data, 8, len(data), found)
    damaged = [(str(path), o, why) for o, why in found['damaged']]
    topics, msgtypes = {}, {}
    for cid, (topic, sid) in found['channels'].items():
        if sid in found['schemas']:
            topics[cid], msgtypes[topic] = topic, found['schemas'][sid]
        else:                              # a message type lost with its schema record: untyped data
            damaged.append((str(path), -1, f'channel {topic}: its schema record is missing or damaged'))
    records = [(topics[cid], t, d) for cid, t, d in found['messages'] if cid in topics]
    return msgtypes, records, damaged


def _salvage_sqlite3(path: pathlib.Path):
    import sqlite3
    try:
        con = sqlite3.connect(f'file:{path}?mode=ro', uri=True)
        try:
            topics = {i: (name, kind) for i, name, kind in con.execute('SELECT id, name, type FROM topics')}
            rows = con.execute('SELECT topic_id, timestamp, data FROM messages ORDER BY timestamp').fetchall()
        finally:
            con.close()
    except sqlite3.Error as exc:
        raise BagError(f'{path}: cannot read the database ({exc})') from exc
    msgtypes = {name: kind for name, kind in topics.values()}
    return msgtypes, [(topics[i][0], t, bytes(d)) for i, t, d in rows if i in topics], []


def salvage(folder) -> Salvaged:
    """What a bag folder without metadata.yaml still holds, the messages in file order (MCAP: every
    complete record; sqlite3: every committed row)."""
    folder = pathlib.Path(folder)
    files = _storage_files(folder) if folder.is_dir() else []
    if not files:
        raise BagError(f'{folder}: no .mcap or .db3 file to recover from')
    out = Salvaged({}, [], [])
    for f in files:
        kinds, recs, damaged = _salvage_mcap(f) if f.suffix == '.mcap' else _salvage_sqlite3(f)
        out.msgtypes.update(kinds)
        out.records.extend(recs)
        out.damaged.extend(damaged)
    return out


@dataclasses.dataclass
class Recovery:
    counts: dict[str, int]                  # messages written, per topic
    damaged: list[tuple[str, int, str]]     # records skipped: (file, byte offset, reason)


def recover_bag(folder, out, storage: str = 'mcap') -> Recovery:
    """Write a complete bag at ``out`` from what ``folder`` holds."""
    salvaged = salvage(folder)
    msgtypes, records = salvaged.msgtypes, salvaged.records
    writer = BagWriter(pathlib.Path(out), storage)
    counts = {}
    try:
        for topic, kind in msgtypes.items():
            writer.add_topic(topic, kind)
            counts[topic] = 0
        for topic, t, data in records:
            writer.write(topic, t, data)
            counts[topic] += 1
    finally:
        writer.close()
    return Recovery(counts, salvaged.damaged)

"""Writing and reading the stack's bags with rosbags (no ROS runtime needed).

Reading returns plain numpy arrays per topic; a missing, empty, truncated or
corrupt bag, or one without the topics a tool needs, raises :class:`BagError`
with a message that says what is wrong (tools print it; no traceback).
"""
from __future__ import annotations

import dataclasses
import pathlib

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
        raise BagError(f'{path}: not a rosbag2 bag (no metadata.yaml); was the recording interrupted '
                       'by SIGKILL? A recorder stopped by SIGINT/SIGTERM writes it')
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


def require_topics(data: dict[str, TopicData], needed, path='bag') -> None:
    missing = [t for t in needed if t not in data or not data[t].messages]
    if missing:
        raise BagError(f'{path}: missing topics (or no messages on them): {", ".join(missing)}; '
                       f'present: {", ".join(sorted(data)) or "none"}')

"""Recovering a bag whose recorder died: checkpoints put messages on disk; salvage reads every
complete record of a truncated MCAP file or every committed sqlite3 row (no ROS runtime)."""
import shutil
import subprocess
import sys

import numpy as np
import pytest

from delta_description import exit_codes

from delta_ident.bags import BagError, BagWriter, read_bag, recover_bag, salvage
from delta_ident.typestore import typestore

from conftest import REPO

TOPIC, MSGTYPE = '/delta/ground_truth', 'delta_msgs/msg/PlantGroundTruthChunk'


def _gt_bytes(k: int) -> bytes:
    store = typestore()
    cls = store.types[MSGTYPE]
    time_cls, header_cls = store.types['builtin_interfaces/msg/Time'], store.types['std_msgs/msg/Header']
    z = np.zeros(3)
    msg = cls(header=header_cls(stamp=time_cls(sec=k // 1000, nanosec=(k % 1000) * 1_000_000), frame_id='base'),
              period=store.types['builtin_interfaces/msg/Duration'](sec=0, nanosec=1_000_000), payload_mass=0.0,
              joint_position=np.full(3, 0.001 * k), joint_velocity=z, ee_position=z, ee_velocity=z,
              disturbance_torque=z, applied_effort=z, loop_closure_error=np.zeros(1))    # one sample per chunk
    return bytes(store.serialize_cdr(msg, MSGTYPE))


def _write_unclosed(folder, storage, n_checkpointed, n_after):
    """A bag written like a recorder that is killed: n_checkpointed messages, a checkpoint, more
    messages, then the files as they are on disk (copied before any close)."""
    w = BagWriter(folder, storage)
    w.add_topic(TOPIC, MSGTYPE)
    for k in range(n_checkpointed):
        w.write(TOPIC, 1_000 + k, _gt_bytes(k))
    w.checkpoint()
    for k in range(n_checkpointed, n_checkpointed + n_after):
        w.write(TOPIC, 1_000 + k, _gt_bytes(k))
    killed = folder.parent / f'{folder.name}_killed'
    shutil.copytree(folder, killed)          # what a SIGKILL would leave
    w.close()
    return killed


@pytest.mark.parametrize('storage', ['mcap', 'sqlite3'])
def test_a_killed_recording_is_recovered_up_to_its_last_checkpoint(tmp_path, storage):
    killed = _write_unclosed(tmp_path / 'bag', storage, 300, 40)
    with pytest.raises(BagError, match='recover_bag.py'):
        read_bag(killed)                     # no metadata.yaml: the error says what to do
    counts = recover_bag(killed, tmp_path / 'recovered').counts
    n = counts[TOPIC]
    assert 300 <= n <= 340
    data = read_bag(tmp_path / 'recovered')[TOPIC]
    assert np.allclose(data.stamp, np.arange(n) * 1e-3)          # a prefix, in order, nothing corrupted
    assert np.allclose([m.joint_position[0] for m in data.messages], 0.001 * np.arange(n))
    assert data.recv_ns.tolist() == list(range(1_000, 1_000 + n))


def test_a_truncated_mcap_file_yields_a_prefix_at_every_cut(tmp_path):
    killed = _write_unclosed(tmp_path / 'bag', 'mcap', 200, 0)
    mcap = next(killed.glob('*.mcap'))
    whole = mcap.read_bytes()
    full = len(salvage(killed).records)
    assert full == 200
    seen = []
    for cut in np.linspace(8, len(whole), 40).astype(int):
        mcap.write_bytes(whole[:cut])
        records = salvage(killed).records
        assert all(t == 1_000 + k for k, (_, t, _) in enumerate(records))   # never garbage, always a prefix
        seen.append(len(records))
    assert seen == sorted(seen) and seen[0] == 0


def test_recovery_refuses_what_it_cannot_use(tmp_path):
    (tmp_path / 'empty').mkdir()
    with pytest.raises(BagError, match='no .mcap or .db3'):
        salvage(tmp_path / 'empty')
    junk = tmp_path / 'junk'
    junk.mkdir()
    (junk / 'junk.mcap').write_bytes(b'not an mcap file at all')
    with pytest.raises(BagError, match='not an MCAP file'):
        salvage(junk)
    res = subprocess.run([sys.executable, str(REPO / 'scripts' / 'recover_bag.py'), str(junk), str(tmp_path / 'o')],
                         capture_output=True, text=True)
    assert res.returncode == exit_codes.BAD_INPUT and 'not an MCAP file' in res.stderr and 'Traceback' not in res.stderr


def test_a_recording_killed_before_its_first_flush_is_refused_on_stderr(tmp_path):
    """make fuzz found recover_bag exiting 2 (a bad command line) with its message on stdout on a
    storage file that holds no complete message: it is BAD_INPUT, in one line on stderr."""
    killed = _write_unclosed(tmp_path / 'bag', 'mcap', 0, 0)
    res = subprocess.run([sys.executable, str(REPO / 'scripts' / 'recover_bag.py'), str(killed), str(tmp_path / 'o')],
                         capture_output=True, text=True)
    assert res.returncode == exit_codes.BAD_INPUT, (res.returncode, res.stdout, res.stderr)
    assert 'holds no complete message' in res.stderr and 'Traceback' not in res.stderr and not res.stdout.strip()


def _two_topic_unclosed(folder, n):
    """An unclosed MCAP bag with the ground truth and a second topic, n messages each."""
    w = BagWriter(folder, 'mcap')
    w.add_topic(TOPIC, MSGTYPE)
    w.add_topic('/delta/other', MSGTYPE)
    for k in range(n):
        w.write(TOPIC, 1_000 + k, _gt_bytes(k))
        w.write('/delta/other', 1_000 + k, _gt_bytes(k))
    w.checkpoint()
    killed = folder.parent / f'{folder.name}_killed'
    shutil.copytree(folder, killed)
    w.close()
    return killed


@pytest.mark.parametrize('damage, reason', [(b'\xff', 'not UTF-8'), (b'#', 'is not a valid name')])
def test_a_damaged_name_skips_its_record_and_keeps_the_rest(tmp_path, damage, reason):
    """What CI's bag fuzzing found: a bit flip in a channel's topic name ended recover_bag.py in a
    UnicodeDecodeError traceback. A record that does not parse is skipped and named; the others
    (here the second topic) are recovered whole."""
    killed = _two_topic_unclosed(tmp_path / 'bag', 50)
    mcap = next(killed.glob('*.mcap'))
    data = bytearray(mcap.read_bytes())
    at = data.index(b'/delta/ground_truth') + 3          # inside the channel record's topic name
    data[at:at + 1] = damage
    mcap.write_bytes(bytes(data))
    salvaged = salvage(killed)
    assert len(salvaged.damaged) == 1 and reason in salvaged.damaged[0][2], salvaged.damaged
    assert set(salvaged.msgtypes) == {'/delta/other'}
    assert [t for _, t, _ in salvaged.records] == list(range(1_000, 1_050))
    res = subprocess.run([sys.executable, str(REPO / 'scripts' / 'recover_bag.py'), str(killed), str(tmp_path / 'o')],
                         capture_output=True, text=True)
    assert res.returncode == exit_codes.OK and 'Traceback' not in res.stderr, res.stderr
    assert 'skipped 1 damaged record(s)' in res.stderr and reason in res.stderr
    assert read_bag(tmp_path / 'o')['/delta/other'].recv_ns.tolist() == list(range(1_000, 1_050))


def test_a_damaged_schema_drops_only_the_channels_that_need_it(tmp_path):
    killed = _two_topic_unclosed(tmp_path / 'bag', 5)
    mcap = next(killed.glob('*.mcap'))
    data = bytearray(mcap.read_bytes())
    at = data.index(MSGTYPE.encode()) + 2                 # the schema record's type name
    data[at] = 0xfe
    mcap.write_bytes(bytes(data))
    salvaged = salvage(killed)
    assert salvaged.records == [] and salvaged.msgtypes == {}
    reasons = [why for _, _, why in salvaged.damaged]
    assert 'not UTF-8' in reasons[0] and sum('schema record is missing' in r for r in reasons) == 2, reasons

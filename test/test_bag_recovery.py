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
    counts = recover_bag(killed, tmp_path / 'recovered')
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
    full = len(salvage(killed)[1])
    assert full == 200
    seen = []
    for cut in np.linspace(8, len(whole), 40).astype(int):
        mcap.write_bytes(whole[:cut])
        _, records = salvage(killed)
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

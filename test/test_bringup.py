"""bringup end to end: equivalence with the offline runner, refusals, node failure, Ctrl-C."""
import json
import os
import pathlib
import re
import shutil
import signal
import subprocess
import sys
import time

import numpy as np
import pytest

from delta_description import exit_codes

from delta_sim.offline import run_offline
from delta_bringup.processes import child_processes as children_of, pid_alive

from conftest import REPO

pytestmark = pytest.mark.ros
BRINGUP = [sys.executable, str(REPO / 'scripts' / 'bringup.py')]


def flat(d, prefix=''):
    for k, v in d.items():
        if isinstance(v, (list, tuple)):
            for i, x in enumerate(v):
                yield f'{prefix}{k}[{i}]', x
        elif isinstance(v, (int, float)) and not isinstance(v, bool):
            yield prefix + k, v


@pytest.mark.parametrize('controller,scenario,engine', [('fosmc', 'nominal', 'pybullet'), ('smc', 'noise', 'pybullet'),
                                                        ('fosmc', 'disturbance', 'mujoco')])
def test_lockstep_ros_run_equals_offline_run(tmp_path, controller, scenario, engine):
    out = tmp_path / 'metrics.json'
    duration = 1.5 if scenario != 'disturbance' else 5.5          # Eq. 36 starts at 5 s
    res = subprocess.run(BRINGUP + ['--controller', controller, '--trajectory', '3', '--scenario', scenario,
                                    '--engine', engine, '--duration', str(duration), '--metrics-json', str(out),
                                    '--log-dir', str(tmp_path)],
                         capture_output=True, text=True, timeout=180)
    assert res.returncode == 0, res.stderr[-3000:]
    assert 'RMSE theta' in res.stdout and f'{engine} plant' in res.stdout
    ros = json.loads(out.read_text())
    assert (ros['controller'], ros['trajectory'], ros['scenario'], ros['engine']) == (controller, 'spiral3', scenario, engine)
    offline = run_offline(controller, '3', scenario, duration, engine=engine).metrics.as_dict()
    # what the nodes warned of (a resend, a second commander, a dropped message) explains a difference
    warned = [ln for log in sorted(tmp_path.glob('*.log')) for ln in log.read_text().splitlines()
              if '[WARN]' in ln or '[ERROR]' in ln]
    compared = 0
    for key, value in flat(offline):
        assert ros_value(ros, key) == pytest.approx(value, rel=1e-6, abs=1e-15), (key, warned[-20:])
        compared += 1
    assert compared > 15


def ros_value(d, key):
    if '[' in key:
        name, idx = key[:-1].split('[')
        return d[name][int(idx)]
    return d[key]


def test_unknown_choices_are_refused_with_the_valid_ones():
    for args, valid in ((['--controller', 'lqr'], 'fosmc'), (['--trajectory', '7'], "'1'"),
                        (['--scenario', 'storm'], 'payload')):
        res = subprocess.run(BRINGUP + args, capture_output=True, text=True, timeout=300)
        assert res.returncode == exit_codes.USAGE and valid in res.stderr, res.stderr


def test_a_node_dying_mid_run_stops_bringup_naming_it(tmp_path):
    proc = subprocess.Popen(BRINGUP + ['--duration', '60', '--log-dir', str(tmp_path)],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        deadline = time.monotonic() + 180
        victim = None
        while victim is None and time.monotonic() < deadline:
            # the controller is up once its log says so
            log = tmp_path / 'delta_controller.log'
            if log.exists() and 'controller up' in log.read_text():
                victim = next((p for p, cmd in children_of(proc.pid) if 'controller_node' in cmd), None)
            time.sleep(0.05)   # polling a file written by another process; no ROS event to wait on
        assert victim is not None, 'the controller never came up'
        kids = [p for p, _ in children_of(proc.pid)]
        os.kill(victim, signal.SIGKILL)
        t0 = time.monotonic()
        _, err = proc.communicate(timeout=180)
        elapsed = time.monotonic() - t0
        assert proc.returncode != 0
        assert 'delta_controller' in err and 'failed' in err
        # noticed within 2 s on a quiet host (elapsed is wall-clock: reported, not asserted)
        print(f'bringup stopped {elapsed:.1f} s after the controller died')
        assert not [p for p in kids if pid_alive(p)]
    finally:
        if proc.poll() is None:
            proc.kill()


def test_ctrl_c_leaves_nothing_behind(tmp_path):
    proc = subprocess.Popen(BRINGUP + ['--duration', '60', '--log-dir', str(tmp_path)],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        deadline = time.monotonic() + 180
        while time.monotonic() < deadline:
            log = tmp_path / 'delta_plant.log'
            if log.exists() and 'plant up' in log.read_text():
                break
            time.sleep(0.05)
        kids = [p for p, _ in children_of(proc.pid)]
        assert kids
        proc.send_signal(signal.SIGINT)
        _, err = proc.communicate(timeout=180)
        assert proc.returncode == 130 and 'interrupted' in err
        assert not [p for p in kids if pid_alive(p)]
    finally:
        if proc.poll() is None:
            proc.kill()


def test_bag_of_a_bringup_run_gives_the_printed_metrics(tmp_path):
    bag, printed, analysed = tmp_path / 'bag', tmp_path / 'bringup.json', tmp_path / 'bag.json'
    res = subprocess.run(BRINGUP + ['--controller', 'pd', '--trajectory', '2', '--duration', '1.0', '--record',
                                    str(bag), '--metrics-json', str(printed)], capture_output=True, text=True,
                         timeout=180)
    assert res.returncode == 0, res.stderr[-2000:]
    res = subprocess.run([sys.executable, str(REPO / 'scripts' / 'analyze_bag.py'), str(bag), '--metrics-json',
                          str(analysed), '--figures', str(tmp_path / 'fig')], capture_output=True, text=True,
                         timeout=120)
    assert res.returncode == 0, res.stderr
    a, b = json.loads(analysed.read_text()), json.loads(printed.read_text())
    assert a['samples'] == b['samples'] == 1000
    for key, value in flat(b):
        if key in ('steps_per_second', 'duration', 'substeps', 'first_truth_published_unix_s', 'period'):  # the run's set-up
            continue
        assert ros_value(a, key) == pytest.approx(value, rel=1e-12), key
    assert (tmp_path / 'fig' / 'run.png').stat().st_size > 10_000
    # replay regression on the same bag: the recorded law gives the recorded torques, another one differs
    replay = [sys.executable, str(REPO / 'scripts' / 'replay_compare.py'), str(bag)]
    same = subprocess.run(replay, capture_output=True, text=True, timeout=120)
    assert same.returncode == 0 and 'recorded pd, replayed pd' in same.stdout, same.stderr
    assert max(replay_max_differences(same.stdout)) <= 1e-12, same.stdout
    # the same through a real controller node over the graph, lockstep on the recorded stamps
    node = subprocess.run(replay + ['--graph'], capture_output=True, text=True, timeout=600)
    assert node.returncode == 0 and 'replayed pd (node over the graph)' in node.stdout, node.stderr
    assert node.stdout.split('states')[0].split()[-1] == same.stdout.split('states')[0].split()[-1]     # as many
    assert max(replay_max_differences(node.stdout)) <= 1e-12, node.stdout
    other = subprocess.run(replay + ['--controller', 'smc', '--figure', str(tmp_path / 'diff.png')],
                           capture_output=True, text=True, timeout=120)
    assert other.returncode == 0 and min(replay_max_differences(other.stdout)) > 1e-6, other.stdout
    assert (tmp_path / 'diff.png').stat().st_size > 10_000
    # an animation of the same bag: frames that show the robot moving
    gif = tmp_path / 'run.gif'
    res = subprocess.run([sys.executable, str(REPO / 'scripts' / 'animate.py'), str(bag), str(gif), '--fps', '5',
                          '--size', '3'], capture_output=True, text=True, timeout=300)
    assert res.returncode == 0, res.stderr[-2000:]
    from PIL import Image
    with Image.open(gif) as im:
        assert im.n_frames == 6                       # 1 s of the run at 5 frames per second, both ends
        first = np.asarray(im.convert('RGB'), dtype=float)
        im.seek(im.n_frames - 1)
        last = np.asarray(im.convert('RGB'), dtype=float)
    assert first.std() > 10 and np.abs(first - last).mean() > 0.1      # not blank, and the robot moved


def replay_max_differences(table: str) -> list[float]:
    return [float(line.split('|')[2]) for line in table.splitlines() if line.startswith('| ') and
            line.split('|')[1].strip().isdigit()]


def test_analyze_bag_refuses_a_broken_bag(tmp_path):
    res = subprocess.run([sys.executable, str(REPO / 'scripts' / 'analyze_bag.py'), str(tmp_path)],
                         capture_output=True, text=True, timeout=300)
    assert res.returncode == exit_codes.BAD_INPUT and 'metadata.yaml' in res.stderr and 'Traceback' not in res.stderr


@pytest.mark.realtime
def test_a_realtime_run_completes_with_metrics(tmp_path):
    """Wall-clock paced at 500 Hz: the run ends on time and reports the tracking (a state the
    controller did not answer in time is a deadline miss, not a missing sample)."""
    out, stats = tmp_path / 'metrics.json', tmp_path / 'rt.json'
    res = subprocess.run(BRINGUP + ['--realtime', '--period', '0.002', '--duration', '2', '--metrics-json', str(out),
                                    '--realtime-stats', str(stats), '--log-dir', str(tmp_path)],
                         capture_output=True, text=True, timeout=180)
    assert res.returncode == 0, res.stderr[-3000:]
    m = json.loads(out.read_text())
    assert m['mode'] == 'realtime' and 0 < m['global_norm'] < 0.05          # SI: below 50 mm-scale error
    s = json.loads(stats.read_text())
    assert s['ticks'] >= 1000 and 0 <= s['deadline_misses'] < s['ticks']
    assert 0 < s['latency_p50_s'] < 0.1


@pytest.mark.parametrize('keep', [False, True])
def test_the_last_line_says_where_the_logs_are_and_a_clean_run_removes_them(keep):
    res = subprocess.run(BRINGUP + ['--duration', '0.2'] + (['--keep-logs'] if keep else []),
                         capture_output=True, text=True, timeout=300)
    assert res.returncode == 0, res.stderr[-2000:]
    last = res.stderr.strip().splitlines()[-1]
    folder = pathlib.Path(last.split('(')[1].split(';')[0] if not keep else last.split('node logs in ')[1])
    assert folder.name.startswith('delta_bringup_')
    if keep:
        assert folder.is_dir() and (folder / 'delta_plant.log').is_file(), last
        shutil.rmtree(folder)
    else:
        assert 'removed' in last and not folder.exists(), last


def test_replay_refuses_a_bag_of_another_robot_in_one_line(tmp_path):
    from rclpy.serialization import serialize_message
    from std_msgs.msg import String

    from delta_description import load_robot
    from delta_description.urdf import urdf
    from delta_ident.bags import BagWriter
    other = load_robot().replace(upper_arm_length=0.25)
    writer = BagWriter(tmp_path / 'bag')
    writer.add_topic('/robot_description', 'std_msgs/msg/String')
    writer.write('/robot_description', 1, serialize_message(String(data=urdf(other))))
    writer.close()
    res = subprocess.run([sys.executable, str(REPO / 'scripts' / 'replay_compare.py'), str(tmp_path / 'bag')],
                         capture_output=True, text=True, timeout=120)
    assert res.returncode == exit_codes.BAD_INPUT
    assert res.stderr.strip().count('\n') == 0 and 'was recorded with another robot' in res.stderr, res.stderr
    res = subprocess.run([sys.executable, str(REPO / 'scripts' / 'play_bag.py'), str(tmp_path / 'bag'), '--view'],
                         capture_output=True, text=True, timeout=120)
    assert res.returncode == exit_codes.BAD_INPUT and 'was recorded with another robot' in res.stderr, res.stderr


def test_the_help_names_each_default_once(capsys):
    from delta_bringup.bringup import parse_args
    with pytest.raises(SystemExit):
        parse_args(['--help'])
    out = capsys.readouterr().out
    options = re.split(r'\n  (?=-)', out)
    assert len(options) > 20
    assert [o for o in options if o.count('(default') > 1] == []
    assert '(default: )' not in out and '(default: None)' not in out
    assert '(default: 10.0)' in out         # --duration: an argparse default still shown

"""A control law from outside the project, working everywhere: examples/delta_law_example is
installed from a copy outside the tree into a private target folder (on PYTHONPATH for the
processes of this test only: the shared venv is not changed), then run through its own tests,
bringup, the controller node's parameter descriptions, experiments and tuning; removing the
folder uninstalls it. Nothing in src/ knows the law: the stack finds it through the entry-point
group delta_control.laws. And a law that fails to load is named while the others load."""
import os
import pathlib
import shutil
import subprocess
import sys

import pytest

REPO = pathlib.Path(__file__).resolve().parents[1]
EXAMPLE = REPO / 'examples' / 'delta_law_example'

pytestmark = [pytest.mark.ros, pytest.mark.slow]


@pytest.fixture(scope='module')
def installed(tmp_path_factory):
    """(env with the law's folder on PYTHONPATH, the folder): pip-installed from a copy of the example."""
    root = tmp_path_factory.mktemp('law_plugin')
    source = root / 'source'
    shutil.copytree(EXAMPLE, source, ignore=shutil.ignore_patterns('__pycache__', '*.egg-info', 'build'))
    target = root / 'site'
    subprocess.run([sys.executable, '-m', 'pip', 'install', '--quiet', '--disable-pip-version-check', '--no-deps',
                    '--no-build-isolation', '--target', str(target), str(source)], check=True, timeout=600)
    env = dict(os.environ, PYTHONPATH=os.pathsep.join([str(target), os.environ.get('PYTHONPATH', '')]).rstrip(os.pathsep))
    yield env, target
    shutil.rmtree(target)                       # the uninstall


def _run(env, *argv, timeout=600):
    return subprocess.run([sys.executable, *map(str, argv)], env=env, capture_output=True, text=True, timeout=timeout,
                          cwd=REPO)


def test_the_law_is_found_and_passes_its_own_tests(installed):
    env, target = installed
    found = _run(env, '-c', 'from delta_control import law_api, laws; import delta_law_example.pid as p; '
                            'print(law_api.law_names(), p.__file__, law_api.load_errors())')
    assert found.returncode == 0, found.stderr
    assert "'pid'" in found.stdout and str(target) in found.stdout and '()' in found.stdout
    tests = _run(env, '-m', 'pytest', '-q', '-p', 'no:cacheprovider', '-n', '0', '-c', os.devnull,
                 EXAMPLE / 'tests')
    assert tests.returncode == 0, tests.stdout + tests.stderr


def test_bringup_runs_it_and_the_node_describes_its_gains(installed, ros_graph):
    env, _ = installed
    run = _run(env, REPO / 'scripts' / 'bringup.py', '--controller', 'pid', '--duration', '0.5')
    assert run.returncode == 0, run.stderr
    assert 'pid on spiral1' in run.stdout and 'global norm' in run.stdout
    # the parameters as `ros2 param describe /delta_controller pid.ki` shows them
    from rcl_interfaces.srv import DescribeParameters
    from rosutil import spin_until
    ros_graph.group.start('controller', [sys.executable, '-m', 'delta_control.controller_node'],
                          extra_env={'PYTHONPATH': env['PYTHONPATH']})
    ros_graph.wait_for_nodes('delta_controller')
    client = ros_graph.node.create_client(DescribeParameters, '/delta_controller/describe_parameters')
    spin_until(ros_graph, client.service_is_ready, what='describe_parameters')
    future = client.call_async(DescribeParameters.Request(names=['pid.ki', 'pid.kd', 'controller_type']))
    spin_until(ros_graph, future.done, what='the descriptions')
    ki, kd, kind = future.result().descriptors
    assert 'integral gain' in ki.description and ki.floating_point_range[0].from_value == 0.0
    assert kd.floating_point_range and not ki.read_only
    assert 'pid' in kind.additional_constraints


def test_experiments_and_tuning_take_it(installed, tmp_path):
    env, _ = installed
    out = tmp_path / 'study'
    study = _run(env, REPO / 'scripts' / 'experiments.py', '--laws', 'pd', 'pid', '--scenarios', 'nominal',
                 '--seeds', '1', '--duration', '0.5', '--out', out, '--no-figures', '--workers', '1')
    assert study.returncode == 0, study.stderr
    table = (out / 'table3_nominal.md').read_text()
    assert 'traj 1 PID' in table and 'traj 3 PD' in table
    gains = tmp_path / 'gains.yaml'
    tune = _run(env, REPO / 'scripts' / 'tune_gains.py', '--controllers', 'pid', '--particles', '2', '--iterations',
                '1', '--duration', '0.3', '--workers', '1', '--out', gains)
    assert tune.returncode == 0, tune.stderr
    import yaml
    tuned = yaml.safe_load(gains.read_text())['gains']['pid']
    assert set(tuned) >= {'kp', 'kd', 'ki'}


def test_a_law_that_fails_to_import_is_named_and_the_others_load(tmp_path):
    """A broken plug-in (its module raises at import) in a folder on PYTHONPATH: one line naming it,
    every other law still there."""
    dist = tmp_path / 'broken_law-0.1.dist-info'
    dist.mkdir()
    (dist / 'METADATA').write_text('Metadata-Version: 2.1\nName: broken-law\nVersion: 0.1\n')
    (dist / 'entry_points.txt').write_text('[delta_control.laws]\nbroken = broken_law:Law\n')
    (tmp_path / 'broken_law.py').write_text('raise RuntimeError("this law is broken")\n')
    env = dict(os.environ, PYTHONPATH=str(tmp_path))
    found = _run(env, '-c', 'from delta_control import law_api; print(law_api.law_names()); '
                            'print(*law_api.load_errors(), sep="\\n")')
    assert found.returncode == 0, found.stderr
    names, *errors = found.stdout.strip().splitlines()
    assert 'fosmc' in names and 'broken' not in names
    assert len(errors) == 1 and "'broken'" in errors[0] and 'this law is broken' in errors[0]


FAULTY_LAWS = '''
import time

import numpy as np

from delta_control.laws import LawOutput, PDLaw
from delta_control.tick_core import pd_output


def _raises(*args):
    raise RuntimeError('deliberately broken')


def _nan(*args):
    pd_output(*args)
    args[-1][0] = np.nan                  # the TAU row


def _slow(*args):
    until = time.thread_time() + 0.005    # five periods of 1 ms of CPU
    while time.thread_time() < until:
        pass
    pd_output(*args)


class _Python(PDLaw):
    compiled_tick = compiled_period = None


class Raises(_Python):
    name = 'raises'
    law_output = staticmethod(_raises)


class NaN(_Python):
    name = 'nan'
    law_output = staticmethod(_nan)


class Slow(_Python):
    name = 'slow'
    law_output = staticmethod(_slow)


class Shape(_Python):
    name = 'shape'

    def step(self, memory, q, qd, q_d, qd_d, qdd_d, state=None):
        z = np.zeros(2)
        return LawOutput(z, z, z > 0, z, z, z, z)
'''


def test_a_faulty_law_never_reaches_the_joints_and_the_node_keeps_serving(ros_graph, tmp_path):
    """Laws that raise, return NaN or return the wrong shape: each tick's command is the safe output
    (the model's gravity torque at the measured pose), one line names the law and why, and
    controller_type is switched from one to the next and back to fosmc through the node's parameter
    service while it happens. A law that takes five periods of CPU keeps its torque in lockstep (the
    plant waits; a lockstep run must not depend on the load) with one line saying it is too slow
    for realtime."""
    import numpy as np
    from test_controller_node import REF, ROBOT, ControllerRig, states_for

    from delta_control.models import make_model
    dist = tmp_path / 'faulty_laws-0.1.dist-info'
    dist.mkdir()
    (dist / 'METADATA').write_text('Metadata-Version: 2.1\nName: faulty-laws\nVersion: 0.1\n')
    (dist / 'entry_points.txt').write_text('[delta_control.laws]\n' + ''.join(
        f'{n} = faulty_laws:{c}\n' for n, c in (('raises', 'Raises'), ('nan', 'NaN'), ('slow', 'Slow'),
                                                 ('shape', 'Shape'))))
    (tmp_path / 'faulty_laws.py').write_text(FAULTY_LAWS)
    old = ros_graph.group.start_module

    def start_with_the_laws(name, module, args=()):
        return ros_graph.group.start(name, [sys.executable, '-m', module, *args],
                                     extra_env={'PYTHONPATH': str(tmp_path)})
    ros_graph.group.start_module = start_with_the_laws
    try:
        rig = ControllerRig(ros_graph, '--ros-args', '-p', 'controller_type:=raises')
    finally:
        ros_graph.group.start_module = old
    from rosutil import spin_until
    rig.send_reference(0, len(REF) - 1)
    gravity = lambda q: np.clip(make_model(ROBOT).mcg(np.asarray(q), np.zeros(3))[2], -ROBOT.effort_limit,
                                ROBOT.effort_limit)
    log = lambda: ros_graph.group.children[-1].log_tail(200)
    for k, (law, said) in enumerate((('raises', 'RuntimeError: deliberately broken'),
                                     ('nan', 'non-finite torque'), ('shape', 'shape (2,)'),
                                     ('slow', 'too slow for realtime'))):
        if k:
            assert rig.set(controller_type=law)[0].successful
        q, qd = states_for(k)
        rig.send_state(k, q, qd)
        spin_until(ros_graph, lambda k=k: len(rig.commands.messages) == k + 1, what=f'the answer under {law}')
        torque = np.array(rig.commands.messages[k].data)
        if law == 'slow':
            assert np.all(np.isfinite(torque)) and np.abs(torque - gravity(q)).max() > 1e-3   # its own torque
        else:
            np.testing.assert_allclose(torque, gravity(q), atol=1e-9)
        spin_until(ros_graph, lambda law=law, said=said: any(f'law {law}' in ln and said in ln
                                                             for ln in log().splitlines()),
                   what=f'the line naming {law}')
    assert rig.set(controller_type='fosmc')[0].successful
    q, qd = states_for(4)
    rig.send_state(4, q, qd)
    spin_until(ros_graph, lambda: len(rig.commands.messages) == 5, what='the answer under fosmc')
    assert np.all(np.isfinite(rig.commands.messages[4].data))
    assert np.abs(np.array(rig.commands.messages[4].data) - gravity(q)).max() > 1e-3   # a law's torque again
    assert rig.get('controller_type') == 'fosmc'


@pytest.mark.realtime
def test_a_law_slower_than_the_period_gives_the_safe_output_in_realtime(ros_graph, tmp_path):
    """In realtime a tick that takes more CPU than the period is late: its command is the safe output
    (the gravity torque at the measured pose) and one line names the law and why."""
    import numpy as np
    from test_controller_node import REF, ROBOT, ControllerRig, states_for

    from delta_control.models import make_model
    from rosutil import spin_until
    dist = tmp_path / 'faulty_laws-0.1.dist-info'
    dist.mkdir()
    (dist / 'METADATA').write_text('Metadata-Version: 2.1\nName: faulty-laws\nVersion: 0.1\n')
    (dist / 'entry_points.txt').write_text('[delta_control.laws]\nslow = faulty_laws:Slow\n')
    (tmp_path / 'faulty_laws.py').write_text(FAULTY_LAWS)
    old = ros_graph.group.start_module
    ros_graph.group.start_module = lambda name, module, args=(): ros_graph.group.start(
        name, [sys.executable, '-m', module, *args], extra_env={'PYTHONPATH': str(tmp_path)})
    try:
        rig = ControllerRig(ros_graph, '--ros-args', '-p', 'controller_type:=slow', '-p', 'mode:=realtime')
    finally:
        ros_graph.group.start_module = old
    rig.send_reference(0, len(REF) - 1)
    q, qd = states_for(0)
    # realtime answers the newest state and drops one that comes before the first reference (the two
    # topics do not keep each other's order): the same state with a newer stamp until one is answered
    sent = [0]

    def answered():
        if not rig.commands.messages and sent[0] < len(REF) - 2:
            sent[0] += 1
            rig.send_state(sent[0], q, qd)
        return len(rig.commands.messages) >= 1
    rig.send_state(0, q, qd)
    spin_until(ros_graph, answered, what='the answer under the slow law')
    gravity = np.clip(make_model(ROBOT).mcg(np.asarray(q), np.zeros(3))[2], -ROBOT.effort_limit, ROBOT.effort_limit)
    np.testing.assert_allclose(rig.commands.messages[0].data, gravity, atol=1e-9)
    log = lambda: ros_graph.group.children[-1].log_tail(200)
    spin_until(ros_graph, lambda: any('law slow' in ln and 'longer than the period' in ln for ln in log().splitlines()),
               what='the line naming the slow law')

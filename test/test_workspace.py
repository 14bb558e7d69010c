"""The ROS 2 way of building and running: ``colcon build --symlink-install`` of a copy of the
workspace, each package importing from the install spaces of what it declares alone, every
executable where ``ros2 run`` looks for it, each node started from the install space and seen on
the graph; and the project's venv as an ament prefix.

The venv holds the workspace's packages in editable mode too; the processes started here drop
the checkout's ``src/`` from ``sys.path`` so that only the install space under test can serve.
"""
from __future__ import annotations

import os
import pathlib
import shutil
import signal
import subprocess
import sys
import xml.etree.ElementTree as ET

import pytest

REPO = pathlib.Path(__file__).resolve().parents[1]
SRC = REPO / 'src'
VENV = pathlib.Path(sys.prefix)
COLCON = VENV / 'bin' / 'colcon'

# package -> {executable: extra ROS arguments it needs to start}
NODES = {
    'delta_sim': {'delta_plant': []},
    'delta_hardware': {'delta_hardware': ['-p', 'autostart:=false']},
    'delta_control': {'delta_controller': [], 'delta_trajectory': []},
    'delta_ident': {'delta_recorder': ['-p', 'output:={tmp}/bag']},
    'delta_viz': {'delta_markers': [], 'delta_view': ['-p', 'port:=0']},
}
# run a script or import modules without the checkout's src/ on sys.path (the venv's editable install)
ISOLATED = ('import runpy, sys; src = {src!r}; sys.path[:] = [p for p in sys.path if not p.startswith(src)]; ')

pytestmark = [pytest.mark.ros, pytest.mark.slow,
              pytest.mark.skipif(not COLCON.exists(), reason=f'colcon is not installed in {VENV} (make env)')]


def python_packages() -> list[str]:
    return sorted(x.parent.name for x in SRC.glob('*/package.xml')
                  if ET.parse(x).getroot().findtext('export/build_type') == 'ament_python')


def build_env() -> dict[str, str]:
    env = dict(os.environ)
    env.pop('PYTHONPATH', None)         # a shell that sourced another install space must not serve imports
    env.update(PATH=f'{VENV / "bin"}:{env.get("PATH", "")}', AMENT_PREFIX_PATH=str(VENV), CMAKE_PREFIX_PATH=str(VENV))
    return env


def colcon_build(ws: pathlib.Path, *args: str) -> None:
    cmd = [str(COLCON), 'build', '--base-paths', 'src', *args, '--event-handlers', 'console_direct-',
           '--cmake-args', f'-DPython3_EXECUTABLE={VENV / "bin" / "python"}', '-DBUILD_TESTING=OFF']
    res = subprocess.run(cmd, cwd=ws, env=build_env(), capture_output=True, text=True, timeout=600)
    assert res.returncode == 0, f'{" ".join(cmd)} failed:\n{res.stdout[-3000:]}\n{res.stderr[-3000:]}'


def sourced(ws: pathlib.Path, install: str) -> dict[str, str]:
    """The environment after ``source <install>/setup.bash``, as a ROS user would have it."""
    res = subprocess.run(['bash', '-c', f'source {ws / install / "setup.bash"} && env -0'], env=build_env(),
                         capture_output=True, check=True)
    env = dict(item.split('=', 1) for item in res.stdout.decode().split('\0') if '=' in item)
    return env


def isolated_python(code: str, env: dict[str, str], *argv: str, **kw) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, '-c', ISOLATED.format(src=str(SRC)) + code, *argv], env=env,
                          capture_output=True, text=True, timeout=120, **kw)


def copy_workspace(root: pathlib.Path) -> pathlib.Path:
    ws = root / 'ws'
    shutil.copytree(SRC, ws / 'src', ignore=shutil.ignore_patterns('*.egg-info', '__pycache__', 'build', 'install'))
    return ws


@pytest.fixture(scope='module')
def full_build(tmp_path_factory):
    """``colcon build --symlink-install`` of the whole workspace."""
    ws = copy_workspace(tmp_path_factory.mktemp('colcon'))
    colcon_build(ws, '--symlink-install')
    return ws


def ros2_run_path(env: dict[str, str], package: str, executable: str) -> str:
    """Where ``ros2 run package executable`` finds it: <ament prefix of package>/lib/<package>/."""
    res = isolated_python('from ament_index_python.packages import get_package_prefix; '
                          'print(get_package_prefix(sys.argv[1]))', env, package)
    assert res.returncode == 0, res.stderr
    return str(pathlib.Path(res.stdout.strip()) / 'lib' / package / executable)


def test_whole_workspace_builds_and_every_executable_is_where_ros2_run_looks(full_build):
    env = sourced(full_build, 'install')
    for package, executables in NODES.items():
        for exe in executables:
            path = ros2_run_path(env, package, exe)
            assert path.startswith(str(full_build / 'install')), path
            assert os.access(path, os.X_OK), f'{path} is not executable'
    # the data files come from the install space too, through the ament index
    res = isolated_python('from delta_description.robot import robot_file_path; '
                          'from delta_node_common.middleware import fastdds_profile; '
                          'from delta_ident.typestore import msg_directory; import delta_sim; '
                          'print(robot_file_path(), fastdds_profile(), msg_directory(), delta_sim.__file__)', env)
    assert res.returncode == 0, res.stderr
    assert all(p.startswith(str(full_build)) for p in res.stdout.split()), res.stdout


@pytest.mark.parametrize('package, executable', [(p, e) for p, exes in NODES.items() for e in exes])
def test_each_node_starts_from_the_install_space_and_joins_the_graph(full_build, ros_graph, tmp_path,
                                                                     package, executable):
    env = sourced(full_build, 'install')
    env.update({k: v for k, v in ros_graph.group.env.items() if k.startswith('ROS_')})   # its own profile
    path = ros2_run_path(env, package, executable)
    args = [a.format(tmp=tmp_path) for a in NODES[package][executable]]
    log = open(tmp_path / f'{executable}.log', 'wb')
    proc = subprocess.Popen([sys.executable, '-c', ISOLATED.format(src=str(SRC))
                             + 'sys.argv = sys.argv[1:]; runpy.run_path(sys.argv[0], run_name="__main__")',
                             path, '--ros-args', *args], env=env, stdout=log, stderr=subprocess.STDOUT,
                            start_new_session=True)
    try:
        from delta_bringup.graph import wait_for_nodes
        wait_for_nodes(ros_graph.node, [executable], timeout=180,
                       abort=lambda: (f'{executable} exited with {proc.returncode}:\n'
                                      + (tmp_path / f'{executable}.log').read_text()[-2000:])
                       if proc.poll() is not None else None)
    finally:
        proc.terminate()
        try:
            proc.wait(timeout=180)      # a node still compiling its kernel ends after that (busy machine)
        finally:
            if proc.poll() is None:     # it must not outlive the test: its domain goes to the next one
                os.killpg(proc.pid, signal.SIGKILL)
                proc.wait()
            log.close()


def declared_closure(package: str) -> list[str]:
    """The package and every workspace package it declares, directly or through others."""
    names = {x.parent.name for x in SRC.glob('*/package.xml')}
    closure, todo = set(), [package]
    while todo:
        name = todo.pop()
        if name not in closure:
            closure.add(name)
            root = ET.parse(SRC / name / 'package.xml').getroot()
            todo += [e.text.strip() for tag in ('depend', 'exec_depend') for e in root.findall(tag)
                     if e.text.strip() in names]
    return sorted(closure)


@pytest.mark.parametrize('package', python_packages())
def test_each_package_imports_from_the_install_spaces_of_what_it_declares(full_build, package):
    """Every module of X imports with only X's declared workspace dependencies installed: the
    install spaces of X and of what it declares (directly or through others), nothing else of the
    workspace, so X declares all it needs. This is what ``colcon build --packages-up-to X``
    installs: colcon's isolated layout gives each package its own prefix and environment script,
    and building an ament_python package imports none of its dependencies, so the builds are the
    same."""
    closure = declared_closure(package)
    # each package's own environment script, as install/setup.bash sources every package's
    scripts = ' && '.join(f'source {full_build / "install" / name / "share" / name / "package.bash"}'
                          for name in closure)
    res = subprocess.run(['bash', '-c', f'{scripts} && env -0'], env=build_env(), capture_output=True, check=True)
    env = dict(item.split('=', 1) for item in res.stdout.decode().split('\0') if '=' in item)
    modules = sorted('.'.join(p.relative_to(SRC / package).with_suffix('').parts)
                     for p in (SRC / package / package).rglob('*.py'))
    modules = [m.removesuffix('.__init__') for m in modules]
    res = isolated_python('import importlib\nfor m in sys.argv[1:]:\n    mod = importlib.import_module(m)\n'
                          f'    assert mod.__file__.startswith({str(full_build)!r}), (m, mod.__file__)\n', env, *modules)
    assert res.returncode == 0, f'{package} (declaring {closure}): {res.stderr[-3000:]}'


def test_the_venv_is_an_ament_prefix_with_every_package_and_executable():
    """After ``make env``: AMENT_PREFIX_PATH=<venv> is all a ROS command line needs."""
    env = dict(os.environ, AMENT_PREFIX_PATH=str(VENV))
    res = isolated_python('from ament_index_python.packages import get_packages_with_prefixes as g; '
                          'print(" ".join(sorted(k for k in g() if k.startswith("delta_"))))', env)
    assert res.returncode == 0, res.stderr
    assert res.stdout.split() == sorted(python_packages() + ['delta_msgs'])
    for package, executables in NODES.items():
        for exe in executables:
            assert os.access(ros2_run_path(env, package, exe), os.X_OK), (package, exe)


def test_a_missing_package_fails_in_one_line(full_build, tmp_path):
    """A node whose dependency was not built says so in one line and exits non-zero."""
    env = sourced(full_build, 'install')
    env['PYTHONPATH'] = ':'.join(p for p in env.get('PYTHONPATH', '').split(':') if 'delta_description' not in p)
    path = ros2_run_path(env, 'delta_sim', 'delta_plant')
    res = isolated_python('sys.argv = sys.argv[1:]; runpy.run_path(sys.argv[0], run_name="__main__")', env, path)
    assert res.returncode != 0
    lines = res.stderr.strip().splitlines()
    assert 'Traceback' not in res.stderr, res.stderr
    assert "package 'delta_description' is not installed" in lines[-1] and 'colcon build' in lines[-1], lines

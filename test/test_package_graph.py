"""The workspace's package graph: every import declared in package.xml, nothing declared unused,
dependencies pointing one way (between packages and between the modules of one), and ROS imports
only where they belong.

The walk reads every module of a package with ``ast`` (imports inside functions included), so a
lazy import is a dependency too. Python libraries are named by their rosdep keys (``ROSDEP_KEYS``).
"""
from __future__ import annotations

import ast
import pathlib
import shutil
import sys
import xml.etree.ElementTree as ET

import pytest

SRC = pathlib.Path(__file__).resolve().parents[1] / 'src'

# import name -> rosdep key, for the Python libraries the packages use (a key ending in -pip is
# rosdep's name for a PyPI-only package)
ROSDEP_KEYS = {
    'numpy': 'python3-numpy', 'scipy': 'python3-scipy', 'yaml': 'python3-yaml',
    'matplotlib': 'python3-matplotlib', 'tqdm': 'python3-tqdm', 'numba': 'python3-numba',
    'pybullet': 'python3-pybullet', 'distributed': 'python3-distributed', 'psutil': 'python3-psutil',
    'rosbags': 'python3-rosbags-pip', 'viser': 'python3-viser-pip', 'PIL': 'python3-pil',
    'playwright': 'python3-playwright-pip', 'mujoco': 'python3-mujoco-pip', 'toppra': 'python3-toppra-pip',
    'hypothesis': 'python3-hypothesis', 'can': 'python3-can', 'canopen': 'python3-canopen-pip',
}
# ROS packages imported by their own name
ROS_PACKAGES = {'rclpy', 'rosidl_default_runtime', 'ament_index_python', 'rcl_interfaces', 'builtin_interfaces', 'rosgraph_msgs',
                'sensor_msgs', 'std_msgs', 'trajectory_msgs', 'visualization_msgs', 'geometry_msgs', 'diagnostic_msgs',
                'lifecycle_msgs', 'std_srvs'}
# where the ROS client library may be imported: the node modules and the ROS-side packages
ROS_SIDE_PACKAGES = {'delta_node_common', 'delta_bringup', 'delta_experiments'}
ROS_RUNTIME = {'rclpy'} | {p for p in ROS_PACKAGES if p.endswith(('_msgs', '_interfaces'))} | {'delta_msgs'}
RUN_DEPENDS = ('depend', 'exec_depend')


def dynamic_imports() -> dict[str, set[str]]:
    """Imports made by name at run time, which ast cannot see: the recorder imports the message
    package of every topic it records (``names.TOPIC_TYPES``); bringup runs each node's module
    (``bringup.NODE_MODULES``); the fuzzer runs every node's module (``fuzz.targets``)."""
    from delta_bringup.bringup import NODE_MODULES
    from delta_description.names import TOPIC_TYPES
    from delta_experiments.fuzz import targets
    return {'delta_ident': {t.split('/')[0] for t in TOPIC_TYPES.values()},
            'delta_bringup': {m.split('.')[0] for m in NODE_MODULES.values()},
            'delta_experiments': {t.module.split('.')[0] for t in targets('')}}


def packages(src: pathlib.Path = SRC) -> dict[str, pathlib.Path]:
    return {xml.parent.name: xml.parent for xml in sorted(src.glob('*/package.xml'))}


def declared(pkg_dir: pathlib.Path) -> set[str]:
    root = ET.parse(pkg_dir / 'package.xml').getroot()
    return {e.text.strip() for tag in RUN_DEPENDS for e in root.findall(tag)}


def build_type(pkg_dir: pathlib.Path) -> str:
    return ET.parse(pkg_dir / 'package.xml').getroot().findtext('export/build_type')


def imports_of(module: pathlib.Path) -> set[str]:
    """Top-level names of the absolute imports in one module (relative ones stay in the package)."""
    names = set()
    for node in ast.walk(ast.parse(module.read_text(), str(module))):
        if isinstance(node, ast.Import):
            names |= {a.name.split('.')[0] for a in node.names}
        elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
            names.add(node.module.split('.')[0])
    return names


def dependency_key(name: str, project: set[str]) -> str | None:
    """The package.xml key for an imported top-level module; None for the standard library."""
    if name in sys.stdlib_module_names or name == '__future__':
        return None
    if name in project or name in ROS_PACKAGES:
        return name
    if name in ROSDEP_KEYS:
        return ROSDEP_KEYS[name]
    raise KeyError(f'no rosdep key known for the import {name!r}: add it to ROSDEP_KEYS')


def problems(src: pathlib.Path = SRC) -> list[str]:
    """Every violation in the workspace under ``src``, one line each (empty: all well)."""
    found = []
    pkgs = packages(src)
    graph = {}
    for name, pkg_dir in pkgs.items():
        if build_type(pkg_dir) != 'ament_python':
            continue
        used: dict[str, set[str]] = {}
        for module in sorted((pkg_dir / name).rglob('*.py')):
            rel = module.relative_to(pkg_dir)
            for imported in imports_of(module):
                try:
                    key = dependency_key(imported, set(pkgs))
                except KeyError as exc:
                    found.append(f'{name}: {rel}: {exc.args[0]}')
                    continue
                if key is not None and key != name:
                    used.setdefault(key, set()).add(str(rel))
                if imported in ROS_RUNTIME and name not in ROS_SIDE_PACKAGES and not module.stem.endswith('_node'):
                    found.append(f'{name}: {rel} imports {imported}: ROS belongs in the *_node modules')
        for imported in dynamic_imports().get(name, ()):
            used.setdefault(dependency_key(imported, set(pkgs)), set()).add('(by name at run time)')
        have = declared(pkg_dir)
        for key in sorted(set(used) - have):
            found.append(f'{name}: imports {key} (in {", ".join(sorted(used[key]))}) but package.xml does not declare it')
        for key in sorted(have - set(used) - {'rosidl_default_runtime'}):
            found.append(f'{name}: package.xml declares {key}, which no module imports')
        graph[name] = {k for k in have if k in pkgs}
    # one way: the project graph has no cycle (an upward import would have to be declared, closing one)
    state: dict[str, int] = {}

    def visit(node, path):
        if state.get(node) == 1:
            found.append('dependency cycle: ' + ' -> '.join(path[path.index(node):] + [node]))
            return
        if state.get(node) == 2:
            return
        state[node] = 1
        for dep in sorted(graph.get(node, ())):
            visit(dep, path + [node])
        state[node] = 2
    for node in sorted(graph):
        visit(node, [])
    return found


def test_every_import_is_declared_and_every_declaration_used():
    assert problems() == []


def test_the_description_package_is_free_of_ros():
    """The science at the bottom runs without any ROS installed (ament_index_python, a plain
    file lookup, is imported only when present)."""
    pkg = packages()['delta_description']
    for module in (pkg / 'delta_description').rglob('*.py'):
        assert not imports_of(module) & (ROS_RUNTIME | {'delta_node_common'}), module


@pytest.mark.parametrize('planted, expected', [
    ('import delta_bringup.processes\n', 'delta_description: imports delta_bringup'),
    ('from delta_sim.offline import run_offline\n', 'delta_control: imports delta_sim'),
    ('import rclpy\n', 'delta_control: delta_control/laws.py imports rclpy'),
])
def test_a_planted_upward_or_ros_import_is_caught(tmp_path, planted, expected):
    """The check would fail: plant an import in a copy of the workspace."""
    copy = tmp_path / 'src'
    shutil.copytree(SRC, copy, ignore=shutil.ignore_patterns('*.egg-info', '__pycache__'))
    target = {'delta_description': copy / 'delta_description/delta_description/kinematics.py',
              'delta_control': copy / 'delta_control/delta_control/laws.py'}[expected.split(':')[0]]
    target.write_text(target.read_text() + '\n' + planted)
    assert any(p.startswith(expected) for p in problems(copy)), problems(copy)
    if 'imports delta_' in expected:      # declaring it instead closes a cycle: still caught
        pkg = target.parents[1]
        xml = pkg / 'package.xml'
        dep = expected.split('imports ')[1]
        xml.write_text(xml.read_text().replace('<export>', f'<exec_depend>{dep}</exec_depend>\n  <export>'))
        assert any(p.startswith('dependency cycle') for p in problems(copy)), problems(copy)


def module_imports(pkg_dir: pathlib.Path) -> dict[str, set[str]]:
    """{module: the package's other modules it imports} for one package (imports inside functions
    included: a lazy import still ties the two modules together)."""
    pkg = pkg_dir.name
    modules = {p.stem: p for p in (pkg_dir / pkg).glob('*.py') if p.stem != '__init__'}
    graph = {}
    for name, path in modules.items():
        deps = set()
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, ast.ImportFrom):
                if node.level == 1:
                    deps |= {node.module.split('.')[0]} if node.module else {a.name for a in node.names}
                elif node.module and node.module.startswith(pkg + '.'):
                    deps.add(node.module.split('.')[1])
                elif node.module == pkg:
                    deps |= {a.name for a in node.names}
            elif isinstance(node, ast.Import):
                deps |= {a.name.split('.')[1] for a in node.names if a.name.startswith(pkg + '.')}
        graph[name] = {d for d in deps if d in modules and d != name}
    return graph


def import_circles(graph: dict[str, set[str]]) -> list[list[str]]:
    """Every circle a depth-first walk meets, as [a, b, ..., a]."""
    found, state = [], {}

    def visit(node, stack):
        state[node] = 'open'
        stack.append(node)
        for dep in sorted(graph[node]):
            if state.get(dep) == 'open':
                found.append(stack[stack.index(dep):] + [dep])
            elif dep not in state:
                visit(dep, stack)
        stack.pop()
        state[node] = 'done'
    for node in sorted(graph):
        if node not in state:
            visit(node, [])
    return found


def test_modules_of_a_package_import_one_way():
    circles = {name: import_circles(module_imports(d)) for name, d in packages().items()
               if (d / name).is_dir()}
    assert not any(circles.values()), {k: [' -> '.join(c) for c in v] for k, v in circles.items() if v}


def test_a_planted_lazy_import_circle_is_caught(tmp_path):
    copy = tmp_path / 'delta_sim'
    shutil.copytree(SRC / 'delta_sim', copy, ignore=shutil.ignore_patterns('*.egg-info', '__pycache__'))
    plant = copy / 'delta_sim' / 'plant.py'
    plant.write_text(plant.read_text() + '\n\ndef _engine():\n    from .mujoco_plant import MujocoDeltaPlant\n'
                     '    return MujocoDeltaPlant\n')
    assert ['mujoco_plant', 'plant', 'mujoco_plant'] in import_circles(module_imports(copy))


def test_ament_python_packages_install_executables_where_ros2_run_looks():
    """setup.cfg sends scripts to lib/<package>/ (ros2 run's lookup), for develop and install."""
    import configparser
    for name, pkg_dir in packages().items():
        if build_type(pkg_dir) != 'ament_python':
            continue
        cfg = configparser.ConfigParser()
        cfg.read(pkg_dir / 'setup.cfg')
        assert cfg.get('develop', 'script_dir') == f'$base/lib/{name}', name
        assert cfg.get('install', 'install_scripts') == f'$base/lib/{name}', name
        assert (pkg_dir / 'resource' / name).is_file(), name

#!/usr/bin/env python3
"""Make the project's venv an ament prefix for the workspace's Python packages (run by ``make env``).

``pip install -e`` (setuptools' develop mode) puts each package's executables in
``<venv>/lib/<package>/`` (the packages' setup.cfg) but installs no data files.
This adds what ``colcon build --symlink-install`` would: the ament index marker
``share/ament_index/resource_index/packages/<package>`` and ``share/<package>/``
with ``package.xml`` and ``config/`` linked to the source tree, so that
``ament_index_python`` (and ``ros2 pkg``/``ros2 run`` with
``AMENT_PREFIX_PATH=<venv>``) find them, and edits in ``src/`` take effect
at once. Packages indexed by an earlier run that are gone from ``src/`` are
unindexed. Idempotent.

    scripts/index_venv.py VENV SRC_DIR
"""
from __future__ import annotations

import pathlib
import shutil
import sys
import xml.etree.ElementTree as ET

MANIFEST = '.delta-ament-index'    # in the venv: the packages this script indexed


def ament_python_packages(src: pathlib.Path) -> list[pathlib.Path]:
    """The package folders under ``src`` whose package.xml says ament_python."""
    found = []
    for xml in sorted(src.glob('*/package.xml')):
        build_type = ET.parse(xml).getroot().findtext('export/build_type')
        if build_type == 'ament_python':
            found.append(xml.parent)
    return found


def link(target: pathlib.Path, path: pathlib.Path) -> None:
    if path.is_symlink() or path.is_file():
        path.unlink()
    elif path.is_dir():
        shutil.rmtree(path)
    path.symlink_to(target.resolve())


def main(venv: str, src: str) -> int:
    prefix, src_dir = pathlib.Path(venv), pathlib.Path(src)
    index = prefix / 'share' / 'ament_index' / 'resource_index' / 'packages'
    index.mkdir(parents=True, exist_ok=True)
    manifest = prefix / MANIFEST
    before = set(manifest.read_text().split()) if manifest.exists() else set()
    now = set()
    for pkg_dir in ament_python_packages(src_dir):
        name = pkg_dir.name
        share = prefix / 'share' / name
        share.mkdir(parents=True, exist_ok=True)
        link(pkg_dir / 'package.xml', share / 'package.xml')
        if (pkg_dir / 'config').is_dir():
            link(pkg_dir / 'config', share / 'config')
        (index / name).touch()
        now.add(name)
    for gone in sorted(before - now):
        (index / gone).unlink(missing_ok=True)
        shutil.rmtree(prefix / 'share' / gone, ignore_errors=True)
        shutil.rmtree(prefix / 'lib' / gone, ignore_errors=True)
    manifest.write_text('\n'.join(sorted(now)) + '\n')
    print(f'[env] ament index in {prefix}: {", ".join(sorted(now))}')
    return 0


if __name__ == '__main__':
    if len(sys.argv) != 3:
        sys.exit(__doc__.strip().splitlines()[-1].strip())
    sys.exit(main(*sys.argv[1:]))

"""Where the installed packages' share data is (robot file, Fast DDS profile, configs, .msg files).

A package's data is installed as ROS share data, ``<prefix>/share/<package>/...``,
by ``colcon build`` (``setup.py`` ``data_files``) or by ``make env`` (the
project's venv is an ament prefix too), and found through the ament index
(``ament_index_python``), never by walking up a source tree, so that a
non-editable install works. No rclpy import: this module runs anywhere.
"""
from __future__ import annotations

import os
import pathlib
import sys


class MissingInstallError(FileNotFoundError):
    """A package of the stack or one of its data files is not installed; the message says how to fix it."""

    missing_install = True      # what delta_node_common.startup recognises without importing this module


def how_to_install(package: str) -> str:
    """How to build and install ``package`` (the end of an error line)."""
    return (f'build it with `colcon build --packages-up-to {package}` and `source install/setup.bash`, '
            f'or run `make env` in the project')


def package_prefix(package: str) -> pathlib.Path:
    """The ament prefix that holds ``package``: the ament index (``AMENT_PREFIX_PATH``) first,
    then this interpreter's prefix (the project's venv, which ``make env`` indexes)."""
    try:
        from ament_index_python.packages import PackageNotFoundError, get_package_prefix
    except ImportError:   # no ROS at all: the venv's own index below is the only place
        pass
    else:
        try:
            return pathlib.Path(get_package_prefix(package))
        except (PackageNotFoundError, OSError):   # not indexed there, or AMENT_PREFIX_PATH unset
            pass
    marker = pathlib.Path(sys.prefix) / 'share' / 'ament_index' / 'resource_index' / 'packages' / package
    if marker.is_file():
        return pathlib.Path(sys.prefix)
    searched = os.environ.get('AMENT_PREFIX_PATH') or '(AMENT_PREFIX_PATH unset)'
    raise MissingInstallError(f'package {package!r} is not installed (searched {searched} and {sys.prefix}): '
                              + how_to_install(package))


def share_directory(package: str) -> pathlib.Path:
    """``<prefix>/share/<package>`` of an installed package."""
    return package_prefix(package) / 'share' / package


def share_file(package: str, *parts: str) -> pathlib.Path:
    """A data file a package installs under its share folder; a clear error if it is not there."""
    path = share_directory(package).joinpath(*parts)
    if not path.exists():
        raise MissingInstallError(f'{package} is installed but its data file {"/".join(parts)} is not '
                                  f'(looked for {path}): ' + how_to_install(package))
    return path

"""A rosbags typestore that knows the project's messages, from the .msg files themselves.

The definitions are read from the installed delta_msgs package (the files
rosidl installed under share/delta_msgs/msg), or from the source tree when the
package is not installed, so that there is no second copy of them. No ROS
runtime is needed: bags with these types are written and read anywhere.
"""
from __future__ import annotations

import functools
import os
import pathlib
import sys

from rosbags.typesys import Stores, get_typestore, get_types_from_msg

PACKAGE = 'delta_msgs'
_SOURCE_MSG_DIR = pathlib.Path(__file__).resolve().parents[2] / PACKAGE / 'msg'


def msg_directory() -> pathlib.Path:
    """Where the delta_msgs .msg files are: the ament index first, then the source tree."""
    # the project's venv is an ament prefix itself (make env installs delta_msgs there)
    prefixes = [sys.prefix] + os.environ.get('AMENT_PREFIX_PATH', '').split(os.pathsep)
    try:  # ament_index_python ships with the ROS wheels; absent on a bare machine
        from ament_index_python.packages import get_package_share_directory
        prefixes.insert(0, str(pathlib.Path(get_package_share_directory(PACKAGE)).parents[1]))
    except Exception:  # noqa: BLE001 - not installed / not indexed: fall through
        pass
    for prefix in filter(None, prefixes):
        candidate = pathlib.Path(prefix) / 'share' / PACKAGE / 'msg'
        if candidate.is_dir():
            return candidate
    if _SOURCE_MSG_DIR.is_dir():
        return _SOURCE_MSG_DIR
    raise FileNotFoundError(f'cannot find the {PACKAGE} .msg files (not installed, no source tree)')


def custom_types() -> dict:
    """{'delta_msgs/msg/Name': parsed definition} for every .msg of delta_msgs."""
    types: dict = {}
    for path in sorted(msg_directory().glob('*.msg')):
        types.update(get_types_from_msg(path.read_text(), f'{PACKAGE}/msg/{path.stem}'))
    if not types:
        raise FileNotFoundError(f'no .msg files in {msg_directory()}')
    return types


@functools.lru_cache(maxsize=None)
def typestore():
    """The ROS 2 Jazzy typestore plus the delta_msgs types (cached)."""
    store = get_typestore(Stores.ROS2_JAZZY)
    store.register(custom_types())
    return store

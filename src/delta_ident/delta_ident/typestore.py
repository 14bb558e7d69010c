"""A rosbags typestore that knows the project's messages, from the .msg files themselves.

The definitions are read from the installed delta_msgs package (the files
rosidl installed under share/delta_msgs/msg, found through the ament index),
so that there is no second copy of them. No ROS
runtime is needed: bags with these types are written and read anywhere.
"""
from __future__ import annotations

import functools
import pathlib

from rosbags.typesys import Stores, get_typestore, get_types_from_msg

from delta_description.resources import share_file

PACKAGE = 'delta_msgs'


def msg_directory() -> pathlib.Path:
    """Where the delta_msgs .msg files are installed (``share/delta_msgs/msg``, ament index)."""
    return share_file(PACKAGE, 'msg')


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

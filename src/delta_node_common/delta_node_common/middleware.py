"""Middleware settings every process of the stack uses unless the user set them.

The stack's Fast DDS profile (``config/fastdds_profile.xml``, installed as share
data of this package; see the file's comment for what it changes and why).
"""
from __future__ import annotations

import os
import pathlib

from delta_description.resources import share_file

PACKAGE = 'delta_node_common'
PROFILE_ENV = 'FASTRTPS_DEFAULT_PROFILES_FILE'


def fastdds_profile() -> pathlib.Path:
    """The installed Fast DDS profile of the stack."""
    return share_file(PACKAGE, 'config', 'fastdds_profile.xml')


def middleware_defaults() -> dict[str, str]:
    """Environment settings of the stack's middleware: {variable: value}."""
    return {PROFILE_ENV: str(fastdds_profile())}


def use_middleware_defaults() -> None:
    """Apply :func:`middleware_defaults` to this process (before its first rclpy.init);
    values the user has set win."""
    for key, value in middleware_defaults().items():
        os.environ.setdefault(key, value)

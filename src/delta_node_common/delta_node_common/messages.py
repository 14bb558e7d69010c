"""ROS message classes by their type names ('sensor_msgs/msg/JointState'), for raw subscribers and
publishers (the recorder, the bag player)."""
from __future__ import annotations

import importlib


def message_class(msgtype: str):
    """The rclpy message class of ``'<package>/msg/<Name>'``; ValueError naming it if unknown."""
    try:
        package, kind, name = msgtype.split('/')
        return getattr(importlib.import_module(f'{package}.{kind}'), name)
    except (ValueError, ImportError, AttributeError):
        raise ValueError(f'unknown message type {msgtype!r} (is its package installed?)') from None

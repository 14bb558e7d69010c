"""Middleware settings of every process of the stack: this host only by default, the network on request.

Two Fast DDS profiles, installed as share data of this package (each file's
comment says what it changes and why):

- ``config/fastdds_loopback.xml`` (default): shared memory and UDP on 127.0.0.1
  only, unicast discovery over loopback; no socket on any other address. It is
  used with ``ROS_AUTOMATIC_DISCOVERY_RANGE=SYSTEM_DEFAULT``: for ``LOCALHOST``
  rmw_fastrtps would add a UDP transport of its own whose sockets bind to every
  interface.
- ``config/fastdds_network.xml`` (``DELTA_NETWORK=1``, which ``bringup.py
  --network`` sets for its children): Fast DDS's own transports and discovery
  (``ROS_AUTOMATIC_DISCOVERY_RANGE=SUBNET`` unless the user set another range).

Both hold the same reliable-protocol timers. A profile the user set in
``FASTRTPS_DEFAULT_PROFILES_FILE`` wins; so does a discovery range other than
``LOCALHOST`` set explicitly.
"""
from __future__ import annotations

import fcntl
import os
import pathlib
import re
import time
from typing import Mapping

from delta_description.resources import share_file

PACKAGE = 'delta_node_common'
PROFILE_ENV = 'FASTRTPS_DEFAULT_PROFILES_FILE'
RANGE_ENV = 'ROS_AUTOMATIC_DISCOVERY_RANGE'
NETWORK_ENV = 'DELTA_NETWORK'           # '1': network mode
MIDDLEWARE_VARIABLES = (PROFILE_ENV, RANGE_ENV, NETWORK_ENV)


def fastdds_profile(network: bool = False) -> pathlib.Path:
    """The installed Fast DDS profile of the stack for the loopback (default) or network mode."""
    return share_file(PACKAGE, 'config', 'fastdds_network.xml' if network else 'fastdds_loopback.xml')


def network_mode(env: Mapping[str, str] = os.environ) -> bool:
    """True when ``DELTA_NETWORK=1`` asks for the network."""
    return env.get(NETWORK_ENV, '') == '1'


def middleware_defaults(env: Mapping[str, str] = os.environ) -> dict[str, str]:
    """The variables to set in an environment ``env`` (a process's or a child's) so that the
    stack's middleware runs in the mode ``env`` asks for: {variable: value}, only what changes.

    Values this function set before (one of the stack's own profiles, and the range that goes
    with the loopback one) are derived again from the mode, so that a network child of a
    loopback parent gets the network; values the user chose are kept."""
    network = network_mode(env)
    loopback = str(fastdds_profile(False))
    profile = env.get(PROFILE_ENV, '')
    discovery_range = env.get(RANGE_ENV, 'LOCALHOST')
    if profile == loopback and discovery_range == 'SYSTEM_DEFAULT':
        discovery_range = 'LOCALHOST'           # set by us for the loopback profile
    changes = {}
    if not profile or profile in (loopback, str(fastdds_profile(True))):
        changes[PROFILE_ENV] = str(fastdds_profile(network))
    if discovery_range == 'LOCALHOST':
        # loopback: the profile is the localhost range, at the socket level; network: the subnet
        changes[RANGE_ENV] = 'SUBNET' if network else 'SYSTEM_DEFAULT'
    return {k: v for k, v in changes.items() if env.get(k) != v}


def use_middleware_defaults() -> None:
    """Apply :func:`middleware_defaults` to this process (before its first rclpy.init)."""
    os.environ.update(middleware_defaults(os.environ))


# Fast DDS's shared-memory files: a participant's segment (fastrtps_<16 hex>) and a listening port
# (fastrtps_port<n>, with its semaphore sem.fastrtps_port<n>_mutex), each with a lock file (_el, or
# _sl for a port) that its owner holds locked while it lives
_SHM_LOCK = re.compile(r'^fastrtps_(?P<id>port\d{1,5}|[0-9a-z]{16})_(?:el|sl)$')


def remove_orphaned_shm(directory: str | os.PathLike = '/dev/shm', min_age_s: float = 10.0) -> int:
    """Remove the shared-memory files of Fast DDS participants that died without closing them
    (a killed node), as ``fastdds shm clean`` does: a file whose lock no live process holds.
    Fast DDS removes nothing of a dead process, and each segment keeps its memory (512 KB by
    default) in /dev/shm, so runs that kill nodes would otherwise fill it. Harmless to live
    participants: theirs stay locked, and a lock file younger than ``min_age_s`` is left alone (a
    participant starting in another process creates it a moment before it locks it). Returns the
    number of segments and ports removed."""
    root = pathlib.Path(directory)
    try:
        names = os.listdir(root)
    except OSError:
        return 0
    removed = 0
    for name in names:
        match = _SHM_LOCK.match(name)
        if match is None:
            continue
        lock = root / name
        try:
            if time.time() - lock.stat().st_mtime < min_age_s:
                continue
            with open(lock, 'ab') as fh:
                try:
                    fcntl.flock(fh, fcntl.LOCK_EX | fcntl.LOCK_NB)
                except OSError:
                    continue                    # a live participant holds it
                base = name[:-3]
                files = [base, name] + ([f'sem.{base}_mutex'] if match['id'].startswith('port') else [])
                for f in files:
                    try:
                        os.remove(root / f)
                    except OSError:
                        pass
                removed += 1
        except OSError:
            continue
    return removed

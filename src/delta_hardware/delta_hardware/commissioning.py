"""Read-only commissioning: boot the drives and show each joint's angle as the hardware file computes
it, with no torque (no ROS import; ``scripts/commission.py``).

The first check on a real robot (docs/commissioning.md): with the drives disabled, move each arm by
hand and watch its line. The right joint must move (node id), its angle must grow as the arm turns
down (direction) and read 0 with the arm horizontal (zero offset). Nothing here enables a drive.
"""
from __future__ import annotations

import math
import threading
import time

from . import cia402
from .hardware_file import HardwareFile
from .master import Cia402Master, CyclicLoop


def readings(master: Cia402Master) -> list[dict]:
    """Each drive's state and position, raw and in joint units."""
    q, _qd, _tau = master.joint_state()
    return [{'node_id': link.joint.node_id, 'joint': link.joint.name, 'state': link.state,
             'statusword': link.statusword, 'increments': link.position, 'angle_rad': angle,
             'angle_deg': math.degrees(angle), 'fault': link.fault or ''}
            for link, angle in zip(master.links, q)]


def format_readings(rows: list[dict]) -> str:
    return '  '.join(f'node {r["node_id"]} {r["joint"]}: {r["angle_deg"]:8.3f} deg ({r["increments"]} inc, '
                     f'{r["state"]}{", " + r["fault"] if r["fault"] else ""})' for r in rows)


def watch(hardware: HardwareFile, bus, period: float, duration: float, every: float, show) -> list[dict]:
    """Boot the drives, keep them disabled, cycle the PDOs for ``duration`` s and hand ``show`` the
    readings every ``every`` s; the last readings."""
    first = threading.Event()
    master = Cia402Master(hardware, bus, period, on_feedback=lambda _m: first.set())
    try:
        master.boot()
        loop = CyclicLoop(period, lambda: master.cycle([cia402.SWITCH_ON_DISABLED] * 3))
        loop.start()
        try:
            end = time.monotonic() + duration
            first.wait(duration)                # the first cycle's TPDOs
            rows = readings(master)
            while time.monotonic() < end:
                show(rows)
                time.sleep(every)
                rows = readings(master)
            show(rows)
            return rows
        finally:
            loop.stop()
    finally:
        master.close()

"""The simulated robot on its own bus, for checks and measurements: a delta_hub process and the
simulated drives' process, each waited for by its own start line (no ROS import)::

    with SimulatedRobot(period=0.002) as robot:
        bus = can.Bus(interface='delta_hub', channel=robot.channel)
        ...
    robot.counts        # the drives' own frame counters, read from their last line

``scripts/bus_check.py`` cycles a master against it and compares the counters of both ends;
the tests start their drives through it.
"""
from __future__ import annotations

import dataclasses
import pathlib
import shutil
import subprocess
import sys
import tempfile

from .bus import READY as HUB_READY
from .sim_drives import COUNTS, READY as DRIVES_READY

STOP_TIMEOUT_S = 60.0       # bounds the wait for a process to end (a hang)


@dataclasses.dataclass
class DriveCounts:
    syncs: int
    tpdos: int
    frames_sent: int
    frames_received: int

    @classmethod
    def parse(cls, line: str) -> 'DriveCounts':
        # 'sim drives: done: 5000 SYNCs, 30000 TPDOs; frames sent 30012, received 20040'
        body = line.split(COUNTS, 1)[1]
        syncs, rest = body.split(' SYNCs, ')
        tpdos, rest = rest.split(' TPDOs; frames sent ')
        sent, received = rest.split(', received ')
        return cls(int(syncs), int(tpdos), int(sent), int(received))


def start_hub(folder: pathlib.Path) -> tuple[subprocess.Popen, str]:
    """A hub listening at FOLDER/bus.sock, once it says so."""
    path = str(folder / 'bus.sock')
    hub = subprocess.Popen([sys.executable, '-m', 'delta_hardware.bus', path], stderr=subprocess.PIPE, text=True)
    line = hub.stderr.readline()
    if HUB_READY not in line:
        hub.kill()
        raise RuntimeError(f'the CAN hub did not start: {line.strip() or hub.wait()}')
    return hub, path


def start_drives(channel: str, period: float, *args: str) -> subprocess.Popen:
    """The simulated drives on ``channel``, once their boot-up messages are out."""
    drives = subprocess.Popen([sys.executable, '-m', 'delta_hardware.sim_drives', '--channel', channel,
                               '--period', str(period), *args], stderr=subprocess.PIPE, text=True)
    seen = []
    for line in drives.stderr:
        seen.append(line)
        if DRIVES_READY in line:
            return drives
    drives.wait()
    raise RuntimeError('the simulated drives did not start: ' + ''.join(seen[-5:]).strip())


def stop_process(proc: subprocess.Popen) -> str:
    """SIGTERM, wait (bounded), and what it wrote to stderr since."""
    if proc.poll() is None:
        proc.terminate()
    try:
        _out, err = proc.communicate(timeout=STOP_TIMEOUT_S)
    except subprocess.TimeoutExpired:
        proc.kill()
        _out, err = proc.communicate()
    return err or ''


class SimulatedRobot:
    """A hub and the simulated drives in a private folder of their own; ``drive_args`` go to
    ``python -m delta_hardware.sim_drives``."""

    def __init__(self, period: float, *drive_args: str):
        self.period = period
        self.drive_args = drive_args
        self.counts: DriveCounts | None = None
        self._folder = pathlib.Path(tempfile.mkdtemp(prefix='delta_can_'))
        self.hub, self.channel = start_hub(self._folder)
        try:
            self.drives = start_drives(self.channel, period, *drive_args)
        except RuntimeError:
            stop_process(self.hub)
            raise

    def stop_drives(self) -> DriveCounts:
        """End the drives (first: the master may still be on the bus) and read their counters."""
        if self.counts is None:
            err = stop_process(self.drives)
            line = next((ln for ln in err.splitlines() if COUNTS in ln), None)
            if line is None:
                raise RuntimeError(f'the simulated drives ended without their counters: {err[-500:]}')
            self.counts = DriveCounts.parse(line)
        return self.counts

    def close(self) -> None:
        if self.drives.poll() is None:
            stop_process(self.drives)
        stop_process(self.hub)
        shutil.rmtree(self._folder, ignore_errors=True)

    def __enter__(self) -> 'SimulatedRobot':
        return self

    def __exit__(self, *exc) -> None:
        self.close()

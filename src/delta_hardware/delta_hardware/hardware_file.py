"""The hardware file: which drive is which joint, and the units both ways (no ROS import).

A YAML file (``config/reference_hardware.yaml`` is the reference robot's) names the bus, the
drives' EDS, the heartbeat times and, per joint in the robot file's order, its drive's node id and
the numbers that turn a drive's integers into SI joint quantities:

* position: ``q = direction * (increments - zero_offset) * 2 pi / (encoder_increments * gear_ratio)``
  (rad at the joint; 0x6064 in increments of the motor's encoder);
* velocity: the same scale without the offset (0x606C in increments/s);
* torque: the drive's unit is one per mille of the motor's rated torque 0x6076, so a joint torque
  ``tau`` (N m) is ``round(1000 * direction * tau / (gear_ratio * rated_torque))`` of it (0x6071,
  0x6077; INT16).

Every value is checked when the file is read; a bad one is refused with one line naming it
(:class:`HardwareFileError`), as the robot file and the nodes' parameters are.
"""
from __future__ import annotations

import dataclasses
import math
import pathlib
from importlib import resources
from typing import Any

import yaml

PACKAGE = 'delta_hardware'
REFERENCE_FILE = 'reference_hardware.yaml'
TORQUE_UNIT = 1000.0            # the drive's torque unit: per mille of the rated torque
INT16_MAX, INT32_MAX = 32767, 2**31 - 1


class HardwareFileError(ValueError):
    """The hardware file is unreadable or a value in it is not allowed; the message names it."""


@dataclasses.dataclass(frozen=True)
class JointDrive:
    """One joint's drive: its node id and the conversions between drive integers and SI."""

    name: str
    node_id: int
    encoder_increments: int
    gear_ratio: float
    direction: int
    zero_offset: int
    rated_torque: float             # N m at the motor
    position_limits: tuple[float, float]
    velocity_limit: float
    torque_limit: float             # N m at the joint

    @property
    def rad_per_increment(self) -> float:
        return 2.0 * math.pi / (self.encoder_increments * self.gear_ratio)

    @property
    def nm_per_unit(self) -> float:
        """Joint torque (N m) of one torque unit (a per mille of the rated motor torque)."""
        return self.gear_ratio * self.rated_torque / TORQUE_UNIT

    def position(self, increments: int) -> float:
        return self.direction * (increments - self.zero_offset) * self.rad_per_increment

    def increments(self, q: float) -> int:
        return int(round(self.direction * q / self.rad_per_increment)) + self.zero_offset

    def velocity(self, increments_per_s: int) -> float:
        return self.direction * increments_per_s * self.rad_per_increment

    def velocity_increments(self, qd: float) -> int:
        return int(round(self.direction * qd / self.rad_per_increment))

    def torque(self, units: int) -> float:
        return self.direction * units * self.nm_per_unit

    def torque_units(self, tau: float) -> int:
        """The drive's target torque for a joint torque (N m), saturated at ``torque_limit`` first."""
        tau = max(-self.torque_limit, min(self.torque_limit, tau))
        limit = self.max_torque_units           # rounding must not pass the drive's max torque (or INT16)
        return max(-limit, min(limit, int(round(self.direction * tau / self.nm_per_unit))))

    @property
    def max_torque_units(self) -> int:
        """The joint's torque limit in the drive's unit, as written to 0x6072 (max torque, per mille of rated)."""
        return int(math.floor(self.torque_limit / self.nm_per_unit + 1e-9))


@dataclasses.dataclass(frozen=True)
class HardwareFile:
    path: pathlib.Path
    interface: str
    channel: str
    bitrate: int
    eds: pathlib.Path
    heartbeat_period: float
    heartbeat_timeout: float
    boot_timeout: float
    joints: tuple[JointDrive, ...]

    def joint_by_node(self, node_id: int) -> JointDrive:
        return next(j for j in self.joints if j.node_id == node_id)


def reference_path() -> pathlib.Path:
    """The reference robot's hardware file (the package's config, installed or in the tree)."""
    here = pathlib.Path(__file__).resolve().parent
    for candidate in (here.parent / 'config' / REFERENCE_FILE,):
        if candidate.is_file():
            return candidate
    from ament_index_python.packages import get_package_share_directory
    return pathlib.Path(get_package_share_directory(PACKAGE)) / 'config' / REFERENCE_FILE


def eds_path(name: str, relative_to: pathlib.Path) -> pathlib.Path:
    """An EDS named in a hardware file: next to the file, else one shipped with the package."""
    given = pathlib.Path(name)
    if given.is_absolute():
        return given
    local = relative_to.parent / given
    if local.is_file():
        return local
    shipped = pathlib.Path(str(resources.files(PACKAGE) / 'data' / given.name))
    return shipped if shipped.is_file() else local


def _number(tree: dict, key: str, where: str, low=None, high=None, integer=False, open_low=False) -> float:
    if key not in tree:
        raise HardwareFileError(f'{where}{key}: missing')
    value = tree[key]
    if isinstance(value, bool) or not isinstance(value, (int, float)) or (integer and not isinstance(value, int)):
        raise HardwareFileError(f'{where}{key} = {value!r}: expected {"an integer" if integer else "a number"}')
    if not math.isfinite(value):
        raise HardwareFileError(f'{where}{key} = {value!r}: not finite')
    if low is not None and (value <= low if open_low else value < low):
        raise HardwareFileError(f'{where}{key} = {value!r}: must be {">" if open_low else ">="} {low}')
    if high is not None and value > high:
        raise HardwareFileError(f'{where}{key} = {value!r}: must be <= {high}')
    return value


def _joint(tree: Any, i: int) -> JointDrive:
    where = f'joints[{i}].'
    if not isinstance(tree, dict):
        raise HardwareFileError(f'joints[{i}]: expected a mapping, got {tree!r}')
    known = {f.name for f in dataclasses.fields(JointDrive)}
    unknown = sorted(set(tree) - known)
    if unknown:
        raise HardwareFileError(f'{where}{unknown[0]}: unknown key (allowed: {", ".join(sorted(known))})')
    name = tree.get('name')
    if not isinstance(name, str) or not name:
        raise HardwareFileError(f'{where}name: expected the joint\'s name, got {name!r}')
    direction = _number(tree, 'direction', where, integer=True)
    if direction not in (1, -1):
        raise HardwareFileError(f'{where}direction = {direction!r}: must be 1 or -1')
    limits = tree.get('position_limits')
    if not (isinstance(limits, list) and len(limits) == 2
            and all(isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v) for v in limits)
            and limits[0] < limits[1]):
        raise HardwareFileError(f'{where}position_limits = {limits!r}: expected [lower, upper] in rad, lower < upper')
    joint = JointDrive(
        name=name, node_id=int(_number(tree, 'node_id', where, 1, 127, integer=True)),
        encoder_increments=int(_number(tree, 'encoder_increments', where, 1, INT32_MAX, integer=True)),
        gear_ratio=float(_number(tree, 'gear_ratio', where, 0.0, open_low=True)), direction=int(direction),
        zero_offset=int(_number(tree, 'zero_offset', where, -INT32_MAX, INT32_MAX, integer=True)),
        rated_torque=float(_number(tree, 'rated_torque', where, 0.0, open_low=True)),
        position_limits=(float(limits[0]), float(limits[1])),
        velocity_limit=float(_number(tree, 'velocity_limit', where, 0.0, open_low=True)),
        torque_limit=float(_number(tree, 'torque_limit', where, 0.0, open_low=True)))
    if joint.max_torque_units > INT16_MAX:
        raise HardwareFileError(f'{where}torque_limit = {joint.torque_limit}: {joint.max_torque_units} per mille of '
                                f'the rated torque does not fit the drive\'s INT16 (at most {INT16_MAX})')
    if joint.max_torque_units < 1:
        raise HardwareFileError(f'{where}torque_limit = {joint.torque_limit}: below one torque unit '
                                f'({joint.nm_per_unit:g} N m)')
    return joint


def load_hardware(path: str | pathlib.Path | None = None, joint_names=None) -> HardwareFile:
    """Read and check a hardware file (default: the reference robot's). ``joint_names``: the robot
    file's, which the file's joints must name in order."""
    path = reference_path() if path is None or str(path) == '' else pathlib.Path(path)
    try:
        tree = yaml.safe_load(path.read_text())
    except OSError as exc:
        raise HardwareFileError(f'{path}: cannot read ({exc.strerror})') from None
    except yaml.YAMLError as exc:
        raise HardwareFileError(f'{path}: not YAML ({str(exc).splitlines()[0]})') from None
    if not isinstance(tree, dict):
        raise HardwareFileError(f'{path}: expected a mapping at the top')
    allowed = {'bus', 'eds', 'heartbeat_period', 'heartbeat_timeout', 'boot_timeout', 'joints'}
    unknown = sorted(set(tree) - allowed)
    if unknown:
        raise HardwareFileError(f'{unknown[0]}: unknown key (allowed: {", ".join(sorted(allowed))})')
    bus = tree.get('bus')
    if not isinstance(bus, dict) or not isinstance(bus.get('interface'), str) or 'channel' not in bus:
        raise HardwareFileError(f'bus = {bus!r}: expected a mapping with interface and channel')
    bitrate = int(_number(bus, 'bitrate', 'bus.', 1, 10_000_000, integer=True))
    joints = tree.get('joints')
    if not isinstance(joints, list) or len(joints) != 3:
        raise HardwareFileError(f'joints: expected a list of 3 joints, got {joints!r:.60}')
    parsed = tuple(_joint(j, i) for i, j in enumerate(joints))
    ids = [j.node_id for j in parsed]
    if len(set(ids)) != len(ids):
        raise HardwareFileError(f'joints[].node_id = {ids}: each drive needs its own node id')
    if joint_names is not None and [j.name for j in parsed] != list(joint_names):
        raise HardwareFileError(f'joints[].name = {[j.name for j in parsed]}: must be the robot\'s joints in '
                                f'order, {list(joint_names)}')
    period = float(_number(tree, 'heartbeat_period', '', 0.001, 65.535))
    timeout = float(_number(tree, 'heartbeat_timeout', '', 0.0, open_low=True))
    if timeout <= period:
        raise HardwareFileError(f'heartbeat_timeout = {timeout}: must be longer than heartbeat_period ({period})')
    if not isinstance(tree.get('eds'), str):
        raise HardwareFileError(f'eds = {tree.get("eds")!r}: expected the path of the drives\' EDS file')
    eds = eds_path(tree['eds'], path)
    if not eds.is_file():
        raise HardwareFileError(f'eds = {tree["eds"]!r}: no such file ({eds})')
    return HardwareFile(path=path, interface=bus['interface'], channel=str(bus['channel']), bitrate=bitrate, eds=eds,
                        heartbeat_period=period, heartbeat_timeout=timeout,
                        boot_timeout=float(_number(tree, 'boot_timeout', '', 0.0, 600.0, open_low=True)),
                        joints=parsed)

"""The robot definition: one YAML file, loaded into an immutable object.

Every other module (kinematics, dynamics, URDF, plant, controllers) takes a
:class:`DeltaRobot`; none of them holds a number of its own. Units are SI and
frames follow REP-103 (see ``config/delta_robot.yaml`` for the conventions).
"""
from __future__ import annotations

import dataclasses
import math
import pathlib
from typing import Any, Mapping

import yaml

DEFAULT_ROBOT_FILE = 'delta_robot.yaml'


class RobotDefinitionError(ValueError):
    """The robot file is missing a field or holds an impossible value."""


@dataclasses.dataclass(frozen=True)
class DeltaRobot:
    """Geometry, inertia and actuator data of a 3-DOF Delta robot (SI units).

    Attributes mirror the YAML file; ``c = R - r`` is the radial offset that
    the kinematics uses (the platform attachment points folded onto the
    centre). All lengths in m, masses in kg, inertias in kg m^2.
    """

    name: str
    joint_names: tuple[str, str, str]
    base_frame: str
    chain_angles: tuple[float, float, float]  # phi_i, rad
    base_radius: float                        # R, m
    platform_radius: float                    # r, m
    upper_arm_length: float                   # a, m
    lower_arm_length: float                   # b, m
    parallelogram_width: float                # m, plant only
    upper_arm_mass: float                     # kg
    upper_arm_com: float                      # m from the motor axis
    upper_arm_inertia_com: float              # kg m^2 about the COM
    lower_arm_mass: float                     # kg, the rod pair
    platform_mass: float                      # kg
    platform_inertia_com: tuple[float, float, float]  # kg m^2
    motor_inertia: float                      # kg m^2, reflected, per actuator
    effort_limit: float                       # N m
    velocity_limit: float                     # rad/s (inf: none given)
    acceleration_limit: float                 # rad/s^2 (inf: none given)
    viscous_friction: float                   # N m s/rad
    coulomb_friction: float                   # N m
    joint_lower: float                        # rad
    joint_upper: float                        # rad
    gravity: float                            # m/s^2
    home_position: tuple[float, float, float]  # platform position at home, m (base frame)

    @property
    def c(self) -> float:
        """Radial offset R - r between motor axes and platform joints, m."""
        return self.base_radius - self.platform_radius

    def replace(self, **changes: Any) -> 'DeltaRobot':
        """A copy with some fields changed (validated like a loaded file)."""
        robot = dataclasses.replace(self, **changes)
        robot.validate()
        return robot

    def validate(self) -> None:
        """Raise :class:`RobotDefinitionError` naming the first bad field."""
        positive = ('base_radius', 'platform_radius', 'upper_arm_length',
                    'lower_arm_length', 'parallelogram_width', 'upper_arm_mass',
                    'upper_arm_inertia_com', 'lower_arm_mass', 'platform_mass',
                    'effort_limit', 'gravity')
        for field in positive:
            value = getattr(self, field)
            if not (math.isfinite(value) and value > 0.0):
                raise RobotDefinitionError(f'{field} must be a finite number > 0, got {value!r}')
        for field in ('velocity_limit', 'acceleration_limit'):
            value = getattr(self, field)
            if not value > 0.0:       # inf allowed: no limit
                raise RobotDefinitionError(f'{field} must be a number > 0 (or .inf), got {value!r}')
        for field in ('motor_inertia', 'viscous_friction', 'coulomb_friction', 'upper_arm_com'):
            value = getattr(self, field)
            if not (math.isfinite(value) and value >= 0.0):
                raise RobotDefinitionError(f'{field} must be a finite number >= 0, got {value!r}')
        if len(self.joint_names) != 3 or len(set(self.joint_names)) != 3:
            raise RobotDefinitionError(f'joint_names must be 3 distinct names, got {self.joint_names!r}')
        if len(self.chain_angles) != 3:
            raise RobotDefinitionError(f'chain_angles must have 3 entries, got {self.chain_angles!r}')
        if any(not (math.isfinite(v) and v > 0) for v in self.platform_inertia_com):
            raise RobotDefinitionError('platform inertia_com must be 3 finite numbers > 0')
        if self.base_radius <= self.platform_radius:
            raise RobotDefinitionError('base_radius must exceed platform_radius')
        if self.lower_arm_length <= self.upper_arm_length:
            raise RobotDefinitionError('lower_arm_length must exceed upper_arm_length')
        if not self.joint_lower < self.joint_upper:
            raise RobotDefinitionError('joint_limits: lower must be below upper')


def _require(tree: Mapping[str, Any], path: str) -> Any:
    node: Any = tree
    for key in path.split('.'):
        if not isinstance(node, Mapping) or key not in node:
            raise RobotDefinitionError(f'robot file: missing field {path!r}')
        node = node[key]
    return node


def robot_from_dict(tree: Mapping[str, Any]) -> DeltaRobot:
    """Build a :class:`DeltaRobot` from the parsed YAML tree."""
    def num(path: str) -> float:
        value = _require(tree, path)
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise RobotDefinitionError(f'robot file: {path} must be a number, got {value!r}')
        return float(value)

    def optional(path: str) -> float:
        # limits a motion is checked against (delta_control.motion); absent: none
        parent, _, key = path.rpartition('.')
        return num(path) if key in _require(tree, parent) else math.inf

    def triple(path: str) -> tuple[float, float, float]:
        value = _require(tree, path)
        if not isinstance(value, (list, tuple)) or len(value) != 3:
            raise RobotDefinitionError(f'robot file: {path} must be a list of 3 numbers')
        return tuple(float(v) for v in value)  # type: ignore[return-value]

    robot = DeltaRobot(
        name=str(_require(tree, 'name')),
        joint_names=tuple(str(n) for n in _require(tree, 'joint_names')),  # type: ignore[arg-type]
        base_frame=str(_require(tree, 'base_frame')),
        chain_angles=triple('geometry.chain_angles'),
        base_radius=num('geometry.base_radius'),
        platform_radius=num('geometry.platform_radius'),
        upper_arm_length=num('geometry.upper_arm_length'),
        lower_arm_length=num('geometry.lower_arm_length'),
        parallelogram_width=num('geometry.parallelogram_width'),
        upper_arm_mass=num('inertia.upper_arm.mass'),
        upper_arm_com=num('inertia.upper_arm.com_distance'),
        upper_arm_inertia_com=num('inertia.upper_arm.inertia_com'),
        lower_arm_mass=num('inertia.lower_arm.mass'),
        platform_mass=num('inertia.platform.mass'),
        platform_inertia_com=triple('inertia.platform.inertia_com'),
        motor_inertia=num('inertia.motor_inertia'),
        effort_limit=num('actuators.effort_limit'),
        velocity_limit=optional('actuators.velocity_limit'),
        acceleration_limit=optional('actuators.acceleration_limit'),
        viscous_friction=num('actuators.viscous_friction'),
        coulomb_friction=num('actuators.coulomb_friction'),
        joint_lower=num('joint_limits.lower'),
        joint_upper=num('joint_limits.upper'),
        gravity=num('gravity'),
        home_position=triple('home_position'),
    )
    robot.validate()
    return robot


def robot_file_path(name: str = DEFAULT_ROBOT_FILE) -> pathlib.Path:
    """Path of a robot file shipped with the package (installed share data, ``config/``)."""
    from .resources import share_file
    return share_file('delta_description', 'config', name)


def load_robot(path: str | pathlib.Path | None = None) -> DeltaRobot:
    """Load a robot file (default: the reference robot shipped here)."""
    path = robot_file_path() if path is None else pathlib.Path(path)
    try:
        tree = yaml.safe_load(path.read_text())
    except OSError as exc:
        raise RobotDefinitionError(f'cannot read robot file {path}: {exc}') from exc
    except yaml.YAMLError as exc:
        raise RobotDefinitionError(f'robot file {path} is not valid YAML: {exc}') from exc
    if not isinstance(tree, Mapping):
        raise RobotDefinitionError(f'robot file {path} must hold a mapping')
    return robot_from_dict(tree)

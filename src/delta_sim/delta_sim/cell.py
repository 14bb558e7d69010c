r"""A picking cell around the plant (no ROS): a conveyor belt, the objects it carries, the camera
that sees them, and a gripper on the platform.

The belt runs along :math:`+x` of ``delta_base`` at ``speed`` (m/s) through the workspace, its
surface at height ``z`` at lateral offset ``y``; an object enters at ``x_enter`` and moves with
it, :math:`p(t) = p_{enter} + v\,(t - t_{enter})` (no slip). An object's pose is its pick point, the
centre of its top face, where the gripper takes it. The camera reports each object's pose
``latency`` s late, with Gaussian ``noise`` (m, per axis), stamped with the instant it was taken:
what a camera or belt-encoder pipeline gives a picking program.

The gripper is a suction cup switched like a digital output. Closed while the platform is within
``tolerance`` (m) of an object's pick point and moving with it (relative speed within
``speed_tolerance``, m/s), it takes the object, whose mass then rides with the platform (the
plant's :meth:`~delta_sim.plant.ClosedChainPlant.set_payload`; the laws' models are not told);
closed elsewhere, the pick fails and is counted. Opened within ``place_radius`` of the place point
it places the object; elsewhere the object drops. A command in the wrong state (close while
holding, open while empty) is refused with its reason and changes nothing.

The cell is scaled to the robot's working diameter at the home height, as the standard
pick-and-place cycle is (:func:`delta_control.timing.standard_cycle`): belt and place point each
half the standard cycle's 305/1130 of the diameter from the robot's axis.
"""
from __future__ import annotations

import dataclasses
import math

import numpy as np


@dataclasses.dataclass(frozen=True)
class Belt:
    """The conveyor: ``speed`` (m/s, along +x), its surface's lateral offset ``y`` and height ``z``
    (m, ``delta_base``), where objects enter (``x_enter``) and where they leave the cell (``x_exit``)."""
    speed: float
    y: float
    z: float
    x_enter: float
    x_exit: float

    def __post_init__(self):
        for name in ('speed', 'y', 'z', 'x_enter', 'x_exit'):
            if not math.isfinite(getattr(self, name)):
                raise ValueError(f'belt {name} must be finite, got {getattr(self, name)!r}')
        if not self.speed >= 0:
            raise ValueError(f'belt speed must be >= 0 m/s, got {self.speed!r}')
        if not self.x_exit > self.x_enter:
            raise ValueError(f'the belt must leave (x_exit {self.x_exit!r} m) downstream of where objects enter '
                             f'(x_enter {self.x_enter!r} m)')

    @property
    def velocity(self) -> np.ndarray:
        return np.array([self.speed, 0.0, 0.0])


@dataclasses.dataclass(frozen=True)
class CellObject:
    """One object: ``id``, the time it enters (s), its mass (kg), its height (m) and its lateral
    offset on the belt (m); its pick point is the centre of its top face."""
    id: int
    t_enter: float
    mass: float
    height: float
    y_offset: float = 0.0

    def position(self, belt: Belt, t) -> np.ndarray:
        """Its pick point at time(s) ``t`` (m): (3,) or (N, 3)."""
        t = np.asarray(t, dtype=float)
        x = belt.x_enter + belt.speed * (t - self.t_enter)
        y, z = belt.y + self.y_offset, belt.z + self.height
        return np.stack(np.broadcast_arrays(x, y, z), axis=-1)

    def on_belt(self, belt: Belt, t: float) -> bool:
        """Entered and not yet past the belt's end at ``t``."""
        return self.t_enter <= t and float(self.position(belt, t)[0]) <= belt.x_exit


def object_stream(count: int, interval: float, mass: float, height: float, jitter: float = 0.0,
                  lateral: float = 0.0, seed: int = 0, t_first: float = 0.0) -> list[CellObject]:
    """``count`` objects entering every ``interval`` s from ``t_first``; with ``jitter`` (0-1), each
    interval is drawn uniformly within ±jitter of it, and with ``lateral`` (m) each object's offset
    uniformly within ±lateral (seeded: the same seed, the same stream)."""
    if count < 0 or not (interval > 0 and math.isfinite(interval)):
        raise ValueError(f'objects: count >= 0 and interval > 0 s, got {count!r}, {interval!r}')
    if not (mass >= 0 and math.isfinite(mass)) or not (height >= 0 and math.isfinite(height)):
        raise ValueError(f'objects: mass >= 0 kg and height >= 0 m, got {mass!r}, {height!r}')
    if not 0 <= jitter < 1 or not (lateral >= 0 and math.isfinite(lateral)):
        raise ValueError(f'objects: 0 <= jitter < 1 and lateral >= 0 m, got {jitter!r}, {lateral!r}')
    rng = np.random.default_rng(seed)
    gaps = interval * (1 + jitter * rng.uniform(-1, 1, count))
    offsets = lateral * rng.uniform(-1, 1, count)
    t = t_first + np.concatenate([[0.0], np.cumsum(gaps[1:])]) if count else []
    return [CellObject(i, float(t[i]), float(mass), float(height), float(offsets[i])) for i in range(count)]


@dataclasses.dataclass(frozen=True)
class Detection:
    """What the camera reports of one object: its ``id``, the instant the image was taken
    (``stamp``, s), the pose then (m) and the instant the report is available (``t_available``)."""
    id: int
    stamp: float
    position: tuple[float, float, float]
    t_available: float

    def predict(self, belt: Belt, t: float) -> np.ndarray:
        """The object's pick point at ``t`` as the report and the belt speed predict it (m)."""
        return np.asarray(self.position) + belt.velocity * (t - self.stamp)


@dataclasses.dataclass(frozen=True)
class Camera:
    """Reports every object on the belt, ``latency`` s after the image, with Gaussian ``noise``
    (m, standard deviation per axis), seeded."""
    latency: float = 0.0
    noise: float = 0.0
    seed: int = 0

    def __post_init__(self):
        if not (self.latency >= 0 and math.isfinite(self.latency)) or not (self.noise >= 0 and math.isfinite(self.noise)):
            raise ValueError(f'camera: latency >= 0 s and noise >= 0 m, got {self.latency!r}, {self.noise!r}')

    def detect(self, belt: Belt, objects, t: float) -> list[Detection]:
        """The reports available at ``t``: each object on the belt in the image taken at
        ``t - latency``. The noise of an object's report is the same whenever it is asked (one
        draw per object and image time, from the seed)."""
        stamp = t - self.latency
        out = []
        for obj in objects:
            if obj.on_belt(belt, stamp):
                noise = np.random.default_rng([self.seed, obj.id, int(round(stamp * 1e6))]).normal(0, self.noise, 3) \
                    if self.noise else np.zeros(3)
                out.append(Detection(obj.id, stamp, tuple(obj.position(belt, stamp) + noise), t))
        return out


# what the gripper can say of a command
PICKED, FAILED, PLACED, DROPPED, REFUSED = 'picked', 'failed', 'placed', 'dropped', 'refused'


@dataclasses.dataclass
class GripperEvent:
    """The outcome of one gripper command: ``result`` (PICKED, FAILED, PLACED, DROPPED, REFUSED), the
    object concerned (None: none), the platform's distance (m) and speed (m/s) relative to it (or
    to the place point) and the reason, for a refusal or a failure."""
    t: float
    result: str
    object_id: int | None = None
    distance: float = math.nan
    relative_speed: float = math.nan
    reason: str = ''


@dataclasses.dataclass
class Gripper:
    """The suction gripper (module docstring). ``holding``: the object it holds (None: empty)."""
    tolerance: float = 0.002
    speed_tolerance: float = 0.05
    place_radius: float = 0.01
    holding: CellObject | None = None
    taken: set = dataclasses.field(default_factory=set)

    def __post_init__(self):
        for name in ('tolerance', 'speed_tolerance', 'place_radius'):
            value = getattr(self, name)
            if not (math.isfinite(value) and value > 0):
                raise ValueError(f'gripper {name} = {value!r}: must be a finite number > 0')

    def close(self, t: float, p, pd, belt: Belt, objects) -> GripperEvent:
        """Close at ``t`` with the platform at ``p`` moving at ``pd`` (m, m/s)."""
        if self.holding is not None:
            return GripperEvent(t, REFUSED, self.holding.id, reason=f'already holding object {self.holding.id}')
        p, pd = np.asarray(p, dtype=float), np.asarray(pd, dtype=float)
        free = [o for o in objects if o.id not in self.taken and o.on_belt(belt, t)]
        if not free:
            return GripperEvent(t, FAILED, reason='no object on the belt')
        distance = [float(np.linalg.norm(o.position(belt, t) - p)) for o in free]
        k = int(np.argmin(distance))
        obj, d = free[k], distance[k]
        speed = float(np.linalg.norm(pd - belt.velocity))
        if not (d <= self.tolerance and speed <= self.speed_tolerance):       # NaN: not within
            return GripperEvent(t, FAILED, obj.id, d, speed,
                                f'object {obj.id} is {d * 1e3:.2f} mm away, {speed * 1e3:.0f} mm/s relative '
                                f'(tolerance {self.tolerance * 1e3:g} mm, {self.speed_tolerance * 1e3:g} mm/s)')
        self.holding = obj
        self.taken.add(obj.id)
        return GripperEvent(t, PICKED, obj.id, d, speed)

    def open(self, t: float, p, place) -> GripperEvent:
        """Open at ``t`` with the platform at ``p``; ``place`` the place point (m)."""
        if self.holding is None:
            return GripperEvent(t, REFUSED, reason='holding nothing')
        obj, self.holding = self.holding, None
        d = float(np.linalg.norm(np.asarray(p, dtype=float) - np.asarray(place, dtype=float)))
        if not d <= self.place_radius:
            return GripperEvent(t, DROPPED, obj.id, d, reason=f'{d * 1e3:.1f} mm from the place point '
                                                               f'(radius {self.place_radius * 1e3:g} mm)')
        return GripperEvent(t, PLACED, obj.id, d)

    @property
    def payload(self) -> float:
        """The mass it holds (kg)."""
        return 0.0 if self.holding is None else self.holding.mass


__all__ = ['Belt', 'CellObject', 'object_stream', 'Detection', 'Camera', 'Gripper', 'GripperEvent',
           'PICKED', 'FAILED', 'PLACED', 'DROPPED', 'REFUSED']

"""The picking cell run offline (no ROS): a picking program that sees only the camera's reports
plans each pick (delta_control.intercept), the law follows the plan on the plant, and the gripper
takes and lets go of the objects, whose mass then rides with the platform.

The program: at rest over the place point, it takes the most downstream object the camera has
reported and not yet handled, plans the approach from where the platform is to the object's
predicted pick point (meeting it with the belt's velocity), waits first if the pick would land
upstream of the pick window, and skips the object if it would land downstream of it (counted);
then the gripper is switched on as the platform meets the object and tracks it for ``close_time``
while it closes; at the end of that time the cup holds (the gripper judges the pick on the
platform's position and velocity relative to the object then, and the mass rides with the
platform from then on), and the loaded leg
(the object's mass in the model) takes it to the place point, where the gripper opens and the
platform rests ``release_time``. The plan is made from the reports before the run (the program
does not see the plant: what it would do in a cell where the law keeps the platform on the plan);
the gripper judges each pick on the plant's true state.
"""
from __future__ import annotations

import dataclasses
import math

import numpy as np

from delta_control.intercept import ACCELERATE, DECELERATE, Hold, Schedule, Track, plan_frame_leg
from delta_control.motion import MotionRefused, to_reference
from delta_control.timing import EFFORT_FRACTION, STANDARD_ACROSS, STANDARD_DIAMETER, STANDARD_LIFT, workspace_radius
from delta_description.dynamics import DeltaDynamics
from delta_description.robot import DeltaRobot

from .cell import DROPPED, FAILED, PICKED, PLACED, Belt, Camera, CellObject, Gripper, GripperEvent, object_stream

WAIT_STEP = 0.01            # s: how often the program looks again while the camera sees nothing new
WINDOW_FRACTION = 0.8       # of the belt's chord through the workspace: where picks may land
WINDOW_SLACK = 1e-4         # m past the window's start a waiting program aims for
TAIL_S = 0.2                # s the run goes on after the last motion


@dataclasses.dataclass(frozen=True)
class CellConfig:
    """A cell (SI units): the belt, the objects, the camera, the gripper and the program's timing.
    :func:`standard_cell` fills the geometry from the robot."""
    belt: Belt
    place: tuple[float, float, float]
    window: tuple[float, float]            # x range (m) where picks may land
    lift: float                            # m, the legs' height above their higher end
    count: int = 10
    interval: float = 0.5                  # s between objects
    mass: float = 0.1                      # kg
    height: float = 0.01                   # m
    jitter: float = 0.2
    lateral: float = 0.0                   # m
    seed: int = 0
    latency: float = 0.05                  # s, camera
    noise: float = 1e-4                    # m, camera (standard deviation per axis)
    tolerance: float = 0.002               # m, gripper
    speed_tolerance: float = 0.05          # m/s, gripper
    max_report_age: float = 0.2            # s: an older camera report is stale, refused
    close_time: float = 0.03               # s the platform tracks the object while the gripper closes
    release_time: float = 0.03             # s at rest at the place point while it opens
    effort_fraction: float = EFFORT_FRACTION

    def __post_init__(self):
        def bad(name, rule):
            raise ValueError(f'cell {name} = {getattr(self, name)!r}: {rule}')
        for name in ('tolerance', 'speed_tolerance', 'lift', 'max_report_age'):
            if not (math.isfinite(getattr(self, name)) and getattr(self, name) > 0):
                bad(name, 'must be a finite number > 0')
        for name in ('close_time', 'release_time'):
            if not (math.isfinite(getattr(self, name)) and getattr(self, name) >= 0):
                bad(name, 'must be a finite time >= 0 s')
        if not (0 < self.effort_fraction <= 1):
            bad('effort_fraction', 'must be in (0, 1]')
        if not all(math.isfinite(v) for v in (*self.place, *self.window)) or len(self.place) != 3:
            raise ValueError(f'cell place {self.place!r} and window {self.window!r} must be finite (m)')
        if not self.window[0] < self.window[1]:
            bad('window', 'must be (x_min, x_max) with x_min < x_max (m)')

    def objects(self) -> list[CellObject]:
        return object_stream(self.count, self.interval, self.mass, self.height, self.jitter, self.lateral, self.seed)

    def camera(self) -> Camera:
        return Camera(self.latency, self.noise, self.seed)


def standard_cell(robot: DeltaRobot, belt_speed: float = 0.2, **options) -> CellConfig:
    """The cell scaled to ``robot`` as the standard cycle is: belt and place point each half the
    standard cycle's across (305/1130 of the working diameter at the home height) from the axis,
    on either side, at the home height; the legs lift by the standard cycle's lift."""
    home = np.asarray(robot.home_position, dtype=float)
    radius = workspace_radius(robot, float(home[2]))
    offset = STANDARD_ACROSS / STANDARD_DIAMETER * radius          # half of 305/1130 of the diameter
    chord = math.sqrt(radius ** 2 - offset ** 2)
    height = options.get('height', CellConfig.height)
    belt = Belt(belt_speed, float(home[1] - offset), float(home[2] - height), float(home[0] - chord),
                float(home[0] + chord))
    window = (float(home[0] - WINDOW_FRACTION * chord), float(home[0] + WINDOW_FRACTION * chord))
    lift = STANDARD_LIFT / STANDARD_DIAMETER * 2 * radius
    return CellConfig(belt, (float(home[0]), float(home[1] + offset), float(home[2])), window, lift, **options)


@dataclasses.dataclass
class PlannedPick:
    """One pick the program planned: the object and when (s) it is met, held and let go of."""
    object_id: int
    t_contact: float        # s: the platform meets the object, the gripper is switched on
    t_grip: float           # s: it has closed: the pick is judged, the mass rides from here
    t_open: float           # s: over the place point, it opens
    mass: float


@dataclasses.dataclass
class CellPlan:
    """The program's plan: the motions (one task-space schedule), the picks, the objects it did
    not try (id: why) and the camera reports it refused."""
    schedule: Schedule
    picks: list[PlannedPick]
    skipped: dict[int, str]          # object id -> why the program did not try it
    # (t, object id, why) of the reports refused, once per object and kind of refusal
    refused: list[tuple[float, int, str]] = dataclasses.field(default_factory=list)


REPORT_MARGIN = 0.02        # m: a report this far off the belt (beyond the lateral spread) is not of an object on it


NOT_FINITE, FUTURE, STALE, OFF_BELT = 'not finite', 'from the future', 'stale', 'off the belt'


def judge_report(report, cell: CellConfig, t: float) -> tuple[str, str] | None:
    """(kind, one line) of why the program refuses a camera report at ``t`` (None: it takes it): a
    pose or stamp that is not finite, a report from the future or older than ``max_report_age``, a
    pose off the belt."""
    belt, p = cell.belt, np.asarray(report.position, dtype=float)
    if not (np.all(np.isfinite(p)) and math.isfinite(report.stamp)):
        return NOT_FINITE, f'object {report.id}: its pose {tuple(p.tolist())} or stamp {report.stamp!r} is not finite'
    age = t - report.stamp
    if age < 0:
        return FUTURE, f'object {report.id}: its report is stamped {-age:.3f} s in the future'
    if age > cell.max_report_age:
        return STALE, f'object {report.id}: its report is {age:.3f} s old (at most {cell.max_report_age:g} s)'
    off = max(abs(p[1] - belt.y) - cell.lateral, abs(p[2] - (belt.z + cell.height)), belt.x_enter - p[0],
              p[0] - belt.x_exit)
    if off > REPORT_MARGIN:
        return OFF_BELT, (f'object {report.id} at ({", ".join(f"{v * 1e3:.1f}" for v in p)}) mm is off the belt '
                          f'({off * 1e3:.0f} mm out)')
    return None


def plan_cell(robot: DeltaRobot, dynamics: DeltaDynamics, cell: CellConfig, objects, period: float = 1e-3,
              detect=None) -> CellPlan:
    """The program's plan from the camera's reports (module docstring); ``detect(t)``: the reports
    available at t (default: the cell's camera). A report :func:`judge_report` refuses is counted
    with its reason and not acted on."""
    belt, v = cell.belt, cell.belt.velocity
    if detect is None:
        camera = cell.camera()

        def detect(t):
            return camera.detect(belt, objects, t)
    refused, refused_kinds = [], set()
    place = np.asarray(cell.place, dtype=float)
    schedule, picks, skipped, handled = Schedule(), [], {}, set()
    mass = {o.id: o.mass for o in objects}
    # the program stops once every object has left the belt
    horizon = max((o.t_enter for o in objects), default=0.0) + (
        (belt.x_exit - belt.x_enter) / belt.speed if belt.speed > 0 else 0.0)
    t, p = 0.0, place

    def hold(until):
        nonlocal t
        if until > t:
            schedule.append(Hold(p, t, until))
            t = until
    while t <= horizon and len(handled) < len(objects):
        reports = []
        for d in detect(t):
            if d.id in handled:
                continue
            verdict = judge_report(d, cell, t)
            if verdict is None:
                reports.append(d)
            elif (d.id, verdict[0]) not in refused_kinds:      # once per object and kind, not per look
                refused_kinds.add((d.id, verdict[0]))
                refused.append((t, d.id, verdict[1]))
        if not reports:
            hold(t + WAIT_STEP)
            continue
        report = max(reports, key=lambda d: d.predict(belt, t)[0])      # the most downstream
        handled.add(report.id)
        leg, start, refusal = None, t, None
        for _ in range(5):      # too early: wait until the pick lands in the window
            try:
                leg = plan_frame_leg(robot, dynamics, p, lambda D, t0=start, seen=report: seen.predict(belt, t0 + D),
                                     ACCELERATE, v, start, cell.lift, period, cell.effort_fraction)
            except MotionRefused as exc:
                # aimed where it is still upstream of the window, out of reach: wait until it is there
                upstream = cell.window[0] - float(report.predict(belt, start)[0])
                if belt.speed > 0 and upstream > 0:
                    leg, refusal, start = None, exc, start + (upstream + WINDOW_SLACK) / belt.speed
                    continue
                leg, refusal = None, exc
                break
            early = cell.window[0] - leg.end[0]
            if early <= 0 or belt.speed == 0:
                break
            start += (early + WINDOW_SLACK) / belt.speed
        if leg is None:
            skipped[report.id] = f'no approach: {refusal}'
            continue
        if not cell.window[0] - WINDOW_SLACK <= leg.end[0] <= cell.window[1]:
            skipped[report.id] = (f'the pick would land at x = {leg.end[0] * 1e3:.1f} mm, outside the window '
                                  f'[{cell.window[0] * 1e3:.1f}, {cell.window[1] * 1e3:.1f}] mm')
            continue
        try:
            track = Track(leg.end, v, leg.t_end, leg.t_end + cell.close_time)
            depart = plan_frame_leg(robot, dynamics, track.end, lambda D: place, DECELERATE, v, track.t_end,
                                    cell.lift, period, cell.effort_fraction, payload=mass[report.id])
        except MotionRefused as exc:
            skipped[report.id] = f'no loaded leg: {exc}'
            continue
        hold(start)
        for motion in (leg, track, depart):
            schedule.append(motion)
        picks.append(PlannedPick(report.id, leg.t_end, track.t_end, depart.t_end, mass[report.id]))
        t = depart.t_end
        p = place
        hold(t + cell.release_time)
    if not schedule.segments:           # nothing came: at rest over the place point
        hold(WAIT_STEP)
    return CellPlan(schedule, picks, skipped, refused)


@dataclasses.dataclass
class CellResult:
    """A cell run: the gripper's events, the plan, the offline run (delta_sim.offline) and the
    metrics (:func:`cell_metrics`)."""
    events: list[GripperEvent]
    plan: CellPlan
    run: object
    metrics: dict


def run_cell(law: str, cell: CellConfig, robot: DeltaRobot | None = None, engine: str = 'pybullet',
             period: float = 1e-3, plan: CellPlan | None = None) -> CellResult:
    """The cell with ``law`` on ``engine``, offline; ``plan``: the program's plan of this cell
    (:func:`plan_cell`; it depends on neither the law nor the engine), made here when not given."""
    from delta_description import load_robot

    from .offline import run_offline
    robot = robot or load_robot()
    objects = cell.objects()
    plan = plan or plan_cell(robot, DeltaDynamics(robot), cell, objects, period)
    t = np.arange(int(round((plan.schedule.t_end + TAIL_S) / period)) + 1) * period
    ref = dataclasses.replace(to_reference(robot, plan.schedule, t), name='cell')
    gripper, events = Gripper(cell.tolerance, cell.speed_tolerance), []

    def close(plant):
        p, pd, _ = plant.platform_state()
        event = gripper.close(plant.t, p, pd, cell.belt, objects)
        if event.result == PICKED:
            plant.set_payload(gripper.payload)
        events.append(event)

    def open_(plant):
        if gripper.holding is None:      # the pick failed: nothing to let go of
            return
        p, _, _ = plant.platform_state()
        events.append(gripper.open(plant.t, p, cell.place))
        plant.set_payload(0.0)
    hooks = []
    for pick in plan.picks:
        hooks += [(int(round(pick.t_grip / period)), close), (int(round(pick.t_open / period)), open_)]
    run = run_offline(law, engine=engine, reference=ref, robot=robot, events=hooks, period=period)
    return CellResult(events, plan, run, cell_metrics(cell, objects, plan, events, run))


def cell_metrics(cell: CellConfig, objects, plan: CellPlan, events: list[GripperEvent], run) -> dict:
    """picks per minute (objects placed per minute from the first object's entry to the last
    place), placed, failed (the gripper closed out of tolerance), dropped (let go of outside the
    place radius), skipped (the program could not
    reach them in the window), missed (every object not placed: also those that left the belt
    before they were handled), the error at each pick the gripper judged, in time order, relative
    to the moving object (position mm, velocity mm/s) and the peak torque (N m)."""
    events = sorted(events, key=lambda e: e.t)
    judged = [e for e in events if e.result in (PICKED, FAILED) and math.isfinite(e.distance)]
    picked = [e for e in events if e.result == PICKED]
    placed = [e for e in events if e.result == PLACED]
    failed = [e for e in events if e.result == FAILED]
    dropped = [e for e in events if e.result == DROPPED]
    first = min((o.t_enter for o in objects), default=0.0)
    last = max((e.t for e in placed), default=first)
    span = last - first
    return {'objects': len(objects), 'placed': len(placed), 'picked': len(picked), 'failed': len(failed),
            'dropped': len(dropped), 'skipped': len(plan.skipped), 'missed': len(objects) - len(placed),
            'picks_per_minute': 60.0 * len(placed) / span if span > 0 else 0.0,
            'pick_errors_mm': [e.distance * 1e3 for e in judged],
            'pick_speed_errors_mm_s': [e.relative_speed * 1e3 for e in judged],
            'max_pick_error_mm': max((e.distance * 1e3 for e in judged), default=math.nan),
            'peak_torque_nm': float(np.max(np.abs(run.tau))) if len(run.tau) else 0.0,
            'saturated': bool(run.saturated.any()), 'belt_speed_m_s': cell.belt.speed, 'mass_kg': cell.mass,
            'failures': [e.reason for e in failed], 'skips': list(plan.skipped.values()),
            'refused_reports': len(plan.refused), 'refusals': sorted({why for _t, _id, why in plan.refused})[:10]}


__all__ = ['CellConfig', 'standard_cell', 'plan_cell', 'run_cell', 'cell_metrics', 'CellPlan', 'CellResult',
           'PlannedPick']

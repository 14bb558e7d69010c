"""The picking cell without ROS: the belt, the objects, the camera and the gripper against their
definitions; the intercept (delta_control.intercept) against its own promises, finite
differences and the inverse dynamics; and a cell run on the plant (delta_sim.picking)."""
import numpy as np
import pytest

from delta_control.intercept import ACCELERATE, DECELERATE, Track, frame_motion, plan_frame_leg
from delta_control.motion import Limits, check
from delta_description import load_robot
from delta_description.dynamics import DeltaDynamics
from delta_sim.cell import DROPPED, FAILED, PICKED, PLACED, REFUSED, Belt, Camera, CellObject, Gripper, object_stream
from delta_sim.picking import plan_cell, run_cell, standard_cell

ROBOT = load_robot()
DYN = DeltaDynamics(ROBOT)
HOME = np.asarray(ROBOT.home_position)
BELT = Belt(0.25, -0.065, -0.295, -0.23, 0.23)


def test_objects_ride_the_belt_and_the_stream_is_seeded():
    obj = CellObject(3, 1.0, 0.2, 0.01, 0.004)
    np.testing.assert_allclose(obj.position(BELT, 1.0), [-0.23, -0.061, -0.285])
    np.testing.assert_allclose(obj.position(BELT, [1.0, 2.0])[1], [-0.23 + 0.25, -0.061, -0.285])
    assert not obj.on_belt(BELT, 0.99) and obj.on_belt(BELT, 1.5) and not obj.on_belt(BELT, 1.0 + 0.46 / 0.25 + 0.01)
    a, b = object_stream(20, 0.5, 0.1, 0.01, jitter=0.3, lateral=0.01, seed=4), object_stream(20, 0.5, 0.1, 0.01, 0.3,
                                                                                              0.01, seed=4)
    assert a == b and a != object_stream(20, 0.5, 0.1, 0.01, 0.3, 0.01, seed=5)
    gaps = np.diff([o.t_enter for o in a])
    assert np.all((gaps >= 0.35 - 1e-12) & (gaps <= 0.65 + 1e-12)) and gaps.std() > 0
    assert all(abs(o.y_offset) <= 0.01 for o in a)
    for bad, match in (({'interval': 0.0}, 'interval'), ({'mass': -1.0}, 'mass'), ({'jitter': 1.0}, 'jitter')):
        kw = dict(count=3, interval=0.5, mass=0.1, height=0.01) | bad
        with pytest.raises(ValueError, match=match):
            object_stream(**kw)
    with pytest.raises(ValueError, match='belt speed'):
        Belt(-0.1, 0, 0, -1, 1)
    with pytest.raises(ValueError, match='downstream'):
        Belt(0.1, 0, 0, 1, -1)
    with pytest.raises(ValueError, match='belt z must be finite'):
        Belt(0.1, 0, float('nan'), -1, 1)


def test_the_camera_reports_late_and_noisy_and_the_report_predicts_the_object():
    objects = object_stream(200, 0.005, 0.1, 0.01)
    t = 1.0
    late = Camera(latency=0.05).detect(BELT, objects, t)
    # every object on the belt at the image time, as it was then; the prediction brings it to t
    seen = {d.id for d in late}
    assert seen == {o.id for o in objects if o.on_belt(BELT, t - 0.05)}
    for d in late:
        obj = objects[d.id]
        assert d.stamp == pytest.approx(0.95) and d.t_available == t
        np.testing.assert_allclose(d.position, obj.position(BELT, 0.95), atol=1e-15)
        np.testing.assert_allclose(d.predict(BELT, t), obj.position(BELT, t), atol=1e-12)
    noisy = Camera(noise=1e-3, seed=2).detect(BELT, objects, t)
    err = np.array([np.subtract(d.position, objects[d.id].position(BELT, t)) for d in noisy])
    assert len(err) > 100 and 0.8e-3 < err.std() < 1.2e-3 and abs(err.mean()) < 3e-4
    # the same image gives the same report (one draw per object and image)
    assert Camera(noise=1e-3, seed=2).detect(BELT, objects, t) == noisy
    with pytest.raises(ValueError, match='latency'):
        Camera(latency=-1.0)


def test_the_gripper_takes_what_is_within_tolerance_and_refuses_the_wrong_state():
    obj = CellObject(0, 0.0, 0.3, 0.01)
    t = 0.4
    at = obj.position(BELT, t)
    g = Gripper(tolerance=0.002, speed_tolerance=0.05, place_radius=0.01)
    assert g.open(t, at, at).result == REFUSED and 'holding nothing' in g.open(t, at, at).reason
    far = g.close(t, at + [0.0, 0.0025, 0.0], BELT.velocity, BELT, [obj])
    assert far.result == FAILED and far.object_id == 0 and '2.50 mm away' in far.reason and g.holding is None
    fast = g.close(t, at, BELT.velocity + [0.0, 0.0, 0.06], BELT, [obj])
    assert fast.result == FAILED and '60 mm/s relative' in fast.reason
    ok = g.close(t, at + [0.001, 0.0, 0.0], BELT.velocity, BELT, [obj])
    assert ok.result == PICKED and ok.distance == pytest.approx(0.001) and g.payload == 0.3
    again = g.close(t, at, BELT.velocity, BELT, [obj])
    assert again.result == REFUSED and 'already holding object 0' in again.reason and g.payload == 0.3
    place = np.array([0.0, 0.065, -0.285])
    assert g.open(1.0, place + [0.005, 0, 0], place).result == PLACED and g.payload == 0.0
    # a taken object is not taken again; an object off the belt is not there
    assert g.close(t, at, BELT.velocity, BELT, [obj]).result == FAILED
    other = Gripper()
    assert other.close(t, at, BELT.velocity, BELT, [obj]).result == PICKED
    assert other.open(1.0, place + [0.02, 0, 0], place).result == DROPPED
    # a NaN position is no pick; a NaN or negative tolerance is refused by name
    assert Gripper().close(t, at + np.nan, BELT.velocity, BELT, [obj]).result == FAILED
    for name in ('tolerance', 'speed_tolerance', 'place_radius'):
        with pytest.raises(ValueError, match=f'gripper {name}'):
            Gripper(**{name: float('nan')})


def test_the_moving_frame_starts_at_rest_and_ends_at_the_belt_velocity():
    v, D = np.array([0.3, 0.0, 0.0]), 0.2
    tau = np.linspace(0, D, 2001)
    for mode, v0, v1 in ((ACCELERATE, 0.0, 0.3), (DECELERATE, 0.3, 0.0)):
        f, fd, fdd = frame_motion(mode, v, D, tau)
        assert f[0] == pytest.approx([0, 0, 0]) and f[-1] == pytest.approx(v * D / 2)
        assert fd[0, 0] == pytest.approx(v0) and fd[-1, 0] == pytest.approx(v1)
        assert abs(fdd[0, 0]) < 1e-12 and abs(fdd[-1, 0]) < 1e-12
        h = tau[1] - tau[0]
        np.testing.assert_allclose(np.gradient(f[:, 0], h), fd[:, 0], atol=1e-5)
        np.testing.assert_allclose(np.gradient(fd[:, 0], h), fdd[:, 0], atol=1e-3)
    with pytest.raises(ValueError, match='frame mode'):
        frame_motion('sideways', v, D, tau)


@pytest.fixture(scope='module')
def legs():
    v = BELT.velocity
    obj0 = HOME + [-0.12, -0.065, 0.0]
    place = HOME + [0.0, 0.065, 0.0]
    approach = plan_frame_leg(ROBOT, DYN, place, lambda D: obj0 + v * (0.1 + D), ACCELERATE, v, 0.1, 0.0107, 1e-3)
    track = Track(approach.end, v, approach.t_end, approach.t_end + 0.03)
    depart = plan_frame_leg(ROBOT, DYN, track.end, lambda D: place, DECELERATE, v, track.t_end, 0.0107, 1e-3,
                            payload=0.5)
    return obj0, place, approach, track, depart


def test_the_intercept_meets_the_object_with_the_belt_velocity_coming_down_on_it(legs):
    obj0, place, approach, _, _ = legs
    v = BELT.velocity
    # just before the end: through the path and the frame, not the end the leg stores
    p, pd, pdd = approach.evaluate([approach.t0, approach.t_end - 1e-9])
    np.testing.assert_allclose(p[0], place, atol=1e-12)
    np.testing.assert_allclose(pd[0], 0.0, atol=1e-9)
    # where the object is when the leg ends, moving with it
    np.testing.assert_allclose(p[1], obj0 + v * approach.t_end, atol=1e-6)
    np.testing.assert_allclose(pd[1], v, atol=1e-5)
    # in the belt's frame the last millimetres come straight down
    near = approach.evaluate([approach.t_end - 0.004])[1][0] - v
    assert near[2] < 0 and np.linalg.norm(near[:2]) < 0.2 * abs(near[2]), near
    # velocities and accelerations integrate to the positions and velocities (trapezoids: the
    # path acceleration is piecewise constant, so differences across its steps would not do)
    from scipy.integrate import cumulative_trapezoid
    t = np.linspace(approach.t0, approach.t_end, 8001)
    p, pd, pdd = approach.evaluate(t)
    assert np.max(np.abs(p[0] + cumulative_trapezoid(pd, t, axis=0, initial=0) - p)) < 1e-6
    assert np.max(np.abs(pd[0] + cumulative_trapezoid(pdd, t, axis=0, initial=0) - pd)) < 1e-3 * np.max(np.abs(pd))


def test_the_legs_hold_the_limits_and_the_loaded_leg_lands_at_rest_on_the_place_point(legs):
    obj0, place, approach, track, depart = legs
    limits = Limits.of(ROBOT, 0.8)
    for leg, payload in ((approach, 0.0), (depart, 0.5)):
        # four times finer than the grid the planner checked on (raises where a limit is passed)
        _ref, effort = check(ROBOT, DYN, leg, 2.5e-4, limits, payload)
        assert np.max(np.abs(effort)) <= limits.effort
    p, pd, _ = depart.evaluate([depart.t0, depart.t_end - 1e-9])
    np.testing.assert_allclose(p[0], track.end, atol=1e-12)
    np.testing.assert_allclose(pd[0], BELT.velocity, atol=1e-9)
    np.testing.assert_allclose(p[1], place, atol=1e-6)
    np.testing.assert_allclose(pd[1], 0.0, atol=1e-5)
    # the object's mass is in the loaded leg's model: the same leg without it is faster
    light = plan_frame_leg(ROBOT, DYN, track.end, lambda D: place, DECELERATE, BELT.velocity, track.t_end, 0.0107, 1e-3)
    assert light.leg_duration < depart.leg_duration


def test_a_cell_without_objects_holds_and_a_bad_cell_is_refused_by_name():
    import dataclasses
    empty = standard_cell(ROBOT, 0.2, count=0)
    res = run_cell('fosmc', empty, ROBOT)
    assert res.events == [] and res.metrics['placed'] == 0 and res.metrics['picks_per_minute'] == 0.0
    for bad, name in (({'tolerance': float('nan')}, 'tolerance'), ({'close_time': -0.01}, 'close_time'),
                      ({'window': (0.1, -0.1)}, 'window'), ({'lift': 0.0}, 'lift')):
        with pytest.raises(ValueError, match=f'cell {name}'):
            dataclasses.replace(empty, **bad)
    with pytest.raises(ValueError, match='outside the run'):
        from delta_sim.offline import run_offline
        run_offline('pd', duration=0.01, events=[(50, lambda plant: None)])


def test_a_cell_plan_skips_what_it_cannot_reach_and_waits_for_what_comes_early():
    cell = standard_cell(ROBOT, 0.2, count=8, interval=0.05, jitter=0.0, noise=0.0)
    plan = plan_cell(ROBOT, DYN, cell, cell.objects())
    # eight objects 10 mm apart: a pick takes about 0.4 s, the belt 1.9 s to cross the window
    assert plan.picks and plan.skipped and len(plan.picks) + len(plan.skipped) == 8
    assert all('outside the window' in why for why in plan.skipped.values())
    # every pick lands inside the window, none before it opens
    for pick in plan.picks:
        x = plan.schedule.evaluate([pick.t_contact])[0][0, 0]
        assert cell.window[0] - 1e-3 <= x <= cell.window[1]


@pytest.mark.parametrize('engine', ['pybullet', 'mujoco'])
def test_fosmc_picks_every_light_object_off_a_moderate_belt_within_a_millimetre(engine):
    cell = standard_cell(ROBOT, 0.2, count=4, interval=0.45, mass=0.1)
    res = run_cell('fosmc', cell, ROBOT, engine)
    m = res.metrics
    assert m['placed'] == 4 and m['failed'] == 0 and m['dropped'] == 0 and m['missed'] == 0, m
    assert m['max_pick_error_mm'] < 1.0 and not m['saturated'] and m['peak_torque_nm'] < ROBOT.effort_limit
    assert m['picks_per_minute'] > 0
    # the payload rode with the platform between each pick and its place
    assert [e.result for e in res.events] == [PICKED, PLACED] * 4


def test_the_cell_study_runs_a_case_and_names_where_each_law_starts_to_miss():
    from delta_experiments import cell_study as S
    row = S.run_cases([S.Case('fosmc', 0.2, 0.05, 'pybullet', count=3)])[0]
    assert row['objects'] == 3 and row['placed'] + row['missed'] == row['objects']
    rows = [dict(row, law=law, belt_speed=v, mass=m, objects=S.COUNT, count=S.COUNT, interval=S.INTERVAL, placed=placed, missed=S.COUNT - placed,
                 failed=S.COUNT - placed, dropped=0)
            for law in ('a', 'b') for v in S.BELT_SPEEDS for m in S.MASSES
            for placed in [S.COUNT if (law == 'a' or v < 0.4 or m < 0.5) else S.COUNT - 1]]
    assert S.first_miss(rows, 'a', 'pybullet') is None
    miss = S.first_miss(rows, 'b', 'pybullet')
    assert (miss['mass'], miss['belt_speed']) == (0.5, 0.4)
    text = S.report(rows, 'scripts/cell_study.py', 'commit x', 'The cell.')
    assert '**a**: loses no object it tries' in text and '**b**: first misses with 0.5 kg objects at 0.4 m/s' in text
    assert text.count('## pybullet, ') == len(S.MASSES) and '## Capacity' not in text
    full = dict(row, law='a', count=S.CAPACITY_COUNT, interval=S.CAPACITY_INTERVAL, objects=S.CAPACITY_COUNT, placed=12,
                skipped=8, missed=8, picks_per_minute=150.0)
    text = S.report(rows + [full], 'scripts/cell_study.py', 'commit x', 'The cell.')
    assert '## Capacity' in text and '12/20, 8 skipped, 150/min' in text
    assert S.first_miss(rows + [full], 'a', 'pybullet') is None       # capacity runs are not misses


def test_the_object_s_mass_rides_with_the_platform_once_it_is_held():
    """1 kg the laws' models do not know: PD, without an integral or switching term, sags with it
    on the loaded leg and lets it go outside the place radius; FOSMC places it."""
    cell = standard_cell(ROBOT, 0.2, count=1, mass=1.0)
    pd_run, fosmc_run = run_cell('pd', cell, ROBOT), run_cell('fosmc', cell, ROBOT)
    assert [e.result for e in pd_run.events] == [PICKED, DROPPED] and pd_run.events[1].distance > 0.01
    assert [e.result for e in fosmc_run.events] == [PICKED, PLACED]
    assert pd_run.metrics['dropped'] == 1 and pd_run.metrics['missed'] == 1 and fosmc_run.metrics['placed'] == 1


def test_bad_camera_reports_are_refused_by_name_and_the_rest_picked():
    """A pose that is not finite, off the belt, or a report that is stale or from the future is
    refused with its reason, once per object and kind; the other objects are picked."""
    import dataclasses

    from delta_sim.cell import Detection
    cell = standard_cell(ROBOT, 0.2, count=4, interval=0.45, noise=0.0)
    objects, camera = cell.objects(), cell.camera()

    def damaged(t):
        out = []
        for d in camera.detect(cell.belt, objects, t):
            if d.id == 1:
                d = dataclasses.replace(d, position=(float('nan'), *d.position[1:]))
            elif d.id == 2:
                d = dataclasses.replace(d, position=(d.position[0], d.position[1] + 0.1, d.position[2]))
            out.append(d)
        return out + [Detection(9, t + 1.0, cell.place, t)]         # an object stamped in the future
    plan = plan_cell(ROBOT, DYN, cell, objects, detect=damaged)
    assert [p.object_id for p in plan.picks] == [0, 3]
    reasons = {oid: why for _t, oid, why in plan.refused}
    assert set(reasons) == {1, 2, 9} and len(plan.refused) == 3
    assert 'not finite' in reasons[1] and 'off the belt' in reasons[2] and 'in the future' in reasons[9]
    # a camera later than the program accepts: every report is stale, nothing is tried
    late = dataclasses.replace(cell, latency=0.3)
    stale = plan_cell(ROBOT, DYN, late, late.objects())
    assert stale.picks == [] and len(stale.refused) == 4
    assert all('0.300 s old (at most 0.2 s)' in why for _t, _id, why in stale.refused)

"""The smooth pick-and-place leg (delta_control.leg_shapes) and its timing: its geometry against
the definition, its timing against the inverse dynamics sampled finely, the search against a
denser scan, and the cycle it gives against the blended leg's under the same limits."""
import numpy as np
import pytest

from delta_control.leg_shapes import LegShape, bezier
from delta_control.motion import Limits
from delta_control.timing import (EFFORT_FRACTION, PATH_STEP, PickPlace, fastest_shape, plan_cycle, standard_cycle,
                                  time_leg_shape)
from delta_description import load_robot
from delta_description.dynamics import DeltaDynamics

ROBOT = load_robot()
DYN = DeltaDynamics(ROBOT)
CYCLE = standard_cycle(ROBOT)
HOME = np.asarray(ROBOT.home_position)


@pytest.mark.parametrize('place_dz', [0.0, 0.012, -0.02])
@pytest.mark.parametrize('ratio, inner', [(0.05, 0.5), (1.0, 0.25), (3.0, 0.0)])
def test_a_leg_joins_its_ends_vertically_and_peaks_at_the_lift(ratio, inner, place_dz):
    pick, place = HOME + [-0.06, 0.01, 0.0], HOME + [0.05, -0.02, place_dz]
    shape = LegShape(tuple(pick), tuple(place), 0.011, ratio, inner)
    s, p = shape.sample(PATH_STEP)
    np.testing.assert_allclose(p[0], pick, atol=1e-12)
    np.testing.assert_allclose(p[-1], place, atol=1e-12)
    # the tangent at both ends is vertical (a Bezier's end tangent is its first control leg):
    # finite differences of the curve itself, not the control points
    c, h = shape.control_points(), 1e-6
    leave = bezier(c, [h])[0] - bezier(c, [0.0])[0]
    arrive = bezier(c, [1.0])[0] - bezier(c, [1.0 - h])[0]
    assert leave[2] > 0 and arrive[2] < 0
    for d in (leave, arrive):
        assert np.linalg.norm(d[:2]) <= 1e-3 * abs(d[2]), d
    # the highest point is the lift above the higher end, on a dense sample of the curve
    top = max(pick[2], place[2]) + 0.011
    dense = bezier(shape.control_points(), np.linspace(0, 1, 200_001))
    assert dense[:, 2].max() == pytest.approx(top, abs=1e-8)
    # it stays in the vertical plane of its ends and s is its arc length
    normal = np.cross(place - pick, [0.0, 0.0, 1.0])
    assert np.max(np.abs((p - pick) @ normal)) < 1e-12
    assert s[-1] == pytest.approx(np.sum(np.linalg.norm(np.diff(dense, axis=0), axis=1)), rel=1e-6)
    assert np.max(np.diff(s)) <= PATH_STEP * (1 + 1e-9)


def test_the_height_along_the_way_is_the_curves_and_a_bad_shape_is_refused():
    shape = LegShape(CYCLE.pick, CYCLE.place, CYCLE.lift, 0.05, 0.5)
    h = shape.height_at([0.0, 0.1, 0.5, 0.9, 1.0])
    assert h[0] == pytest.approx(0.0, abs=1e-12) and h[-1] == pytest.approx(0.0, abs=1e-12)
    assert h[2] == pytest.approx(CYCLE.lift, rel=1e-6)          # symmetric: the peak is mid-way
    assert h[1] == pytest.approx(h[3], rel=1e-6) and 0 < h[1] < CYCLE.lift
    # a taller start climbs sooner
    assert LegShape(CYCLE.pick, CYCLE.place, CYCLE.lift, 2.0, 0.5).height_at(0.1) > h[1]
    for bad in ({'lift': 0.0}, {'ratio': -1.0}, {'inner': 0.6}):
        kw = dict(lift=CYCLE.lift, ratio=1.0, inner=0.25) | bad
        with pytest.raises(ValueError, match='a smooth leg needs'):
            LegShape(CYCLE.pick, CYCLE.place, **kw)


@pytest.fixture(scope='module')
def searched():
    return fastest_shape(ROBOT, DYN, CYCLE)


def test_the_smooth_legs_timing_holds_the_limits_on_the_inverse_dynamics(searched):
    _shape, leg, _ = searched
    # every 0.1 ms of the motion through DeltaDynamics.rne: within the effort limit, the
    # velocity and the acceleration limits
    q, qd, qdd = leg.sample(np.arange(0.0, leg.duration, 1e-4))
    assert np.max(np.abs(DYN.rne(q, qd, qdd))) < ROBOT.effort_limit
    assert np.max(np.abs(leg.predicted_torque)) <= EFFORT_FRACTION * ROBOT.effort_limit * (1 + 1e-6)
    assert np.max(np.abs(qd)) <= ROBOT.velocity_limit * 1.001
    assert np.max(np.abs(qdd)) <= ROBOT.acceleration_limit * 1.001
    # time-optimal along its own path: 3 % faster breaks a limit somewhere
    q, qd, qdd = leg.sample(np.arange(0.0, leg.duration / 1.03, 1e-4), speed=1.03)
    ratios = (np.max(np.abs(DYN.rne(q, qd, qdd))) / (EFFORT_FRACTION * ROBOT.effort_limit),
              np.max(np.abs(qd)) / ROBOT.velocity_limit, np.max(np.abs(qdd)) / ROBOT.acceleration_limit)
    assert max(ratios) > 1.02, ratios


def test_the_search_finds_the_family_s_fastest_within_one_percent_of_a_denser_scan(searched):
    shape, leg, candidates = searched
    assert (shape.ratio, shape.inner, leg.duration) in candidates
    assert leg.duration == min(c[2] for c in candidates)
    limits = Limits.of(ROBOT, EFFORT_FRACTION)
    scan = []
    for ratio in np.geomspace(0.05, 3.0, 6):
        for inner in np.linspace(0.0, 0.5, 5):
            scan.append(time_leg_shape(ROBOT, DYN, LegShape(CYCLE.pick, CYCLE.place, CYCLE.lift, ratio, inner),
                                       limits).duration)
    assert leg.duration <= min(scan) * 1.01, (leg.duration, min(scan))


def test_the_fastest_cycle_beats_the_blended_one_by_over_ten_percent_at_the_same_limits(searched):
    blended = plan_cycle(ROBOT, DYN, CYCLE)
    fastest = plan_cycle(ROBOT, DYN, CYCLE, path='fastest')
    assert blended.path == 'blended' and blended.shape is None
    assert fastest.path == 'smooth' and fastest.leg.duration == pytest.approx(searched[1].duration)
    assert fastest.cycle_time() < 0.9 * blended.cycle_time()
    # the issue's cycle: 100 mm across, 25 mm up at z = -0.30 m
    issue = PickPlace((-0.05, 0.0, -0.30), (0.05, 0.0, -0.30), 0.025, 0.0125)
    assert plan_cycle(ROBOT, DYN, issue, path='fastest').cycle_time() < 0.9 * plan_cycle(ROBOT, DYN, issue).cycle_time()
    # the way back mirrors the way there, as for the blended leg
    tt = np.linspace(0.01, fastest.leg_time - 0.01, 5)
    there, back = fastest.sample(tt), fastest.sample(fastest.cycle_time() - tt)
    assert np.allclose(there[0], back[0]) and np.allclose(there[1], -back[1])
    with pytest.raises(ValueError, match="path 'curved' is not one of"):
        plan_cycle(ROBOT, DYN, CYCLE, path='curved')


def test_the_smooth_cycle_runs_on_the_plant_without_saturating_the_motors():
    """The faster cycle is not bought with saturation: FOSMC follows 3 cycles of it on pybullet
    (offline runner, the lockstep computation) and the applied torque stays below the limit."""
    from delta_control.timing import cycle_metrics
    from delta_sim.offline import run_offline
    plan = plan_cycle(ROBOT, DYN, CYCLE, path='smooth')
    cycles = 3
    t = np.arange(int(round((cycles * plan.cycle_time() + 0.2) / 1e-3)) + 1) * 1e-3
    ref = plan.reference(ROBOT, t, 1.0, cycles)
    res = run_offline('fosmc', reference=ref, robot=ROBOT)
    assert not res.saturated.any()
    m = cycle_metrics(plan, res.t, res.p, ref.p[:len(res.t)], res.tau, 1.0, cycles)
    assert m['path'] == 'smooth' and m['peak_torque_nm'] < ROBOT.effort_limit
    assert m['max_place_error_mm'] < 2.0        # the blended leg's at full speed: 0.77 mm (results/pick_place.md)

"""The stack as a managed component: lifecycle nodes driven from outside, the bumpless
re-activation, /diagnostics read by a plain subscriber, and the latched safe stop.

The ROS tests talk to the nodes only through the standard interfaces a supervisor or the
``ros2`` CLI uses (lifecycle_msgs services, std_srvs/Trigger, diagnostic_msgs), never
through the project's own helpers, so they show what an outside tool sees.
"""
import pathlib
import re

import numpy as np
import pytest

from delta_bringup.supervisor import published_counts, shortfall, unmatched

BRINGUP = pathlib.Path(__file__).resolve().parents[1] / 'scripts' / 'bringup.py'


# -- the supervisor's arithmetic (no ROS) ---------------------------------------------------------
def test_unmatched_names_every_endpoint_short_of_its_peers():
    rows = {'plant': [('/joint_states', True, 2, 10), ('/effort_controller/commands', False, 1, -1)],
            'controller': [('/joint_states', False, 1, -1), ('/effort_controller/commands', True, 1, 5)],
            'recorder': [('/joint_states', False, 0, 3)]}
    assert unmatched(rows) == ['recorder subscription /joint_states: 0 of 1']
    rows['recorder'] = [('/joint_states', False, 1, 3)]
    assert unmatched(rows) == []
    rows['plant'][0] = ('/joint_states', True, 1, 10)      # the publisher has not matched the recorder yet
    assert unmatched(rows) == ['plant publisher /joint_states: 1 of 2']


def test_published_counts_and_shortfall():
    rows = {'a': [('/x', True, 1, 7), ('/y', True, 1, -1)], 'b': [('/x', True, 1, 3), ('/x', False, 2, 9)]}
    sent = published_counts(rows)
    assert sent == {'/x': 10}                               # uncounted (-1) publishers are left out
    assert shortfall(sent, {'/x': 10}) == {}
    assert shortfall(sent, {'/x': 9}) == {'/x': (9, 10)}


# -- ROS ------------------------------------------------------------------------------------------
def _call(ros_graph, client, request):
    from rosutil import spin_until
    spin_until(ros_graph, client.service_is_ready, what=f'service {client.srv_name}')
    future = client.call_async(request)
    spin_until(ros_graph, future.done, what=f'answer of {client.srv_name}')
    return future.result()


def _change_state(ros_graph, node, transition_id):
    from lifecycle_msgs.msg import Transition
    from lifecycle_msgs.srv import ChangeState
    client = ros_graph.node.create_client(ChangeState, f'/{node}/change_state')
    return _call(ros_graph, client, ChangeState.Request(transition=Transition(id=transition_id))).success


def _get_state(ros_graph, node):
    from lifecycle_msgs.srv import GetState
    client = ros_graph.node.create_client(GetState, f'/{node}/get_state')
    return _call(ros_graph, client, GetState.Request()).current_state.label


def _sim_time(line: str) -> float | None:
    """The sim time a node's log line names ('t = 1.234 s'), if any."""
    import re
    found = re.search(r't = (-?\d+\.\d+) s', line)
    return float(found.group(1)) if found else None


@pytest.mark.realtime
@pytest.mark.ros
@pytest.mark.slow
def test_controller_deactivated_mid_run_holds_then_resumes_bumplessly(ros_graph, host_stalls):
    """Realtime run; the controller is deactivated and re-activated through its lifecycle services,
    as ``ros2 lifecycle set /delta_controller deactivate`` does.

    Held: once the plant's watchdog has put the brakes on, the joints do not move at all, and the
    arm moved less than 0.05 rad between the deactivation and the brakes (20 periods of zero torque).
    Bumpless: at the first tick after re-activation error and error rate are zero and the torque
    is the model's computed torque M(q) qdd_r + G(q) (q at rest): the smallest torque step a
    restart can have, since G(q) is what holds the arm once the brakes let go; without the
    re-sync the law would answer the distance the reference moved meanwhile with up to its
    saturation. Then tracking resumes: one second later the error is below 5 mrad or three times
    the largest error of this run before the deactivation (realtime on a busy machine), except in
    the half second after the plant went 10 ms or more without a command while the host had taken
    a CPU away for as long (on this VM, with both CPUs busy, the host takes one for 100 ms:
    docs/performance.md); each such outage must have a host stall to explain it.
    """
    from delta_description import load_robot
    from delta_control.models import make_model
    from delta_msgs.msg import ControllerState, TrackingReferenceChunk
    from delta_description.chunks import REFERENCE_LAYOUT
    from delta_node_common.qos import stack_qos
    from lifecycle_msgs.msg import Transition
    from rosutil import (ChunkInbox, Diagnosed, Inbox, after_an_outage, explained_by_host_stalls, spin_until,
                         truth_inbox, watchdog_episodes)
    truth = truth_inbox(ros_graph)
    states = Inbox(ros_graph, ControllerState, '/delta/controller_state', stack_qos())
    reference = ChunkInbox(ros_graph, TrackingReferenceChunk, '/delta/reference', REFERENCE_LAYOUT)
    diagnosed = Diagnosed(ros_graph)
    duration = 20.0         # the reference's length: the controller stops commanding at its end (a hold)
    for name, module in (('plant', 'delta_sim.plant_node'), ('controller', 'delta_control.controller_node'),
                         ('trajectory', 'delta_control.trajectory_node')):
        args = ['--ros-args', '-p', 'mode:=realtime'] if name != 'trajectory' else \
            ['--ros-args', '-p', f'duration:={duration}']
        ros_graph.start_module(name, module, *args)
    ros_graph.wait_for_nodes('delta_plant', 'delta_controller', 'delta_trajectory')

    # what `ros2 lifecycle nodes` lists: nodes serving lifecycle_msgs/srv/GetState
    def lifecycle_nodes():
        return {n.split('/')[1] for n, types in ros_graph.node.get_service_names_and_types()
                if n.endswith('/get_state') and 'lifecycle_msgs/srv/GetState' in types}
    spin_until(ros_graph, lambda: {'delta_plant', 'delta_controller', 'delta_trajectory'} <= lifecycle_nodes(),
               what='three lifecycle nodes')
    for node in ('delta_plant', 'delta_controller', 'delta_trajectory'):
        assert _get_state(ros_graph, node) == 'active'       # autostart (default true)
    # realtime: the plant's and the controller's processes under SCHED_FIFO 50 where permitted,
    # every thread (the middleware's too) but the log relay's, which stays SCHED_OTHER
    import os
    from delta_node_common.log_relay import THREAD_NAME

    def comm(pid, tid):
        with open(f'/proc/{pid}/task/{tid}/comm', 'rb') as f:
            return f.read().strip()
    for child in ros_graph.group.children[:2]:
        tasks = os.listdir(f'/proc/{child.pid}/task')
        relay = [t for t in tasks if comm(child.pid, t) == THREAD_NAME]
        assert len(relay) == 1 and os.sched_getscheduler(int(relay[0])) == os.SCHED_OTHER
        policies = {os.sched_getscheduler(int(t)) for t in tasks if t not in relay}
        said = 'SCHED_FIFO priority 50' in child.log_tail(50)
        applied = 'process under SCHED_FIFO' in child.log_tail(50)
        assert said and policies == ({os.SCHED_FIFO} if applied else {os.SCHED_OTHER}), child.log_tail(50)

    newest = lambda: max((p.t[-1] for p in truth.parts if len(p)), default=-1.0)
    spin_until(ros_graph, lambda: newest() >= 1.0, what='1 s of the run')
    assert _change_state(ros_graph, 'delta_controller', Transition.TRANSITION_DEACTIVATE)
    assert _get_state(ros_graph, 'delta_controller') == 'inactive'
    t_off = newest()

    def braked_samples():
        s = truth.series()
        after = s.t > t_off
        rest = np.all(s['joint_velocity'] == 0.0, axis=1) & np.all(s['applied_effort'] == 0.0, axis=1)
        return int(np.sum(after & rest))
    spin_until(ros_graph, lambda: braked_samples() >= 300, what='300 braked periods')
    assert _change_state(ros_graph, 'delta_controller', Transition.TRANSITION_ACTIVATE)
    stamp = lambda m: m.header.stamp.sec + 1e-9 * m.header.stamp.nanosec

    def resumed_for(seconds):
        """The controller's states show the deactivation's gap and this long after it (the deactivation
        as the plant saw it: this observer receives the run late, so its own clock does not tell)."""
        answered = np.array(sorted(stamp(m) for m in states.messages))
        if answered.size < 2:
            return False
        gap = int(np.argmax(np.diff(answered)))
        return answered[gap + 1] - answered[gap] > 0.3 and answered[-1] - answered[gap + 1] >= seconds
    spin_until(ros_graph, lambda: resumed_for(1.2), what='1.2 s of controller states after re-activation')

    def judged_after(t_from):
        """Errors of the states from t_from on (as far as the ground truth has come), outside the
        half second after each outage. The watchdog's zero torque at the reference's end is the
        deliberate hold after it, not an outage (a slow test sees the truth run past it)."""
        t_to = newest()
        outages = [e for e in watchdog_episodes(truth.series()) if e[1] > t_from - 0.5 and e[0] < duration]
        return outages, [np.abs(m.error).max() for m in states.messages if t_from < stamp(m) <= t_to
                         and not after_an_outage(stamp(m), outages)]
    answered = np.array(sorted(stamp(m) for m in states.messages))
    t_judged = answered[int(np.argmax(np.diff(answered))) + 1] + 1.0      # a second after re-activation
    for seconds in (1.8, 2.4, 3.0, 3.6):        # an outage in the window: judge the states after it
        if len(judged_after(t_judged)[1]) >= 200:
            break
        spin_until(ros_graph, lambda s=seconds: resumed_for(s), what=f'{seconds} s after re-activation')
    spin_until(ros_graph, lambda: diagnosed.of('delta_plant') and diagnosed.of('delta_controller')
               and diagnosed.of('delta_trajectory'), what='the three nodes on /diagnostics')

    answered = np.array(sorted(stamp(m) for m in states.messages))
    gap = int(np.argmax(np.diff(answered)))
    last_on, first_again = answered[gap], answered[gap + 1]
    assert first_again - last_on > 0.3
    spin_until(ros_graph, lambda: newest() >= first_again, what='the ground truth up to the re-activation')
    s = truth.series()
    window = (s.t > last_on) & (s.t < first_again)
    braked = window & np.all(s['joint_velocity'] == 0.0, axis=1)
    # the hold that lasts until the re-activation: the braked periods since the last unbraked one
    # (on a busy machine a command sent before the deactivation can arrive after the brakes went
    # on, release them and let the watchdog brake again a little further on)
    unbraked = np.flatnonzero(window & ~braked)
    held = braked & (s.t > (s.t[unbraked[-1]] if unbraked.size else last_on))
    q_held = s['joint_position'][held]
    assert len(q_held) >= 250
    assert np.ptp(q_held, axis=0).max() == 0.0                       # the brakes hold exactly
    assert s.t[braked][0] - last_on < 0.05                            # brakes within brake_periods (+ jitter)
    q_off = s['joint_position'][np.searchsorted(s.t, last_on)]
    assert np.abs(q_held[0] - q_off).max() < 0.05
    first = next(m for m in states.messages if stamp(m) == first_again)
    np.testing.assert_allclose(first.error, 0.0, atol=1e-12)
    np.testing.assert_allclose(first.error_rate, 0.0, atol=1e-12)
    k = int(round(stamp(first) * 1000))
    ref = reference.series()
    k_ref = int(round((first.reference_stamp.sec + 1e-9 * first.reference_stamp.nanosec) * 1000))
    qdd_r = ref['joint_acceleration'][np.searchsorted(np.round(ref.t * 1000).astype(int), k_ref)]
    q_first = s['joint_position'][np.searchsorted(np.round(s.t * 1000).astype(int), k)]
    M, _C, G = make_model(load_robot()).mcg(q_first, np.zeros(3))
    np.testing.assert_allclose(first.effort, M @ qdd_r + G, atol=1e-6)
    # tracking resumes: a second after re-activation the error is back to what this run had before
    # the deactivation (the same machine, as busy: realtime errors grow with missed periods)
    outages, later = judged_after(t_judged)
    earlier = watchdog_episodes(s)             # outages before the deactivation do not set the bound either
    before = [np.abs(m.error).max() for m in states.messages if 0.5 <= stamp(m) <= last_on
              and not after_an_outage(stamp(m), earlier)]
    warned = [ln for child in ros_graph.group.children for ln in child.log_tail(200).splitlines()
              if '[WARN]' in ln or '[ERROR]' in ln]       # what explains a failure: outages, stale references
    assert len(later) >= 200, (outages, warned[-12:])
    bound = max(5e-3, 3 * max(before, default=0.0))
    assert max(later) < bound, (max(later), bound, outages, warned[-12:])
    unexplained = explained_by_host_stalls([e for e in outages if e[0] > first_again], host_stalls)
    if unexplained is not None:
        # a plain text (pytest shortens a tuple's repr): the outages, the re-activation, and the nodes'
        # warnings in the two seconds after it (a sim time in the line) or without one
        logged = [ln for child in ros_graph.group.children for ln in child.log_tail(5000).splitlines()
                  if '[WARN]' in ln or '[ERROR]' in ln]
        near = [ln for ln in logged if (lambda t: t is None or first_again - 0.5 <= t <= first_again + 2.0)(_sim_time(ln))]
        raise AssertionError(f'{unexplained}; deactivated at {last_on:.3f} s, re-activated at {first_again:.3f} s; '
                             f'outages {[(round(a, 3), round(b, 3)) for a, b in outages]}; warnings:\n'
                             + '\n'.join(near[-30:]))

    level, _message, values = diagnosed.of('delta_controller')
    assert values['controller type'] == 'fosmc' and values['lifecycle state'] == 'active'
    assert 'latency p99 (s)' in diagnosed.of('delta_plant')[2]
    assert 'lookahead margin (s)' in diagnosed.of('delta_trajectory')[2]


@pytest.mark.realtime
@pytest.mark.ros
@pytest.mark.slow
def test_the_safe_stop_holds_against_full_torque_nan_and_a_dead_controller(ros_graph, tmp_path):
    """A realtime plant commanded by this test: full torque, then NaN, then nothing. Once stop is
    called (std_srvs/Trigger, as `ros2 service call /delta/stop std_srvs/srv/Trigger` does) the
    joints stay exactly where they were whatever comes; only reset releases them. The stop button
    topic latches it too. The recorder's health is on /diagnostics beside the plant's."""
    from std_msgs.msg import Bool, Float64MultiArray
    from std_srvs.srv import Trigger
    from delta_description import load_robot
    from rosutil import Diagnosed, spin_until, truth_inbox
    limit = load_robot().effort_limit
    truth = truth_inbox(ros_graph)
    diagnosed = Diagnosed(ros_graph)
    ros_graph.start_module('plant', 'delta_sim.plant_node', '--ros-args', '-p', 'mode:=realtime')
    ros_graph.start_module('recorder', 'delta_ident.recorder_node', '--ros-args', '-p',
                           f'output:={tmp_path / "bag"}')
    ros_graph.wait_for_nodes('delta_plant', 'delta_recorder')
    node = ros_graph.node
    pub = node.create_publisher(Float64MultiArray, '/effort_controller/commands', 10)
    button = node.create_publisher(Bool, '/delta/stop_button', 10)
    command = {'data': [limit, -limit, limit]}
    node.create_timer(1e-3, lambda: command['data'] is not None and pub.publish(
        Float64MultiArray(data=command['data'])))
    series = truth.series
    newest = lambda: max((p.t[-1] for p in truth.parts if len(p)), default=-1.0)
    spin_until(ros_graph, lambda: len(truth) and np.any(np.abs(series()['applied_effort']) == limit),
               what='full torque applied')
    stop = node.create_client(Trigger, '/delta/stop')
    reset = node.create_client(Trigger, '/delta/reset')
    answer = _call(ros_graph, stop, Trigger.Request())
    assert answer.success and 'latched' in answer.message
    # every period after the one the answer names is braked (this observer receives the run late)
    t_stop = float(re.search(r'latched at t = ([0-9.]+) s', answer.message).group(1)) + 5e-4

    def held_since(t0, n):
        s = series()
        after = s.t > t0
        return int(after.sum()) >= n and np.ptp(s['joint_position'][after], axis=0).max() == 0.0 \
            and not np.any(s['applied_effort'][after])
    spin_until(ros_graph, lambda: newest() > t_stop + 0.3, what='0.3 s under full torque after the stop')
    assert held_since(t_stop, 200)
    command['data'] = [float('nan'), 0.0, 0.0]
    t_nan = newest()
    spin_until(ros_graph, lambda: newest() > t_nan + 0.3, what='0.3 s of NaN commands')
    command['data'] = None                                              # the controller dies
    t_dead = newest()
    spin_until(ros_graph, lambda: newest() > t_dead + 0.3, what='0.3 s without commands')
    assert held_since(t_stop, 700)
    spin_until(ros_graph, lambda: (diagnosed.of('delta_plant') or (0, '', {}))[2].get('safe stop') == 'latched'
               and diagnosed.of('delta_recorder'), what='the latched stop and the recorder on /diagnostics')
    assert diagnosed.of('delta_plant')[0] == 2                          # ERROR while latched
    assert 'messages' in diagnosed.of('delta_recorder')[2]

    assert _call(ros_graph, reset, Trigger.Request()).success
    command['data'] = [limit, -limit, limit]
    t_reset = newest()
    spin_until(ros_graph, lambda: np.any(np.abs(series()['applied_effort'][series().t > t_reset]) == limit),
               what='full torque applied again after reset')
    button.publish(Bool(data=True))
    spin_until(ros_graph, lambda: (diagnosed.of('delta_plant') or (0, '', {}))[2].get('safe stop') == 'latched'
               and 'stop_button' in diagnosed.of('delta_plant')[1], what='the button latches the stop')
    # a second commander (a command has no stamp: the plant cannot tell whose it applies) is said
    assert diagnosed.of('delta_plant')[2]['command publishers'] == '1'
    node.create_publisher(Float64MultiArray, '/effort_controller/commands', 10)
    spin_until(ros_graph, lambda: diagnosed.of('delta_plant')[2]['command publishers'] == '2',
               what='two command publishers on /diagnostics')


@pytest.mark.ros
@pytest.mark.slow
def test_a_recorded_run_holds_every_message_and_the_robot_without_markers(tmp_path):
    """bringup --record (no --markers): the run starts only once the recorder has matched, so the
    bag holds every state, command, controller state and clock message of the run, judged from
    the bag alone (delta_ident.completeness), and /robot_description once; bringup's own check
    against the publishers' counts says so in its last lines."""
    import subprocess
    import sys
    from delta_ident.bags import read_bag
    from delta_ident.completeness import lockstep_run_gaps
    bag = tmp_path / 'bag'
    proc = subprocess.run([sys.executable, str(BRINGUP), '--duration', '1', '--record', str(bag)],
                          capture_output=True, text=True, timeout=600)
    assert proc.returncode == 0, proc.stderr
    assert 'recorded every message sent' in proc.stderr
    data = read_bag(bag)
    assert lockstep_run_gaps(data) == []
    assert len(data['/joint_states'].messages) >= 1001 and len(data['/robot_description'].messages) == 1


@pytest.mark.ros
def test_a_node_failing_to_configure_is_named_in_one_line(tmp_path):
    """A parameters file (--params-file, the standard ROS 2 YAML) gives the plant a robot file that
    does not exist: its configure fails, and bringup names the node and the reason."""
    import subprocess
    import sys
    params = tmp_path / 'params.yaml'
    params.write_text('delta_plant:\n  ros__parameters:\n    robot_file: /nonexistent/robot.yaml\n')
    proc = subprocess.run([sys.executable, str(BRINGUP), '--duration', '1', '--params-file', str(params)],
                          capture_output=True, text=True, timeout=600)
    assert proc.returncode == 7, proc.stderr                      # exit_codes.NODE_FAILED
    line = next(ln for ln in proc.stderr.splitlines() if 'failed to configure' in ln)
    assert 'delta_plant' in line and '/nonexistent/robot.yaml' in line


@pytest.mark.ros
def test_the_plant_deactivated_and_reactivated_resumes_the_lockstep_run(ros_graph):
    """Lockstep: a deactivated plant stops (nothing is integrated); re-activated, it goes on with a
    new state (one braked period), so the loop resumes and no stamp appears twice."""
    from lifecycle_msgs.msg import Transition
    from rosutil import spin_until, truth_inbox
    truth = truth_inbox(ros_graph)
    ros_graph.start_module('plant', 'delta_sim.plant_node')
    ros_graph.start_module('controller', 'delta_control.controller_node')
    # a reference far longer than the test (the plant may run ahead of this observer by seconds)
    ros_graph.start_module('trajectory', 'delta_control.trajectory_node', '--ros-args', '-p', 'duration:=600.0')
    ros_graph.wait_for_nodes('delta_plant', 'delta_controller', 'delta_trajectory')
    newest = lambda: max((p.t[-1] for p in truth.parts if len(p)), default=-1.0)
    spin_until(ros_graph, lambda: newest() >= 0.2, what='0.2 s of the run')
    assert _change_state(ros_graph, 'delta_plant', Transition.TRANSITION_DEACTIVATE)
    assert _get_state(ros_graph, 'delta_plant') == 'inactive'
    stopped = newest()          # the deactivation sent the ground truth so far
    assert _change_state(ros_graph, 'delta_plant', Transition.TRANSITION_ACTIVATE)
    spin_until(ros_graph, lambda: newest() >= stopped + 0.3, what='0.3 s more after re-activation')
    t = truth.series().t
    assert np.all(np.diff(t) > 0)                   # no stamp twice, none out of order
    k = np.round(t * 1000).astype(int)
    assert np.array_equal(k, np.arange(k[0], k[0] + k.size))

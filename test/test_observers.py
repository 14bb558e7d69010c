"""A ROS user's inspection of a running realtime stack: ``ros2 topic echo --once /joint_states``
from a new participant prints the current state (the streams are volatile), a parameter read
and a graph query are answered, and the loop threads of the plant and the controller open, read
and write no file while active, also when they log (delta_node_common.log_relay, loop_audit)."""
import json

import pytest

from delta_experiments import observers

pytestmark = [pytest.mark.ros, pytest.mark.slow]


def test_cli_qos_follows_the_publishers_as_ros2cli_does():
    from types import SimpleNamespace

    from rclpy.qos import DurabilityPolicy, ReliabilityPolicy

    from delta_node_common.qos import stack_qos
    from delta_description.names import JOINT_STATES, MOTION_STATUS
    stream = observers.cli_qos([SimpleNamespace(qos_profile=stack_qos(JOINT_STATES))])
    assert (stream.reliability, stream.durability) == (ReliabilityPolicy.RELIABLE, DurabilityPolicy.VOLATILE)
    state = observers.cli_qos([SimpleNamespace(qos_profile=stack_qos(MOTION_STATUS))])
    assert state.durability == DurabilityPolicy.TRANSIENT_LOCAL and state.depth == observers.CLI_DEPTH


@pytest.mark.realtime
def test_a_late_echo_sees_the_current_state_and_the_loop_threads_touch_no_file(ros_graph, tmp_path):
    from rcl_interfaces.msg import Parameter, ParameterType, ParameterValue
    from rcl_interfaces.srv import SetParameters
    from rosutil import spin_until, truth_inbox
    audit = tmp_path / 'audit'
    audit.mkdir()
    ros_graph.group.env['DELTA_LOOP_AUDIT_DIR'] = str(audit)
    truth = truth_inbox(ros_graph)
    ros_graph.start_module('plant', 'delta_sim.plant_node', '--ros-args', '-p', 'mode:=realtime')
    ros_graph.start_module('controller', 'delta_control.controller_node', '--ros-args', '-p', 'mode:=realtime')
    ros_graph.start_module('trajectory', 'delta_control.trajectory_node', '--ros-args', '-p', 'duration:=60.0')
    ros_graph.wait_for_nodes('delta_plant', 'delta_controller', 'delta_trajectory')
    newest = lambda: max((p.t[-1] for p in truth.parts if len(p)), default=-1.0)
    spin_until(ros_graph, lambda: newest() >= 1.5, what='1.5 s of the run')

    echo = observers.run_one('echo', env=ros_graph.group.env)
    assert 'error' not in echo, echo
    # the first sample printed is the current state (a transient-local history would replay the
    # run from its start), and its age as the echo printed it is within 0.1 s
    assert echo['durability'] == 'volatile'
    assert echo['first_stamp_s'] >= 1.4 and abs(echo['age_s']) < 0.1, echo

    # a switch of the law at run time: the controller logs it from its loop thread
    client = ros_graph.node.create_client(SetParameters, '/delta_controller/set_parameters')
    spin_until(ros_graph, client.service_is_ready, what='the controller parameter service')
    future = client.call_async(SetParameters.Request(parameters=[Parameter(
        name='controller_type', value=ParameterValue(type=ParameterType.PARAMETER_STRING, string_value='smc'))]))
    spin_until(ros_graph, future.done, what='the law switched')
    assert future.result().results[0].successful
    param = observers.run_one('param', env=ros_graph.group.env)
    assert param.get('value') == 'smc', param
    graph = observers.run_one('graph', env=ros_graph.group.env)
    assert graph.get('nodes', 0) >= 3, graph
    at = newest()
    spin_until(ros_graph, lambda: newest() >= at + 0.5, what='the run going on after the observers')

    assert all(status == 0 for status in ros_graph.group.stop_all(timeout=60).values())
    for node in ('delta_plant', 'delta_controller'):
        record = json.loads((audit / f'{node}.json').read_text())
        assert record['windows'] == 1, record
        assert record['events'] == [], f'{node} loop thread: {record["events"][:10]}'
        io = record['io']
        assert io and io['syscr'] == 0 and io['syscw'] == 0 and io['rchar'] == 0 and io['wchar'] == 0, (node, io)
    controller = json.loads((audit / 'delta_controller.json').read_text())
    assert controller['log_lines'] >= 1         # the switch was logged, through the relay
    log = (tmp_path / 'logs' / 'controller.log').read_text()
    assert 'controller_type -> smc' in log


def test_the_study_compares_the_medians_of_alternated_pairs_and_judges_the_goals():
    from delta_experiments import observer_study

    def fig(unanswered, worst, gap=1, brakes=0, age=None):
        return {'unanswered_pct': unanswered, 'latency_max_ms': worst, 'latency_p99_ms': 0.5, 'watchdog_trips': 0,
                'brake_episodes': brakes, 'longest_gap_periods': gap, 'echo_age_max_s': age,
                'echoes': 0 if age is None else 5, 'observer_errors': [], 'completed': True}
    runs = []
    # quiet: the observers change nothing at the median although one pair's ratio is 3x
    for k, (wo, w) in enumerate([(0.1, 0.3), (0.3, 0.3), (0.2, 0.1), (0.4, 0.2), (0.3, 0.4)]):
        runs += [{'pair': k, 'load': 'quiet', 'side': 'without', 'figures': fig(wo, 20.0)},
                 {'pair': k, 'load': 'quiet', 'side': 'with', 'figures': fig(w, 21.0, age=0.002)}]
    # busy: a join held the loop (a 300-period gap, the brakes on) in one pair
    for k in range(5):
        runs += [{'pair': k, 'load': 'busy', 'side': 'without', 'figures': fig(1.0, 25.0)},
                 {'pair': k, 'load': 'busy', 'side': 'with',
                  'figures': fig(1.5, 300.0 if k == 2 else 30.0, gap=300 if k == 2 else 2, brakes=int(k == 2),
                                 age=0.003)}]
    data = {'runs': runs, 'pairs': 5, 'duration_s': 30.0, 'every_s': 2.0, 'loads': ['busy', 'quiet']}
    summary = observer_study.summarize(data)
    quiet, busy = summary['quiet'], summary['busy']
    assert quiet['unanswered_pct']['medians_ratio'] == 1.0
    assert quiet['unanswered_pct']['pair_ratios']['high'] == pytest.approx(3.0)
    assert all(quiet['verdicts'].values()), quiet['verdicts']
    assert busy['unanswered_pct']['medians_ratio'] == 1.5 and busy['latency_max_ms']['medians_ratio'] == pytest.approx(1.2)
    v = busy['verdicts']
    assert not v['no gap beyond the watchdog with observers'] and not v['no brake episode with observers']
    assert not v['misses within 1.2x'] and v['worst latency within 1.2x'] and v['every echo current (< 0.1 s)']
    text = observer_study.report(data, summary, 'scripts/observer_study.py', 'commit abc, today')
    assert '| periods unanswered (%) | 0.30 (0.10-0.40) | 0.30 (0.10-0.40) | 1.00x |' in text
    assert '- no brake episode with observers: MISSED' in text
    # make bench's rows of the same summary
    import pathlib
    import sys
    sys.path.insert(0, str(pathlib.Path(__file__).resolve().parents[1] / 'benchmarks'))
    import bench_observers
    rows = {r['name']: r for r in bench_observers.table(summary, 5, 30.0)}
    where = 'realtime 1 kHz, {}, 5 pairs of 30 s with / without observers: '
    assert rows[where.format('busy') + 'longest gap in commands']['value'] == 300
    assert rows[where.format('busy') + 'longest gap in commands']['ok'] is False
    assert rows[where.format('quiet') + 'longest gap in commands']['ok'] is True
    assert rows[where.format('quiet') + 'periods unanswered, medians with / without']['value'] == 1.0
    assert rows[where.format('busy') + 'periods unanswered, medians with / without']['ok'] is False
    assert rows[where.format('quiet') + 'oldest first sample of 25 echoes']['value'] == pytest.approx(2.0)

"""delta_plant through the real topics: a gravity commander holds the robot still."""
import numpy as np
import pytest

from delta_description import exit_codes
from std_msgs.msg import Float64MultiArray

from delta_description import ikine, load_robot
from sensor_msgs.msg import JointState

from conftest import TEST_NODES
from rosutil import Inbox, spin_until, stamp_s, truth_inbox

pytestmark = pytest.mark.ros
ROBOT = load_robot()


@pytest.mark.realtime
@pytest.mark.parametrize('mode', ['lockstep', 'realtime'])
def test_gravity_commander_holds_the_robot(ros_graph, mode):
    truth = truth_inbox(ros_graph)
    states = Inbox(ros_graph, JointState, '/joint_states')
    # realtime: the hold is what is tested, not the watchdog (its own test below), so a command late
    # on a busy machine keeps acting instead of the watchdog's zero torque
    watchdog = ['-p', 'watchdog_periods:=100000'] if mode == 'realtime' else []
    ros_graph.start_module('plant', 'delta_sim.plant_node', '--ros-args', '-p', f'mode:={mode}', *watchdog)
    ros_graph.start_script('commander', TEST_NODES / 'gravity_commander.py')
    ros_graph.wait_for_nodes('delta_plant', 'delta_test_gravity_commander')
    # wait for what is asserted below: 800 steps of ground truth and the plant's joint states
    spin_until(ros_graph, lambda: len(truth) >= 800 and any(stamp_s(m) >= 0.5 for m in states.messages),
               what='800 plant steps and a joint state from after 0.5 s')
    q0 = ikine(ROBOT, [0.0, 0.0, -0.285])          # spiral1's start pose
    gt = truth.series()
    tol = 1e-6 if mode == 'lockstep' else 2e-3    # realtime: late commands act a few periods late
    assert np.max(np.abs(gt['joint_position'][-1] - q0)) < tol
    assert np.max(np.abs(gt['joint_velocity'][-1])) < 50 * tol
    assert gt['loop_closure_error'][-1] < 1e-6
    stamps = gt.t
    assert np.all(np.diff(stamps) > 0)
    js = max(states.messages, key=stamp_s)      # (the inbox is not sorted: a late match delivers history)
    assert list(js.name) == list(ROBOT.joint_names)
    assert all(np.isfinite(js.effort)) and js.effort[0] < 0           # holding torque pushes the arm up
    if mode == 'lockstep':
        assert np.allclose(np.diff(stamps), 1e-3, atol=1e-12)         # one period per command, none skipped


def test_bad_commands_dropped_then_watchdog_zeroes_the_torque(ros_graph):
    truth = truth_inbox(ros_graph)
    states = Inbox(ros_graph, JointState, '/joint_states')
    plant = ros_graph.start_module('plant', 'delta_sim.plant_node', '--ros-args', '-p', 'mode:=realtime',
                                   '-p', 'watchdog_periods:=3')
    ros_graph.wait_for_nodes('delta_plant')
    from delta_node_common.qos import stack_qos
    from rosutil import spin_until as spin
    pub = ros_graph.node.create_publisher(Float64MultiArray, '/effort_controller/commands', stack_qos('/effort_controller/commands', publisher=True))
    from delta_bringup.graph import wait_for_topic
    wait_for_topic(ros_graph.node, '/effort_controller/commands', publishers=1, subscribers=1)
    for bad in ([float('nan'), 0.0, 0.0], [1.0, 2.0], [], [float('inf')] * 3):
        pub.publish(Float64MultiArray(data=bad))
    spin(ros_graph, lambda: 'dropped command #1' in plant.log_tail(200), what='the (throttled) drop warning')
    # bad commands do not release the brakes: the start state, repeated, and no step
    spin(ros_graph, lambda: len(states.messages) >= 5, what='5 repeated start states')
    assert all(stamp_s(m) == 0.0 for m in states.messages) and len(truth) == 0
    # a stream of valid commands, then silence: the watchdog must take the torque to zero
    sent = {'n': 0}

    def stream():
        if sent['n'] < 100:
            pub.publish(Float64MultiArray(data=[-0.25, -0.25, -0.25]))
            sent['n'] += 1
        return sent['n'] >= 100
    spin(ros_graph, stream, what='100 commands sent')

    def zero_after_the_commands(min_zero_steps=100):
        # the plant's own record, however late it reaches us: valid torque, then zero torque
        # held for min_zero_steps plant steps
        if not len(truth):
            return False
        applied = truth.series()['applied_effort']
        nonzero = np.flatnonzero(np.any(applied != 0.0, axis=1))
        return len(nonzero) > 0 and len(applied) - 1 - nonzero[-1] >= min_zero_steps
    spin(ros_graph, zero_after_the_commands, what='the commands, then 100 steps of zero torque')
    applied = truth.series()['applied_effort']
    assert np.all(np.isfinite(applied))
    assert np.all(np.isin(applied, (-0.25, 0.0)))           # only the valid command or the watchdog's zero
    assert np.any(applied[:, 0] == -0.25)                   # the valid commands were applied
    # (the 3-period bound itself is wall-clock: see the realtime statistics of make bench)
    assert plant.alive()
    spin(ros_graph, lambda: 'zero torque' in plant.log_tail(200), what='the watchdog warning')


def test_a_diverging_simulation_stops_the_node_with_a_clear_error(ros_graph):
    plant = ros_graph.start_module('plant', 'delta_sim.plant_node', '--ros-args', '-p', 'mode:=realtime',
                                   '-p', 'limit_effort:=false', '-p', 'max_loop_error:=0.0001')
    ros_graph.wait_for_nodes('delta_plant')
    from delta_node_common.qos import stack_qos
    from delta_bringup.graph import wait_for_topic
    pub = ros_graph.node.create_publisher(Float64MultiArray, '/effort_controller/commands', stack_qos('/effort_controller/commands', publisher=True))
    wait_for_topic(ros_graph.node, '/effort_controller/commands', publishers=1, subscribers=1)

    def push():
        if plant.alive():
            pub.publish(Float64MultiArray(data=[5e4, -5e4, 5e4]))
        return not plant.alive()
    spin_until(ros_graph, push, what='the plant to stop')
    assert plant.popen.returncode == exit_codes.DIVERGED
    log = plant.log_tail(50)
    assert 'diverged' in log and 'Traceback' not in log

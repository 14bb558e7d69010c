"""FastSpinner runs what rclpy.spin runs: subscriptions (with and without message info),
timers, parameter services, and entities created while it spins."""
import time

import pytest
from rcl_interfaces.srv import SetParameters
from rclpy.executors import SingleThreadedExecutor
from rclpy.parameter import Parameter
from std_msgs.msg import Int32

from delta_node_common.fast_spin import FastSpinner, supported


def _turn(spinner, client_executor, condition, what, timeout=180.0):
    deadline = time.monotonic() + timeout
    while not condition():
        assert time.monotonic() < deadline, f'timed out waiting for {what}'
        spinner.spin_once(0.01)
        client_executor.spin_once(timeout_sec=0)


def test_fast_spinner_serves_subscriptions_timers_services_and_new_entities(ros_graph):
    import rclpy
    ctx = ros_graph.context
    served = rclpy.create_node('fast_spin_subject', context=ctx)
    client_node = ros_graph.node
    client_exec = SingleThreadedExecutor(context=ctx)
    client_exec.add_node(client_node)
    try:
        served.declare_parameter('gain', 1.0)
        got, got_info, ticks, late = [], [], [], []
        served.create_subscription(Int32, '/fast_spin/a', lambda m: got.append(m.data), 500)
        served.create_subscription(Int32, '/fast_spin/b', lambda m, info: got_info.append(info['source_timestamp']),
                                   500)
        served.create_timer(0.005, lambda: ticks.append(time.monotonic()))
        pub_a = client_node.create_publisher(Int32, '/fast_spin/a', 500)
        pub_b = client_node.create_publisher(Int32, '/fast_spin/b', 500)
        pub_late = client_node.create_publisher(Int32, '/fast_spin/late', 500)
        assert supported(served)
        with FastSpinner(served, housekeeping_s=0.02) as spinner:
            _turn(spinner, client_exec, lambda: pub_a.get_subscription_count() and pub_b.get_subscription_count(),
                  'discovery')
            for k in range(200):                         # a burst: drained, none lost, in order
                pub_a.publish(Int32(data=k))
            pub_b.publish(Int32(data=1))
            _turn(spinner, client_exec, lambda: len(got) == 200 and got_info and len(ticks) >= 5, 'messages, timer')
            assert got == list(range(200))
            assert got_info[0] > 0                       # the callback received the message info
            # a parameter service request from another node is answered while spinning
            cli = client_node.create_client(SetParameters, '/fast_spin_subject/set_parameters')
            _turn(spinner, client_exec, cli.service_is_ready, 'the parameter service')
            future = cli.call_async(SetParameters.Request(parameters=[Parameter('gain', value=2.5).to_parameter_msg()]))
            _turn(spinner, client_exec, future.done, 'the parameter reply')
            assert future.result().results[0].successful
            assert served.get_parameter('gain').value == 2.5
            # a subscription created while spinning is picked up
            served.create_subscription(Int32, '/fast_spin/late', lambda m: late.append(m.data), 500)
            _turn(spinner, client_exec, lambda: pub_late.get_subscription_count() > 0, 'the new subscription')
            pub_late.publish(Int32(data=7))
            _turn(spinner, client_exec, lambda: late == [7], 'a message on the new subscription')
    finally:
        client_exec.remove_node(client_node)
        served.destroy_node()


def test_fast_spinner_refuses_a_node_it_cannot_run(ros_graph):
    import rclpy
    node = rclpy.create_node('fast_spin_guarded', context=ros_graph.context)
    try:
        node.create_guard_condition(lambda: None)
        assert not supported(node)
        with pytest.raises(ValueError, match='rclpy.spin'):
            FastSpinner(node)
    finally:
        node.destroy_node()


def test_a_timer_due_with_a_message_runs_after_it(ros_graph):
    """The realtime plant's tick must see a command that arrived with it: messages first."""
    import rclpy
    from rclpy.impl.implementation_singleton import rclpy_implementation as _rclpy
    ctx = ros_graph.context
    served = rclpy.create_node('fast_spin_order', context=ctx)
    client_exec = SingleThreadedExecutor(context=ctx)
    client_exec.add_node(ros_graph.node)
    events = []
    try:
        sub = served.create_subscription(Int32, '/fast_spin/order', lambda m: events.append('message'), 10)
        timer = served.create_timer(1e-4, lambda: events.append('tick'))
        pub = ros_graph.node.create_publisher(Int32, '/fast_spin/order', 10)
        with FastSpinner(served, housekeeping_s=10.0) as spinner:
            _turn(spinner, client_exec, lambda: pub.get_subscription_count() > 0, 'discovery')
            pub.publish(Int32(data=1))
            # wait (on the middleware, not on time) until the message is there and the timer due
            wait_set = _rclpy.WaitSet(1, 0, 1, 0, 0, 0, ctx.handle)
            deadline = time.monotonic() + 60
            ready = set()
            while ready != {'subscription', 'timer'}:
                assert time.monotonic() < deadline, 'the message never arrived'
                wait_set.clear_entities()
                if 'subscription' not in ready:
                    wait_set.add_subscription(sub.handle)
                if 'timer' not in ready:
                    wait_set.add_timer(timer.handle)
                wait_set.wait(int(0.1e9))
                if sub.handle.pointer in wait_set.get_ready_entities('subscription'):
                    ready.add('subscription')
                if timer.handle.pointer in wait_set.get_ready_entities('timer'):
                    ready.add('timer')
            events.clear()
            spinner.spin_once(0)
            assert events[:2] == ['message', 'tick']
    finally:
        client_exec.remove_node(ros_graph.node)
        served.destroy_node()

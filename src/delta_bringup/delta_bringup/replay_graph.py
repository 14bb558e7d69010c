"""Replay regression over the graph: a recorded run's joint states and reference fed to a real
``delta_controller`` node (lockstep) and its published commands collected.

The in-process replay (:func:`delta_control.replay.replay`) runs the controller's core; this runs
the node itself, through the middleware and its input checks, as a plant would: state k goes out
only after the command for state k - 1 came back (lockstep on the recorded stamps), with the
reference chunk holding sample k published before it. On a private domain, localhost only.
"""
from __future__ import annotations

import sys

import numpy as np

from delta_description.chunks import REFERENCE_LAYOUT, encode
from delta_description.names import CONTROLLER_NODE, EFFORT_COMMANDS, JOINT_STATES, REFERENCE
from delta_node_common.qos import stack_qos

from .bringup import NODE_MODULES
from .graph import HANG_TIMEOUT_S, spin_until, wait_for_nodes, wait_for_topic
from .processes import ProcessGroup, reserve_domain_id

REFERENCE_CHUNK = 50      # samples per reference chunk sent ahead of the states


def replay_over_graph(joint_names, period: float, states, reference, controller_type: str,
                      gains_file: str | None, log_dir) -> dict[int, np.ndarray]:
    """``states``: (t_ns, q, qd) in the order received; ``reference``: a chunks Series.
    Returns {state stamp ns: the command the node published for it}."""
    import rclpy
    from delta_msgs.msg import TrackingReferenceChunk
    from sensor_msgs.msg import JointState
    from std_msgs.msg import Float64MultiArray

    from delta_node_common.middleware import use_middleware_defaults

    t_ns, q, qd = states
    period_ns = int(round(period * 1e9))
    ref_k = reference.t_ns // period_ns
    answers: dict[int, np.ndarray] = {}
    commands: list = []
    with reserve_domain_id() as domain:
        group = ProcessGroup(domain, log_dir)
        use_middleware_defaults()
        context = rclpy.Context()
        rclpy.init(context=context, domain_id=domain)
        node = rclpy.create_node('delta_replay', context=context)
        try:
            argv = [sys.executable, '-m', NODE_MODULES[CONTROLLER_NODE], '--ros-args', '-p', 'mode:=lockstep',
                    '-p', f'period:={period}', '-p', f'controller_type:={controller_type}']
            group.start(CONTROLLER_NODE, argv + (['-p', f'gains_file:={gains_file}'] if gains_file else []))

            def abort():
                dead = group.exited()
                return f'{CONTROLLER_NODE} exited ({dead[0].popen.returncode}):\n{dead[0].log_tail()}' if dead else None
            wait_for_nodes(node, [CONTROLLER_NODE], abort=abort)
            js_pub = node.create_publisher(JointState, JOINT_STATES, stack_qos(topic=JOINT_STATES))
            ref_pub = node.create_publisher(TrackingReferenceChunk, REFERENCE, stack_qos(topic=REFERENCE))
            node.create_subscription(Float64MultiArray, EFFORT_COMMANDS, commands.append, stack_qos(topic=EFFORT_COMMANDS))
            for topic, pubs, subs in ((JOINT_STATES, 1, 1), (REFERENCE, 1, 1), (EFFORT_COMMANDS, 1, 1)):
                wait_for_topic(node, topic, publishers=pubs, subscribers=subs)
            sent_to = 0         # reference samples [0, sent_to) are out
            for i in np.argsort(t_ns, kind='stable'):
                stamp = int(t_ns[i])
                k = stamp // period_ns
                if stamp in answers or not np.any(ref_k == k):
                    continue        # answered once, as the lockstep node does; no reference: no answer
                while sent_to < len(reference) and ref_k[sent_to] <= k:
                    end = min(len(reference), sent_to + REFERENCE_CHUNK)
                    ref_pub.publish(encode(TrackingReferenceChunk(), int(reference.t_ns[sent_to]), period_ns,
                                           {f: reference[f][sent_to:end] for f in REFERENCE_LAYOUT}, REFERENCE_LAYOUT))
                    sent_to = end
                msg = JointState(name=list(joint_names), position=[float(v) for v in q[i]],
                                 velocity=[float(v) for v in qd[i]])
                msg.header.stamp.sec, msg.header.stamp.nanosec = divmod(stamp, 1_000_000_000)
                before = len(commands)
                js_pub.publish(msg)
                spin_until(node, lambda before=before: len(commands) > before, HANG_TIMEOUT_S,
                           lambda stamp=stamp: f'no command for the state at t = {stamp * 1e-9:.3f} s', abort)
                answers[stamp] = np.asarray(commands[-1].data, dtype=float)
        finally:
            node.destroy_node()
            rclpy.shutdown(context=context)
            group.stop_all()
    return answers

"""What a ROS user's ordinary inspection of a running stack does, done the way the CLI does it.

``ros2 topic echo --once /joint_states`` starts a new participant, waits for the topic's
publishers, takes the QoS they offer (ros2cli's ``choose_qos``: reliable if every publisher is,
transient-local if every publisher is, keep-last 10), prints the first sample and exits.
``ros2 node list``/``ros2 topic list`` query the graph, ``ros2 param get`` calls a node's
``get_parameters`` service. ros2cli is not on the registry this project installs from: these
stand in for it, each in a process of its own (a participant that joins and leaves).

``python -m delta_experiments.observers echo [--topic T]`` prints one JSON line: the first
sample's stamp, the stamp of the newest sample taken within ``WINDOW_S`` after it, and the
first sample's age when it was printed, ``newest - first - (wall time between them)`` (s; in a
realtime run sim time runs at the wall's pace, so a current first sample is about 0 s old and a
transient-local replay of the past is as old as the history it replays).
``... observe --every 2 --duration 30`` runs the three kinds in turn, one process each, every
``--every`` s, and prints one JSON line per observation.
"""
from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import time

from delta_description.names import CONTROLLER_NODE, JOINT_STATES

WINDOW_S = 0.3          # how long the echo keeps taking samples after the first (its age estimate)
CLI_DEPTH = 10          # ros2 topic echo's --qos-depth default
TIMEOUT_S = 60.0        # bounds a hang only


def cli_qos(infos):
    """The QoS ``ros2 topic echo`` picks for publishers with these endpoint infos (ros2cli's
    choose_qos: the strictest policy every publisher offers)."""
    from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
    reliable = bool(infos) and all(i.qos_profile.reliability == ReliabilityPolicy.RELIABLE for i in infos)
    latched = bool(infos) and all(i.qos_profile.durability == DurabilityPolicy.TRANSIENT_LOCAL for i in infos)
    return QoSProfile(depth=CLI_DEPTH,
                      reliability=ReliabilityPolicy.RELIABLE if reliable else ReliabilityPolicy.BEST_EFFORT,
                      durability=DurabilityPolicy.TRANSIENT_LOCAL if latched else DurabilityPolicy.VOLATILE)


def _stamp_s(msg) -> float:
    return msg.header.stamp.sec + msg.header.stamp.nanosec * 1e-9


def echo_once(topic: str = JOINT_STATES) -> dict:
    """One new participant's first sample of ``topic`` (sensor_msgs/JointState), as ``ros2 topic
    echo --once`` takes it; see the module docstring for the fields."""
    import rclpy
    from sensor_msgs.msg import JointState

    from delta_node_common.middleware import use_middleware_defaults
    use_middleware_defaults()
    t_start = time.monotonic()
    rclpy.init()
    node = rclpy.create_node(f'delta_echo_{os.getpid()}')
    try:
        deadline = time.monotonic() + TIMEOUT_S
        executor = rclpy.executors.SingleThreadedExecutor()
        executor.add_node(node)
        while not node.get_publishers_info_by_topic(topic):
            if time.monotonic() > deadline:
                raise TimeoutError(f'no publisher of {topic} within {TIMEOUT_S} s')
            executor.spin_once(timeout_sec=0.05)
        qos = cli_qos(node.get_publishers_info_by_topic(topic))
        taken = []
        node.create_subscription(JointState, topic, lambda m: taken.append((time.monotonic(), _stamp_s(m))), qos)
        while not taken or time.monotonic() - taken[0][0] < WINDOW_S:
            if time.monotonic() > deadline:
                raise TimeoutError(f'no sample of {topic} within {TIMEOUT_S} s')
            executor.spin_once(timeout_sec=0.01)
        (w0, first), (w1, newest) = taken[0], taken[-1]
        return {'kind': 'echo', 'topic': topic, 'durability': qos.durability.name.lower(),
                'first_stamp_s': first, 'newest_stamp_s': newest, 'age_s': newest - first - (w1 - w0),
                'samples': len(taken), 'joined_s': w0 - t_start}
    finally:
        node.destroy_node()
        rclpy.try_shutdown()


def query_graph() -> dict:
    """``ros2 node list`` and ``ros2 topic list`` from a new participant, once it sees a node."""
    import rclpy

    from delta_node_common.middleware import use_middleware_defaults
    use_middleware_defaults()
    rclpy.init()
    node = rclpy.create_node(f'delta_graph_{os.getpid()}')
    try:
        executor = rclpy.executors.SingleThreadedExecutor()
        executor.add_node(node)
        deadline = time.monotonic() + TIMEOUT_S
        while CONTROLLER_NODE not in node.get_node_names() and time.monotonic() < deadline:
            executor.spin_once(timeout_sec=0.05)
        return {'kind': 'graph', 'nodes': len(node.get_node_names()), 'topics': len(node.get_topic_names_and_types())}
    finally:
        node.destroy_node()
        rclpy.try_shutdown()


def read_parameter(node_name: str = CONTROLLER_NODE, name: str = 'controller_type') -> dict:
    """``ros2 param get /<node_name> <name>`` from a new participant."""
    import rclpy
    from rcl_interfaces.srv import GetParameters

    from delta_node_common.middleware import use_middleware_defaults
    use_middleware_defaults()
    rclpy.init()
    node = rclpy.create_node(f'delta_param_{os.getpid()}')
    try:
        client = node.create_client(GetParameters, f'/{node_name}/get_parameters')
        if not client.wait_for_service(timeout_sec=TIMEOUT_S):
            raise TimeoutError(f'/{node_name}/get_parameters did not appear within {TIMEOUT_S} s')
        future = client.call_async(GetParameters.Request(names=[name]))
        rclpy.spin_until_future_complete(node, future, timeout_sec=TIMEOUT_S)
        if not future.done():
            raise TimeoutError(f'/{node_name}/get_parameters did not answer within {TIMEOUT_S} s')
        value = future.result().values[0]
        return {'kind': 'param', 'node': node_name, 'name': name, 'value': value.string_value or value.integer_value}
    finally:
        node.destroy_node()
        rclpy.try_shutdown()


KINDS = {'echo': echo_once, 'graph': query_graph, 'param': read_parameter}


def run_one(kind: str, env=None, timeout_s: float = TIMEOUT_S + 30) -> dict:
    """One observation in a process of its own (a participant that joins and leaves); its JSON,
    or {'kind': kind, 'error': the process's last line}."""
    out = subprocess.run([sys.executable, '-m', 'delta_experiments.observers', kind], capture_output=True, text=True,
                         env=env, timeout=timeout_s)
    lines = out.stdout.strip().splitlines()
    if out.returncode != 0 or not lines:
        tail = (out.stderr.strip().splitlines() or ['(no output)'])[-1]
        return {'kind': kind, 'error': f'exit {out.returncode}: {tail}'}
    return json.loads(lines[-1])


def observe(every_s: float, duration_s: float, stop=lambda: False, env=None, log=lambda r: None,
            run_s: float | None = None) -> list[dict]:
    """Every ``every_s`` s for ``duration_s`` s, the next kind in turn (echo first, then graph,
    param), each in a new process; the observations. With ``run_s`` (a realtime run's length in
    sim time) no observer is started once the run, as the echoes see its clock (advanced at the
    wall's pace between them), is within ``every_s`` + 1 s of its end: one started later would wait
    for a stack that is winding down."""
    kinds = list(KINDS)
    results, t0, n = [], time.monotonic(), 0
    sim_at = None           # (sim time, wall time) of the newest echo's newest sample
    while time.monotonic() - t0 < duration_s and not stop():
        if run_s is not None and sim_at is not None and sim_at[0] + time.monotonic() - sim_at[1] > run_s - every_s - 1.0:
            break
        start = time.monotonic()
        result = run_one(kinds[n % len(kinds)], env)
        result['at_s'] = start - t0
        if 'newest_stamp_s' in result:
            sim_at = (result['newest_stamp_s'], time.monotonic())
        results.append(result)
        log(result)
        n += 1
        # the next one every_s after this one started (a slow one starts the next at once)
        while time.monotonic() - start < every_s and time.monotonic() - t0 < duration_s and not stop():
            time.sleep(0.05)        # pacing the observer, not synchronising with the stack
    return results


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    sub = ap.add_subparsers(dest='kind', required=True)
    echo = sub.add_parser('echo', help='ros2 topic echo --once (one JSON line)')
    echo.add_argument('--topic', default=JOINT_STATES)
    sub.add_parser('graph', help='ros2 node list + ros2 topic list (one JSON line)')
    sub.add_parser('param', help=f'ros2 param get /{CONTROLLER_NODE} controller_type (one JSON line)')
    obs = sub.add_parser('observe', help='all three in turn, a new process each, every --every s')
    obs.add_argument('--every', type=float, default=2.0)
    obs.add_argument('--duration', type=float, default=30.0)
    args = ap.parse_args(argv)
    try:
        if args.kind == 'observe':
            observe(args.every, args.duration, log=lambda r: print(json.dumps(r), flush=True))
        elif args.kind == 'echo':
            print(json.dumps(echo_once(args.topic)))
        else:
            print(json.dumps(KINDS[args.kind]()))
    except (TimeoutError, KeyboardInterrupt) as exc:
        print(f'observers: {exc}', file=sys.stderr)
        return 1
    return 0


if __name__ == '__main__':
    sys.exit(main())

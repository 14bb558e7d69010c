"""Message fuzzing: every subscription of every node fed generated messages, the properties checked.

Each node of the stack runs in a process of its own (a *worker*, ``python -m
delta_experiments.fuzz worker ...``), built and brought up as ``ros2 run`` would, with the real
parameters. The worker calls each subscription's own callback (the one the spin loop calls) with
messages made by hypothesis, ``budget`` per input, reproducible by ``seed``; between batches it
spins the node (its timers: watchdogs, diagnostics, the realtime loop) and asks the node's
parameter service for a value through the middleware. Why hypothesis: its strategies reach the
corners a hand-written generator forgets (NaN, ±inf, subnormals, huge and empty arrays, the ends
of every integer type), and a seed reproduces a run; why in-process calls: 10,000 messages per
input in seconds, each one handled before the next (a burst over the middleware would be
dropped by the queues before the node saw it, and a crash pinned to a message index).

The messages: a valid message of the input (the ``BASES`` below), each field corrupted with
probability 1/4 by a value of its type (any float, any length of a sequence around the valid
one, any string, the ends of each integer range; nested messages alike), and the stamp (the
header's, or a Clock's) chosen from: the next valid one, the same as the last, going back, far in
the past, far in the future, or any. Raw subscriptions get serialized messages, truncated or with
a byte flipped now and then.

The properties, per input:

- no callback raises (a crash of the node; the traceback's last line and the message index are
  kept);
- every effort command published is finite and within the effort limit, every joint state and
  ground-truth chunk the plant publishes is finite (nothing non-finite reaches the joints, the
  plant's state stays finite);
- the node's warnings are throttled: no one kind of line (its text up to the first colon, digits
  masked) more often than once per wall-clock second plus one;
- the parameter service answers after every batch.
"""
from __future__ import annotations

import argparse
import contextlib
import dataclasses
import json
import os
import subprocess
import sys
import tempfile
import time
import traceback

import numpy as np

from .fuzz_parameters import fuzz_parameters, line_kind
from .fuzz_strategies import NS, _set_stamp, _time_field, message, raw_bytes, stamped

BATCH = 250                     # messages between spins of the node and parameter-service checks
THROTTLE_S = 1.0                # the stack's throttled warnings: once per second per kind
PERIOD_NS = 1_000_000
CHUNK = 20                      # samples in a base chunk


# -- the targets ------------------------------------------------------------------------------
@dataclasses.dataclass(frozen=True)
class Target:
    """A node to fuzz: its module (with the node class), and the ROS parameters it starts with."""
    name: str
    module: str
    node_class: str
    parameters: tuple[str, ...] = ()


def targets(tmp: str) -> list[Target]:
    """Every node of the stack, in each mode that subscribes differently."""
    return [
        Target('plant (lockstep)', 'delta_sim.plant_node', 'PlantNode'),
        Target('plant (realtime)', 'delta_sim.plant_node', 'PlantNode', ('mode:=realtime', 'rt_priority:=0')),
        Target('controller (lockstep)', 'delta_control.controller_node', 'ControllerNode'),
        Target('controller (realtime)', 'delta_control.controller_node', 'ControllerNode',
               ('mode:=realtime', 'rt_priority:=0')),
        Target('trajectory (external)', 'delta_control.trajectory_node', 'TrajectoryNode', ('trajectory:=external',)),
        Target('markers', 'delta_viz.markers_node', 'MarkersNode'),
        Target('view', 'delta_viz.view_node', 'ViewNode', ('port:=0',)),
        Target('recorder', 'delta_ident.recorder_node', 'RecorderNode', (f'output:={tmp}/bag',)),
    ]


# -- valid messages of each input -------------------------------------------------------------
def _robot():
    from delta_description import load_robot
    from delta_description.kinematics import ikine
    robot = load_robot()
    return robot, ikine(robot, np.asarray(robot.home_position))


def bases() -> dict:
    """topic -> (message class, valid message, ns between consecutive valid stamps)."""
    from builtin_interfaces.msg import Duration
    from geometry_msgs.msg import Transform, Vector3
    from rosgraph_msgs.msg import Clock
    from sensor_msgs.msg import JointState
    from std_msgs.msg import Bool, Float64MultiArray, String
    from trajectory_msgs.msg import (JointTrajectory, JointTrajectoryPoint, MultiDOFJointTrajectory,
                                     MultiDOFJointTrajectoryPoint)
    from visualization_msgs.msg import MarkerArray

    from delta_description import names
    from delta_description.chunks import REFERENCE_LAYOUT, TRUTH_LAYOUT, encode
    from delta_msgs.msg import ControllerState, MotionStatus, PlantGroundTruthChunk, TrackingReferenceChunk
    robot, q = _robot()
    p = np.asarray(robot.home_position, dtype=float)
    tile = lambda v, n=CHUNK: np.tile(np.asarray(v, dtype=float), (n, 1))
    zeros = np.zeros((CHUNK, 3))
    reference = encode(TrackingReferenceChunk(trajectory_name='external'), 0, PERIOD_NS, {
        'joint_position': tile(q), 'joint_velocity': zeros, 'joint_acceleration': zeros,
        'ee_position': tile(p), 'ee_velocity': zeros, 'ee_acceleration': zeros}, REFERENCE_LAYOUT)
    truth = encode(PlantGroundTruthChunk(), 0, PERIOD_NS, {
        'joint_position': tile(q), 'joint_velocity': zeros, 'ee_position': tile(p), 'ee_velocity': zeros,
        'disturbance_torque': zeros, 'applied_effort': zeros, 'loop_closure_error': np.zeros((CHUNK, 1))},
        TRUTH_LAYOUT)
    state = JointState(name=list(robot.joint_names), position=q.tolist(), velocity=[0.0] * 3, effort=[0.0] * 3)
    joint = JointTrajectory(joint_names=list(robot.joint_names), points=[
        JointTrajectoryPoint(positions=(q + 0.05).tolist(), time_from_start=Duration(sec=1)),
        JointTrajectoryPoint(positions=q.tolist(), time_from_start=Duration(sec=2))])
    cartesian = MultiDOFJointTrajectory(joint_names=[names.PLATFORM_JOINT], points=[
        MultiDOFJointTrajectoryPoint(transforms=[Transform(translation=Vector3(x=p[0] + 0.02, y=p[1], z=p[2]))],
                                     time_from_start=Duration(sec=1))])
    controller_state = ControllerState(controller_type='fosmc')
    return {
        names.JOINT_STATES: (JointState, state, PERIOD_NS),
        names.EFFORT_COMMANDS: (Float64MultiArray, Float64MultiArray(data=[0.0, 0.0, 0.0]), PERIOD_NS),
        names.REFERENCE: (TrackingReferenceChunk, reference, CHUNK * PERIOD_NS),
        names.GROUND_TRUTH: (PlantGroundTruthChunk, truth, CHUNK * PERIOD_NS),
        names.CONTROLLER_STATE: (ControllerState, controller_state, PERIOD_NS),
        names.CLOCK: (Clock, Clock(), 10 * PERIOD_NS),
        names.STOP_BUTTON: (Bool, Bool(data=False), PERIOD_NS),
        names.JOINT_TRAJECTORY: (JointTrajectory, joint, 3 * NS),
        names.CARTESIAN_TRAJECTORY: (MultiDOFJointTrajectory, cartesian, 3 * NS),
        names.MOTION_STATUS: (MotionStatus, MotionStatus(source=names.JOINT_TRAJECTORY), NS),
        names.ROBOT_DESCRIPTION: (String, String(data='<robot name="delta"/>'), NS),
        names.MARKERS: (MarkerArray, MarkerArray(), PERIOD_NS),
    }


# -- the worker ---------------------------------------------------------------------------------
class RecordingLogger:
    """A node's logger that keeps every line (severity, text, wall time) instead of printing it."""

    def __init__(self, real):
        self._real = real
        self.lines: list[tuple[str, str, float]] = []

    def __getattr__(self, name):
        return getattr(self._real, name)

    def _keep(self, severity: str, text, **_kw) -> bool:
        self.lines.append((severity, str(text), time.monotonic()))
        return True

    def debug(self, text, **kw):
        return True

    def info(self, text, **kw):
        return self._keep('info', text)

    def warn(self, text, **kw):
        return self._keep('warn', text)

    warning = warn

    def error(self, text, **kw):
        return self._keep('error', text)

    def fatal(self, text, **kw):
        return self._keep('fatal', text)


class Checks:
    """The properties of what the node publishes (wrapped publishers)."""

    def __init__(self, effort_limit: float):
        self.effort_limit = effort_limit
        self.violations: list[str] = []
        self.published = 0

    def wrap(self, publisher) -> None:
        from delta_description import names
        topic, publish = publisher.topic_name, publisher.publish
        check = {names.EFFORT_COMMANDS: self._command, names.JOINT_STATES: self._state,
                 names.GROUND_TRUTH: self._truth, names.REFERENCE: self._reference}.get(topic)

        def checked(msg, *args, **kw):
            self.published += 1
            if check is not None:
                problem = check(msg)
                if problem and len(self.violations) < 20:
                    self.violations.append(f'{topic}: {problem}')
            return publish(msg, *args, **kw)
        publisher.publish = checked

    def _command(self, msg) -> str | None:
        tau = np.asarray(msg.data, dtype=float)
        if not np.all(np.isfinite(tau)):
            return f'a non-finite effort command {tau.tolist()}'
        if np.any(np.abs(tau) > self.effort_limit * (1 + 1e-9)):
            return f'an effort command beyond the limit {self.effort_limit} N m: {tau.tolist()}'
        return None

    def _state(self, msg) -> str | None:
        values = np.concatenate([np.asarray(msg.position, float), np.asarray(msg.velocity, float)])
        return None if np.all(np.isfinite(values)) else 'a non-finite joint state'

    def _truth(self, msg) -> str | None:
        effort = np.asarray(msg.applied_effort, dtype=float)
        if not all(np.all(np.isfinite(np.asarray(getattr(msg, f), float)))
                   for f in ('joint_position', 'joint_velocity', 'ee_position', 'applied_effort')):
            return 'a non-finite ground-truth chunk'
        if np.any(np.abs(effort) > self.effort_limit * (1 + 1e-9)):
            return f'an applied effort beyond the limit: {float(np.max(np.abs(effort)))} N m'
        return None

    def _reference(self, msg) -> str | None:
        return None if np.all(np.isfinite(np.asarray(msg.joint_position, float))) else 'a non-finite reference'


def _patch_loggers() -> dict:
    """Every node created from now on logs into a RecordingLogger (by node name)."""
    from rclpy.node import Node
    loggers: dict[str, RecordingLogger] = {}
    original = Node.get_logger

    def get_logger(self):
        name = self.get_name()
        if name not in loggers:
            loggers[name] = RecordingLogger(original(self))
        return loggers[name]
    Node.get_logger = get_logger
    return loggers


def _callback_arity(callback) -> int:
    import inspect
    try:
        return len([p for p in inspect.signature(callback).parameters.values()
                    if p.default is inspect.Parameter.empty and p.kind in (p.POSITIONAL_ONLY, p.POSITIONAL_OR_KEYWORD)])
    except (TypeError, ValueError):
        return 1


def run_worker(target: Target, budget: int, seed: int) -> dict:
    """Fuzz every subscription of ``target`` in this process; the figures and findings as a dict."""
    import importlib

    import rclpy
    from hypothesis import HealthCheck, Phase, given, settings
    from hypothesis import seed as fixed_seed
    from rcl_interfaces.srv import GetParameters
    from rclpy.executors import SingleThreadedExecutor

    from delta_node_common.managed import ManagedNode
    from delta_node_common.middleware import use_middleware_defaults
    use_middleware_defaults()
    args = ['--ros-args'] + [a for p in target.parameters for a in ('-p', p)]
    rclpy.init(args=args)
    loggers = _patch_loggers()
    robot, _ = _robot()
    result = {'target': target.name, 'seed': seed, 'budget': budget, 'inputs': {}, 'started': True}
    node = None
    try:
        module = importlib.import_module(target.module)
        node = getattr(module, target.node_class)()
        if isinstance(node, ManagedNode):
            node.bring_up()
    except BaseException as exc:  # noqa: BLE001 - a node that cannot start is the finding
        result.update(started=False, error=f'{type(exc).__name__}: {exc}')
        rclpy.shutdown()
        return result
    checks = Checks(robot.effort_limit)
    for pub in list(node.publishers):
        checks.wrap(pub)
    asker = rclpy.create_node('delta_fuzz_asker')
    client = asker.create_client(GetParameters, f'/{node.get_name()}/get_parameters')
    executor = SingleThreadedExecutor()
    executor.add_node(node)
    executor.add_node(asker)
    known = bases()
    logger = loggers.get(node.get_name())

    def spin_and_ask() -> bool:
        for _ in range(5):
            executor.spin_once(timeout_sec=0)
        deadline = time.monotonic() + 30.0
        while not client.service_is_ready() and time.monotonic() < deadline:
            executor.spin_once(timeout_sec=0.05)
        future = client.call_async(GetParameters.Request(names=['use_sim_time']))
        while not future.done() and time.monotonic() < deadline:
            executor.spin_once(timeout_sec=0.05)
        return future.done() and future.result() is not None

    def fuzz_input(sub) -> dict:
        topic = sub.topic_name
        cls, base, step_ns = known.get(topic, (sub.msg_type, sub.msg_type(), PERIOD_NS))
        raw = bool(getattr(sub, 'raw', False))
        two_args = _callback_arity(sub.callback) >= 2
        row = {'type': f'{cls.__module__.split(".")[0]}/{cls.__name__}', 'raw': raw, 'messages': 0,
               'crashes': [], 'service_checks': 0, 'service_failures': 0, 'has_base': topic in known}
        first_line = len(logger.lines) if logger else 0
        t_start = time.monotonic()
        state = {'k': 0, 'last_ns': 0}
        strategy = raw_bytes(cls, base) if raw else (stamped(cls, base) if _time_field(base) is not None
                                                     else message(cls, base))

        def feed(example):
            k = state['k']
            state['k'] += 1
            if isinstance(example, tuple):
                msg, mode, any_ns = example
                ns = {'next': (k + 1) * step_ns, 'same': state['last_ns'], 'back': max(state['last_ns'] - 5 * step_ns, 0),
                      'far_past': 0, 'far_future': (2 ** 31 - 1) * NS, 'any': any_ns}[mode]
                _set_stamp(_time_field(msg), ns)
                if mode == 'next':
                    state['last_ns'] = ns
            else:
                msg = example
            row['messages'] += 1
            try:
                if two_args:
                    sub.callback(msg, {'source_timestamp': time.time_ns(), 'received_timestamp': time.time_ns()})
                else:
                    sub.callback(msg)
            except BaseException as exc:  # noqa: BLE001 - SystemExit too: the node would end
                if len(row['crashes']) < 5:
                    row['crashes'].append({'index': k, 'error': f'{type(exc).__name__}: {exc}'[:300],
                                           'where': traceback.format_exc().strip().splitlines()[-3][:200]})
            if state['k'] % BATCH == 0:
                row['service_checks'] += 1
                row['service_failures'] += not spin_and_ask()

        run = fixed_seed(seed)(settings(max_examples=budget, database=None, deadline=None, phases=[Phase.generate],
                                        suppress_health_check=list(HealthCheck), derandomize=False)(given(strategy)(feed)))
        run()
        row['service_checks'] += 1
        row['service_failures'] += not spin_and_ask()
        wall = time.monotonic() - t_start
        lines = logger.lines[first_line:] if logger else []
        kinds: dict[str, int] = {}
        for severity, text, _t in lines:
            if severity in ('warn', 'error', 'fatal'):
                kinds[line_kind(text)] = kinds.get(line_kind(text), 0) + 1
        allowed = int(wall / THROTTLE_S) + 2
        row.update(wall_s=wall, log_kinds=kinds, flooding={k: n for k, n in kinds.items() if n > allowed},
                   allowed_per_kind=allowed)
        return row

    for sub in list(node.subscriptions):
        if not sub.topic_name.startswith('/parameter_events') and not sub.topic_name.endswith('/transition_event'):
            result['inputs'][sub.topic_name] = fuzz_input(sub)
    result['parameters'] = fuzz_parameters(node.get_name(), executor, asker, max(budget // 10, 20), seed)
    result['violations'] = checks.violations
    result['published'] = checks.published
    import resource
    result['peak_rss_mb'] = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
    with contextlib.suppress(Exception):
        if isinstance(node, ManagedNode):
            node.shut_down()
        node.destroy_node()
    asker.destroy_node()
    rclpy.shutdown()
    return result


# -- the driver ---------------------------------------------------------------------------------
MEMORY_LIMIT = 3 << 30          # bytes of heap a worker may take (RLIMIT_DATA): a leak is a finding, not an OOM


def _limit_memory() -> None:
    import resource
    resource.setrlimit(resource.RLIMIT_DATA, (MEMORY_LIMIT, MEMORY_LIMIT))


def fuzz(budget: int, seed: int, only: list[str] | None = None, log=print) -> list[dict]:
    """Run a worker per target (each in its own process, on its own ROS domain); their results."""
    from delta_bringup.processes import reserve_domain_id
    results = []
    with tempfile.TemporaryDirectory() as tmp:
        for target in targets(tmp):
            if only and not any(o in target.name for o in only):
                continue
            out = os.path.join(tmp, 'result.json')
            with reserve_domain_id() as domain:
                env = dict(os.environ, ROS_DOMAIN_ID=str(domain))
                t0 = time.monotonic()
                try:
                    proc = subprocess.run([sys.executable, '-m', 'delta_experiments.fuzz', 'worker', target.name,
                                           str(budget), str(seed), out, tmp], env=env, capture_output=True,
                                          text=True, timeout=600 + budget, preexec_fn=_limit_memory)
                except subprocess.TimeoutExpired:   # a node that hangs on its input: the finding
                    proc = subprocess.CompletedProcess([], None, '', f'no end within {600 + budget} s (hung)')
            if proc.returncode != 0 or not os.path.exists(out):
                results.append({'target': target.name, 'started': False, 'inputs': {}, 'violations': [],
                                'error': f'worker exited {proc.returncode}: {proc.stderr.strip()[-500:]}'})
            else:
                with open(out) as fh:
                    results.append(json.load(fh))
                os.remove(out)
            log(f'[fuzz] {target.name}: {sum(r["messages"] for r in results[-1]["inputs"].values())} messages '
                f'on {len(results[-1]["inputs"])} inputs, {time.monotonic() - t0:.0f} s', file=sys.stderr, flush=True)
    return results


def failures(results: list[dict]) -> list[str]:
    """Every broken property, one line each (empty: all held)."""
    out = []
    for r in results:
        if not r.get('started'):
            out.append(f'{r["target"]}: did not start: {r.get("error")}')
        out += [f'{r["target"]}: {v}' for v in r.get('violations', [])]
        out += [f'{r["target"]} parameters: {v}' for v in r.get('parameters', {}).get('violations', [])]
        for topic, row in r['inputs'].items():
            out += [f'{r["target"]} {topic} message {c["index"]}: {c["error"]} ({c["where"]})' for c in row['crashes']]
            if row['service_failures']:
                out.append(f'{r["target"]} {topic}: the parameter service did not answer '
                           f'{row["service_failures"]} of {row["service_checks"]} times')
            out += [f'{r["target"]} {topic}: "{kind}" logged {n} times in {row["wall_s"]:.0f} s (throttled: at most '
                    f'{row["allowed_per_kind"]})' for kind, n in row['flooding'].items()]
    return out


def report(results: list[dict], command: str, stamp: str) -> str:
    lines = ['# Message fuzzing: every input of every node', '',
             f'Generated by `{command}` ({stamp}). Each node in its own process, each subscription\'s callback fed '
             'the generated messages one by one (delta_experiments.fuzz: a valid message with each field corrupted '
             'with probability 1/4 by any value of its type, the stamp chosen among next, same, back, far past, far '
             'future and any; raw inputs serialized, truncated or bit-flipped). Refusals: the node\'s warning and '
             'error lines by kind (the text up to its first colon, digits masked) and how often each was printed.',
             '', '| node | input | type | messages | crashes | parameter service | log lines by kind |',
             '|---|---|---|---|---|---|---|']
    total = crashes = 0
    for r in results:
        if not r.get('started'):
            lines.append(f'| {r["target"]} | – | – | 0 | did not start: {r.get("error", "")[:80]} | – | – |')
            continue
        for topic, row in r['inputs'].items():
            total += row['messages']
            crashes += len(row['crashes'])
            kinds = '; '.join(f'{k} ({n})' for k, n in sorted(row['log_kinds'].items(), key=lambda x: -x[1])[:4])
            more = len(row['log_kinds']) - 4
            kinds += f'; {more} more kinds' if more > 0 else ''
            lines.append(f'| {r["target"]} | `{topic}` | {row["type"]}{" (raw)" if row["raw"] else ""} | '
                         f'{row["messages"]:,} | {len(row["crashes"])} | '
                         f'{row["service_checks"] - row["service_failures"]} of {row["service_checks"]} answered | '
                         f'{kinds or "none"} |')
    lines += ['', '## Parameters, through the real services', '',
              'Sets from two clients at once, single and atomic (2-3 parameters) sets, values at and beyond each '
              'range and of other types; every refusal must carry a reason, an accepted value must be what the '
              'node then reports and within its range, and a refused set (atomic: any of it) must change nothing.',
              '', '| node | sets | atomic | accepted | refused | refusals by reason | broken |', '|---|---|---|---|---|---|---|']
    for r in results:
        q = r.get('parameters')
        if q:
            reasons = '; '.join(f'{k} ({n})' for k, n in sorted(q['reasons'].items(), key=lambda x: -x[1])[:3])
            lines.append(f'| {r["target"]} | {q["sets"]} | {q["atomic_sets"]} | {q["accepted"]} | {q["refused"]} | '
                         f'{reasons or "none"} | {len(q["violations"])} |')
    lines += ['', 'Peak memory of each node\'s process (a worker may take at most '
              f'{MEMORY_LIMIT >> 30} GB of heap): ' + ', '.join(f'{r["target"]} {r["peak_rss_mb"]:.0f} MB'
                                                                for r in results if 'peak_rss_mb' in r) + '.']
    broken = failures(results)
    lines += ['', f'{total:,} messages on {sum(len(r["inputs"]) for r in results)} inputs of {len(results)} nodes; '
              f'{crashes} crashes; {len(broken)} properties broken.', '']
    lines += (['## Broken', ''] + [f'- {b}' for b in broken] + ['']) if broken else []
    return '\n'.join(lines)


def main(argv=None) -> int:
    argv = sys.argv[1:] if argv is None else argv
    if argv and argv[0] == 'worker':
        name, budget, seed, out, tmp = argv[1], int(argv[2]), int(argv[3]), argv[4], argv[5]
        target = next(t for t in targets(tmp) if t.name == name)
        result = run_worker(target, budget, seed)
        with open(out, 'w') as fh:
            json.dump(result, fh)
        return 0
    ap = argparse.ArgumentParser(prog='delta_experiments.fuzz', description=__doc__.splitlines()[0])
    ap.add_argument('--budget', type=int, default=200)
    ap.add_argument('--seed', type=int, default=0)
    ap.add_argument('--only', nargs='*')
    args = ap.parse_args(argv)
    results = fuzz(args.budget, args.seed, args.only)
    print(report(results, f'python -m delta_experiments.fuzz --budget {args.budget} --seed {args.seed}', 'now'))
    return 1 if failures(results) else 0


if __name__ == '__main__':
    sys.exit(main())

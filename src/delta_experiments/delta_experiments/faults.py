"""Fault injection against the real processes, from a separate process, through real topics and signals.

Each ``fault_*`` function starts what it needs on a private domain, injects one
class of fault, checks what must hold, stops everything, and returns a
:class:`FaultResult` row. ``test/test_faults.py`` asserts every row;
``scripts/faults.py`` (``make faults``) prints them as the fault report.
"""
from __future__ import annotations

import dataclasses
import json
import math
import os
import pathlib
import signal
import subprocess
import sys
import tempfile
import time
from contextlib import contextmanager

import numpy as np

from delta_description import exit_codes

BRINGUP = [sys.executable, '-m', 'delta_bringup.bringup']
# the suite drives the checkout's own scripts and test nodes (it is a developer tool of the repo)
REPO = pathlib.Path(__file__).resolve().parents[3]


@dataclasses.dataclass
class FaultResult:
    fault: str
    expected: str
    observed: str
    lost: str           # messages lost or corrupted
    recovery_s: float   # time until normal service again (nan: not applicable)
    ok: bool


@contextmanager
def observer(name: str, domain: int):
    """(node, spin_until) of an rclpy participant on ``domain``; shut down at exit."""
    import rclpy
    from rclpy.executors import SingleThreadedExecutor

    from delta_node_common.middleware import use_middleware_defaults
    context = rclpy.Context()
    use_middleware_defaults()
    rclpy.init(context=context, domain_id=domain)
    node = rclpy.create_node(f'delta_fault_{name}', context=context)

    def spin_until(cond, timeout=120.0):
        # a fresh executor per wait: it sees the subscriptions created since the last one
        executor = SingleThreadedExecutor(context=context)
        executor.add_node(node)
        deadline = time.monotonic() + timeout
        try:
            while not cond():
                if time.monotonic() > deadline:
                    return False
                executor.spin_once(timeout_sec=0.02)
            return True
        finally:
            executor.remove_node(node)
    try:
        yield node, spin_until
    finally:
        node.destroy_node()
        rclpy.shutdown(context=context)


@contextmanager
def graph(name: str):
    """(group, node, spin_until) on a private domain; everything stopped at exit."""
    from delta_bringup.processes import ProcessGroup, reserve_domain_id
    with reserve_domain_id() as domain:
        group = ProcessGroup(domain, tempfile.mkdtemp(prefix=f'delta_fault_{name}_'))
        try:
            with observer(name, domain) as (node, spin_until):
                yield group, node, spin_until
        finally:
            group.stop_all()


def _plant(group, mode='realtime', *extra):
    return group.start_module('plant', 'delta_sim.plant_node', ['--ros-args', '-p', f'mode:={mode}', *extra])


def fault_malformed_commands() -> FaultResult:
    """NaN, +-inf, wrong length, empty and huge commands to the plant; then a burst of 10,000."""
    from std_msgs.msg import Float64MultiArray

    from delta_description import load_robot
    from delta_description.chunks import TRUTH_LAYOUT, decode
    from delta_description.names import EFFORT_COMMANDS, GROUND_TRUTH
    from delta_node_common.qos import stack_qos
    from delta_msgs.msg import PlantGroundTruthChunk

    from delta_bringup.graph import wait_for_nodes, wait_for_topic
    limit = load_robot().effort_limit
    with graph('cmd') as (group, node, spin_until):
        chunks = []
        node.create_subscription(PlantGroundTruthChunk, GROUND_TRUTH, lambda m: chunks.append(decode(m, TRUTH_LAYOUT)),
                                 stack_qos(topic=GROUND_TRUTH))
        steps = lambda: sum(len(c) for c in chunks)
        plant = _plant(group)
        wait_for_nodes(node, ['delta_plant'])
        pub = node.create_publisher(Float64MultiArray, EFFORT_COMMANDS, stack_qos(EFFORT_COMMANDS, publisher=True))
        wait_for_topic(node, EFFORT_COMMANDS, publishers=1, subscribers=1)
        bad = [[math.nan, 0.0, 0.0], [math.inf, 0.0, 0.0], [-math.inf, 0.0, 0.0], [1.0, 2.0], [], [0.0] * 4]
        for data in bad:
            pub.publish(Float64MultiArray(data=data))
        pub.publish(Float64MultiArray(data=[1e12, -1e12, 0.0]))       # huge but finite: saturated
        t0 = time.monotonic()
        for _ in range(10_000):                                        # burst
            pub.publish(Float64MultiArray(data=[-0.25, -0.25, -0.25]))
        burst = time.monotonic() - t0
        spin_until(lambda: steps() >= 300, timeout=120)
        applied = np.concatenate([c['applied_effort'] for c in chunks]) if chunks else np.zeros((0, 3))
        finite = bool(np.all(np.isfinite(applied)))
        within = bool(np.all(np.abs(applied) <= limit + 1e-12))
        alive = plant.alive()
        log = plant.log_tail(400)
    ok = alive and finite and within and steps() >= 300 and 'dropped command #1' in log
    return FaultResult('malformed commands to the plant (NaN, +-inf, wrong length, empty, huge) + 10,000 in '
                       f'{burst:.2f} s', 'dropped and counted; huge ones saturated; plant keeps running',
                       f'alive={alive}, applied finite={finite}, max abs(applied) <= {limit} N m: {within}, '
                       f'{steps()} steps after', 'none (all bad ones dropped by design)', math.nan, ok)


def fault_malformed_states() -> FaultResult:
    """NaN/inf/wrong-length/empty states and out-of-order/duplicated stamps to the controller."""
    from sensor_msgs.msg import JointState
    from std_msgs.msg import Float64MultiArray

    from delta_description import load_robot
    from delta_description.names import EFFORT_COMMANDS, JOINT_STATES, REFERENCE
    from delta_node_common.qos import stack_qos
    from delta_description.trajectories import sample_grid
    from delta_description.chunks import REFERENCE_LAYOUT, encode
    from delta_msgs.msg import TrackingReferenceChunk

    from delta_bringup.graph import wait_for_nodes, wait_for_topic
    robot = load_robot()
    ref = sample_grid(robot, 'spiral1', 0.1)
    with graph('state') as (group, node, spin_until):
        cmds = []
        node.create_subscription(Float64MultiArray, EFFORT_COMMANDS, cmds.append, stack_qos())
        ctrl = group.start_module('controller', 'delta_control.controller_node')
        wait_for_nodes(node, ['delta_controller'])
        pub_js = node.create_publisher(JointState, JOINT_STATES, stack_qos())
        pub_ref = node.create_publisher(TrackingReferenceChunk, REFERENCE, stack_qos(REFERENCE))
        wait_for_topic(node, JOINT_STATES, publishers=1, subscribers=1)
        wait_for_topic(node, REFERENCE, publishers=1, subscribers=1)
        wait_for_topic(node, EFFORT_COMMANDS, publishers=1, subscribers=1)
        pub_ref.publish(encode(TrackingReferenceChunk(), 0, 1_000_000, ref.chunk_fields(), REFERENCE_LAYOUT))

        def state(k, pos, vel=(0.0, 0.0, 0.0)):
            js = JointState(name=list(robot.joint_names), position=list(pos), velocity=list(vel))
            js.header.stamp.sec, js.header.stamp.nanosec = divmod(k * 1_000_000, 1_000_000_000)
            pub_js.publish(js)
        valid = 0
        for k in range(60):
            if k % 10 == 5:
                state(k, [math.nan, 0.2, 0.2])
                state(k, [math.inf, 0.2, 0.2])
                state(k, [0.1, 0.2])
                state(k, [])
            state(k, ref.q[k])
            valid += 1
            if k % 10 == 7:
                state(k, ref.q[k])              # duplicate stamp
                state(k - 3, ref.q[k - 3])      # out of order
            spin_until(lambda valid=valid: len(cmds) >= valid, timeout=120)
        spin_until(lambda: False, timeout=0.3)   # let any wrong extra answer arrive
        data = np.array([c.data for c in cmds]) if cmds else np.zeros((0, 3))
        finite = bool(np.all(np.isfinite(data)))
        alive = ctrl.alive()
    ok = alive and finite and len(cmds) == valid
    return FaultResult('malformed states to the controller (NaN, inf, wrong length, empty, duplicate and '
                       'out-of-order stamps)', 'dropped and counted; exactly one finite command per new valid state',
                       f'alive={alive}, {len(cmds)} commands for {valid} valid states, all finite={finite}',
                       'none' if ok else f'{valid - len(cmds)} answers missing', math.nan, ok)


def fault_plant_commands_stop() -> FaultResult:
    """Realtime plant: a commander answers every state, then falls silent; the watchdog must zero
    the torque within watchdog_periods (3) plant periods of the first missed answer."""
    from sensor_msgs.msg import JointState
    from std_msgs.msg import Float64MultiArray

    from delta_description.names import EFFORT_COMMANDS, JOINT_STATES
    from delta_node_common.qos import stack_qos

    from delta_bringup.graph import wait_for_nodes, wait_for_topic
    torque = [-0.3, -0.3, -0.3]
    with graph('wdog') as (group, node, spin_until):
        states = []                 # (stamp ns, effort, wall arrival)
        pub = node.create_publisher(Float64MultiArray, EFFORT_COMMANDS, stack_qos(EFFORT_COMMANDS, publisher=True))
        last = [-0.31, -0.31, -0.31]           # the last command differs: its periods can be counted
        answering = {'on': True, 'last_sent': None}

        def on_state(msg):
            stamp = msg.header.stamp.sec * 1_000_000_000 + msg.header.stamp.nanosec
            states.append((stamp, list(msg.effort), time.monotonic()))
            if answering['on']:
                pub.publish(Float64MultiArray(data=torque))
        node.create_subscription(JointState, JOINT_STATES, on_state, stack_qos())
        plant = _plant(group)
        wait_for_nodes(node, ['delta_plant'])
        wait_for_topic(node, EFFORT_COMMANDS, publishers=1, subscribers=1)
        spin_until(lambda: sum(1 for _, e, _ in states if e == torque) >= 300, timeout=120)
        answering['on'] = False
        pub.publish(Float64MultiArray(data=last))
        answering['last_sent'] = time.monotonic()
        spin_until(lambda: any(e == last for _, e, _ in states) and states[-1][1] == [0.0, 0.0, 0.0], timeout=120)
        # the plant's own line: its log relay writes it a moment after the loop queued it
        spin_until(lambda: 'zero torque' in plant.log_tail(50), timeout=30)
        alive = plant.alive()
        log = plant.log_tail(50)
    # in plant periods, whatever the scheduling: how many steps applied the last command before
    # the watchdog's zero took over (states carry the torque applied in the step that led to them)
    applied_last = [i for i, (_, e, _) in enumerate(states) if e == last]
    zero = next(((i, w) for i, (_, e, w) in enumerate(states)
                 if applied_last and i > applied_last[-1] and e == [0.0, 0.0, 0.0]), None)
    if zero is None:
        return FaultResult('commands to the realtime plant stop', 'zero torque within 3 periods, a warning',
                           'no zero-torque state after the last command', 'n/a', math.nan, False)
    periods = len(applied_last)
    contiguous = applied_last == list(range(applied_last[0], applied_last[0] + periods)) and zero[0] == applied_last[-1] + 1
    wall = zero[1] - answering['last_sent']
    ok = alive and periods <= 3 and contiguous and 'zero torque' in log
    return FaultResult('commands to the realtime plant stop (1 kHz)',
                       'the last command applies for at most watchdog_periods (3) plant periods, then zero torque; '
                       'a warning',
                       f'last command applied for {periods} period(s), then zero torque; the zero seen '
                       f'{wall * 1e3:.1f} ms of wall time after the last command was sent; warning logged: '
                       f'{"zero torque" in log}', 'n/a', wall, ok)


def fault_controller_inputs_stop() -> FaultResult:
    """Realtime controller: the reference stream stops (no command once it is stale_periods old: the
    plant's watchdog brakes), then the states stop (a warning after state_timeout_periods, no command)."""
    from sensor_msgs.msg import JointState
    from std_msgs.msg import Float64MultiArray

    from delta_description import load_robot
    from delta_description.names import CONTROLLER_STATE, EFFORT_COMMANDS, JOINT_STATES, REFERENCE
    from delta_node_common.qos import stack_qos
    from delta_description.trajectories import sample_grid
    from delta_description.chunks import REFERENCE_LAYOUT, encode
    from delta_msgs.msg import ControllerState, TrackingReferenceChunk

    from delta_bringup.graph import wait_for_nodes, wait_for_topic
    robot = load_robot()
    ref = sample_grid(robot, 'spiral1', 0.5)
    stale_periods = 3
    with graph('stale') as (group, node, spin_until):
        cmds, answered = [], {}             # commands (data, wall time); ControllerState effort by stamp
        node.create_subscription(Float64MultiArray, EFFORT_COMMANDS,
                                 lambda m: cmds.append((list(m.data), time.monotonic())), stack_qos())
        node.create_subscription(ControllerState, CONTROLLER_STATE, lambda m: answered.__setitem__(
            m.header.stamp.sec * 1_000_000_000 + m.header.stamp.nanosec, list(m.effort)), stack_qos())
        ctrl = group.start_module('controller', 'delta_control.controller_node',
                                  ['--ros-args', '-p', 'mode:=realtime'])
        wait_for_nodes(node, ['delta_controller'])
        pub_js = node.create_publisher(JointState, JOINT_STATES, stack_qos())
        pub_ref = node.create_publisher(TrackingReferenceChunk, REFERENCE, stack_qos(REFERENCE))
        for topic in (JOINT_STATES, REFERENCE, EFFORT_COMMANDS, CONTROLLER_STATE):
            wait_for_topic(node, topic, publishers=1, subscribers=1)
        refs_until = 200                          # references exist for stamps 0..199 only

        def state(k):
            js = JointState(name=list(robot.joint_names), position=list(ref.q[min(k, len(ref) - 1)]),
                            velocity=[0.0, 0.0, 0.0])
            js.header.stamp.sec, js.header.stamp.nanosec = divmod(k * 1_000_000, 1_000_000_000)
            return js

        def answer(k):
            # the state, sent again while unanswered: the first ones can reach the controller before
            # the reference does (then they get no answer)
            deadline = time.monotonic() + 120
            while k * 1_000_000 not in answered and time.monotonic() < deadline:
                pub_js.publish(state(k))
                spin_until(lambda k=k: k * 1_000_000 in answered, timeout=0.2)

        pub_ref.publish(encode(TrackingReferenceChunk(), 0, 1_000_000, ref.chunk_fields(0, refs_until),
                               REFERENCE_LAYOUT))
        for k in range(refs_until):
            answer(k)
        for k in range(refs_until, refs_until + stale_periods):    # still current: answered
            answer(k)
        # every answer has its command (the two topics may arrive in either order)
        spin_until(lambda: len(cmds) >= len(answered), timeout=60)
        # a state the newest reference is 11 periods older than: refused, the controller says so
        stale_k = refs_until + 10
        pub_js.publish(state(stale_k))
        said = spin_until(lambda: 'no current reference' in ctrl.log_tail(20), timeout=60)
        # then a reference again and states it answers: the controller is still serving. Newer
        # states until one is answered: the first can arrive before the chunk (then it is stale,
        # and a state with the same stamp is refused as not newer)
        resume = refs_until + 20
        pub_ref.publish(encode(TrackingReferenceChunk(), resume * 1_000_000, 1_000_000,
                               ref.chunk_fields(resume, resume + 20), REFERENCE_LAYOUT))
        for k in range(resume, resume + 20):
            pub_js.publish(state(k))
            last_state_sent = time.time()   # the clock of the log lines' stamps
            if spin_until(lambda k=k: k * 1_000_000 in answered, timeout=0.2):
                break
        resumed = any(k * 1_000_000 in answered for k in range(resume, resume + 20))
        spin_until(lambda: len(cmds) >= len(answered), timeout=60)
        stale_commands = len(cmds) - len(answered)        # commands that answered no state
        refused = stale_k * 1_000_000 not in answered
        n = len(cmds)

        def outage_said():
            # a warning stamped after the last state was sent ('[WARN] [<unix s>] [node]: text'):
            # the waits above can have been outages of their own
            return any(float(line.split('] [', 2)[1]) > last_state_sent
                       for line in ctrl.log_tail(10_000).splitlines()
                       if 'joint states stopped' in line and line.count('] [') >= 2)
        states_stopped = time.monotonic()
        warned = spin_until(outage_said, timeout=60)
        wall = time.monotonic() - states_stopped
        spin_until(lambda: False, timeout=0.3)
        extra = len(cmds) - n
        alive = ctrl.alive()
    finite = all(all(math.isfinite(v) for v in c) for c, _ in cmds)
    ok = alive and finite and said and refused and resumed and stale_commands == 0 and warned and extra == 0
    return FaultResult('the realtime controller\'s reference stops, then its states stop',
                       f'no command once the newest reference is more than stale_periods ({stale_periods}) old '
                       '(the plant brakes); then a warning after state_timeout_periods (100 ms) and no command',
                       f'a state 11 periods past the last reference: refused={refused}, said so={said}, '
                       f'{stale_commands} command(s) beside the answers, served again={resumed}; after the states stopped: '
                       f'warned={warned} after {wall * 1e3:.0f} ms, {extra} command(s); all finite={finite}',
                       'n/a', wall, ok)


def fault_parameter_abuse() -> FaultResult:
    """Unknown type, wrong types, negative gains, alpha outside (0, 1); 100 switches in a second mid-run."""
    from rcl_interfaces.msg import Parameter, ParameterType, ParameterValue
    from rcl_interfaces.srv import GetParameters, SetParameters

    from delta_description.names import CONTROLLER_STATE
    from delta_node_common.qos import stack_qos
    from delta_msgs.msg import ControllerState

    from delta_bringup.bringup import node_commands, parse_args
    from delta_bringup.graph import wait_for_nodes
    from delta_control.law_api import law_names

    def pv(v):
        if isinstance(v, str):
            return ParameterValue(type=ParameterType.PARAMETER_STRING, string_value=v)
        return ParameterValue(type=ParameterType.PARAMETER_DOUBLE, double_value=v)
    with graph('param') as (group, node, spin_until):
        states = []
        node.create_subscription(ControllerState, CONTROLLER_STATE, states.append, stack_qos())
        args = parse_args(['--duration', '30'])    # long enough to outlast the abuse at any speed
        for name, argv in node_commands(args, 1e-3, managed=False).items():
            group.start(name, argv)
        wait_for_nodes(node, ['delta_plant', 'delta_controller', 'delta_trajectory'])
        set_cli = node.create_client(SetParameters, '/delta_controller/set_parameters')
        get_cli = node.create_client(GetParameters, '/delta_controller/get_parameters')
        set_cli.wait_for_service(timeout_sec=10)
        get_cli.wait_for_service(timeout_sec=10)

        def call(cli, req):
            fut = cli.call_async(req)
            spin_until(fut.done, timeout=120)
            return fut.result()

        def set_(name, value):
            return call(set_cli, SetParameters.Request(parameters=[Parameter(name=name, value=pv(value))])).results[0]
        abuse = [('controller_type', 'lqr'), ('controller_type', 3.0), ('fosmc.alpha', 1.5), ('fosmc.alpha', 0.0),
                 ('pd.kp', -1.0), ('smc.ks', 'big'), ('smc.switching', 'relay')]
        refused = [not set_(n, v).successful for n, v in abuse]
        kept = call(get_cli, GetParameters.Request(names=['controller_type', 'fosmc.alpha'])).values
        kept_ok = kept[0].string_value == 'fosmc' and abs(kept[1].double_value - 0.2327) < 1e-12
        spin_until(lambda: len(states) > 200, timeout=120)
        # back-to-back switches while the loop runs (a count, not a rate: the machine's speed varies)
        tries = 60
        switches = sum(set_('controller_type', law_names()[i % len(law_names())]).successful for i in range(tries))
        n_before = len(states)
        progressed = spin_until(lambda: len(states) > n_before + 200, timeout=120)
        effort = np.array([m.effort for m in states])
        finite = bool(np.all(np.isfinite(effort)))
        alive = all(c.alive() for c in group.children)
    ok = all(refused) and kept_ok and finite and alive and progressed and switches == tries
    return FaultResult('parameter abuse (unknown type, wrong types, negative gain, alpha 0 and 1.5, unknown '
                       f'switching) and {tries} back-to-back switches mid-run ({switches} accepted)',
                       'each refused with a reason, old value kept; switching never yields NaN',
                       f'refused {sum(refused)}/{len(abuse)}, old values kept={kept_ok}, efforts finite={finite}, '
                       f'run continued={progressed}', 'none', math.nan, ok)


def _wait_for_steps(domain: int, steps: int, timeout: float = 120.0) -> bool:
    """Join ``domain`` as an observer until the plant's ground truth holds ``steps`` samples."""
    from delta_description.chunks import TRUTH_LAYOUT, decode
    from delta_description.names import GROUND_TRUTH
    from delta_msgs.msg import PlantGroundTruthChunk
    from delta_node_common.qos import stack_qos
    with observer('observer', domain) as (node, spin_until):
        seen = [0]
        node.create_subscription(PlantGroundTruthChunk, GROUND_TRUTH,
                                 lambda m: seen.__setitem__(0, seen[0] + len(decode(m, TRUTH_LAYOUT))),
                                 stack_qos(topic=GROUND_TRUTH))
        return spin_until(lambda: seen[0] >= steps, timeout)


def fault_process_signal(target: str, sig: int) -> FaultResult:
    """Kill one node of a bringup run (or bringup itself) with ``sig`` mid-run."""
    from delta_bringup.processes import child_processes as _children, pid_alive
    modules = {'delta_plant': 'plant_node', 'delta_controller': 'controller_node',
               'delta_trajectory': 'trajectory_node', 'bringup': None}
    log_dir = pathlib.Path(tempfile.mkdtemp(prefix='delta_fault_sig_'))
    proc = subprocess.Popen(BRINGUP + ['--duration', '60', '--log-dir', str(log_dir)], stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True)
    try:
        # bringup names its domain on its first line; join it and wait until the loop has run
        # 300 steps (mid-run, not at start-up), by the plant's own ground truth
        from delta_bringup.bringup import announced_domain
        domain = announced_domain(proc.stderr)
        if domain is not None:
            _wait_for_steps(domain, 300)
        kids = [p for p, _ in _children(proc.pid)]
        victim = proc.pid if modules[target] is None else next(
            (p for p, cmd in _children(proc.pid) if modules[target] in cmd), None)
        os.kill(victim, sig)
        t0 = time.monotonic()
        _, err = proc.communicate(timeout=120)
        elapsed = time.monotonic() - t0
        left = [p for p in kids if pid_alive(p)]
    finally:
        if proc.poll() is None:
            proc.kill()
    name = signal.Signals(sig).name
    if modules[target] is None:
        # SIGKILL cannot be handled by bringup: its children get SIGTERM from the kernel (PDEATHSIG)
        deadline = time.monotonic() + 120
        while [p for p in kids if pid_alive(p)] and time.monotonic() < deadline:
            time.sleep(0.05)   # the children exit on their own; nothing to wait on but their pids
        left = [p for p in kids if pid_alive(p)]
        ok = not left and proc.returncode != 0
        expected = 'every child stops (SIGKILL: by parent-death signal) and bringup exits non-zero'
    else:
        # the time to notice is reported, not asserted: it is wall-clock and moves with the host's load
        ok = proc.returncode != 0 and target in err and 'failed' in err and not left
        expected = 'bringup notices (within 2 s on a quiet host), stops the others, exits non-zero naming the node'
    return FaultResult(f'{name} to {target} mid-run', expected,
                       f'bringup exit {proc.returncode} after {elapsed:.2f} s, named: {target in err}, '
                       f'processes left: {len(left)}', 'run aborted (by design)', elapsed, ok)


def fault_bad_bags() -> FaultResult:
    """Truncated, corrupt, empty bags and a folder without metadata, to the analysis tools."""
    from delta_ident.bags import BagWriter
    tmp = pathlib.Path(tempfile.mkdtemp(prefix='delta_fault_bag_'))
    good = tmp / 'good'
    w = BagWriter(good)
    w.add_topic('/clock', 'rosgraph_msgs/msg/Clock')
    clock = w.store.types['rosgraph_msgs/msg/Clock']
    stamp = w.store.types['builtin_interfaces/msg/Time']
    for k in range(100):
        w.write('/clock', k, w.store.serialize_cdr(clock(clock=stamp(sec=0, nanosec=k)), 'rosgraph_msgs/msg/Clock'))
    w.close()
    cases = {}
    truncated = tmp / 'truncated'
    truncated.mkdir()
    for f in good.iterdir():
        data = f.read_bytes()
        (truncated / f.name).write_bytes(data if f.suffix == '.yaml' else data[: len(data) // 3])
    corrupt = tmp / 'corrupt'
    corrupt.mkdir()
    for f in good.iterdir():
        data = bytearray(f.read_bytes())
        if f.suffix != '.yaml':
            data[100:400] = os.urandom(300)
        (corrupt / f.name).write_bytes(bytes(data))
    empty = tmp / 'empty'
    empty.mkdir()
    (empty / 'metadata.yaml').write_text('')
    nometa = tmp / 'nometa'
    nometa.mkdir()
    for f in good.iterdir():
        if f.suffix != '.yaml':
            (nometa / f.name).write_bytes(f.read_bytes())
    for name, path in (('truncated', truncated), ('corrupt', corrupt), ('empty', empty), ('no metadata', nometa)):
        for tool in ('analyze_bag.py', 'identify.py'):
            res = subprocess.run([sys.executable, str(REPO / 'scripts' / tool), str(path)], capture_output=True,
                                 text=True, timeout=60)
            cases[(name, tool)] = (res.returncode, 'Traceback' in res.stderr, res.stderr.strip().splitlines()[-1:])
    ok = all(code != 0 and not tb for code, tb, _ in cases.values())
    return FaultResult('truncated, corrupt, empty bags and a bag folder without metadata (analyze_bag, identify)',
                       'a one-line error and a non-zero exit, no traceback',
                       '; '.join(f'{n}/{t}: exit {c}{" TRACEBACK" if tb else ""}' for (n, t), (c, tb, _) in
                                 cases.items()), 'n/a', math.nan, ok)


def fault_recorder_output() -> FaultResult:
    """The recorder's output folder exists already, or its parent is not a folder."""
    with graph('rec') as (group, node, spin_until):
        tmp = pathlib.Path(tempfile.mkdtemp(prefix='delta_fault_rec_'))
        (tmp / 'a_file').write_text('x')
        r1 = group.start_module('rec_exists', 'delta_ident.recorder_node', ['--ros-args', '-p', f'output:={tmp}'])
        r2 = group.start_module('rec_parent', 'delta_ident.recorder_node',
                                ['--ros-args', '-p', f'output:={tmp / "a_file" / "bag"}'])
        codes = [r.popen.wait(timeout=120) for r in (r1, r2)]
        logs = [r.log_tail(5) for r in (r1, r2)]
    ok = all(c != 0 for c in codes) and 'already exists' in logs[0] and 'does not exist' in logs[1] \
        and not any('Traceback' in l for l in logs)
    return FaultResult('recorder output folder exists / its parent is not a folder',
                       'clear error, non-zero exit, nothing overwritten',
                       f'exit codes {codes}; messages: {[l.splitlines()[-1] for l in logs]}', 'n/a', math.nan, ok)


def fault_recorder_cannot_write() -> FaultResult:
    """The recorder's disk fills up mid-run (a file-size limit of 3 MB stands in for a full disk),
    or its output folder is read-only (as root: without the capabilities that override permissions)."""
    import os
    import shutil

    from delta_description.chunks import TRUTH_LAYOUT
    from delta_description.names import GROUND_TRUTH
    from delta_ident.bags import BagError, chunk_series, read_bag, recover_bag
    from delta_ident.recorder_node import EXIT_WRITE_FAILED

    from delta_bringup.graph import wait_for_nodes
    tmp = pathlib.Path(tempfile.mkdtemp(prefix='delta_fault_disk_'))
    with graph('disk') as (group, node, spin_until):
        full = group.start('rec_full', ['prlimit', f'--fsize={3 * 2**20}', sys.executable, '-m',
                                        'delta_ident.recorder_node', '--ros-args', '-p', f'output:={tmp / "full"}'])
        wait_for_nodes(node, ['delta_recorder'])
        group.start_module('plant', 'delta_sim.plant_node')
        # the streams are volatile: the recorder matches the plant's before the commander starts the run
        wait_for_nodes(node, ['delta_plant'])
        from delta_bringup.supervisor import Supervisor
        Supervisor(node, [], ['delta_recorder', 'delta_plant']).wait_until_matched()
        group.start('commander', [sys.executable, str(REPO / 'test' / 'nodes' / 'gravity_commander.py')])
        spin_until(lambda: not full.alive(), timeout=120)
        full_code, full_log = full.popen.poll(), full.log_tail(30)
        try:
            recovered = recover_bag(tmp / 'full', tmp / 'full_recovered')
            gt = chunk_series(read_bag(tmp / 'full_recovered'), GROUND_TRUTH, TRUTH_LAYOUT)
            prefix_ok = gt.t_ns[0] == 0 and gt.gaps() == 0
            kept = f'{sum(recovered.counts.values())} messages recovered, ground truth a gap-free prefix: {prefix_ok}'
        except (BagError, OSError, KeyError) as exc:
            prefix_ok, kept = False, f'recovery failed: {exc}'
        readonly = tmp / 'readonly'
        readonly.mkdir(mode=0o555)
        readonly.chmod(0o555)
        prefix = []
        if os.geteuid() == 0:
            # root ignores permission bits through CAP_DAC_OVERRIDE; without it (and the related
            # capabilities) root is an ordinary owner, which still reaches a private (0700) checkout
            # and venv but cannot write into a 0555 folder
            prefix = [shutil.which('setpriv') or 'setpriv', '--bounding-set=-dac_override,-dac_read_search,-fowner']
        ro = group.start('rec_readonly', prefix + [sys.executable, '-m', 'delta_ident.recorder_node', '--ros-args',
                                                   '-p', f'output:={readonly / "bag"}'])
        try:
            ro_code = ro.popen.wait(timeout=60)
        except Exception:  # noqa: BLE001
            ro_code = None
        ro_log = ro.log_tail(10)
    shutil.rmtree(tmp, ignore_errors=True)
    full_clear = 'cannot write to the bag' in full_log and 'Traceback' not in full_log
    ro_clear = 'cannot create bag' in ro_log and 'Traceback' not in ro_log
    ok = full_code == EXIT_WRITE_FAILED and full_clear and prefix_ok and ro_code not in (0, None) and ro_clear
    line = lambda log, key: next((l for l in log.splitlines() if key in l), log.splitlines()[-1] if log else '')
    return FaultResult('recorder: disk full mid-run (3 MB file-size limit) / read-only output folder',
                       f'clear error, exit {EXIT_WRITE_FAILED} (full) / non-zero (read-only); what was written '
                       'stays recoverable',
                       f'full: exit {full_code}, "{line(full_log, "cannot write")[-120:]}"; read-only: exit {ro_code}, '
                       f'"{line(ro_log, "cannot create")[-120:]}"', kept, math.nan, ok)


def fault_diverging_plant() -> FaultResult:
    """Torques far above the limit with limiting off: the mechanism comes apart."""
    from std_msgs.msg import Float64MultiArray

    from delta_description.names import EFFORT_COMMANDS
    from delta_node_common.qos import stack_qos

    from delta_bringup.graph import wait_for_nodes, wait_for_topic
    with graph('div') as (group, node, spin_until):
        plant = _plant(group, 'realtime', '-p', 'limit_effort:=false', '-p', 'max_loop_error:=0.0001')
        wait_for_nodes(node, ['delta_plant'])
        pub = node.create_publisher(Float64MultiArray, EFFORT_COMMANDS, stack_qos(EFFORT_COMMANDS, publisher=True))
        wait_for_topic(node, EFFORT_COMMANDS, publishers=1, subscribers=1)
        t0 = time.monotonic()

        def push():
            if plant.alive():
                pub.publish(Float64MultiArray(data=[5e4, -5e4, 5e4]))
            return not plant.alive()
        spin_until(push, timeout=120)
        elapsed = time.monotonic() - t0
        code, log = plant.popen.returncode, plant.log_tail(20)
    ok = code == exit_codes.DIVERGED and 'diverged' in log and 'Traceback' not in log
    return FaultResult('diverging plant (5e4 N m with limiting off)', 'the plant stops with a clear error, exit 3',
                       f'exit {code} after {elapsed:.2f} s: {[l for l in log.splitlines() if "diverged" in l][-1:]}',
                       'n/a', elapsed, ok)


def all_faults():
    yield fault_malformed_commands
    yield fault_malformed_states
    yield fault_plant_commands_stop
    yield fault_controller_inputs_stop
    yield fault_parameter_abuse
    for target in ('delta_plant', 'delta_controller', 'delta_trajectory'):
        for sig in (signal.SIGKILL, signal.SIGTERM):
            yield lambda target=target, sig=sig: fault_process_signal(target, sig)
    yield lambda: fault_process_signal('bringup', signal.SIGTERM)
    yield lambda: fault_process_signal('bringup', signal.SIGKILL)
    yield fault_bad_bags
    yield fault_recorder_output
    yield fault_recorder_cannot_write
    yield fault_diverging_plant


def report(rows: list[FaultResult]) -> str:
    lines = ['| fault | expected | observed | lost / corrupted | recovery (s) | result |', '|---|---|---|---|---|---|']
    for r in rows:
        rec = '–' if math.isnan(r.recovery_s) else f'{r.recovery_s:.2f}'
        lines.append(f'| {r.fault} | {r.expected} | {r.observed} | {r.lost} | {rec} | {"ok" if r.ok else "FAILED"} |')
    return '\n'.join(lines)


__all__ = ['FaultResult', 'all_faults', 'report', 'json']

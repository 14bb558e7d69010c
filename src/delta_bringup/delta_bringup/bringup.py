"""Bring the stack up as processes, run one experiment, print the Eq. 32-35 metrics.

``scripts/bringup.py`` is the command-line entry; this module holds the logic.
The children are plain processes (no ``launch`` here): plant, controller and
trajectory (and the recorder on request), on a private ROS_DOMAIN_ID with
localhost-only discovery unless ``--network`` is given. Bringup waits for the
graph by discovery, follows the run through the ground-truth, reference and
controller-state topics, stops every child at the end (or on Ctrl-C), and
exits non-zero naming any node that failed, with the tail of its log.
"""
from __future__ import annotations

import argparse
import contextlib
import json
import os
import pathlib
import shutil
import signal
import subprocess
import sys
import tempfile
import time


from delta_control.metrics import format_table
from delta_control.law_api import DEFAULT_LAW, law_names
from delta_control.leg_shapes import PATHS
from delta_description.names import CONTROLLER_NODE, HARDWARE_NODE, MARKERS, PLANT_NODE, MARKERS_NODE, RECORDER_NODE, SCENARIOS, TRAJECTORY_NODE, VIEW_NODE, ENGINES, INTEGRATORS
from delta_node_common.qos import QOS_DEPTH
from delta_description import exit_codes
from delta_description.trajectories import MOTION_SOURCES, PICK_PLACE, resolve_name
from delta_viz.live_view import DEFAULT_PORT, LOOPBACK

from .collector import Collector, SafeStopWatch
from .processes import CPU_PLACEMENTS, DEFAULT_CPUS, ProcessGroup, cpu_latency_qos, cpu_plan, reserve_domain_id
from delta_node_common.middleware import MIDDLEWARE_VARIABLES


TRAJECTORY_CHOICES = ('1', '2', '3') + MOTION_SOURCES
PICK_PLACE_TAIL_S = 0.2      # pick_place: the run goes on this long after the last cycle (the last arrival)
OBSERVE_PERIOD_S = 0.02      # how often bringup drains what it follows (s)
RECORDER_DRAIN_TIMEOUT_S = 120.0   # bounds the wait for the recorder to take what was sent (a hang)


class DefaultsHelpFormatter(argparse.ArgumentDefaultsHelpFormatter):
    """argparse's defaults in the help, once: not where the help already says its default, and
    not for an option whose default is empty (a flag, an optional file)."""

    def _get_help_string(self, action):
        text = action.help or ''
        default = action.default
        if '(default' in text or default is None or default is False or default == '' or default == argparse.SUPPRESS:
            return text
        return super()._get_help_string(action)


def parse_args(argv=None) -> argparse.Namespace:
    ap = argparse.ArgumentParser(prog='bringup.py', description=__doc__.split('\n\n')[0],
                                 formatter_class=DefaultsHelpFormatter)
    ap.add_argument('--controller', default=DEFAULT_LAW, choices=law_names())
    ap.add_argument('--trajectory', default='1', choices=TRAJECTORY_CHOICES,
                    help="the paper's spiral 1, 2 or 3; pick_place: the pick-and-place cycle (--cycles, --pick, "
                         '--place, --lift, --speed); external: hold the home pose and follow the motions sent on '
                         '/delta/joint_trajectory and /delta/cartesian_trajectory (docs/motion.md)')
    ap.add_argument('--cycles', type=int, default=5, help='pick_place: cycles (the run lasts as long as they do)')
    ap.add_argument('--pick', default='', help="pick_place: pick point 'x,y,z' in m (default: the standard cycle "
                                               'scaled to the robot)')
    ap.add_argument('--place', default='', help="pick_place: place point 'x,y,z' in m")
    ap.add_argument('--lift', type=float, default=0.0, help='pick_place: lift height, m (0: the standard cycle\'s)')
    ap.add_argument('--dwell', type=float, default=0.0, help='pick_place: rest at each end, s')
    ap.add_argument('--speed', type=float, default=1.0, help='pick_place: fraction of the time-optimal speed')
    ap.add_argument('--path', default='blended', choices=PATHS,
                    help='pick_place: the leg: blended (up, across, down, corners blended); smooth (the fastest '
                         'smooth curve with the same ends and height: it reaches the full lift only mid-way, '
                         'docs/motion.md); fastest (the faster of the two)')
    ap.add_argument('--scenario', default='nominal', choices=SCENARIOS)
    ap.add_argument('--engine', default='pybullet', choices=ENGINES, help="the plant's physics engine")
    ap.add_argument('--substeps', type=int, default=1, help='physics steps per control period')
    ap.add_argument('--integrator', default='Euler', choices=INTEGRATORS,
                    help="MuJoCo's integrator (pybullet has one: semi-implicit Euler)")
    ap.add_argument('--duration', type=float, default=10.0, help='s of sim time')
    ap.add_argument('--period', type=float, default=None,
                    help=f'control period, s (default: {DEFAULT_PERIOD}; {HARDWARE_PERIOD} with --hardware: the '
                         'bus carries ten frames a cycle)')
    ap.add_argument('--realtime', action='store_true', help='wall-clock paced plant (default: lockstep)')
    ap.add_argument('--hardware', default='plant', choices=HARDWARE_CHOICES,
                    help='plant: the physics engine as a node; sim-can: the whole stack through the fieldbus '
                         '(delta_hardware, a CAN bus on this host, three simulated CiA 402 drives moving the '
                         'plant); can: delta_hardware on the real bus of --hardware-file (docs/hardware.md). '
                         'sim-can and can run in realtime')
    ap.add_argument('--drive-fault', action='append', default=[], metavar='NODE:KIND@T',
                    help='sim-can: a fault a simulated drive raises T s into operation (KIND: heartbeat, overcurrent, '
                         'following, drop, leave; delta_hardware.sim_drives)')
    ap.add_argument('--device-cpus', default='none', choices=('none', 'plant', 'others'),
                    help="sim-can: where the bus and the simulated drives run: none (unpinned), plant (delta_hardware's "
                         'CPU), others (the CPUs of the other processes); docs/hardware.md')
    ap.add_argument('--hardware-file', default='',
                    help="the drives and the bus (default: the reference robot's, delta_hardware's config)")
    ap.add_argument('--record', metavar='DIR', help='record a bag into DIR (delta_recorder)')
    ap.add_argument('--metrics-json', metavar='FILE', help='write the metrics as JSON')
    ap.add_argument('--domain-id', type=int, help='ROS_DOMAIN_ID (default: a free private one)')
    ap.add_argument('--network', action='store_true',
                    help="open the stack to the network (Fast DDS's transports and discovery; docs/network.md); "
                         'default: this host only, every socket on loopback')
    ap.add_argument('--seed', type=int, default=0, help='seed of the noise scenario')
    ap.add_argument('--gains-file', default='', help='YAML gains for the controller')
    ap.add_argument('--log-dir', help='where the nodes write their logs (default: a temporary folder, removed '
                                      'after a successful run unless --keep-logs)')
    ap.add_argument('--markers', action='store_true',
                    help='also start delta_markers: /robot_description and /delta/markers for RViz / Foxglove')
    ap.add_argument('--view', action='store_true',
                    help='also start delta_view: a live 3D view in the browser (docs/viewing.md); it stays up '
                         'after the run until Ctrl-C')
    ap.add_argument('--view-port', type=int, default=DEFAULT_PORT, help='port of the live view (0: any free port)')
    ap.add_argument('--view-host', default=LOOPBACK,
                    help='address of the live view (default: this host only; 0.0.0.0 for every interface)')
    ap.add_argument('--keep-logs', action='store_true', help='keep the temporary log folder after a successful run')
    ap.add_argument('--realtime-stats', metavar='FILE', help='realtime: the plant writes deadline/latency stats here')
    ap.add_argument('--cpus', default=None, choices=CPU_PLACEMENTS,
                    help='loop: plant and controller share one CPU, the other processes use the rest; '
                         'split: the plant on a CPU of its own, the controller and the rest on the others; '
                         'none: no pinning. Default: {lockstep} in lockstep, {realtime} in realtime (the measured '
                         'best of each, docs/performance.md)'.format(**DEFAULT_CPUS))
    ap.add_argument('--rt-priority', type=int, default=None,
                    help='realtime: SCHED_FIFO priority of the plant\'s and the controller\'s processes (their loop '
                         'and middleware threads) where permitted (0: off; default: the nodes\' own, 50)')
    ap.add_argument('--no-cpu-latency-qos', action='store_true',
                    help='realtime: do not hold /dev/cpu_dma_latency at 0 (see docs/performance.md)')
    ap.add_argument('--params-file', metavar='YAML',
                    help='a standard ROS 2 parameters file passed to every node (--ros-args --params-file); '
                         "bringup's own options win over it")
    ap.add_argument('--timeout', type=float, default=600.0, help='give up after this many s of wall time')
    ap.add_argument('--stall-timeout', type=float, default=20.0,
                    help='give up when no sample arrived for this many s of wall time')
    args = ap.parse_args(argv)
    if args.period is None:
        args.period = HARDWARE_PERIOD if args.hardware != 'plant' else DEFAULT_PERIOD
    if args.hardware != 'plant':
        args.realtime = True            # drives keep the wall clock's time
    if args.drive_fault and args.hardware != 'sim-can':
        ap.error('--drive-fault needs --hardware sim-can (the simulated drives raise it)')
    if args.hardware == 'can' and not args.hardware_file:
        ap.error('--hardware can needs --hardware-file (the drives, their node ids and units; docs/commissioning.md)')
    if args.hardware_file:
        from delta_description import load_robot
        from delta_hardware.hardware_file import HardwareFileError, load_hardware
        try:
            load_hardware(args.hardware_file, load_robot().joint_names)
        except HardwareFileError as exc:
            ap.error(f'--hardware-file: {exc}')
    if not args.duration > 0:
        ap.error('--duration must be > 0 s')
    if args.trajectory == PICK_PLACE:
        if args.cycles < 1 or not 0 < args.speed <= 1 or args.lift < 0 or args.dwell < 0:
            ap.error('pick_place: --cycles >= 1, 0 < --speed <= 1, --lift >= 0, --dwell >= 0')
        try:
            args.plan = pick_place_plan(args)
        except ValueError as exc:
            ap.error(str(exc))
        args.duration = round(args.cycles * args.plan.cycle_time(args.speed) + PICK_PLACE_TAIL_S, 3)
    if not 1e-4 <= args.period <= 0.1:
        ap.error('--period must be in [1e-4, 0.1] s')
    if args.domain_id is not None and not 0 <= args.domain_id <= 101:
        ap.error('--domain-id must be in 0..101')
    if args.substeps < 1:
        ap.error('--substeps must be >= 1')
    if args.rt_priority is not None and not 0 <= args.rt_priority <= 99:
        ap.error('--rt-priority must be in 0..99')
    if not 0 <= args.view_port <= 65535:
        ap.error('--view-port must be in 0..65535')
    return args


def pick_place_values(args) -> dict:
    """The trajectory node's pick_place.* parameters from bringup's options."""
    from delta_control.timing import EFFORT_FRACTION
    return {'pick_place.pick': args.pick, 'pick_place.place': args.place, 'pick_place.lift': float(args.lift),
            'pick_place.blend': 0.0, 'pick_place.path': args.path, 'pick_place.dwell': float(args.dwell), 'pick_place.cycles': args.cycles,
            'pick_place.speed': float(args.speed), 'motion.effort_fraction': EFFORT_FRACTION}


def pick_place_plan(args):
    """The plan the trajectory node will stream (the same function on the same values)."""
    from delta_control.timing import plan_from_parameters
    from delta_description import load_robot
    return plan_from_parameters(load_robot(), pick_place_values(args))


# the module each node runs as (python -m): bringup's run-time dependencies (package.xml)
NODE_MODULES = {PLANT_NODE: 'delta_sim.plant_node', HARDWARE_NODE: 'delta_hardware.hardware_node',
                CONTROLLER_NODE: 'delta_control.controller_node',
                TRAJECTORY_NODE: 'delta_control.trajectory_node', RECORDER_NODE: 'delta_ident.recorder_node',
                MARKERS_NODE: 'delta_viz.markers_node', VIEW_NODE: 'delta_viz.view_node'}
# the lifecycle nodes, in the order bringup activates them (the plant last: its first state starts the run)
MANAGED_NODES = (CONTROLLER_NODE, TRAJECTORY_NODE, PLANT_NODE)
HARDWARE_CHOICES = ('plant', 'sim-can', 'can')
DEFAULT_PERIOD = 1e-3
HARDWARE_PERIOD = 0.002          # delta_hardware.hardware_node.DEFAULT_PERIOD, without importing canopen here
BUS_NAME, DRIVES_NAME = 'can_hub', 'sim_drives'     # the children of sim-can that are no ROS nodes


def loop_node(args) -> str:
    """The node in the plant's place: delta_plant, or delta_hardware with --hardware."""
    return PLANT_NODE if args.hardware == 'plant' else HARDWARE_NODE


def managed_nodes(args) -> tuple[str, ...]:
    return tuple(loop_node(args) if n == PLANT_NODE else n for n in MANAGED_NODES)


def bus_path(args) -> str:
    """sim-can: the hub's socket, in a private folder of its own (a Unix socket's path is short)."""
    if not getattr(args, 'bus_dir', None):
        args.bus_dir = tempfile.mkdtemp(prefix='delta_can_')
    return os.path.join(args.bus_dir, 'bus.sock')


def device_commands(args) -> dict[str, list[str]]:
    """sim-can: the bus and the simulated drives (processes, no ROS nodes), started before the nodes."""
    if args.hardware != 'sim-can':
        return {}
    py, path = sys.executable, bus_path(args)
    priority = str(args.rt_priority if args.rt_priority is not None else 50)
    traj = args.trajectory if args.trajectory in MOTION_SOURCES else resolve_name(args.trajectory)
    start = ['--start-position=' + ','.join(f'{v!r}' for v in start_point(args))] if traj in MOTION_SOURCES \
        else ['--start-trajectory', traj]
    return {BUS_NAME: [py, '-m', 'delta_hardware.bus', path, '--rt-priority', priority],
            DRIVES_NAME: [py, '-m', 'delta_hardware.sim_drives', '--channel', path, '--period', str(args.period),
                          '--engine', args.engine, '--scenario', args.scenario, *start, '--rt-priority', priority]
                         + (['--hardware-file', args.hardware_file] if args.hardware_file else [])
                         + [a for fault in args.drive_fault for a in ('--fault', fault)]}
DOMAIN_ANNOUNCEMENT = 'on ROS_DOMAIN_ID='    # bringup's start line names the domain after this
VIEW_ANNOUNCEMENT = 'live view at '            # --view: the page's address follows
LINGER_ANNOUNCEMENT = 'the live view stays up'   # --view: the run is over, the page is still served


def default_cpus(args) -> str:
    """The CPU placement: --cpus, or the measured best of the mode (processes.DEFAULT_CPUS)."""
    return args.cpus or DEFAULT_CPUS['realtime' if args.realtime else 'lockstep']


def announced_domain(stderr) -> int | None:
    """Read bringup's stderr (a text stream) up to the line that names its domain; the domain id,
    or None if bringup ended first. Lets a test or tool join a running bringup's graph."""
    for line in stderr:
        if DOMAIN_ANNOUNCEMENT in line:
            return int(line.split(DOMAIN_ANNOUNCEMENT)[1].split()[0])
    return None


def announced_view(stderr) -> str | None:
    """Read bringup's stderr (text) up to the line saying the run ended with the view still up; the
    page's address, or None if bringup ended first. Lets a test or tool open the page after a run."""
    url = None
    for line in stderr:
        if VIEW_ANNOUNCEMENT in line and url is None:
            url = line.split(VIEW_ANNOUNCEMENT)[1].split()[0]
        if LINGER_ANNOUNCEMENT in line:
            return url
    return None


def node_commands(args, period: float, managed: bool = True) -> dict[str, list[str]]:
    """The children: name -> argv (ROS parameters via --ros-args -p). ``managed``: the lifecycle
    nodes wait for bringup's transitions (``autostart:=false``); else they come up active by themselves."""
    py = sys.executable
    mode = 'realtime' if args.realtime else 'lockstep'
    traj = args.trajectory if args.trajectory in MOTION_SOURCES else resolve_name(args.trajectory)
    start = [] if traj not in MOTION_SOURCES else \
        ['-p', 'start_position:=' + ','.join(f'{v!r}' for v in start_point(args))]
    motion = [] if traj != PICK_PLACE else \
        [a for name, v in pick_place_values(args).items() for a in ('-p', f'{name}:={v!r}' if isinstance(v, str)
                                                                    else f'{name}:={v}')]
    if args.hardware != 'plant':
        loop = [py, '-m', NODE_MODULES[HARDWARE_NODE], '--ros-args', '-p', f'period:={period}'] \
            + (['-p', f'hardware_file:={args.hardware_file}'] if args.hardware_file else []) \
            + (['-p', 'can_interface:=delta_hub', '-p', f'can_channel:={bus_path(args)}']
               if args.hardware == 'sim-can' else []) \
            + (['-p', f'stats_file:={args.realtime_stats}'] if args.realtime_stats else [])
    cmds = {
        PLANT_NODE: [py, '-m', NODE_MODULES[PLANT_NODE], '--ros-args', '-p', f'mode:={mode}',
                     '-p', f'period:={period}', '-p', f'scenario:={args.scenario}', '-p', f'seed:={args.seed}',
                     *(start or ['-p', f'start_trajectory:={traj}']), '-p', f'engine:={args.engine}',
                     '-p', f'substeps:={args.substeps}', '-p', f'integrator:={args.integrator}']
                    + (['-p', f'stats_file:={args.realtime_stats}'] if args.realtime_stats else []),
        CONTROLLER_NODE: [py, '-m', NODE_MODULES[CONTROLLER_NODE], '--ros-args', '-p', f'mode:={mode}',
                          '-p', f'period:={period}', '-p', f'controller_type:={args.controller}']
                         + (['-p', f'gains_file:={args.gains_file}'] if args.gains_file else []),
        TRAJECTORY_NODE: [py, '-m', NODE_MODULES[TRAJECTORY_NODE], '--ros-args', '-p', f'trajectory:={traj}',
                          '-p', f'duration:={args.duration}', '-p', f'period:={period}', *motion],
    }
    if args.hardware != 'plant':
        cmds = {HARDWARE_NODE: loop, **{k: v for k, v in cmds.items() if k != PLANT_NODE}}
    if args.markers:
        cmds[MARKERS_NODE] = [py, '-m', NODE_MODULES[MARKERS_NODE]]
    if args.view:
        cmds[VIEW_NODE] = [py, '-m', NODE_MODULES[VIEW_NODE], '--ros-args', '-p', f'host:={args.view_host}',
                           '-p', f'port:={args.view_port}', '-p', f'url_file:={view_url_file(args)}']
    if args.record:
        cmds[RECORDER_NODE] = [py, '-m', NODE_MODULES[RECORDER_NODE], '--ros-args', '-p', f'output:={args.record}']
    if args.rt_priority is not None:
        for name in (loop_node(args), CONTROLLER_NODE):
            cmds[name] += ['-p', f'rt_priority:={args.rt_priority}']
    for name, argv in cmds.items():
        if '--ros-args' not in argv:
            argv.append('--ros-args')
        at = argv.index('--ros-args') + 1
        # a parameters file first: bringup's own options (given with -p after it) win over it
        if args.params_file:
            argv[at:at] = ['--params-file', str(args.params_file)]
        if managed and name in managed_nodes(args):
            argv += ['-p', 'autostart:=false']        # bringup drives their lifecycle
    return cmds


def start_point(args) -> tuple:
    """Where the platform starts (m): the pick point, or home for external motions."""
    if args.trajectory == PICK_PLACE:
        return tuple(float(v) for v in args.plan.cycle.pick)
    from delta_description import load_robot
    return tuple(load_robot().home_position)


def view_url_file(args) -> pathlib.Path:
    """Where delta_view writes its page's address once served (its own signal that the page is up)."""
    return pathlib.Path(args.log_dir) / 'view_url'


def wait_for_view(node, group: ProcessGroup, args, abort) -> str:
    """Wait until delta_view serves its page; its address."""
    from .graph import HANG_TIMEOUT_S, spin_until
    path = view_url_file(args)
    spin_until(node, path.exists, HANG_TIMEOUT_S, lambda: f'{VIEW_NODE} did not write {path}', abort)
    return path.read_text().strip()


def linger_with_view(group: ProcessGroup, url: str, stop: dict) -> dict:
    """After the run: keep the live view up (the page shows the last state) until a signal or
    the view ends; then stop it. Its exit status."""
    print(f'bringup: the run ended; {LINGER_ANNOUNCEMENT} at {url} until Ctrl-C', file=sys.stderr, flush=True)
    view = next(c for c in group.children if c.name == VIEW_NODE)
    while not stop['signal'] and view.alive():
        try:
            view.popen.wait(0.5)          # woken by the view's end; a signal sets stop['signal']
        except subprocess.TimeoutExpired:
            pass                          # look at the flag again
    return group.stop_all(timeout=5.0)


def _dead(group: ProcessGroup):
    """The first child that has exited, or None."""
    dead = group.exited()
    return dead[0] if dead else None


def _node_failed(child) -> str:
    return (f'bringup: node {child.name} failed (exit status {child.popen.returncode}); '
            f'last lines of {child.log_path}:\n{child.log_tail()}')


def observe(node, group: ProcessGroup, collector: Collector, args, stop: dict) -> int:
    """Follow the run until the collector has it all, a node dies, a signal comes, or it stalls or
    times out; the exit status, with one line saying why when it is not OK."""
    from delta_node_common.fast_spin import FastSpinner
    # the observer drains its queues every OBSERVE_PERIOD_S instead of waking for each
    # message: on two cores every wake-up is taken from the lockstep loop; the writers'
    # history keeps the chunks meanwhile
    with FastSpinner(node, max_take=QOS_DEPTH) as spinner:
        deadline = time.monotonic() + args.timeout
        last_report = last_progress = time.monotonic()
        seen = 0
        stalled = False
        while not collector.done():
            time.sleep(OBSERVE_PERIOD_S)
            spinner.spin_once(timeout_sec=0)
            if collector.count() != seen:
                seen, last_progress = collector.count(), time.monotonic()
            stalled = time.monotonic() - last_progress > args.stall_timeout
            if _dead(group) is not None or stop['signal'] or time.monotonic() > deadline or stalled:
                break
            if time.monotonic() - last_report > 5.0:
                last_report = time.monotonic()
                print(f'bringup: {100 * collector.progress():.0f} % of {args.duration} s', file=sys.stderr)
    dead = _dead(group)
    if dead is not None:
        print(_node_failed(dead), file=sys.stderr)
        return exit_codes.NODE_FAILED
    if stop['signal']:
        print('bringup: interrupted', file=sys.stderr)
        return exit_codes.INTERRUPTED
    if not collector.done():
        why = f'no progress for {args.stall_timeout} s' if stalled else f'timed out after {args.timeout} s'
        print(f'bringup: {why} at {100 * collector.progress():.0f} % ({collector.missing()}); '
              f'node logs in {args.log_dir}', file=sys.stderr)
        return exit_codes.TIMED_OUT
    return exit_codes.OK


def report(args, metrics, rate: float, cycle: dict | None = None, first_published: float | None = None) -> None:
    """Print the metrics table (and write --metrics-json; ``first_published``: the wall-clock time,
    s since the epoch, at which the plant published the run's first ground truth)."""
    name = args.trajectory if args.trajectory in MOTION_SOURCES else f'spiral{args.trajectory}'
    plant = {'plant': f'{args.engine} plant', 'sim-can': f'{args.engine} plant through the bus (sim-can)',
             'can': 'the robot on its bus'}[args.hardware]
    title = (f'{args.controller} on {name}, scenario {args.scenario}, {plant}, '
             f'{args.duration} s, {"realtime" if args.realtime else "lockstep"}')
    print(format_table(metrics, title))
    if cycle:
        from delta_control.timing import format_cycle_metrics
        print(format_cycle_metrics(cycle))
    print(f'  control steps per second of wall clock: {rate:.0f} ({rate * args.period:.2f}x real time)')
    if args.metrics_json:
        payload = {'controller': args.controller, 'engine': args.engine, 'hardware': args.hardware,
                   'period': args.period, **(cycle or {}),
                   'trajectory': args.trajectory if args.trajectory in MOTION_SOURCES else resolve_name(args.trajectory),
                   'substeps': args.substeps,
                   'scenario': args.scenario, 'duration': args.duration,
                   'mode': 'realtime' if args.realtime else 'lockstep', 'steps_per_second': rate,
                   'first_truth_published_unix_s': first_published, **metrics.as_dict()}
        pathlib.Path(args.metrics_json).write_text(json.dumps(payload, indent=2, sort_keys=True))


class StartFailed(RuntimeError):
    """A node failed a lifecycle transition at start-up; the message names it and why."""


def configure_all(supervisor, group: ProcessGroup) -> None:
    """configure every managed node; StartFailed naming the first that fails, with its reason."""
    from .supervisor import TransitionRefused
    for name in supervisor.managed:
        try:
            supervisor.transition(name, 'configure')
        except TransitionRefused:
            child = next(c for c in group.children if c.name == name)
            lines = [ln for ln in child.log_tail(50).splitlines() if 'configure failed' in ln]
            why = lines[-1].split('configure failed:', 1)[1].strip() if lines else f'see {child.log_path}'
            raise StartFailed(f'node {name} failed to configure: {why}') from None


def activate_all(supervisor) -> None:
    """activate every managed node in order; StartFailed naming the first that refuses."""
    from .supervisor import TransitionRefused
    for name in supervisor.managed:
        try:
            supervisor.transition(name, 'activate')
        except TransitionRefused:
            raise StartFailed(f'node {name} failed to activate (its log says why)') from None


def wind_down(supervisor, group: ProcessGroup, count: bool, stop: dict) -> dict | None:
    """Deactivate the managed nodes that still run (their safe output; the plant first, which ends
    the loop). ``count`` (a recorded run that succeeded): the messages each recorded topic's
    publishers sent, once the recorder took them all (or did not within the hang bound:
    :func:`check_recording` then names the shortfall). A second signal cuts it short."""
    from .graph import GraphTimeout, spin_until
    from .supervisor import published_counts
    alive = {c.name for c in group.children if c.alive()}
    signals = stop['count']
    supervisor.abort = lambda: ('a node exited' if not all(c.alive() for c in group.children if c.name in alive)
                                else 'interrupted again' if stop['count'] > signals else None)
    try:
        for name in (PLANT_NODE, HARDWARE_NODE, CONTROLLER_NODE, TRAJECTORY_NODE):
            if name in alive and name in supervisor.managed and supervisor.state(name) == 'active':
                supervisor.transition(name, 'deactivate')
        if not count or RECORDER_NODE not in alive:
            return None
        rows = {name: supervisor.endpoints(name) for name in supervisor.reporting if name in alive}
        recorder = {t: n for t, is_pub, _m, n in rows.pop(RECORDER_NODE) if not is_pub}
        # the markers are a viewer's topic, kept shallow by design (a late viewer wants the last
        # frames only): not held to every message
        sent = {t: n for t, n in published_counts(rows).items() if t in recorder and t != MARKERS}

        def taken_all() -> bool:
            taken = {t: n for t, is_pub, _m, n in supervisor.endpoints(RECORDER_NODE) if not is_pub}
            return all(taken.get(t, 0) >= n for t, n in sent.items())
        try:
            spin_until(supervisor.node, taken_all, RECORDER_DRAIN_TIMEOUT_S, lambda: 'recorder behind',
                       supervisor.abort)
        except GraphTimeout:
            pass                    # check_recording names what is missing
        return sent
    except Exception as exc:  # noqa: BLE001 - the teardown must go on: said in one line
        print(f'bringup: winding down: {type(exc).__name__}: {exc}', file=sys.stderr)
        return None


def check_recording(folder: str, sent: dict | None) -> int:
    """Compare the bag's messages per topic with what the publishers sent: a shortfall is an error
    (one line, RECORDING_INCOMPLETE), never a silent incomplete bag."""
    from delta_ident.bags import BagError, message_counts
    from .supervisor import shortfall
    try:
        recorded = message_counts(folder)
    except BagError as exc:
        print(f'bringup: the recording is unreadable: {exc}', file=sys.stderr)
        return exit_codes.RECORDING_INCOMPLETE
    if sent is None:
        print(f'bringup: the recording could not be checked (the publishers\' counts are unknown): {folder}',
              file=sys.stderr)
        return exit_codes.RECORDING_INCOMPLETE
    missing = shortfall(sent, {t: recorded.get(t, 0) for t in sent})
    if missing:
        print('bringup: the recording is incomplete: ' + ', '.join(
            f'{t} {got} of {want}' for t, (got, want) in sorted(missing.items())) + f' messages ({folder})',
            file=sys.stderr)
        return exit_codes.RECORDING_INCOMPLETE
    print(f'bringup: recorded every message sent ({sum(sent.values())} on {len(sent)} topics) into {folder}',
          file=sys.stderr)
    return exit_codes.OK


def run(args) -> int:
    """Set up (signals, CPUs, domain, middleware, the nodes), observe, tear down, report."""
    import rclpy

    from delta_node_common.managed import endpoints

    from .graph import GraphTimeout, wait_for_nodes
    from .supervisor import Supervisor

    stop = {'signal': None, 'count': 0}

    def on_signal(signum, _frame):
        stop['signal'] = signum
        stop['count'] += 1
    old_handlers = {s: signal.signal(s, on_signal) for s in (signal.SIGINT, signal.SIGTERM)}

    plan = cpu_plan(default_cpus(args))
    # the bus and the simulated drives are other devices: unpinned by default (docs/hardware.md: on the
    # plant's CPU beside delta_hardware they missed more periods)
    devices = {'none': None, 'plant': plan.plant, 'others': plan.others}[args.device_cpus]
    node_cpus = {PLANT_NODE: plan.plant, HARDWARE_NODE: plan.plant, BUS_NAME: devices, DRIVES_NAME: devices,
                 CONTROLLER_NODE: plan.controller}
    own_cpus = os.sched_getaffinity(0)
    if plan.others:
        os.sched_setaffinity(0, plan.others)       # bringup itself (and its middleware threads) too
    with contextlib.ExitStack() as held:
        if args.realtime and not args.no_cpu_latency_qos:
            print(f'bringup: {held.enter_context(cpu_latency_qos())}', file=sys.stderr)
        domain = held.enter_context(reserve_domain_id(args.domain_id))
        group = ProcessGroup(domain, args.log_dir, localhost_only=not args.network)
        context = rclpy.Context()
        # bringup's own participant runs in its children's mode (the group derived it)
        os.environ.update({k: v for k, v in group.env.items() if k in MIDDLEWARE_VARIABLES})
        rclpy.init(context=context, domain_id=domain, signal_handler_options=rclpy.signals.SignalHandlerOptions.NO)
        node = rclpy.create_node('delta_bringup', context=context)
        result = None
        view_url = None
        supervisor = None
        status = exit_codes.ERROR
        try:
            collector = Collector(node, args.period, args.duration)
            safe_stop = SafeStopWatch(node)
            cmds = node_commands(args, args.period)
            for name, argv in {**device_commands(args), **cmds}.items():
                group.start(name, argv, cpus=node_cpus.get(name, plan.others))
            print(f'bringup: {", ".join(cmds)} {DOMAIN_ANNOUNCEMENT}{domain} '
                  f'({"network" if args.network else "localhost only"}), logs in {args.log_dir}', file=sys.stderr)

            def abort_reason():
                if stop['signal']:
                    return 'interrupted'
                dead = _dead(group)
                return f'{dead.name} exited with status {dead.popen.returncode}' if dead else None

            wait_for_nodes(node, cmds, abort=abort_reason)
            supervisor = Supervisor(node, managed_nodes(args), cmds, abort_reason)
            configure_all(supervisor, group)
            if args.view:
                view_url = wait_for_view(node, group, args, abort_reason)
                print(f'bringup: {VIEW_ANNOUNCEMENT}{view_url}', file=sys.stderr, flush=True)
            # nothing moves until every publisher has matched every subscription of the run
            # (the recorder's, the markers', the view's and bringup's own): a late subscriber misses nothing
            supervisor.wait_until_matched(own=lambda: endpoints(node))
            activate_all(supervisor)
            status = observe(node, group, collector, args, stop)
            if status == exit_codes.OK:
                result = (collector.metrics()[0], collector.steps_per_second(), collector.cycle_metrics(args),
                          collector.first_published())
                if safe_stop.latched is not None:
                    # the run went to its end with the robot held: its metrics are not the law's
                    print(f'bringup: the safe stop latched during the run ({safe_stop.latched}); the metrics '
                          f'include the stopped part', file=sys.stderr)
                    status = exit_codes.SAFE_STOPPED
        except StartFailed as exc:
            status = exit_codes.NODE_FAILED
            print(f'bringup: {exc}', file=sys.stderr)
        except GraphTimeout as exc:
            dead = group.exited()
            if stop['signal'] and not dead:
                status = exit_codes.INTERRUPTED
                print('bringup: interrupted', file=sys.stderr)
            else:
                status = exit_codes.NODE_FAILED if dead else exit_codes.TIMED_OUT
                print(f'bringup: the graph did not come up: {exc}', file=sys.stderr)
            for child in dead:
                print(_node_failed(child), file=sys.stderr)
        finally:
            completed = status in (exit_codes.OK, exit_codes.SAFE_STOPPED)     # the run went to its end
            sent = wind_down(supervisor, group, bool(args.record) and completed, stop) \
                if supervisor else None
            node.destroy_node()
            rclpy.shutdown(context=context)
            lingering = view_url is not None and status == exit_codes.OK
            # the nodes first, then the devices they talk to (the drives, then their bus)
            devices = (DRIVES_NAME, BUS_NAME)
            exits = group.stop_all(timeout=5.0, keep=((VIEW_NODE,) if lingering else ()) + devices)
            for i, device in enumerate(devices):
                exits.update(group.stop_all(timeout=5.0, keep=(VIEW_NODE,) + devices[i + 1:]) if any(
                    c.name == device for c in group.children) else {})
            if result is not None:
                report(args, *result)
                sys.stdout.flush()
            if completed and args.record:
                recorded = check_recording(args.record, sent)
                status = recorded if recorded != exit_codes.OK else status
                if recorded != exit_codes.OK and lingering:
                    lingering = False
                    exits.update(group.stop_all(timeout=5.0))
            if lingering:
                exits.update(linger_with_view(group, view_url, stop))
            if getattr(args, 'bus_dir', None):
                shutil.rmtree(args.bus_dir, ignore_errors=True)
            for s, h in old_handlers.items():
                signal.signal(s, h)
            os.sched_setaffinity(0, own_cpus)
    bad = {n: c for n, c in exits.items() if c not in (0, None, -signal.SIGINT)}
    if status in (exit_codes.OK, exit_codes.SAFE_STOPPED) and bad:
        print(f'bringup: node(s) exited uncleanly: {bad}', file=sys.stderr)
        status = exit_codes.NODE_FAILED
    return status


def main(argv=None) -> int:
    args = parse_args(argv)
    temporary = args.log_dir is None
    if temporary:
        args.log_dir = tempfile.mkdtemp(prefix='delta_bringup_')
    status = run(args)
    # the last line says where the node logs are (or that a temporary folder was cleaned up)
    if temporary and status == 0 and not args.keep_logs:
        shutil.rmtree(args.log_dir, ignore_errors=True)
        print(f'bringup: run succeeded, node logs removed ({args.log_dir}; --keep-logs keeps them)', file=sys.stderr)
    else:
        print(f'bringup: node logs in {args.log_dir}', file=sys.stderr)
    return status


if __name__ == '__main__':
    sys.exit(main())

"""ROS 2 node ``delta_controller``: PD / SMC / FOSMC computed-torque control.

Subscribes to ``/joint_states`` (sensor_msgs/JointState) and ``/delta/reference``
(delta_msgs/TrackingReferenceChunk, samples ahead of time); publishes
``/effort_controller/commands``
(std_msgs/Float64MultiArray, N m) and ``/delta/controller_state``
(delta_msgs/ControllerState).

Parameters (``ros2 param set /delta_controller controller_type smc``):
``controller_type``: any installed law (pd, smc, fosmc, sta, plug-ins: delta_control.law_api), switchable while running (bumpless:
the fractional memory is shared by all laws); gains ``pd.kp``, ``pd.kd``,
``smc.lam``, ``smc.ks``, ``smc.eta``, ``smc.switching``, ``smc.boundary``,
``fosmc.kp``, ``fosmc.alpha``, ``fosmc.ks``, ``fosmc.eta``,
``fosmc.switching``, ``fosmc.boundary``; ``stale_periods``, ``state_timeout_periods``. Read-only:
``mode`` (lockstep | realtime), ``period``, ``model`` (nominal | identified |
paper), ``model_file``, ``gains_file``, ``fractional_operator``. A refused
value leaves the old one in force and says why.

Tick: take the state, match the reference by its control-grid index
k = stamp / period (lockstep: exactly that sample, waiting for it if it has
not arrived; realtime: the newest one not after the state), compute,
saturate, publish. It never raises and never publishes NaN: NaN/inf or
wrong-length states, malformed reference chunks and non-finite reference
samples are dropped and counted;
a stale reference (older than ``stale_periods`` periods) gives zero effort
(lockstep) or no command at all (realtime: the plant's watchdog then gives zero
torque and puts the brakes on) and a warning; in realtime, no command goes out
before the first reference (not even a zero), and joint states that stop for
``state_timeout_periods`` periods (checked every WATCH_EVERY_PERIODS periods)
give a warning (the plant's watchdog holds the robot meanwhile). In lockstep it answers exactly one
command per state stamp (duplicates and out-of-order states are dropped).

A lifecycle node (delta_node_common.managed; docs/lifecycle.md): inactive, it sends
nothing (the plant's watchdog then holds the robot); a re-activation restarts the
memory at zero error and re-syncs the reference to the robot (delta_control.resync), so
its first torque is the model's computed torque. Health on ``/diagnostics`` at 1 Hz.
"""
from __future__ import annotations

import delta_node_common  # noqa: F401 - first: an incomplete install then ends in one clear line

import array
import math
import sys
import time

import numpy as np
import rclpy  # noqa: F401 - ROS node module
import yaml
from rclpy.parameter import Parameter
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray

from delta_node_common.main import run_node
from delta_node_common.managed import ERROR, OK, WARN, Diagnostics, ManagedNode, Window, worst
from delta_node_common.parameters import Param, declare
from delta_description import load_robot
from delta_description.names import CONTROLLER_NODE, CONTROLLER_STATE, EFFORT_COMMANDS, JOINT_STATES, REFERENCE
from delta_node_common.qos import stack_qos
from delta_node_common.realtime import DEFAULT_PRIORITY, PRIORITY_HELP
from delta_node_common.period_trace import COMMAND_SENT, STATE_TAKEN, PeriodTrace
from delta_node_common.throttle import ThrottledLogger
from delta_description.chunks import REFERENCE_LAYOUT, ChunkError, decode, stamp_ns
from delta_msgs.msg import ControllerState, TrackingReferenceChunk

from .core import BadSample, ControllerCore, LawFailed, check_vector, zero_output
from .fractional import OPERATORS
from . import law_api
from .gains import GainError
from .models import MODEL_KINDS, make_model
from .references import AnswerPolicy
from .resync import ReferenceResync

WATCH_EVERY_PERIODS = 10     # realtime: how often the joint-state timeout is checked (periods)

MODES = ('lockstep', 'realtime')

# the controller's parameters, written once (delta_node_common.parameters); the gains' come
# from each installed law's gains table (law_api) as <law>.<gain>
CONFIG_PARAMETERS = (
    Param('mode', 'lockstep', 'lockstep (answer each state by stamp) or realtime', choices=MODES),
    Param('period', 1e-3, 'control period', 's', low=1e-5, high=1.0),
    Param('model', 'nominal', "the controller's model of the robot", choices=MODEL_KINDS),
    Param('model_file', '', 'parameter file of the identified / paper model (written by delta_ident)'),
    Param('gains_file', '', 'YAML gains file, gains: {<law>: {<gain>: value}} (e.g. from scripts/tune_gains.py)'),
    Param('fractional_operator', 'oustaloup', 'Caputo operator: oustaloup (O(1)) or gl (full memory)',
          choices=tuple(sorted(OPERATORS))),
    Param('robot_file', '', 'robot YAML (empty: the reference robot)'),
    Param('rt_priority', DEFAULT_PRIORITY, PRIORITY_HELP, low=0, high=99),
)


def run_parameters(gains: dict | None = None) -> tuple:
    """The parameters that can be set while running; gains start at ``gains`` ({law: {gain: value}},
    default: the table's)."""
    laws = law_api.laws()
    table = [Param('controller_type', law_api.DEFAULT_LAW, 'active law (switchable while running; bumpless): any installed '
                   'law (delta_control.law_api)', settable=True, choices=tuple(laws))]
    for law, cls in laws.items():
        for g in cls.gains:
            value = (gains or {}).get(law, {}).get(g.name, g.default)
            table.append(Param(f'{law}.{g.name}', value if g.choices else float(value), g.description, g.unit,
                               settable=True, choices=g.choices, low=g.low, high=g.high, open_low=g.open_low,
                               open_high=g.open_high))
    table += [
        Param('stale_periods', 3, 'zero effort when the matching reference is older than this', 'periods',
              settable=True, low=1, high=1_000_000),
        Param('resync_time', 0.5, 'on re-activation, blend from the robot back to the reference over this long '
              '(delta_control.resync)', 's', settable=True, low=0.0, high=60.0),
        Param('diagnostics.tick_warn', 0.5, 'WARN when a tick of the last second took longer than this fraction '
              'of the period', settable=True, low=0.0, open_low=True, high=100.0),
        Param('diagnostics.error_warn', 0.05, 'WARN when the largest joint tracking error of the last second '
              'exceeds this', 'rad', settable=True, low=0.0, open_low=True, high=10.0),
        Param('state_timeout_periods', 100, "realtime: zero effort when no joint state came for this long (the "
              "plant's own watchdog covers short gaps; scheduling jitter of a few ms is normal)", 'periods',
              settable=True, low=1, high=1_000_000),
    ]
    return tuple(table)


def gain_parameters() -> dict[str, tuple[str, str]]:
    """{'<law>.<gain>': (law, gain)} of every installed law."""
    return {f'{law}.{g.name}': (law, g.name) for law, cls in law_api.laws().items() for g in cls.gains}


def load_gains_file(path: str) -> dict:
    """{law: {gain: value}} from a YAML gains file (as written by scripts/tune_gains.py)."""
    with open(path) as fh:
        data = yaml.safe_load(fh)
    gains = data.get('gains', data) if isinstance(data, dict) else None
    if not isinstance(gains, dict):
        raise ValueError(f'gains file {path} must map controller types to gains')
    return gains


class ControllerNode(ManagedNode):
    def __init__(self):
        super().__init__(CONTROLLER_NODE)
        self._say = ThrottledLogger(self.log)     # throttled lines, written by the log relay's thread
        self._trace = PeriodTrace.from_env(CONTROLLER_NODE)   # DELTA_TRACE_DIR: scripts/period_trace.py
        for line in law_api.load_errors():      # a law that did not load is named; the others run
            self.get_logger().error(line)
        self._gain_parameters = gain_parameters()
        config = declare(self, CONFIG_PARAMETERS)
        self.mode = config['mode']
        self.period = float(config['period'])
        self.rt_priority = config['rt_priority'] if self.mode == 'realtime' else 0   # main() applies it
        # the robot, the model and the gains are read here, not at configure: the gains' parameters
        # are declared with the file's values and validated by the laws they build
        self.robot = load_robot(config['robot_file'] or None)
        self.model = make_model(self.robot, config['model'], config['model_file'] or None)
        file_gains = load_gains_file(config['gains_file']) if config['gains_file'] else None
        self.core = ControllerCore(self.robot, self.period, law_api.DEFAULT_LAW, gains=file_gains, model=self.model,
                                   operator=config['fractional_operator'])
        self.switches = 0
        self.period_ns = int(round(self.period * 1e9))
        # which state to answer with which reference, and when: a ROS-free policy (stale_periods set below)
        self.policy = AnswerPolicy(self.period_ns, self.mode, stale_periods=1)
        self.resync = ReferenceResync()
        # one path for start-up values and run-time sets: checked by the table and the gains'
        # laws (on_set), applied after they were accepted (post_set)
        self.add_post_set_parameters_callback(self._apply_parameters)
        running = declare(self, run_parameters(self.core.gains), extra_check=self._check_gains)
        self._apply_parameters([Parameter(n, value=v) for n, v in running.items()])
        self.activations = 0
        self.resync_pending = False
        self.law_failures = 0
        self._window = Window()             # the diagnostics' counts of rare events
        self._ticks, self._tick_seconds, self._max_tick, self._max_error = 0, 0.0, 0.0, 0.0
        self.last_error = np.zeros(3)
        Diagnostics(self, 'controller', self._diagnostics)

    def configure(self) -> None:
        self.state_outage_said = False
        self.last_state_wall = None
        self.dropped_state = 0
        self.commanded = False              # a command has been sent (the state watchdog then acts)
        self.dropped_reference = 0
        self.policy = AnswerPolicy(self.period_ns, self.mode, stale_periods=self.get_parameter('stale_periods').value)
        self.core.reset()
        self.activations = 0
        self._cmd = Float64MultiArray()
        self._st = ControllerState()
        self._st.header.frame_id = self.robot.base_frame
        self.pub_cmd = self.publisher(Float64MultiArray, EFFORT_COMMANDS, stack_qos(EFFORT_COMMANDS, publisher=True))
        self.pub_state = self.publisher(ControllerState, CONTROLLER_STATE, stack_qos())
        # realtime: only the newest state is worth an answer; after this process was descheduled a
        # queue of older ones would make every later answer late (a skipped state is a deadline miss)
        state_qos = stack_qos()
        if self.mode == 'realtime':
            state_qos.depth = 1
        self.subscription(JointState, JOINT_STATES, self._on_state, state_qos)
        # the reference stream is taken from its start, also when this node started late
        self.subscription(TrackingReferenceChunk, REFERENCE, self._on_reference, stack_qos(topic=REFERENCE))
        if self.mode == 'realtime':
            # a 100-period outage is seen within a tenth of it: no need for a wake-up every period
            self.timer(self.period * WATCH_EVERY_PERIODS, self._watch_state)
        self.get_logger().info(f'{self.mode} controller up (configured): {self.core.controller_type}, '
                               f'model {self.model.name}')

    def activate(self) -> None:
        # joining a run under way (a re-activation, a late start) is bumpless: the memory restarts
        # at zero error and the reference is re-synced to the robot at the first state
        # (delta_control.resync); a run's start (t = 0) is the paper's (at rest at the first pose)
        self.activations += 1
        self.resync_pending = True          # decided at the first state: re-sync unless it is t = 0
        self.commanded = False
        self.state_outage_said = False
        self.last_state_wall = None

    def deactivate(self) -> None:
        """Stop commanding (the plant's watchdog then holds the robot: zero torque, then brakes)."""
        self.resync.start_ns = None

    # -- parameters --------------------------------------------------------------
    def _staged_gains(self, params) -> dict:
        staged: dict = {}
        names = self._gain_parameters
        for p in params:
            if p.name in names:
                law, key = names[p.name]
                staged.setdefault(law, {})[key] = p.value
        return staged

    def _check_gains(self, params) -> str | None:
        """All gain changes of one set together, built into their laws (and so validated)."""
        try:
            for law, changes in self._staged_gains(params).items():
                self.core.validated_law(law, **changes)
        except GainError as exc:
            return str(exc)
        return None

    def _apply_parameters(self, params) -> None:
        for law, changes in self._staged_gains(params).items():
            self.core.set_gains(law, **changes)
        for p in params:
            if p.name == 'controller_type' and p.value != self.core.controller_type:
                self.core.set_controller_type(p.value)
                self.switches += 1
                self.log.info(f'controller_type -> {p.value} (bumpless: memory kept)')
            elif p.name == 'stale_periods':
                self.policy.stale_periods = p.value
            elif p.name == 'state_timeout_periods':
                self.state_timeout_periods = p.value
            elif p.name == 'resync_time':
                self.resync.duration_s = p.value

    # -- inputs ------------------------------------------------------------------------
    def _state_vectors(self, msg: JointState):
        names = list(msg.name)
        perm = None
        if names:
            if names != self._names:
                if sorted(names) != sorted(self.robot.joint_names):
                    raise BadSample(f'joint names {names} do not match the robot {list(self.robot.joint_names)}')
                self._names = names
                self._perm = [names.index(n) for n in self.robot.joint_names]
            perm = self._perm
        pos, vel = np.asarray(msg.position, float), np.asarray(msg.velocity, float)
        if pos.shape != (3,) or vel.shape != (3,):
            raise BadSample(f'joint state: expected 3 positions and 3 velocities, got {pos.size} and {vel.size}')
        if perm is not None:
            pos, vel = pos[perm], vel[perm]
        return check_vector(pos, 'joint position'), check_vector(vel, 'joint velocity')

    _names: list | None = None
    _perm: list | None = None

    def _on_state(self, msg: JointState) -> None:
        if not self.active:
            return                          # inactive: no command at all
        t = stamp_ns(msg.header.stamp)
        if self._trace:
            self._trace.mark(STATE_TAKEN, t // self.period_ns)
        try:
            q, qd = self._state_vectors(msg)
        except BadSample as exc:
            self._drop_state(str(exc))
            return
        reason = self.policy.offer_state(t, q, qd)
        if reason:
            self._drop_state(reason)
            return
        self.last_state_wall = time.monotonic()
        self.state_outage_said = False
        self._serve()

    def _on_reference(self, msg: TrackingReferenceChunk) -> None:
        try:
            bad = self.policy.add_reference(decode(msg, REFERENCE_LAYOUT))
        except ChunkError as exc:
            self.dropped_reference += 1
            self._window.add('dropped references')
            self._say.warn('dropped reference', f'dropped reference chunk (#{self.dropped_reference} dropped): {exc}')
            return
        if bad:
            self.dropped_reference += bad
            self._window.add('dropped references', bad)
            self._say.warn('bad reference', f'dropped {bad} non-finite reference sample(s) '
                                            f'({self.dropped_reference} dropped so far)')
        self._serve()

    def _law_failed(self, why: str, answer):
        """The safe output (the model's gravity torque at the measured pose) in place of the law's;
        one line naming the law and why (throttled); controller_type can be switched meanwhile."""
        self.law_failures += 1
        self._window.add('law failures')
        self._say.error(f'law {self.core.controller_type} failed', f'{why}: sending the safe output (gravity torque) instead; switch '
                                      'controller_type to another law to go on', every_s=5.0)
        out = self.core.safe_output(answer.q, answer.qd)
        self._safe = out
        return out

    def _is_safe(self, out) -> bool:
        return out is getattr(self, '_safe', None)

    def _drop_state(self, why: str) -> None:
        self.dropped_state += 1
        self._window.add('dropped states')
        self._say.warn('dropped state', f'dropped state #{self.dropped_state}: {why}')

    # -- the tick -------------------------------------------------------------------------
    def _serve(self) -> None:
        if not self.active:
            return
        answer = self.policy.next_answer()
        if answer is None:
            if self.policy.waiting_for_first_reference:
                # realtime, before the first reference: no command at all, so that the plant keeps
                # its brakes on (it starts with the first command) instead of falling under zero torque
                self._say.info('first reference', 'waiting for the first reference: no command yet', math.inf)
            return
        if answer.stale:
            if self.mode == 'realtime':
                # no command: the plant's watchdog gives zero torque, then the brakes (a zero command
                # would count as a fresh one and keep the brakes off while the arm falls)
                self._say.warn('stale reference', f'no current reference for t = {answer.t_ns * 1e-9:.3f} s: '
                                                  'no command (the plant brakes)')
                return
            self._say.warn('stale reference', f'no current reference for t = {answer.t_ns * 1e-9:.3f} s: zero effort')
            self._publish(answer.t_ns, zero_output(), None)
            return
        ref = answer.reference
        q_d, qd_d, qdd_d = ref[1], ref[2], ref[3]
        if self.resync_pending:             # the first tick after an activation (activate())
            self.resync_pending = False
            if answer.t_ns > 0:             # joining a run under way: bumpless, from the robot's state
                self.core.reset()
                self.resync.start(answer.t_ns, answer.q, answer.qd, q_d, qd_d)
        if self.resync.start_ns is not None:        # a blend under way (ReferenceResync.active)
            q_d, qd_d, qdd_d = self.resync.apply(answer.t_ns, q_d, qd_d, qdd_d)
        started, started_cpu = time.perf_counter(), time.thread_time()
        try:
            out = self.core.compute(answer.q, answer.qd, q_d, qd_d, qdd_d)
        except LawFailed as exc:
            out = self._law_failed(str(exc), answer)
        except BadSample as exc:
            self._drop_state(str(exc))
            out = zero_output()
        tick_s = time.perf_counter() - started
        if tick_s > self.period and not self._is_safe(out):
            # the law's own CPU time, not the wall clock: a process descheduled on a busy machine is
            # not a slow law (and its torque is as good as ever)
            cpu_s = time.thread_time() - started_cpu
            if cpu_s > self.period:
                slow = (f'law {self.core.controller_type} took {cpu_s * 1e3:.2f} ms of CPU, longer than the period '
                        f'{self.period * 1e3:.2f} ms')
                if self.mode == 'realtime':
                    # its torque is late and the next one may be too
                    out = self._law_failed(slow, answer)
                else:
                    # lockstep waits for it: the torque is on time, and the run stays the same run on a
                    # loaded machine (a garbage collection or a stolen CPU also counts as thread time)
                    self._say.warn(f'law {self.core.controller_type} slow', f'{slow}: too slow for realtime',
                                   every_s=5.0)
        # the diagnostics' window, in plain floats (this is the 1 kHz path)
        self._ticks += 1
        self._tick_seconds += tick_s
        if tick_s > self._max_tick:
            self._max_tick = tick_s
        e0, e1, e2 = out.e.tolist()
        error = max(abs(e0), abs(e1), abs(e2))
        if error > self._max_error:
            self._max_error = error
        self._publish(answer.t_ns, out, ref[0])

    def _publish(self, t: int, out, k_ref) -> None:
        cmd = self._cmd                   # one object refilled each tick (publish copies it)
        cmd.data = array.array('d', out.tau.tobytes())
        self.pub_cmd.publish(cmd)
        self.commanded = True
        if self._trace:
            self._trace.mark(COMMAND_SENT, t // self.period_ns)
        st = self._st                     # one object refilled each tick (publish copies it)
        st.header.stamp.sec, st.header.stamp.nanosec = divmod(t, 1_000_000_000)
        st.controller_type = self.core.controller_type
        # float64 (3,) arrays go into float64[3] fields without conversion
        st.error, st.error_rate = out.e, out.edot
        st.sliding_surface, st.fractional_term = out.s, out.frac
        st.effort, st.saturated = out.tau, out.saturated.tolist()
        # zero: no reference was used
        st.reference_stamp.sec, st.reference_stamp.nanosec = \
            divmod(k_ref * self.period_ns, 1_000_000_000) if k_ref is not None else (0, 0)
        st.dropped_state, st.dropped_reference = self.dropped_state, self.dropped_reference
        self.pub_state.publish(st)

    def _watch_state(self) -> None:
        if self.last_state_wall is None or not self.commanded:
            # nothing sent yet, nothing to zero: a zero now would release the realtime plant's
            # brakes before the first reference (it starts with the first command)
            return
        if time.monotonic() - self.last_state_wall > self.state_timeout_periods * self.period:
            # once per outage (a state taken ends it: _on_state), and no more often than once a
            # second: an outage that starts inside that second is said when the second is over
            if not self.state_outage_said and self._say.due('states stopped', 1.0):
                self.state_outage_said = True
                self.log.warn('joint states stopped: no command until they resume')


    # -- diagnostics ---------------------------------------------------------------------
    def _diagnostics(self):
        window = self._window.take()
        ticks, tick_seconds, max_tick, max_error = self._ticks, self._tick_seconds, self._max_tick, self._max_error
        self._ticks, self._tick_seconds, self._max_tick, self._max_error = 0, 0.0, 0.0, 0.0
        values = {'controller type': self.core.controller_type, 'mode': self.mode, 'ticks': ticks,
                  'mean tick time (s)': tick_seconds / max(ticks, 1), 'max tick time (s)': max_tick,
                  'max tracking error (rad)': max_error,
                  'dropped states': getattr(self, 'dropped_state', 0),
                  'dropped references': getattr(self, 'dropped_reference', 0), 'switches': self.switches,
                  'law failures': self.law_failures}
        if not self.active:
            return OK, self.state, values
        tick_limit = self.get_parameter('diagnostics.tick_warn').value * self.period
        error_limit = self.get_parameter('diagnostics.error_warn').value
        return worst((ERROR, f'law {self.core.controller_type} failed {window["law failures"]:.0f} time(s): '
                      'safe output') if window.get('law failures') else (OK, ''),
                     (WARN, f'a tick took {values["max tick time (s)"] * 1e3:.2f} ms')
                     if values['max tick time (s)'] > tick_limit else (OK, ''),
                     (WARN, f'tracking error {values["max tracking error (rad)"]:.3f} rad')
                     if values['max tracking error (rad)'] > error_limit else (OK, ''),
                     (ERROR if not ticks else WARN, f'dropped {window["dropped states"]:.0f} state(s)')
                     if window.get('dropped states') else (OK, ''),
                     (WARN, f'dropped {window["dropped references"]:.0f} reference sample(s)')
                     if window.get('dropped references') else (OK, '')) + (values,)


def main(args=None) -> int:
    return run_node(ControllerNode, CONTROLLER_NODE, args)


if __name__ == '__main__':
    sys.exit(main())

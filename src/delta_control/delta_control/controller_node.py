"""ROS 2 node ``delta_controller``: PD / SMC / FOSMC computed-torque control.

Subscribes to ``/joint_states`` (sensor_msgs/JointState) and ``/delta/reference``
(delta_msgs/TrackingReferenceChunk, samples ahead of time); publishes
``/effort_controller/commands``
(std_msgs/Float64MultiArray, N m) and ``/delta/controller_state``
(delta_msgs/ControllerState).

Parameters (``ros2 param set /delta_controller controller_type smc``):
``controller_type`` in {pd, smc, fosmc}, switchable while running (bumpless:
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
a stale reference (older than ``stale_periods`` periods) gives zero effort and
a warning; in realtime, no command goes out before the first reference (not
even a zero), and once commands go out, joint states that stop for
``state_timeout_periods`` periods (checked every WATCH_EVERY_PERIODS periods)
give one zero command and a warning (short gaps are the plant watchdog's
business). In lockstep it answers exactly one
command per state stamp (duplicates and out-of-order states are dropped).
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
from rclpy.node import Node
from rclpy.parameter import Parameter
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray

from delta_node_common.main import run_node
from delta_node_common.parameters import Param, declare
from delta_description import load_robot
from delta_description.names import CONTROLLER_NODE, CONTROLLER_STATE, CONTROLLER_TYPES, EFFORT_COMMANDS, JOINT_STATES, REFERENCE
from delta_node_common.qos import stack_qos
from delta_node_common.period_trace import COMMAND_SENT, STATE_TAKEN, PeriodTrace
from delta_node_common.throttle import ThrottledLogger
from delta_description.chunks import REFERENCE_LAYOUT, ChunkError, decode, stamp_ns
from delta_msgs.msg import ControllerState, TrackingReferenceChunk

from .core import BadSample, ControllerCore, check_vector, zero_output
from .fractional import OPERATORS
from .gains import DEFAULT_GAINS, GAINS, GainError
from .models import MODEL_KINDS, make_model
from .references import AnswerPolicy

WATCH_EVERY_PERIODS = 10     # realtime: how often the joint-state timeout is checked (periods)

MODES = ('lockstep', 'realtime')

# the controller's parameters, written once (delta_node_common.parameters); the gains' come
# from the gains table (gains.GAINS) as <law>.<gain>
CONFIG_PARAMETERS = (
    Param('mode', 'lockstep', 'lockstep (answer each state by stamp) or realtime', choices=MODES),
    Param('period', 1e-3, 'control period', 's', low=1e-5, high=1.0),
    Param('model', 'nominal', "the controller's model of the robot", choices=MODEL_KINDS),
    Param('model_file', '', 'parameter file of the identified / paper model (written by delta_ident)'),
    Param('gains_file', '', 'YAML gains file, gains: {<law>: {<gain>: value}} (e.g. from scripts/tune_gains.py)'),
    Param('fractional_operator', 'oustaloup', 'Caputo operator: oustaloup (O(1)) or gl (full memory)',
          choices=tuple(sorted(OPERATORS))),
    Param('robot_file', '', 'robot YAML (empty: the reference robot)'),
)


def run_parameters(gains: dict | None = None) -> tuple:
    """The parameters that can be set while running; gains start at ``gains`` ({law: {gain: value}},
    default: the table's)."""
    gains = gains or DEFAULT_GAINS
    table = [Param('controller_type', 'fosmc', 'active law (switchable while running; bumpless)', settable=True,
                   choices=CONTROLLER_TYPES)]
    for law, specs in GAINS.items():
        for g in specs:
            value = gains[law][g.name]
            table.append(Param(f'{law}.{g.name}', value if g.choices else float(value), g.description, g.unit,
                               settable=True, choices=g.choices, low=g.low, high=g.high, open_low=g.open_low,
                               open_high=g.open_high))
    table += [
        Param('stale_periods', 3, 'zero effort when the matching reference is older than this', 'periods',
              settable=True, low=1, high=1_000_000),
        Param('state_timeout_periods', 100, "realtime: zero effort when no joint state came for this long (the "
              "plant's own watchdog covers short gaps; scheduling jitter of a few ms is normal)", 'periods',
              settable=True, low=1, high=1_000_000),
    ]
    return tuple(table)


GAIN_PARAMETERS = {f'{law}.{g.name}': (law, g.name) for law, specs in GAINS.items() for g in specs}


def load_gains_file(path: str) -> dict:
    """{law: {gain: value}} from a YAML gains file (as written by scripts/tune_gains.py)."""
    with open(path) as fh:
        data = yaml.safe_load(fh)
    gains = data.get('gains', data) if isinstance(data, dict) else None
    if not isinstance(gains, dict):
        raise ValueError(f'gains file {path} must map controller types to gains')
    return gains


class ControllerNode(Node):
    def __init__(self):
        super().__init__(CONTROLLER_NODE)
        self._say = ThrottledLogger(self.get_logger())     # throttled lines without rclpy's per-call cost
        self._trace = PeriodTrace.from_env(CONTROLLER_NODE)   # DELTA_TRACE_DIR: scripts/period_trace.py
        config = declare(self, CONFIG_PARAMETERS)
        self.mode = mode = config['mode']
        self.period = float(config['period'])
        self.robot = load_robot(config['robot_file'] or None)
        model = make_model(self.robot, config['model'], config['model_file'] or None)
        file_gains = load_gains_file(config['gains_file']) if config['gains_file'] else None
        self.core = ControllerCore(self.robot, self.period, 'fosmc', gains=file_gains, model=model,
                                   operator=config['fractional_operator'])
        self.switches = 0
        self.period_ns = int(round(self.period * 1e9))
        # which state to answer with which reference, and when: a ROS-free policy (stale_periods set below)
        self.policy = AnswerPolicy(self.period_ns, self.mode, stale_periods=1)
        # one path for start-up values and run-time sets: checked by the table and the gains'
        # laws (on_set), applied after they were accepted (post_set)
        self.add_post_set_parameters_callback(self._apply_parameters)
        running = declare(self, run_parameters(self.core.gains), extra_check=self._check_gains)
        self._apply_parameters([Parameter(n, value=v) for n, v in running.items()])
        self.zeroed_for_stale_state = False

        self.last_state_wall = None
        self.dropped_state = 0
        self.commanded = False              # a command has been sent (the state watchdog then acts)
        self.dropped_reference = 0

        self._cmd = Float64MultiArray()
        self._st = ControllerState()
        self._st.header.frame_id = self.robot.base_frame
        self.pub_cmd = self.create_publisher(Float64MultiArray, EFFORT_COMMANDS, stack_qos())
        self.pub_state = self.create_publisher(ControllerState, CONTROLLER_STATE, stack_qos())
        # realtime: only the newest state is worth an answer; after this process was descheduled a
        # queue of older ones would make every later answer late (a skipped state is a deadline miss)
        state_qos = stack_qos(latched=False)
        if self.mode == 'realtime':
            state_qos.depth = 1
        self.create_subscription(JointState, JOINT_STATES, self._on_state, state_qos)
        # the reference stream is taken from its start, also when this node started late
        self.create_subscription(TrackingReferenceChunk, REFERENCE, self._on_reference,
                                 stack_qos(topic=REFERENCE))
        if self.mode == 'realtime':
            # a 100-period outage is seen within a tenth of it: no need for a wake-up every period
            self.create_timer(self.period * WATCH_EVERY_PERIODS, self._watch_state)
        self.get_logger().info(f'{mode} controller up: {self.core.controller_type}, model {model.name}')

    # -- parameters --------------------------------------------------------------
    def _staged_gains(self, params) -> dict:
        staged: dict = {}
        for p in params:
            if p.name in GAIN_PARAMETERS:
                law, key = GAIN_PARAMETERS[p.name]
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
                self.get_logger().info(f'controller_type -> {p.value} (bumpless: memory kept)')
            elif p.name == 'stale_periods':
                self.policy.stale_periods = p.value
            elif p.name == 'state_timeout_periods':
                self.state_timeout_periods = p.value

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
        self._serve()

    def _on_reference(self, msg: TrackingReferenceChunk) -> None:
        try:
            bad = self.policy.add_reference(decode(msg, REFERENCE_LAYOUT))
        except ChunkError as exc:
            self.dropped_reference += 1
            self._say.warn('dropped reference', f'dropped reference chunk (#{self.dropped_reference} dropped): {exc}')
            return
        if bad:
            self.dropped_reference += bad
            self._say.warn('bad reference', f'dropped {bad} non-finite reference sample(s) '
                                            f'({self.dropped_reference} dropped so far)')
        self._serve()

    def _drop_state(self, why: str) -> None:
        self.dropped_state += 1
        self._say.warn('dropped state', f'dropped state #{self.dropped_state}: {why}')

    # -- the tick -------------------------------------------------------------------------
    def _serve(self) -> None:
        answer = self.policy.next_answer()
        if answer is None:
            if self.policy.waiting_for_first_reference:
                # realtime, before the first reference: no command at all, so that the plant keeps
                # its brakes on (it starts with the first command) instead of falling under zero torque
                self._say.info('first reference', 'waiting for the first reference: no command yet', math.inf)
            return
        if answer.stale:
            self._say.warn('stale reference', f'no current reference for t = {answer.t_ns * 1e-9:.3f} s: zero effort')
            self._publish(answer.t_ns, zero_output(), None)
            return
        ref = answer.reference
        try:
            out = self.core.compute(answer.q, answer.qd, ref[1], ref[2], ref[3])
        except BadSample as exc:
            self._drop_state(str(exc))
            out = zero_output()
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
            if not self.zeroed_for_stale_state:       # once per outage: the plant's watchdog does the rest
                self.zeroed_for_stale_state = True
                self._say.warn('states stopped', 'joint states stopped: zero effort')
                cmd = Float64MultiArray()
                cmd.data = [0.0, 0.0, 0.0]
                self.pub_cmd.publish(cmd)
        else:
            self.zeroed_for_stale_state = False


def main(args=None) -> int:
    return run_node(ControllerNode, CONTROLLER_NODE, args)


if __name__ == '__main__':
    sys.exit(main())

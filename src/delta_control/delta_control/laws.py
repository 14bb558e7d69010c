r"""The built-in computed-torque control laws: PD, SMC, fractional-order SMC (FOSMC) and
super-twisting SMC (STA, :class:`~delta_control.laws.STALaw`), and the law interface they share
(:class:`~delta_control.laws.ComputedTorqueLaw`).

Notation (all joint vectors shape (3,), SI): :math:`e = \theta - \theta_d` (rad),
:math:`\dot e = \dot\theta - \dot\theta_d` (rad/s); M, C, G from the law's model
at the measured :math:`\theta, \dot\theta`; :math:`\tau` in N m, saturated at
the effort limit (flagged per joint).

**PD** (computed torque, the paper's baseline):

.. math:: \tau = M(\ddot\theta_d - K_d\dot e - K_p e) + C\dot\theta + G

**FOSMC** (paper Eq. 20-23, signs derived for :math:`e = \theta - \theta_d`):
surface :math:`s = \dot e + D^\alpha e + K_p e` (rad/s), reference velocity
:math:`\dot\theta_r = \dot\theta_d - D^\alpha e - K_p e`, so that
:math:`s = \dot\theta - \dot\theta_r`, and

.. math:: \tau = M(\ddot\theta_d - D^{\alpha+1}e - K_p\dot e)
               + C(\dot\theta_d - D^\alpha e - K_p e) + G - K_s s - \eta\,\mathrm{sw}(s)

With the plant :math:`M\ddot\theta + C\dot\theta + G + \tau_d = \tau` and
:math:`V = \tfrac12 s^TMs`, the skew symmetry of :math:`\dot M - 2C` gives
:math:`\dot V = s^T(M\dot s + Cs) = s^T(-K_s s - \eta\,\mathrm{sw}(s) - \tau_d)
\le -s^TK_ss` whenever :math:`\eta_i \ge |\tau_{d,i}|` and sw = sign. The
paper's Eq. 22-23 carry + on every feedback term, which is this law for
:math:`e = \theta_d - \theta`, and the wrong sign (positive feedback) for the
:math:`e = \theta - \theta_d` it states. See docs/control.md.

**SMC**: the same law with :math:`D^\alpha e \equiv 0` and :math:`K_p = \lambda`.

``sw`` is ``sign`` (the paper), ``sat`` (boundary layer of width phi rad/s)
or ``tanh`` (tanh(s/phi)).

Laws hold only constants; the changing state (the fractional operator's
memory) is a :class:`TrackingMemory` that the caller owns and that every law
updates every tick, so that a switch between laws carries it over.
"""
from __future__ import annotations

import dataclasses
import math

import numpy as np

from delta_description.terms import raise_terms_error

from . import kernel, tick_core
from .fractional import Oustaloup, make_operator
from .gains import BOUNDARY, ETA, KS, SWITCHING_GAIN, Gain, GainError
from .models import JointSpaceModel, LumpedModel


_warm: set = set()


def warm_up(compiled_tick=None) -> None:
    """Load (or, after a change, compile) a law's compiled tick now (default: FOSMC's), not in a first
    control period (a controller node would otherwise miss its first deadlines by the compilation time)."""
    compiled_tick = compiled_tick or kernel.fosmc_tick
    if compiled_tick in _warm:
        return
    from delta_description import DeltaDynamics, load_robot
    geometry, params = kernel.model_arrays(DeltaDynamics(load_robot()))
    op = Oustaloup(0.5, 1e-3, 3)
    q = np.array([0.3, 0.3, 0.3])
    z = np.zeros(3)
    compiled_tick(geometry, params, np.ones((3, 3)), 1, 0.02, 10.0, q, z, q, z, z, *op.modal_state(),
                  np.zeros((1, 3)), np.empty((kernel.OUT_ROWS, 3)))
    _warm.add(compiled_tick)

@dataclasses.dataclass(frozen=True)
class LawOutput:
    tau: np.ndarray            # commanded torque after saturation, N m
    tau_raw: np.ndarray        # what the law asked for, N m
    saturated: np.ndarray      # bool per joint
    e: np.ndarray              # rad
    edot: np.ndarray           # rad/s
    s: np.ndarray              # sliding surface, rad/s
    frac: np.ndarray           # D^alpha e, rad/s^alpha (zeros for pd/smc)


class TrackingMemory:
    """The state a law carries between ticks: the fractional operator of e. Only this class
    changes it (:meth:`TrackingMemory.update`, or :meth:`TrackingMemory.compiled_tick` for the fused compiled tick).

    ``alpha`` and ``operator`` ('oustaloup' O(1), or 'gl' full memory) fix the
    operator; :meth:`TrackingMemory.update` must be called once per tick with the current
    error (every law does). :meth:`TrackingMemory.reset` forgets everything (start of a run).
    """

    def __init__(self, period: float, alpha: float = 0.5, operator: str = 'oustaloup'):
        self.period = float(period)
        self.operator_kind = operator
        self.alpha = float(alpha)
        self.op = make_operator(operator, self.alpha, self.period, 3)
        self.frac = np.zeros(3)
        self.dfrac = np.zeros(3)
        self.ticks = 0

    def reset(self) -> None:
        self.op.reset()
        self.frac = np.zeros(3)
        self.dfrac = np.zeros(3)
        self.ticks = 0

    def set_alpha(self, alpha: float) -> None:
        """Change the order; the full-memory GL operator replays its history, Oustaloup restarts at e(now)."""
        if alpha == self.alpha:
            return
        if hasattr(self.op, 'with_alpha'):
            self.op = self.op.with_alpha(alpha)
        else:
            self.op = make_operator(self.operator_kind, alpha, self.period, 3)
        self.alpha = float(alpha)

    def update(self, e: np.ndarray) -> None:
        self.frac, self.dfrac = self.op.update(e)
        self.ticks += 1

    def compiled_tick(self, compiled_tick, kernel_args, state, q, qd, q_d, qd_d, qdd_d) -> np.ndarray:
        """One fused compiled tick (a law's ``compiled_tick``: model, this memory's Oustaloup
        update, the law with the constants ``kernel_args`` and its ``state``); the (9, 3) output
        rows (tick_core). A pose the model rejects raises before the memory changes
        (WorkspaceError / SingularityError)."""
        q = np.asarray(q, float)
        out = np.empty((tick_core.OUT_ROWS, 3))
        status = compiled_tick(*kernel_args, q, np.asarray(qd, float), np.asarray(q_d, float),
                               np.asarray(qd_d, float), np.asarray(qdd_d, float), *self.op.modal_state(), state, out)
        if status:
            raise_terms_error(status, out[0, 0], q)
        self.frac, self.dfrac = out[tick_core.MEM_FRAC], out[tick_core.MEM_DFRAC]
        self.ticks += 1
        return out


class ComputedTorqueLaw:
    """A control law of the stack: the interface every law implements (delta_control.law_api).

    Subclasses declare ``name``, ``gains`` (their gains table), ``law_output`` (their torque as a
    law function, run as Python) and optionally ``compiled_tick`` / ``compiled_period``,
    ``state_rows``, ``memory_order_gain``, ``colour``; and :meth:`ComputedTorqueLaw.gain_rows`, the (k, 3) rows of
    gains the law function reads. Laws hold only constants: new gains, new law. Built with
    keyword gains (the table's defaults for the missing ones; unknown names and values outside
    the table's ranges are refused, GainError).
    """

    name = 'base'
    gains: tuple = ()
    state_rows = 0                  # rows of (rows, 3) floats the law carries between ticks
    memory_order_gain = None        # its gain that sets the shared fractional memory's order
    colour = ''                     # figure colour ('' : law_api.PALETTE by position)
    law_output = None               # the law function (tick_core), run as Python
    compiled_tick = None            # the same fused with model and memory, compiled (as kernel.fosmc_tick)
    compiled_period = None          # ... and the offline runner's period (kernel.fused_period)

    def __init__(self, model: JointSpaceModel, effort_limit: float, **gains):
        if not (math.isfinite(effort_limit) and effort_limit > 0):
            raise GainError(f'effort_limit must be > 0 N m, got {effort_limit}')
        self.model = model
        self.effort_limit = float(effort_limit)
        unknown = sorted(set(gains) - {g.name for g in self.gains})
        if unknown:
            raise GainError(f'{self.name}: unknown gain(s) {", ".join(unknown)}; valid: '
                            f'{", ".join(g.name for g in self.gains)}')
        self.values = {g.name: g.check(gains.get(g.name, g.default), self.name) for g in self.gains}
        self.switching = self.values.get('switching', 'sat')
        boundary = self.values.get('boundary')
        self.boundary = float(boundary[0]) if boundary is not None else 1.0
        # the order the shared memory must have (read every tick: computed once)
        self._order = (float(self.values[self.memory_order_gain][0]) if self.memory_order_gain is not None
                       else None)
        rows = np.array(self.gain_rows(), dtype=float).reshape(-1, 3)
        self._law_args = (rows, tick_core.SWITCH_IDS[self.switching], self.boundary, self.effort_limit)
        self._kernel_args = None
        self._compiled_tick = type(self).compiled_tick
        if self.compiled_tick is not None and isinstance(model, LumpedModel):
            geometry, params = kernel.model_arrays(model.dynamics)
            self._kernel_args = (geometry, params, *self._law_args)
            warm_up(type(self).compiled_tick)

    def __getattr__(self, name: str):
        # a gain by its table name (law.kp, law.eta): the values the law was built with
        values = self.__dict__.get('values')
        if values is not None and name in values:
            return values[name]
        raise AttributeError(f'{type(self).__name__!r} object has no attribute {name!r}')

    def gain_rows(self) -> list:
        """The (k, 3) gain rows the law function reads (default: the numeric gains in table order)."""
        return [self.values[g.name] for g in self.gains if not g.choices]

    @property
    def memory_order(self) -> float | None:
        """The order this law needs the shared fractional memory to have, or None."""
        return self._order

    def new_state(self) -> np.ndarray:
        """The law's own state at rest: zeros (max(state_rows, 1), 3)."""
        return np.zeros((max(self.state_rows, 1), 3))

    def step(self, memory: TrackingMemory, q, qd, q_d, qd_d, qdd_d, state=None) -> LawOutput:
        """One control tick. Inputs are (3,) arrays; the memory (and the law's ``state``, from
        :meth:`ComputedTorqueLaw.new_state`) are updated in place.

        Runs the law's compiled tick for the lumped model with an Oustaloup memory, else
        :meth:`ComputedTorqueLaw.step_reference`; the two agree to 1e-11 (test_kernel.py).
        """
        if state is None:
            state = self.new_state()
        if self._kernel_args is not None and isinstance(memory.op, Oustaloup):     # runs_compiled, inlined
            return self._step_compiled(memory, state, q, qd, q_d, qd_d, qdd_d)
        return self.step_reference(memory, q, qd, q_d, qd_d, qdd_d, state)

    def runs_compiled(self, memory: TrackingMemory) -> bool:
        """True when :meth:`ComputedTorqueLaw.step` runs the fused compiled tick: a compiled law, the lumped model, an Oustaloup memory."""
        return self._kernel_args is not None and isinstance(memory.op, Oustaloup)

    def runs_compiled_offline(self, memory: TrackingMemory) -> bool:
        """True when the offline runner can fuse whole periods (the law has a ``compiled_period``)."""
        return self.runs_compiled(memory) and type(self).compiled_period is not None

    def tick_arguments(self, memory: TrackingMemory) -> tuple:
        """The compiled tick's arguments around the sample, for a caller that fuses the tick into its
        own compiled loop (the offline runner): (model and law constants, memory arrays). Only
        when :meth:`ComputedTorqueLaw.runs_compiled`; GainError if the memory does not suit the law."""
        if not self.runs_compiled(memory):
            raise ValueError(f'law {self.name} does not run compiled with this model and memory')
        self._check_memory(memory)
        return self._kernel_args, memory.op.modal_state()

    def step_reference(self, memory: TrackingMemory, q, qd, q_d, qd_d, qdd_d, state=None) -> LawOutput:
        """The tick with any model and memory: the law function run as Python on the model's M, C, G;
        the definition the compiled tick is tested against."""
        self._check_memory(memory)
        if state is None:
            state = self.new_state()
        q, qd = np.asarray(q, float), np.asarray(qd, float)
        e = q - np.asarray(q_d, float)
        M, C, G = self.model.mcg(q, qd)          # first: a pose the model rejects leaves the memory as it was
        memory.update(e)
        out = np.empty((tick_core.OUT_ROWS, 3))
        M9 = tuple(float(M[i][j]) for i in range(3) for j in range(3))
        C9 = tuple(float(C[i][j]) for i in range(3) for j in range(3))
        type(self).law_output(*self._law_args, memory.period, M9, C9, tuple(map(float, G)), q, qd,
                              np.asarray(q_d, float), np.asarray(qd_d, float), np.asarray(qdd_d, float),
                              memory.frac, memory.dfrac, state, out)
        return self._output(out)

    @staticmethod
    def _output(out) -> LawOutput:
        R = tick_core
        return LawOutput(out[R.TAU], out[R.TAU_RAW], out[R.SATURATED] > 0.5, out[R.E], out[R.EDOT], out[R.S],
                         out[R.FRAC])

    def _step_compiled(self, memory, state, q, qd, q_d, qd_d, qdd_d) -> LawOutput:
        self._check_memory(memory)
        return self._output(memory.compiled_tick(self._compiled_tick, self._kernel_args, state, q, qd, q_d,
                                                 qd_d, qdd_d))

    def _check_memory(self, memory) -> None:
        """Raise GainError if the memory does not suit this law (its order is not the law's)."""
        order = self._order
        if order is not None and memory.alpha != order:
            raise GainError(f'memory has alpha = {memory.alpha}, law has {order}: call memory.set_alpha')


class PDLaw(ComputedTorqueLaw):
    r"""Computed-torque PD: tau = M(qdd_d - Kd edot - Kp e) + C qd + G.

    kp (1/s^2), kd (1/s): (3,) or scalars >= 0. Reported surface: s = edot + (Kp/Kd) e.
    """

    name = 'pd'
    gains = (Gain('kp', 81.6718, '1/s^2', 'position gain K_p (Table 2)', search=(1.0, 400.0)),
             Gain('kd', 27.2603, '1/s', 'velocity gain K_d (Table 2)', open_low=True, search=(1.0, 60.0)))
    colour = 'tab:green'
    law_output = staticmethod(tick_core.pd_output)
    compiled_tick = staticmethod(kernel.pd_tick)
    compiled_period = staticmethod(kernel.pd_period)

    def gain_rows(self):
        return [self.values['kp'], self.values['kd'], np.zeros(3)]


class SMCLaw(ComputedTorqueLaw):
    r"""Computed-torque SMC: s = edot + lambda e,
    tau = M(qdd_d - lambda edot) + C(qd_d - lambda e) + G - Ks s - eta sw(s).

    lam (1/s), ks (N m s/rad), eta (N m), boundary phi (rad/s).
    """

    name = 'smc'
    surface_gain = 'lam'        # the name of the surface gain in this law's table
    gains = (Gain('lam', 10.3064, '1/s', 'surface gain lambda: s = edot + lambda e (Table 2)', open_low=True,
                  search=(1.0, 100.0)), KS, ETA, SWITCHING_GAIN, BOUNDARY)
    colour = 'tab:blue'
    law_output = staticmethod(tick_core.smc_output)
    compiled_tick = staticmethod(kernel.smc_tick)
    compiled_period = staticmethod(kernel.smc_period)

    def gain_rows(self):
        return [self.values[self.surface_gain], self.values['ks'], self.values['eta']]

    @property
    def lam(self):
        return self.values[self.surface_gain]


class FOSMCLaw(SMCLaw):
    r"""Fractional-order SMC: s = edot + D^alpha e + Kp e (Eq. 20), law in the module docstring.

    kp (1/s), alpha in (0, 1), ks (N m s/rad), eta (N m), boundary phi (rad/s).
    The memory's order must equal alpha (the controller core keeps them equal).
    """

    name = 'fosmc'
    surface_gain = 'kp'
    gains = (Gain('kp', 68.2263, '1/s', 'surface gain K_p: s = edot + D^alpha e + K_p e (Table 2)', open_low=True,
                  search=(1.0, 100.0)),
             Gain('alpha', 0.2327, '', 'fractional order alpha of D^alpha e (Table 2)', open_low=True, high=1.0,
                  open_high=True, search=(0.01, 0.99)),
             KS, ETA, SWITCHING_GAIN, BOUNDARY)
    memory_order_gain = 'alpha'
    colour = 'tab:red'
    law_output = staticmethod(tick_core.fosmc_output)
    compiled_tick = staticmethod(kernel.fosmc_tick)
    compiled_period = staticmethod(kernel.fosmc_period)

    def __init__(self, model, effort_limit, **gains):
        if np.ndim(gains.get('alpha', 0.5)) != 0:
            raise GainError(f'fosmc gain alpha = {gains["alpha"]!r}: one order for all joints')
        super().__init__(model, effort_limit, **gains)

    @property
    def alpha(self):
        return self.memory_order


class STALaw(ComputedTorqueLaw):
    r"""Super-twisting sliding-mode control (Levant's second-order sliding mode), computed torque.

    Surface :math:`s = \dot e + \lambda e` (rad/s). With the plant
    :math:`M\ddot\theta + C\dot\theta + G + \tau_d = \tau` and

    .. math:: \tau = M(\ddot\theta_d - \lambda\dot e + u) + C\dot\theta + G, \qquad
              u = -k_1 |s|^{1/2}\,\mathrm{sign}(s) + z, \qquad \dot z = -k_2\,\mathrm{sign}(s),

    the surface obeys :math:`\dot s = u - M^{-1}\tau_d` per joint (the model's M, C, G exact):
    the super-twisting algorithm with the matched perturbation :math:`\rho = -M^{-1}\tau_d`.
    If :math:`|\dot\rho| \le L`, gains such as :math:`k_1 = 1.5\sqrt L`, :math:`k_2 = 1.1 L`
    (Levant 2003; Moreno and Osorio 2012 give a Lyapunov proof) reach :math:`s = \dot s = 0`
    in finite time, and z converges to :math:`M^{-1}\tau_d`: the integral term learns the
    disturbance, so the control is continuous (no chattering from a discontinuous sign, unlike
    SMC's ``sign`` switching) and needs no boundary layer. Then :math:`\dot e = -\lambda e`.
    Discrete time: z is integrated with explicit Euler at the control period,
    :math:`z_{k+1} = z_k - h k_2 \mathrm{sign}(s_k)`; its state (one row) is reset when the law
    becomes active. Signs as every law here: :math:`e = \theta - \theta_d`.

    lam (1/s), k1 (rad^(1/2) s^(-3/2)), k2 (rad/s^3).
    """

    name = 'sta'
    gains = (Gain('lam', 10.3064, '1/s', 'surface gain lambda: s = edot + lambda e', open_low=True,
                  search=(1.0, 100.0)),
             Gain('k1', 15.0, 'rad^0.5/s^1.5', 'super-twisting gain k1 on |s|^(1/2) sign(s) (1.5 sqrt(L), L = 100)',
                  search=(0.0, 100.0)),
             Gain('k2', 110.0, 'rad/s^3', 'super-twisting integral gain k2 (1.1 L, L = 100 rad/s^3)',
                  search=(0.0, 2000.0)))
    state_rows = 1
    colour = 'tab:purple'
    law_output = staticmethod(tick_core.sta_output)
    compiled_tick = staticmethod(kernel.sta_tick)
    compiled_period = staticmethod(kernel.sta_period)


def make_law(kind: str, model: JointSpaceModel, effort_limit: float, **gains) -> ComputedTorqueLaw:
    """Build an installed law by name (delta_control.law_api); unknown names and gains are refused."""
    from .law_api import law_class
    return law_class(kind)(model, effort_limit, **gains)

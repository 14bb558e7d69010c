r"""Computed-torque control laws: PD, SMC and fractional-order SMC (FOSMC).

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

from delta_description.dynamics import raise_terms_error

from . import kernel, tick_core
from .fractional import Oustaloup, make_operator
from .gains import DEFAULT_GAINS, GainError, check_gains, gain
from .models import JointSpaceModel, LumpedModel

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
    changes it (:meth:`update`, or :meth:`compiled_tick` for the fused compiled tick).

    ``alpha`` and ``operator`` ('oustaloup' O(1), or 'gl' full memory) fix the
    operator; :meth:`update` must be called once per tick with the current
    error (every law does). :meth:`reset` forgets everything (start of a run).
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

    def compiled_tick(self, kernel_args, q, qd, q_d, qd_d, qdd_d) -> np.ndarray:
        """One fused compiled tick (kernel.tick: model, this memory's Oustaloup update, the law of
        ``kernel_args``); the (9, 3) output rows (tick_core). A pose the model rejects raises
        before the memory changes (WorkspaceError / SingularityError)."""
        q = np.asarray(q, float)
        out = np.empty((tick_core.OUT_ROWS, 3))
        status = kernel.tick(*kernel_args, q, np.asarray(qd, float), np.asarray(q_d, float),
                             np.asarray(qd_d, float), np.asarray(qdd_d, float), *self.op.modal_state(), out)
        if status:
            raise_terms_error(status, out[0, 0], q)
        self.frac, self.dfrac = out[tick_core.MEM_FRAC], out[tick_core.MEM_DFRAC]
        self.ticks += 1
        return out


class ComputedTorqueLaw:
    """Shared shape of the three laws: errors, memory update, torque, saturation."""

    name = 'base'

    def __init__(self, model: JointSpaceModel, effort_limit: float):
        if not (math.isfinite(effort_limit) and effort_limit > 0):
            raise GainError(f'effort_limit must be > 0 N m, got {effort_limit}')
        self.model = model
        self.effort_limit = float(effort_limit)

    def step(self, memory: TrackingMemory, q, qd, q_d, qd_d, qdd_d) -> LawOutput:
        """One control tick. Inputs are (3,) arrays; the memory is updated in place.

        Runs the compiled tick (delta_control.kernel) for the lumped model with an Oustaloup
        memory, else :meth:`step_reference`; the two agree to 1e-11 (test_kernel.py).
        """
        if self.runs_compiled(memory):
            return self._step_compiled(memory, q, qd, q_d, qd_d, qdd_d)
        return self.step_reference(memory, q, qd, q_d, qd_d, qdd_d)

    def runs_compiled(self, memory: TrackingMemory) -> bool:
        """True when :meth:`step` runs the fused compiled tick: the lumped model, an Oustaloup memory."""
        return self._kernel_args is not None and isinstance(memory.op, Oustaloup)

    def tick_arguments(self, memory: TrackingMemory) -> tuple:
        """kernel.tick's arguments around the sample, for a caller that fuses the tick into its own
        compiled loop (delta_sim.offline_kernel): (model and law constants, memory arrays). Only
        when :meth:`runs_compiled`; GainError if the memory does not suit the law."""
        if not self.runs_compiled(memory):
            raise ValueError(f'law {self.name} does not run compiled with this model and memory')
        self._check_memory(memory)
        return self._kernel_args, memory.op.modal_state()

    def step_reference(self, memory: TrackingMemory, q, qd, q_d, qd_d, qdd_d) -> LawOutput:
        """The tick with any model and memory: the law's source (tick_core.law_output) run as Python
        on the model's M, C, G; the definition the compiled tick is tested against."""
        self._check_memory(memory)
        q, qd = np.asarray(q, float), np.asarray(qd, float)
        e = q - np.asarray(q_d, float)
        M, C, G = self.model.mcg(q, qd)          # first: a pose the model rejects leaves the memory as it was
        memory.update(e)
        out = np.empty((tick_core.OUT_ROWS, 3))
        M9 = tuple(float(M[i][j]) for i in range(3) for j in range(3))
        C9 = tuple(float(C[i][j]) for i in range(3) for j in range(3))
        tick_core.law_output(*self._law_args, M9, C9, tuple(map(float, G)), q, qd, np.asarray(q_d, float),
                             np.asarray(qd_d, float), np.asarray(qdd_d, float), memory.frac, memory.dfrac, out)
        return self._output(out)

    @staticmethod
    def _output(out) -> LawOutput:
        R = tick_core
        return LawOutput(out[R.TAU], out[R.TAU_RAW], out[R.SATURATED] > 0.5, out[R.E], out[R.EDOT], out[R.S],
                         out[R.FRAC])

    # -- the compiled tick ------------------------------------------------------------
    _law_args = None            # the law's constants as tick_core.law_output takes them
    _kernel_args = None         # the same with the lumped model's, for kernel.tick

    def _prepare_kernel(self, gain_rows, switching: str = 'sat', boundary: float = 1.0) -> None:
        """Called once by each law's constructor (laws are immutable: new gains, new law)."""
        self._law_args = (tick_core.LAW_IDS[self.name], np.array(gain_rows, dtype=float),
                          tick_core.SWITCH_IDS[switching], float(boundary), self.effort_limit)
        if isinstance(self.model, LumpedModel):
            geometry, params = kernel.model_arrays(self.model.dynamics)
            self._kernel_args = (geometry, params, *self._law_args)

    def _step_compiled(self, memory, q, qd, q_d, qd_d, qdd_d) -> LawOutput:
        self._check_memory(memory)
        return self._output(memory.compiled_tick(self._kernel_args, q, qd, q_d, qd_d, qdd_d))

    def _check_memory(self, memory) -> None:
        """Raise GainError if the memory does not suit this law (FOSMC: the same alpha)."""


class PDLaw(ComputedTorqueLaw):
    r"""Computed-torque PD: tau = M(qdd_d - Kd edot - Kp e) + C qd + G.

    kp (1/s^2), kd (1/s): (3,) or scalars >= 0. Reported surface: s = edot + (Kp/Kd) e.
    """

    name = 'pd'

    def __init__(self, model, effort_limit, kp=DEFAULT_GAINS['pd']['kp'], kd=DEFAULT_GAINS['pd']['kd']):
        super().__init__(model, effort_limit)
        self.kp = gain('pd', 'kp').check(kp, 'pd')
        self.kd = gain('pd', 'kd').check(kd, 'pd')
        self._prepare_kernel([self.kp, self.kd, np.zeros(3)])


class SMCLaw(ComputedTorqueLaw):
    r"""Computed-torque SMC: s = edot + lambda e,
    tau = M(qdd_d - lambda edot) + C(qd_d - lambda e) + G - Ks s - eta sw(s).

    lam (1/s), ks (N m s/rad), eta (N m), boundary phi (rad/s).
    """

    name = 'smc'
    surface_gain = 'lam'        # the name of the surface gain in this law's table (gains.py)

    def __init__(self, model, effort_limit, lam=DEFAULT_GAINS['smc']['lam'], ks=DEFAULT_GAINS['smc']['ks'],
                 eta=DEFAULT_GAINS['smc']['eta'], switching=DEFAULT_GAINS['smc']['switching'],
                 boundary=DEFAULT_GAINS['smc']['boundary']):
        super().__init__(model, effort_limit)
        law = self.name
        self.lam = gain(law, self.surface_gain).check(lam, law)
        self.ks = gain(law, 'ks').check(ks, law)
        self.eta = gain(law, 'eta').check(eta, law)
        self.switching = gain(law, 'switching').check(switching, law)
        self.boundary = float(gain(law, 'boundary').check(boundary, law)[0])
        self._prepare_kernel([self.lam, self.ks, self.eta], self.switching, self.boundary)


class FOSMCLaw(SMCLaw):
    r"""Fractional-order SMC: s = edot + D^alpha e + Kp e (Eq. 20), law in the module docstring.

    kp (1/s), alpha in (0, 1), ks (N m s/rad), eta (N m), boundary phi (rad/s).
    The memory's order must equal alpha (the controller node keeps them equal).
    """

    name = 'fosmc'
    surface_gain = 'kp'

    def __init__(self, model, effort_limit, kp=DEFAULT_GAINS['fosmc']['kp'], alpha=DEFAULT_GAINS['fosmc']['alpha'],
                 ks=DEFAULT_GAINS['fosmc']['ks'], eta=DEFAULT_GAINS['fosmc']['eta'],
                 switching=DEFAULT_GAINS['fosmc']['switching'], boundary=DEFAULT_GAINS['fosmc']['boundary']):
        if np.ndim(alpha) != 0:
            raise GainError(f'fosmc gain alpha = {alpha!r}: one order for all joints')
        alpha = float(gain('fosmc', 'alpha').check(alpha, 'fosmc')[0])
        super().__init__(model, effort_limit, lam=kp, ks=ks, eta=eta, switching=switching, boundary=boundary)
        self.alpha = alpha

    @property
    def kp(self):
        return self.lam

    def _check_memory(self, memory) -> None:
        if memory.alpha != self.alpha:
            raise GainError(f'memory has alpha = {memory.alpha}, law has {self.alpha}: call memory.set_alpha')


LAWS = {'pd': PDLaw, 'smc': SMCLaw, 'fosmc': FOSMCLaw}


def make_law(kind: str, model: JointSpaceModel, effort_limit: float, **gains) -> ComputedTorqueLaw:
    """Build a law by name; unknown names and unknown gain names (gains.GAINS) are refused."""
    check_gains(kind, gains)
    return LAWS[kind](model, effort_limit, **gains)

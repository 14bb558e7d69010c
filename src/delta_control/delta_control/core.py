"""The controller's logic without ROS: the active law, its gains, the shared memory.

The node (and the offline runner) hand each sample to :meth:`ControllerCore.compute`;
everything that decides a torque is here, so that a ROS run and an offline run
compute the same numbers. Bad samples raise :class:`BadSample` (the node
counts and drops them); nothing returns NaN.
"""
from __future__ import annotations

import math

import numpy as np

from delta_description import DeltaRobot, WorkspaceError

from .gains import GainError
from .law_api import DEFAULT_LAW, default_gains
from .laws import LawOutput, TrackingMemory, make_law, warm_up
from .models import JointSpaceModel, make_model



class BadSample(ValueError):
    """An input sample that must be dropped (NaN/inf or wrong size); the message says which."""


def check_vector(values, name: str) -> np.ndarray:
    """values as a (3,) float array; BadSample if the size is wrong or any entry is NaN/inf."""
    arr = np.asarray(values, dtype=float)
    if arr.shape != (3,):
        raise BadSample(f'{name}: expected 3 values, got {arr.size}')
    a, b, c = arr.tolist()
    if not (math.isfinite(a) and math.isfinite(b) and math.isfinite(c)):   # ~10x faster than np.isfinite here
        raise BadSample(f'{name}: holds NaN or inf: {[a, b, c]}')
    return arr


class LawFailed(BadSample):
    """The active law raised, returned non-finite or wrongly shaped torque: the message names it and why."""


class ControllerCore:
    """Active law + every installed law's gains + the shared :class:`~delta_control.laws.TrackingMemory` + each law's
    own state.

    Switching the type keeps the memory (bumpless: the new law starts from the current state,
    fractional memory included); the new law's own state (if it has one) starts at rest. The
    memory's order is that of the law that declares one (``memory_order_gain``: FOSMC's alpha;
    :meth:`~delta_control.laws.TrackingMemory.set_alpha` when it changes).
    """

    def __init__(self, robot: DeltaRobot, period: float = 1e-3, controller_type: str = DEFAULT_LAW,
                 gains: dict | None = None, model: JointSpaceModel | None = None,
                 operator: str = 'oustaloup'):
        warm_up()
        self.robot = robot
        self.period = float(period)
        self.model = model if model is not None else make_model(robot)
        self.gains = default_gains()
        for kind, values in (gains or {}).items():
            if kind not in self.gains:
                raise GainError(f'unknown controller type {kind!r} in gains; valid: {", ".join(self.gains)}')
            self.gains[kind].update(values)
        self.laws = {kind: make_law(kind, self.model, robot.effort_limit, **g) for kind, g in self.gains.items()}
        self.states = {kind: law.new_state() for kind, law in self.laws.items()}
        self.memory = TrackingMemory(self.period, alpha=self._memory_order(controller_type) or 0.5,
                                     operator=operator)
        self.controller_type = controller_type if controller_type in self.laws else next(iter(self.laws))
        self.set_controller_type(controller_type)

    def _memory_order(self, active: str) -> float | None:
        """The memory's order: the active law's if it declares one, else the first law's that does."""
        if active in self.laws and self.laws[active].memory_order is not None:
            return self.laws[active].memory_order
        return next((law.memory_order for law in self.laws.values() if law.memory_order is not None), None)

    @property
    def law(self):
        return self.laws[self.controller_type]

    def set_controller_type(self, kind: str) -> None:
        if kind not in self.laws:
            raise GainError(f'unknown controller type {kind!r}; valid: {", ".join(self.laws)}')
        if kind != self.controller_type:
            self.states[kind] = self.laws[kind].new_state()      # its own state starts at rest
        self.controller_type = kind
        order = self._memory_order(kind)
        if order is not None:
            self.memory.set_alpha(order)

    def validated_law(self, kind: str, **changes):
        """The law ``kind`` with some gains changed, built (and so validated) but not installed."""
        if kind not in self.gains:
            raise GainError(f'unknown controller type {kind!r}; valid: {", ".join(self.gains)}')
        gains = dict(self.gains[kind], **changes)
        return make_law(kind, self.model, self.robot.effort_limit, **gains), gains

    def set_gains(self, kind: str, **changes) -> None:
        """Change gains of one law; refused (GainError, old gains kept) if invalid."""
        law, gains = self.validated_law(kind, **changes)
        self.laws[kind], self.gains[kind] = law, gains
        order = self._memory_order(self.controller_type)
        if order is not None:
            self.memory.set_alpha(order)

    def reset(self) -> None:
        self.memory.reset()
        self.states = {kind: law.new_state() for kind, law in self.laws.items()}

    def compute(self, q, qd, q_d, qd_d, qdd_d) -> LawOutput:
        """One tick. Raises BadSample for non-finite or wrong-size inputs (memory untouched) and
        LawFailed when the law raises or its torque is not 3 finite numbers."""
        q, qd = check_vector(q, 'joint position'), check_vector(qd, 'joint velocity')
        q_d, qd_d = check_vector(q_d, 'reference position'), check_vector(qd_d, 'reference velocity')
        qdd_d = check_vector(qdd_d, 'reference acceleration')
        try:
            out = self.law.step(self.memory, q, qd, q_d, qd_d, qdd_d, self.states[self.controller_type])
        except (WorkspaceError, np.linalg.LinAlgError, ArithmeticError) as exc:
            # a pose the model cannot act at (outside the workspace, singular): a bad sample. A
            # configuration error (GainError: e.g. the memory's alpha not the law's) is not, and surfaces.
            raise BadSample(f'law {self.controller_type} cannot act at q = {q.tolist()}: {exc}') from exc
        except GainError:
            raise
        except Exception as exc:  # noqa: BLE001 - a law from outside may raise anything: contained
            raise LawFailed(f'law {self.controller_type} failed: {type(exc).__name__}: {exc}') from exc
        tau = getattr(out, 'tau', None)
        if not isinstance(tau, np.ndarray) or tau.shape != (3,):
            raise LawFailed(f'law {self.controller_type} returned a torque of shape '
                            f'{getattr(tau, "shape", type(tau).__name__)}, not (3,)')
        t0, t1, t2 = tau.tolist()
        if not (math.isfinite(t0) and math.isfinite(t1) and math.isfinite(t2)):
            # e.g. a model evaluated at a singular pose: never command NaN
            raise self.non_finite_torque(q)
        return out

    def non_finite_torque(self, q) -> BadSample:
        """The error of a tick whose torque came out NaN or inf at the measured q."""
        return LawFailed(f'law {self.controller_type} produced a non-finite torque at q = {list(map(float, q))}')

    def safe_output(self, q, qd) -> LawOutput:
        """What the controller sends when the active law failed: the model's gravity torque G(q)
        (holds the arm where it is, no law involved), saturated; zero if the model cannot act at q."""
        try:
            _M, _C, G = self.model.mcg(np.asarray(q, float), np.zeros(3))
            G = np.clip(np.asarray(G, float), -self.robot.effort_limit, self.robot.effort_limit)
            if G.shape == (3,) and np.all(np.isfinite(G)):
                z = np.zeros(3)
                return LawOutput(G, G, np.zeros(3, dtype=bool), z, z, z, z)
        except Exception:  # noqa: BLE001 - the last resort must not raise
            pass
        return zero_output()


def zero_output() -> LawOutput:
    z = np.zeros(3)
    return LawOutput(z, z, np.zeros(3, dtype=bool), z, z, z, z)


__all__ = ['ControllerCore', 'BadSample', 'LawFailed', 'check_vector', 'zero_output']

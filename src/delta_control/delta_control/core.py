"""The controller's logic without ROS: the active law, its gains, the shared memory.

The node (and the offline runner) hand each sample to :meth:`ControllerCore.compute`;
everything that decides a torque is here, so that a ROS run and an offline run
compute the same numbers. Bad samples raise :class:`BadSample` (the node
counts and drops them); nothing returns NaN.
"""
from __future__ import annotations

import copy
import math

import numpy as np

from delta_description import DeltaRobot, WorkspaceError
from delta_description.names import CONTROLLER_TYPES

from . import kernel
from .gains import DEFAULT_GAINS, GainError
from .laws import LawOutput, TrackingMemory, make_law
from .models import JointSpaceModel, make_model

# The paper's Table 2 where it gives a value; Ks, eta, switching and boundary are ours
# (the tuning issue replaces them with PSO-tuned values).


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


class ControllerCore:
    """Active law + all laws' gains + the shared :class:`TrackingMemory`.

    Switching the type keeps the memory (bumpless: the new law starts from the
    current state, fractional memory included). Changing fosmc.alpha changes
    the memory's order (see :meth:`TrackingMemory.set_alpha`).
    """

    def __init__(self, robot: DeltaRobot, period: float = 1e-3, controller_type: str = 'fosmc',
                 gains: dict | None = None, model: JointSpaceModel | None = None,
                 operator: str = 'oustaloup'):
        kernel.warm_up()
        self.robot = robot
        self.period = float(period)
        self.model = model if model is not None else make_model(robot)
        self.gains = copy.deepcopy(DEFAULT_GAINS)
        for kind, values in (gains or {}).items():
            if kind not in self.gains:
                raise GainError(f'unknown controller type {kind!r} in gains; valid: {", ".join(CONTROLLER_TYPES)}')
            self.gains[kind].update(values)
        self.laws = {kind: make_law(kind, self.model, robot.effort_limit, **g) for kind, g in self.gains.items()}
        self.memory = TrackingMemory(self.period, alpha=self.gains['fosmc']['alpha'], operator=operator)
        self.controller_type = 'fosmc'
        self.set_controller_type(controller_type)

    @property
    def law(self):
        return self.laws[self.controller_type]

    def set_controller_type(self, kind: str) -> None:
        if kind not in self.laws:
            raise GainError(f'unknown controller type {kind!r}; valid: {", ".join(CONTROLLER_TYPES)}')
        self.controller_type = kind

    def validated_law(self, kind: str, **changes):
        """The law ``kind`` with some gains changed, built (and so validated) but not installed."""
        if kind not in self.gains:
            raise GainError(f'unknown controller type {kind!r}; valid: {", ".join(CONTROLLER_TYPES)}')
        gains = dict(self.gains[kind], **changes)
        return make_law(kind, self.model, self.robot.effort_limit, **gains), gains

    def set_gains(self, kind: str, **changes) -> None:
        """Change gains of one law; refused (GainError, old gains kept) if invalid."""
        law, gains = self.validated_law(kind, **changes)
        self.laws[kind], self.gains[kind] = law, gains
        if kind == 'fosmc':
            self.memory.set_alpha(gains['alpha'])

    def reset(self) -> None:
        self.memory.reset()

    def compute(self, q, qd, q_d, qd_d, qdd_d) -> LawOutput:
        """One tick. Raises BadSample for non-finite or wrong-size inputs (memory untouched)."""
        q, qd = check_vector(q, 'joint position'), check_vector(qd, 'joint velocity')
        q_d, qd_d = check_vector(q_d, 'reference position'), check_vector(qd_d, 'reference velocity')
        qdd_d = check_vector(qdd_d, 'reference acceleration')
        try:
            out = self.law.step(self.memory, q, qd, q_d, qd_d, qdd_d)
        except (WorkspaceError, np.linalg.LinAlgError, ArithmeticError) as exc:
            # a pose the model cannot act at (outside the workspace, singular): a bad sample. A
            # configuration error (GainError: e.g. the memory's alpha not the law's) is not, and surfaces.
            raise BadSample(f'law {self.controller_type} cannot act at q = {q.tolist()}: {exc}') from exc
        t0, t1, t2 = out.tau.tolist()
        if not (math.isfinite(t0) and math.isfinite(t1) and math.isfinite(t2)):
            # e.g. a model evaluated at a singular pose: never command NaN
            raise self.non_finite_torque(q)
        return out

    def non_finite_torque(self, q) -> BadSample:
        """The error of a tick whose torque came out NaN or inf at the measured q."""
        return BadSample(f'law {self.controller_type} produced a non-finite torque at q = {list(map(float, q))}')


def zero_output() -> LawOutput:
    z = np.zeros(3)
    return LawOutput(z, z, np.zeros(3, dtype=bool), z, z, z, z)


__all__ = ['ControllerCore', 'BadSample', 'DEFAULT_GAINS', 'check_vector', 'zero_output']

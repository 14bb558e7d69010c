"""The model a computed-torque law uses: an interface with three implementations.

A :class:`JointSpaceModel` returns M(q) (3x3), C(q, qd) (3x3) and G(q) (3,)
as numpy arrays for one sample. Model mismatch is an experiment: the plant
is always the full pybullet robot; the controller's model is one of

* ``nominal``: the lumped model of delta_description from the robot file;
* ``identified``: the same structure with parameters from a file written by
  delta_ident (YAML with the five base parameters);
* ``paper``: the paper's regression model, M = X1 * I, C = 0 and G from Eq. 15
  with theta_ddot = 0 (14 constant parameters).
"""
from __future__ import annotations

import pathlib
from typing import Protocol

import numpy as np
import yaml

from delta_description import DeltaDynamics, DeltaRobot, LumpedParameters
from delta_description import regressors


class JointSpaceModel(Protocol):
    name: str

    def mcg(self, q, qd):
        """(M (3x3) kg m^2, C (3x3) kg m^2/s, G (3) N m) at one sample, G including friction.

        Any indexable form: ``M[i][j]`` and ``G[i]`` (nested tuples or numpy arrays).
        """


class LumpedModel:
    """The delta_description lumped model with a given parameter set."""

    def __init__(self, robot: DeltaRobot, params: LumpedParameters | None = None, name: str = 'nominal'):
        self.name = name
        self.dynamics = DeltaDynamics(robot, params)

    def mcg(self, q, qd):
        T = self.dynamics.terms(q, qd)
        return T.M, T.C, (T.G[0] + T.F[0], T.G[1] + T.F[1], T.G[2] + T.F[2])


class PaperRegressionModel:
    """The paper's model: M = X1 I, C = 0, G_i from Eq. 15 (corrected) at theta_ddot = 0."""

    def __init__(self, robot: DeltaRobot, X, name: str = 'paper'):
        X = np.asarray(X, dtype=float)
        if X.shape != (14,) or not np.all(np.isfinite(X)):
            raise ValueError(f'the paper model needs 14 finite parameters, got shape {X.shape}')
        if X[0] <= 0:
            raise ValueError(f'X1 (the inertia) must be > 0, got {X[0]}')
        self.name = name
        self.X = X
        self._kin = DeltaDynamics(robot)  # only its kinematics (fkine) is used
        self._M = X[0] * np.eye(3)
        self._C = np.zeros((3, 3))

    def mcg(self, q, qd):
        p = self._kin.terms(q, (0.0, 0.0, 0.0)).p
        G = regressors.paper_regressor(np.asarray(q, float), np.zeros(3), np.asarray(p)) @ self.X
        return self._M, self._C, G


def load_model_file(robot: DeltaRobot, path: str | pathlib.Path) -> JointSpaceModel:
    """Read a parameter file written by delta_ident (``model: lumped`` or ``model: paper``)."""
    path = pathlib.Path(path)
    try:
        data = yaml.safe_load(path.read_text())
    except (OSError, yaml.YAMLError) as exc:
        raise ValueError(f'cannot read model file {path}: {exc}') from exc
    if not isinstance(data, dict) or 'model' not in data or 'parameters' not in data:
        raise ValueError(f'model file {path} needs the keys "model" and "parameters"')
    kind, values = data['model'], data['parameters']
    if kind == 'lumped':
        vector = [values[k] for k in regressors.PHYSICAL_PARAMETER_NAMES]
        return LumpedModel(robot, LumpedParameters.from_vector(vector, robot.gravity), name='identified')
    if kind == 'paper':
        return PaperRegressionModel(robot, [values[k] for k in regressors.PAPER_PARAMETER_NAMES], name='paper')
    raise ValueError(f'model file {path}: unknown model {kind!r}; valid: lumped, paper')


MODEL_KINDS = ('nominal', 'identified', 'paper')


def make_model(robot: DeltaRobot, kind: str = 'nominal', path: str | None = None) -> JointSpaceModel:
    """'nominal', or 'identified' / 'paper' read from ``path``."""
    if kind == 'nominal':
        return LumpedModel(robot)
    if kind in ('identified', 'paper'):
        if not path:
            raise ValueError(f'model {kind!r} needs a parameter file (written by delta_ident)')
        return load_model_file(robot, path)
    raise ValueError(f'unknown model {kind!r}; valid: {", ".join(MODEL_KINDS)}')

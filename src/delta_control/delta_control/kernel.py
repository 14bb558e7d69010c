"""One controller tick compiled with numba: lumped model, Oustaloup memory and law in one call.

Why: in plain Python a FOSMC tick costs ~30 us (model terms, the fractional
filter, the law, a dozen small numpy calls), as much as a pybullet step; the
offline runner, gain tuning and the 1 kHz controller node spend most of their
time there. Compiled, the tick costs a few microseconds.

What: this module compiles sources written once elsewhere: the model
(``delta_description.dynamics.terms_core``), the Oustaloup filter and the laws
(``delta_control.tick_core``), and fuses them into one call; test_kernel.py
checks it against the same sources run as Python to 1e-12 for every law,
switching function, saturation and error case. Laws use the fused tick when
their model is the lumped model and the memory an Oustaloup filter (the
defaults); other combinations run the law source as Python on their model's
M, C, G (``ComputedTorqueLaw.step_reference``).

Compiled code is cached next to this file (``__pycache__``), so only the
first process after a change pays the compilation (a few seconds).
"""
from __future__ import annotations

import numba
import numpy as np

from delta_description.dynamics import terms_core

from . import tick_core
from .tick_core import LAW_IDS, MEM_DFRAC, MEM_FRAC, OUT_ROWS, SWITCH_IDS  # noqa: F401 - used by the laws

_terms = numba.njit(cache=True)(terms_core)
oustaloup_step = numba.njit(cache=True)(tick_core.oustaloup_step)
_law_output = numba.njit(cache=True)(tick_core.law_output)


@numba.njit(cache=True)
def tick(geometry, params, law, gains, switching, boundary, effort_limit,
         q, qd, q_d, qd_d, qdd_d, fx, fe0, flast, fsteps, fp, fr, fc0, fgain, period, out):
    """One tick: model terms, the Oustaloup memory (updated every tick whatever the law:
    bumpless switching), the law; writes the rows TAU..MEM_DFRAC of ``out`` (9, 3); returns 0
    or a TERMS_* status.

    geometry: a, b, c, u0x, u0y, u1x, u1y, u2x, u2y; params: I_a, m_t, g_m, m_t g, f_v, f_c;
    law, gains, switching, boundary, effort_limit: as tick_core.law_output; f*: the Oustaloup
    filter's arrays (Oustaloup.modal_state(), updated in place).
    """
    g = geometry
    status, chain, _p, _pd, _J, _Jd, Mf, Cf, G, F = _terms(
        g[0], g[1], g[2], g[3], g[4], g[5], g[6], g[7], g[8],
        params[0], params[1], params[2], params[3], params[4], params[5], q[0], q[1], q[2], qd[0], qd[1], qd[2])
    if status != 0:
        out[0, 0] = chain           # the chain of a serial singularity
        return status
    GF = (G[0] + F[0], G[1] + F[1], G[2] + F[2])
    e = np.empty(3)
    for i in range(3):
        e[i] = q[i] - q_d[i]
    oustaloup_step(e, fx, fe0, flast, fsteps, fp, fr, fc0, fgain, period, out[MEM_FRAC], out[MEM_DFRAC])
    _law_output(law, gains, switching, boundary, effort_limit, Mf, Cf, GF, q, qd, q_d, qd_d, qdd_d,
                out[MEM_FRAC], out[MEM_DFRAC], out)
    return 0


def model_arrays(dynamics) -> tuple[np.ndarray, np.ndarray]:
    """(geometry, params) of a DeltaDynamics for :func:`tick`."""
    robot, P = dynamics.robot, dynamics.params
    (u0x, u0y, _), (u1x, u1y, _), (u2x, u2y, _) = dynamics._u
    geometry = np.array([robot.upper_arm_length, robot.lower_arm_length, robot.c, u0x, u0y, u1x, u1y, u2x, u2y])
    params = np.array([P.arm_inertia, P.platform_mass, P.gravity_moment, P.platform_mass * P.gravity,
                       P.viscous, P.coulomb])
    return geometry, params


_warm = False


def warm_up() -> None:
    """Load (or, after a change, compile) the compiled tick now, not in a first control period
    (a controller node would otherwise miss its first deadlines by the compilation time)."""
    global _warm
    if _warm:
        return
    from delta_description import DeltaDynamics, load_robot
    from .fractional import Oustaloup
    geometry, params = model_arrays(DeltaDynamics(load_robot()))
    op = Oustaloup(0.5, 1e-3, 3)
    q = np.array([0.3, 0.3, 0.3])
    z = np.zeros(3)
    tick(geometry, params, 2, np.ones((3, 3)), 1, 0.02, 10.0, q, z, q, z, z, *op.modal_state(),
         np.empty((OUT_ROWS, 3)))
    _warm = True

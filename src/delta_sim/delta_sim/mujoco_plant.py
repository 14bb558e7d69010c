"""The Delta robot as a closed-chain simulation in MuJoCo (no ROS): the second engine.

Same interface, torque path, scenarios, ground truth and divergence detection as the pybullet
plant (:class:`delta_sim.plant.ClosedChainPlant`); the bodies come from the robot file through
:func:`delta_description.mjcf.mjcf` (three hinged arms with the motor inertia as armature, six
rods and the platform as free bodies, twelve ``connect`` constraints between sites).

Solver settings that close the loops (docs/plant.md): the connect constraints get
``solref = (2 dt, 1)``, the stiffest time constant MuJoCo accepts without disabling its safety
clamp, and ``solimp = (0.9999, 0.9999, 1e-6)`` (impedance 0.9999 everywhere: almost hard).
MuJoCo's defaults, ``solref = (0.02, 1)`` and ``solimp = (0.9, 0.95, 0.001)``, let the loops
open by millimetres under the spirals' loads. The Newton solver runs to a tolerance of 1e-12.
"""
from __future__ import annotations

import mujoco
import numpy as np

from delta_description import DeltaRobot
from delta_description.mjcf import mjcf, quat_x_to

from .plant import ClosedChainPlant, PlantConfig

SOLVER_TOLERANCE = 1e-12
SOLVER_ITERATIONS = 100


class MujocoDeltaPlant(ClosedChainPlant):
    """The Delta robot in MuJoCo, one period per :meth:`~delta_sim.plant.ClosedChainPlant.step` (``config.substeps`` mj_steps)."""

    engine = 'mujoco'

    def __init__(self, robot: DeltaRobot, config: PlantConfig | None = None, constraint_solver: dict | None = None):
        # constraint_solver: solref / solimp of the loop constraints instead of mjcf()'s (docs/plant.md
        # compares MuJoCo's own defaults)
        self._constraint_solver = constraint_solver or {}
        super().__init__(robot, config)

    def _build(self) -> None:
        cfg = self.config
        xml = mjcf(self.robot, cfg.period, cfg.substeps, cfg.payload, cfg.integrator, **self._constraint_solver)
        try:
            self.model = mujoco.MjModel.from_xml_string(xml)
        except ValueError as exc:       # MuJoCo's compile errors
            raise RuntimeError(f'the MuJoCo model of {self.robot.name} does not compile: {exc}') from None
        m = self.model
        m.opt.tolerance = SOLVER_TOLERANCE
        m.opt.iterations = SOLVER_ITERATIONS
        self.data = mujoco.MjData(m)
        joint = lambda name: mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, name)
        ids = [joint(n) for n in self.robot.joint_names]
        self._qpos = np.array([m.jnt_qposadr[j] for j in ids])
        self._dof = np.array([m.jnt_dofadr[j] for j in ids])
        body = lambda name: mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, name)
        self._platform = body('platform')
        free = lambda b: (m.jnt_qposadr[m.body_jntadr[b]], m.jnt_dofadr[m.body_jntadr[b]])
        self._rods = [free(body(f'rod_{i + 1}_{s}')) for i in range(3) for s in range(2)]
        self._platform_free = free(self._platform)
        self._sites = np.array([[m.eq_obj1id[k], m.eq_obj2id[k]] for k in range(m.neq)])
        self._dof_list = [int(d) for d in self._dof]
        self._qpos_list = [int(a) for a in self._qpos]

    def _set_state(self, q, qd, p, pd, rods) -> None:
        d = self.data
        mujoco.mj_resetData(self.model, d)
        d.qpos[self._qpos] = q
        d.qvel[self._dof] = qd
        for (qa, va), (centre, axis, vel, omega) in zip(self._rods, rods):
            d.qpos[qa:qa + 3], d.qpos[qa + 3:qa + 7] = centre, quat_x_to(axis)
            # a free joint's angular velocity is in the body frame
            rot = np.empty(9)
            mujoco.mju_quat2Mat(rot, d.qpos[qa + 3:qa + 7])
            d.qvel[va:va + 3], d.qvel[va + 3:va + 6] = vel, rot.reshape(3, 3).T @ omega
        qa, va = self._platform_free
        d.qpos[qa:qa + 3], d.qpos[qa + 3:qa + 7] = p, (1.0, 0.0, 0.0, 0.0)
        d.qvel[va:va + 3], d.qvel[va + 3:va + 6] = pd, 0.0
        mujoco.mj_forward(self.model, d)

    def _set_platform_mass(self, mass: float) -> None:
        # the inertia about the centre stays; mj_setConst recomputes what the compiler derived from
        # the masses (the constraints' inverse weights scale their softness), at qpos0 in data: the
        # state is put back after it
        m, d = self.model, self.data
        state = d.qpos.copy(), d.qvel.copy(), d.qacc_warmstart.copy(), d.time
        m.body_mass[self._platform] = mass
        mujoco.mj_setConst(m, d)
        d.qpos[:], d.qvel[:], d.qacc_warmstart[:], d.time = state
        mujoco.mj_forward(m, d)

    def _substep(self, total):
        d = self.data
        applied = d.qfrc_applied
        for dof, value in zip(self._dof_list, total):
            applied[dof] = value
        mujoco.mj_step(self.model, d)
        qpos, qvel = d.qpos, d.qvel
        return [float(qpos[a]) for a in self._qpos_list], [float(qvel[v]) for v in self._dof_list]

    def loop_closure_error(self) -> float:
        """Largest distance between the two sites of any loop constraint, m."""
        mujoco.mj_kinematics(self.model, self.data)     # mj_step leaves the sites of the state before it
        xpos = self.data.site_xpos
        return float(np.max(np.linalg.norm(xpos[self._sites[:, 0]] - xpos[self._sites[:, 1]], axis=1)))

    def platform_state(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Platform position (m), linear velocity (m/s) and orientation quaternion (x, y, z, w)."""
        d = self.data
        qa, va = self._platform_free
        w, x, y, z = d.qpos[qa + 3:qa + 7]
        return d.qpos[qa:qa + 3].copy(), d.qvel[va:va + 3].copy(), np.array([x, y, z, w])

    def platform_motion(self) -> tuple[list, list]:
        """Platform position (m) and linear velocity (m/s) as 3 floats each (the offline loop's read)."""
        d = self.data
        qa, va = self._platform_free
        return d.qpos[qa:qa + 3].tolist(), d.qvel[va:va + 3].tolist()

    def close(self) -> None:
        self.data = None

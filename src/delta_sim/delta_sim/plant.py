"""The Delta robot as a closed-chain rigid-body simulation in pybullet (no ROS).

This is "the real robot" of the project: built from the robot file, but an
independent rigid-body model, so the controllers' lumped model meets real
model error (rods with their own inertia, a platform held by parallelograms).

Construction (pybullet DIRECT mode, no collision shapes):

* one multibody: the fixed base and the three actuated upper arms (the
  robot file's URDF with ``lower_arms=False``), motor inertia in the arm;
* six rod bodies (two per lower arm, mass m_b/2 each, solid cylinders) and the
  platform body, each a separate single-body multibody;
* twelve point-to-point constraints (ball joints): each rod's top end to its
  arm at elbow +- w/2 along the motor axis, its bottom end to the platform at
  r u_i +- w/2 v_i. The three parallelograms keep the platform's orientation.

Facts this relies on (checked by the tests): pivots are given in the bodies'
centre-of-mass frames; default velocity motors are disabled; link damping is
zeroed; inertias are taken from the file; torques last one ``stepSimulation``;
the MLCP Dantzig solver closes the loops far better than the default SI one
(constraints are between different multibodies, which MLCP honours).

Torque path per step: command -> saturation at the effort limit -> plus the
injected disturbance d(t) -> minus joint friction (viscous + Coulomb, from
the robot file) -> pybullet.
"""
from __future__ import annotations

import contextlib
import dataclasses
import math
import os
import sys
import tempfile
from typing import Callable

import ctypes

import numpy as np

from delta_description import DeltaRobot, fkine, ikine, jacob
from delta_description.kinematics import chain_frames, elbow_positions
from delta_description.mjcf import SIDES, quat_x_to, rod_inertia
from delta_description.names import ENGINES, INTEGRATORS
from delta_description.urdf import urdf

_libc = ctypes.CDLL(None)

@contextlib.contextmanager
def _quiet_stdout():
    """Silence what the pybullet C code prints on fd 1 (its build banner, solver switches)."""
    sys.stdout.flush()
    saved = os.dup(1)
    try:
        with open(os.devnull, 'w') as null:
            os.dup2(null.fileno(), 1)
        yield
    finally:
        _libc.fflush(None)          # C stdio buffers still hold the text: drop it into /dev/null
        os.dup2(saved, 1)
        os.close(saved)


with _quiet_stdout():
    import pybullet

SOLVERS = {'dantzig': pybullet.CONSTRAINT_SOLVER_LCP_DANTZIG,
           'pgs': pybullet.CONSTRAINT_SOLVER_LCP_PGS,
           'si': pybullet.CONSTRAINT_SOLVER_LCP_SI}


class PlantDiverged(RuntimeError):
    """The simulation produced a non-finite state or its loops opened beyond the threshold."""


@dataclasses.dataclass(frozen=True)
class PlantConfig:
    """Plant settings (SI). Scenario extras are off by default.

    engine: 'pybullet' (default) or 'mujoco' (``delta_description.names.ENGINES``, :func:`delta_sim.engines.make_plant`);
    period: control period (s); substeps: physics steps per period;
    solver: pybullet's constraint solver, 'dantzig' (default), 'pgs' or 'si';
    integrator: MuJoCo's, 'Euler' (default, semi-implicit as pybullet), 'implicitfast' or 'RK4';
    payload: extra platform mass (kg);
    disturbance: d(t) -> (3,) N m added at the joints (None: off);
    friction: apply the robot file's joint friction; limit_effort: saturate
    commands at the robot file's effort limit; max_loop_error: divergence
    threshold on the loop-closure error (m).
    """

    engine: str = 'pybullet'
    period: float = 1e-3
    substeps: int = 1
    solver: str = 'dantzig'
    integrator: str = 'Euler'
    payload: float = 0.0
    disturbance: Callable[[float], np.ndarray] | None = None
    friction: bool = True
    limit_effort: bool = True
    max_loop_error: float = 1e-3
    solver_iterations: int = 50

    def __post_init__(self):
        if self.engine not in ENGINES:
            raise ValueError(f'unknown engine {self.engine!r}; valid: {", ".join(ENGINES)}')
        if self.integrator not in INTEGRATORS:
            raise ValueError(f'unknown integrator {self.integrator!r}; valid: {", ".join(INTEGRATORS)}')
        if not (self.period > 0 and math.isfinite(self.period)):
            raise ValueError(f'period must be > 0 s, got {self.period}')
        if self.substeps < 1:
            raise ValueError(f'substeps must be >= 1, got {self.substeps}')
        if self.solver not in SOLVERS:
            raise ValueError(f'unknown solver {self.solver!r}; valid: {", ".join(SOLVERS)}')
        if not (self.payload >= 0 and math.isfinite(self.payload)):
            raise ValueError(f'payload must be a mass >= 0 kg, got {self.payload}')
        if not self.max_loop_error > 0:
            raise ValueError('max_loop_error must be > 0 m')


def paper_disturbance(t: float, start: float = 5.0, stop: float = 6.0) -> np.ndarray:
    """Eq. 36: d(t) = 1.5e5 exp(-2t) sin(500t) N m on all three joints for start <= t <= stop."""
    if start <= t <= stop:
        return np.full(3, 1.5e5 * math.exp(-2.0 * t) * math.sin(500.0 * t))
    return np.zeros(3)


def closed_chain_state(robot: DeltaRobot, q, qd):
    """The whole mechanism at joint angles q and rates qd, loops closed: the platform's position
    and velocity (m, m/s) and, per rod (chain i, side s, in that order), its centre, unit axis
    (top to bottom), linear and angular velocity. Every engine resets from this."""
    p = fkine(robot, q)
    pd = jacob(robot, q, p) @ qd
    u, v = chain_frames(robot)
    a, w, r, b = robot.upper_arm_length, robot.parallelogram_width, robot.platform_radius, robot.lower_arm_length
    elbows = elbow_positions(robot, q)
    rods = []
    for i in range(3):
        # elbow velocity: d/dt of B_i + a (cos q u_i - sin q z)
        e_vel = a * qd[i] * (-math.sin(q[i]) * u[i] - math.cos(q[i]) * np.array([0, 0, 1.0]))
        for sgn in SIDES:
            top = elbows[i] + sgn * w / 2 * v[i]
            bottom = p + r * u[i] + sgn * w / 2 * v[i]
            axis = (bottom - top) / np.linalg.norm(bottom - top)
            rel = pd - e_vel
            rods.append(((top + bottom) / 2, axis, (e_vel + pd) / 2, np.cross(axis, rel) / b))
    return p, pd, rods


def _fresh_array(attr: str, doc: str) -> property:
    """A read-only attribute: a new array of the float list ``attr`` at each access."""
    return property(lambda self: np.array(getattr(self, attr)), doc=doc)


class ClosedChainPlant:
    """What every engine's Delta plant shares: the torque path (saturation, disturbance,
    friction, per physics substep), the reset to a closed state, divergence detection.

    ``q``, ``qd`` (rad, rad/s) are the true actuated joint states after the last step; ``t`` the
    sim time (s); ``payload`` the mass riding on the platform now (kg: the configuration's, until
    :meth:`set_payload` changes it). Create, :meth:`ClosedChainPlant.reset`, then step. An engine
    implements ``_build``, ``_set_state``, ``_substep``, ``_set_platform_mass``,
    ``loop_closure_error``, ``platform_state``, ``platform_motion``, ``close``.
    """

    engine = ''

    def __init__(self, robot: DeltaRobot, config: PlantConfig | None = None):
        self.robot = robot
        self.config = config or PlantConfig(engine=self.engine)
        self.period = self.config.period
        self.payload = self.config.payload
        self._build()
        self.t = 0.0
        self.steps = 0
        self.reset()

    # the state after the last step, kept as plain floats (the step is the offline loop's hot path)
    # and handed out as fresh arrays
    q = _fresh_array('_q_list', 'True actuated joint angles after the last step, rad (3,).')
    qd = _fresh_array('_qd_list', 'True actuated joint rates after the last step, rad/s (3,).')
    applied = _fresh_array('_applied', 'Motor torque of the last step after saturation, N m (3,).')
    disturbance = _fresh_array('_disturbance', 'Torque injected at the joints in the last step, N m (3,).')

    def reset(self, q=None, qd=None) -> None:
        """Put the whole mechanism in a closed-loop-consistent state (default: home, at rest)."""
        robot = self.robot
        q = ikine(robot, robot.home_position) if q is None else np.asarray(q, dtype=float)
        qd = np.zeros(3) if qd is None else np.asarray(qd, dtype=float)
        self._set_state(q, qd, *closed_chain_state(robot, q, qd))
        self.t, self.steps = 0.0, 0
        self._q_list, self._qd_list = q.tolist(), qd.tolist()
        self._applied = self._disturbance = [0.0, 0.0, 0.0]

    def set_payload(self, mass: float) -> None:
        """From the next step on, ``mass`` kg rides on the platform (a gripper took or let go of an
        object): a point mass at the platform's centre, its velocity the platform's (the object is
        taken without an impulse: a gripper that closes while it moves with the object)."""
        mass = float(mass)
        if not (math.isfinite(mass) and mass >= 0.0):
            raise ValueError(f'payload must be a finite mass >= 0 kg, got {mass!r}')
        self._set_platform_mass(self.robot.platform_mass + mass)
        self.payload = mass

    def step(self, tau) -> tuple[np.ndarray, np.ndarray]:
        """Apply torque tau (N m, (3,)) for one period; return the true (q, qd) after it.

        Raises :class:`PlantDiverged` (and stays diverged) on a non-finite
        state or a loop-closure error above ``max_loop_error``; ValueError on a
        torque that is not 3 finite numbers.
        """
        try:
            t0, t1, t2 = (float(v) for v in tau)
        except (TypeError, ValueError):
            raise ValueError(f'tau must be 3 finite torques (N m), got {tau!r}') from None
        if not (math.isfinite(t0) and math.isfinite(t1) and math.isfinite(t2)):
            raise ValueError(f'tau must be 3 finite torques (N m), got {tau!r}')
        q, qd = self.advance(t0, t1, t2)
        return np.array(q), np.array(qd)

    def advance(self, t0: float, t1: float, t2: float) -> tuple[list, list]:
        """:meth:`ClosedChainPlant.step` for a torque already known to be three finite floats (N m); returns the
        true (q, qd) after the period as lists. The fused offline loop steps through this."""
        cfg, robot = self.config, self.robot
        # plain floats: this runs 1000 times per simulated second
        if cfg.limit_effort:
            lim = robot.effort_limit
            t0, t1, t2 = min(max(t0, -lim), lim), min(max(t1, -lim), lim), min(max(t2, -lim), lim)
        applied = [t0, t1, t2]
        dist = cfg.disturbance(self.t) if cfg.disturbance is not None else None
        if dist is not None:
            d0, d1, d2 = (float(v) for v in dist)
            base = [t0 + d0, t1 + d1, t2 + d2]
            self._disturbance = [d0, d1, d2]
        else:
            base = applied
            self._disturbance = [0.0, 0.0, 0.0]
        fv, fc = robot.viscous_friction, robot.coulomb_friction
        use_friction = cfg.friction and (fv or fc)
        substep, copysign = self._substep, math.copysign
        b0, b1, b2 = base
        qd = self._qd_list
        for _ in range(cfg.substeps):
            if use_friction:                    # viscous + Coulomb at this substep's rates
                w0, w1, w2 = qd
                q, qd = substep([b0 - fv * w0 - (copysign(fc, w0) if w0 else 0.0),
                                 b1 - fv * w1 - (copysign(fc, w1) if w1 else 0.0),
                                 b2 - fv * w2 - (copysign(fc, w2) if w2 else 0.0)])
            else:
                q, qd = substep(base)
        self._applied = applied
        self.steps += 1
        self.t = self.steps * cfg.period
        if not math.isfinite(q[0] + q[1] + q[2] + qd[0] + qd[1] + qd[2]):
            raise PlantDiverged(f't = {self.t:.3f} s: the simulation produced a non-finite joint state')
        self._q_list, self._qd_list = q, qd
        return q, qd

    def hold(self) -> tuple[list, list]:
        """One period with the brakes on: the actuated joints locked where they are, at rest; no
        motor torque and nothing integrated. Returns the true (q, qd) as lists.

        Ideal brakes: an arm that was moving stops within the period (the whole mechanism is put
        at rest at its current closed pose); the joint disturbance is taken by the brakes, so the
        recorded disturbance is zero. :meth:`ClosedChainPlant.step` continues from the held state.
        """
        if self._qd_list != [0.0, 0.0, 0.0]:
            q, rest = np.array(self._q_list), np.zeros(3)
            self._set_state(q, rest, *closed_chain_state(self.robot, q, rest))
            self._qd_list = [0.0, 0.0, 0.0]
        self._applied = self._disturbance = [0.0, 0.0, 0.0]
        self.steps += 1
        self.t = self.steps * self.config.period
        return self._q_list, self._qd_list

    def check_loops(self) -> float:
        """The loop-closure error (m); raise PlantDiverged above the threshold."""
        err = self.loop_closure_error()
        if not err <= self.config.max_loop_error:
            raise PlantDiverged(f't = {self.t:.3f} s: loop-closure error {err:.3e} m exceeds '
                                f'{self.config.max_loop_error:.1e} m (the mechanism came apart)')
        return err

    def __del__(self):
        try:
            self.close()
        except Exception:  # noqa: BLE001 - interpreter shutdown
            pass


class DeltaPlant(ClosedChainPlant):
    """The Delta robot in pybullet (the module docstring), one period per :meth:`ClosedChainPlant.step`."""

    engine = 'pybullet'

    # -- construction ----------------------------------------------------------
    def _build(self) -> None:
        with _quiet_stdout():
            self._client = pybullet.connect(pybullet.DIRECT)
            self._build_bodies()

    def _build_bodies(self) -> None:
        c, robot, cfg = self._client, self.robot, self.config
        pybullet.resetSimulation(physicsClientId=c)
        pybullet.setGravity(0, 0, -robot.gravity, physicsClientId=c)
        pybullet.setPhysicsEngineParameter(
            fixedTimeStep=cfg.period / cfg.substeps, numSubSteps=0,
            constraintSolverType=SOLVERS[cfg.solver], numSolverIterations=cfg.solver_iterations,
            physicsClientId=c)
        with tempfile.NamedTemporaryFile('w', suffix='.urdf', delete=False) as fh:
            fh.write(urdf(robot, lower_arms=False))
            path = fh.name
        try:
            self.arms = pybullet.loadURDF(path, useFixedBase=True, flags=pybullet.URDF_USE_INERTIA_FROM_FILE,
                                          physicsClientId=c)
        finally:
            os.unlink(path)
        names = [pybullet.getJointInfo(self.arms, k, physicsClientId=c)[1].decode()
                 for k in range(pybullet.getNumJoints(self.arms, physicsClientId=c))]
        self.joints = [names.index(n) for n in robot.joint_names]
        # torque control: the default velocity motors hold every joint unless disabled
        pybullet.setJointMotorControlArray(self.arms, self.joints, pybullet.VELOCITY_CONTROL,
                                           forces=[0.0] * 3, physicsClientId=c)
        for link in [-1] + self.joints:
            pybullet.changeDynamics(self.arms, link, linearDamping=0.0, angularDamping=0.0,
                                    jointDamping=0.0, physicsClientId=c)
        # rods and platform
        mb, b = robot.lower_arm_mass / 2.0, robot.lower_arm_length
        axial, transverse, _ = rod_inertia(mb, b)
        self.rods = []
        for _ in range(6):
            body = pybullet.createMultiBody(baseMass=mb, baseCollisionShapeIndex=-1, baseVisualShapeIndex=-1,
                                            baseInertialFramePosition=[0, 0, 0], physicsClientId=c)
            pybullet.changeDynamics(body, -1, localInertiaDiagonal=[axial, transverse, transverse],
                                    linearDamping=0.0, angularDamping=0.0, physicsClientId=c)
            self.rods.append(body)
        self.platform = pybullet.createMultiBody(baseMass=robot.platform_mass + cfg.payload,
                                                 baseCollisionShapeIndex=-1, baseVisualShapeIndex=-1,
                                                 physicsClientId=c)
        ix, iy, iz = robot.platform_inertia_com
        pybullet.changeDynamics(self.platform, -1, localInertiaDiagonal=[ix, iy, iz],
                                linearDamping=0.0, angularDamping=0.0, physicsClientId=c)
        # constraints, pivots in COM frames: the arm link's COM is com_distance along its x axis
        u, v = chain_frames(robot)
        a, w, r = robot.upper_arm_length, robot.parallelogram_width, robot.platform_radius
        self._pivots = []   # (body, link, local pivot, body2, link2, local pivot2)
        for i in range(3):
            for side, sgn in enumerate((1.0, -1.0)):
                rod = self.rods[2 * i + side]
                top = [a - robot.upper_arm_com, sgn * w / 2, 0.0]         # arm frame: y is the motor axis
                bottom_on_platform = list(r * u[i] + sgn * w / 2 * v[i])
                self._pivots.append((self.arms, self.joints[i], top, rod, -1, [-b / 2, 0.0, 0.0]))
                self._pivots.append((self.platform, -1, bottom_on_platform, rod, -1, [b / 2, 0.0, 0.0]))
        self.constraints = []
        for body, link, piv, body2, link2, piv2 in self._pivots:
            cid = pybullet.createConstraint(body, link, body2, link2, pybullet.JOINT_POINT2POINT, [0, 0, 0],
                                            piv, piv2, physicsClientId=c)
            pybullet.changeConstraint(cid, maxForce=1e9, physicsClientId=c)
            self.constraints.append(cid)

    # -- state -----------------------------------------------------------------
    def _set_state(self, q, qd, p, pd, rods) -> None:
        c = self._client
        for k, j in enumerate(self.joints):
            pybullet.resetJointState(self.arms, j, q[k], qd[k], physicsClientId=c)
        pybullet.resetBasePositionAndOrientation(self.platform, p.tolist(), [0, 0, 0, 1], physicsClientId=c)
        pybullet.resetBaseVelocity(self.platform, pd.tolist(), [0, 0, 0], physicsClientId=c)
        for body, (centre, axis, vel, omega) in zip(self.rods, rods):
            w, x, y, z = quat_x_to(axis)
            pybullet.resetBasePositionAndOrientation(body, centre.tolist(), [x, y, z, w], physicsClientId=c)
            pybullet.resetBaseVelocity(body, vel.tolist(), omega.tolist(), physicsClientId=c)

    def _set_platform_mass(self, mass: float) -> None:
        # the inertia about the centre stays the platform's: the payload is a point mass there
        pybullet.changeDynamics(self.platform, -1, mass=mass, localInertiaDiagonal=list(self.robot.platform_inertia_com),
                                physicsClientId=self._client)

    def _substep(self, total):
        c = self._client
        pybullet.setJointMotorControlArray(self.arms, self.joints, pybullet.TORQUE_CONTROL,
                                           forces=total, physicsClientId=c)
        pybullet.stepSimulation(physicsClientId=c)
        states = pybullet.getJointStates(self.arms, self.joints, physicsClientId=c)
        return [states[0][0], states[1][0], states[2][0]], [states[0][1], states[1][1], states[2][1]]

    def loop_closure_error(self) -> float:
        """Largest distance between the two halves of any constraint, m."""
        c = self._client
        worst = 0.0
        for body, link, piv, body2, link2, piv2 in self._pivots:
            a = _world_point(body, link, piv, c)
            b = _world_point(body2, link2, piv2, c)
            worst = max(worst, math.dist(a, b))
        return worst

    def platform_state(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Platform position (m), linear velocity (m/s) and orientation quaternion (x, y, z, w)."""
        pos, orn = pybullet.getBasePositionAndOrientation(self.platform, physicsClientId=self._client)
        vel, _ = pybullet.getBaseVelocity(self.platform, physicsClientId=self._client)
        return np.array(pos), np.array(vel), np.array(orn)

    def platform_motion(self) -> tuple[tuple, tuple]:
        """Platform position (m) and linear velocity (m/s) as 3 floats each (the offline loop's read)."""
        pos, _ = pybullet.getBasePositionAndOrientation(self.platform, physicsClientId=self._client)
        vel, _ = pybullet.getBaseVelocity(self.platform, physicsClientId=self._client)
        return pos, vel

    def close(self) -> None:
        if self._client is not None and pybullet.isConnected(self._client):
            pybullet.disconnect(self._client)
        self._client = None

def _world_point(body, link, local, client):
    if link == -1:
        pos, orn = pybullet.getBasePositionAndOrientation(body, physicsClientId=client)
    else:
        st = pybullet.getLinkState(body, link, computeForwardKinematics=True, physicsClientId=client)
        pos, orn = st[0], st[1]
    return pybullet.multiplyTransforms(pos, orn, local, [0, 0, 0, 1])[0]

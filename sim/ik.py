"""Inverse kinematics for top-down grasp and place poses: damped least squares on MuJoCo Jacobians.

Problem. Find the 7 joint angles ``q`` of one arm that put the grip site at a
target position ``p*`` (MuJoCo frame, [m]) with a *top-down* orientation: the
site's z axis (the approach direction, wrist to fingertips) points along world
``-z`` and its x axis (the closing direction of the fingers) along
``(cos yaw, sin yaw, 0)``.

Method (Buss, "Introduction to inverse kinematics with Jacobian transpose,
pseudoinverse and damped least squares methods", 2004). With the stacked
position/rotation error ``e`` (6,) and the site Jacobian ``J`` (6, 7) from
``mj_jacSite``::

    dq = J^T (J J^T + lambda^2 I)^-1 e  +  (I - J^+ J) k_null (q_nominal - q)

The null-space term pulls the redundant degree of freedom toward a nominal
posture (elbow up and out), which keeps Baxter's elbows off its torso and head.
Steps are clipped to ``max_step`` [rad] and joints to their limits. A solve
restarts from perturbed seeds around the nominal posture until one converges;
callers collision-check the result (:func:`solve_top_down` takes an optional
``is_valid`` callback and keeps looking when it rejects a solution).

Every solve works on a scratch :class:`mujoco.MjData`, never on the live one.
``sim/README.md`` compares this with ``mink`` (measured): DLS is the default.
"""
from __future__ import annotations

import logging
import math
import time
from dataclasses import dataclass
from typing import Callable

import mujoco
import numpy as np

from .scene import ArmIndex

logger = logging.getLogger(__name__)

#: Position tolerance of a converged solution [m].
POS_TOL = 0.002
#: Orientation tolerance of a converged solution [rad].
ROT_TOL = 0.02


@dataclass(frozen=True)
class IkResult:
    """An IK answer: ``q`` (7,) [rad] when ``ok``; errors of the best attempt [m], [rad]."""

    ok: bool
    q: np.ndarray
    pos_err: float
    rot_err: float
    iterations: int
    restarts: int
    elapsed_ms: float
    reason: str = ""


def top_down_rotation(yaw: float) -> np.ndarray:
    """Rotation matrix (3, 3) of a grip site pointing down with its closing axis at ``yaw`` [rad]."""
    c, s = math.cos(yaw), math.sin(yaw)
    x = np.array([c, s, 0.0])
    z = np.array([0.0, 0.0, -1.0])
    y = np.cross(z, x)
    return np.column_stack([x, y, z])


def rotation_error(r_target: np.ndarray, r_now: np.ndarray) -> np.ndarray:
    """Axis-angle vector (3,) [rad] that rotates ``r_now`` onto ``r_target`` (world frame)."""
    r_err = r_target @ r_now.T
    quat = np.empty(4)
    mujoco.mju_mat2Quat(quat, r_err.reshape(-1))
    vel = np.empty(3)
    mujoco.mju_quat2Vel(vel, quat, 1.0)
    return vel


def grasp_yaws(cube_yaw: float, preferred: float) -> list[float]:
    """Closing-axis yaws [rad] that grasp a cube of yaw ``cube_yaw`` across a face pair.

    A cube is symmetric under quarter turns and a parallel gripper under half
    turns, so ``cube_yaw + k * pi/2`` all work; they are returned wrapped to
    (-pi, pi] and sorted by closeness to ``preferred`` (the arm's natural wrist yaw).
    """
    out = []
    for k in range(4):
        yaw = math.remainder(cube_yaw + k * math.pi / 2, 2 * math.pi)
        out.append(yaw)
    return sorted(out, key=lambda y: abs(math.remainder(y - preferred, 2 * math.pi)))


class DlsIk:
    """Damped-least-squares IK for one arm's grip site on a scratch copy of the model.

    Args:
        model: the MuJoCo model of the scene.
        arm: the arm's ids (see :class:`sim.scene.ArmIndex`).
        nominal: (7,) nominal posture [rad]: restart centre and null-space attractor.
        damping: lambda of the DLS step (unitless, on [m] and [rad] errors).
        max_iters: iterations per attempt.
        max_step: largest joint change per iteration [rad].
        null_gain: gain of the null-space pull toward ``nominal``.
    """

    def __init__(self, model: mujoco.MjModel, arm: ArmIndex, nominal: np.ndarray,
                 damping: float = 0.05, max_iters: int = 120, max_step: float = 0.25,
                 null_gain: float = 0.0):
        self.model = model
        self.arm = arm
        self.nominal = np.asarray(nominal, dtype=float)
        self.damping = damping
        self.max_iters = max_iters
        self.max_step = max_step
        self.null_gain = null_gain
        self.data = mujoco.MjData(model)
        self._jacp = np.zeros((3, model.nv))
        self._jacr = np.zeros((3, model.nv))

    def forward(self, q: np.ndarray, base_qpos: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
        """Grip-site position (3,) [m] and rotation (3, 3) for arm angles ``q`` (MuJoCo frame)."""
        d = self.data
        if base_qpos is not None:
            d.qpos[:] = base_qpos
        d.qpos[self.arm.qpos_adr] = q
        mujoco.mj_kinematics(self.model, d)
        return d.site_xpos[self.arm.site_id].copy(), d.site_xmat[self.arm.site_id].reshape(3, 3).copy()

    def _attempt(self, q0: np.ndarray, p_target: np.ndarray, r_target: np.ndarray
                 ) -> tuple[np.ndarray, float, float, int]:
        m, d, arm = self.model, self.data, self.arm
        q = np.clip(q0, arm.lower, arm.upper)
        lam2 = self.damping ** 2
        dofs = arm.dof_adr
        pe = re = float("inf")
        for it in range(1, self.max_iters + 1):
            d.qpos[arm.qpos_adr] = q
            mujoco.mj_kinematics(m, d)
            mujoco.mj_comPos(m, d)
            p = d.site_xpos[arm.site_id]
            r = d.site_xmat[arm.site_id].reshape(3, 3)
            e_p = p_target - p
            e_r = rotation_error(r_target, r)
            pe, re = float(np.linalg.norm(e_p)), float(np.linalg.norm(e_r))
            if pe < POS_TOL and re < ROT_TOL:
                return q, pe, re, it
            mujoco.mj_jacSite(m, d, self._jacp, self._jacr, arm.site_id)
            jac = np.vstack([self._jacp[:, dofs], self._jacr[:, dofs]])
            err = np.concatenate([e_p, 0.5 * e_r])
            jac_w = jac.copy()
            jac_w[3:] *= 0.5
            jjt = jac_w @ jac_w.T + lam2 * np.eye(6)
            dq = jac_w.T @ np.linalg.solve(jjt, err)
            # null-space pull toward the nominal posture
            j_pinv = jac_w.T @ np.linalg.inv(jjt)
            null = np.eye(7) - j_pinv @ jac_w
            dq += null @ (self.null_gain * (self.nominal - q))
            step = float(np.max(np.abs(dq)))
            if step > self.max_step:
                dq *= self.max_step / step
            q = np.clip(q + dq, arm.lower, arm.upper)
        return q, pe, re, self.max_iters

    def solve(self, p_target: np.ndarray, r_target: np.ndarray, base_qpos: np.ndarray,
              seeds: list[np.ndarray] | None = None, restarts: int = 12,
              rng: np.random.Generator | None = None,
              is_valid: Callable[[np.ndarray], bool] | None = None) -> IkResult:
        """Solve for a grip-site pose; ``base_qpos`` fixes every other joint (the other arm, cubes).

        Args:
            p_target: (3,) site position, MuJoCo frame [m].
            r_target: (3, 3) site rotation.
            base_qpos: (nq,) full configuration the arm is solved in.
            seeds: first seeds to try, (7,) each [rad]; then perturbations of ``nominal``.
            restarts: number of perturbed restarts after the given seeds.
            rng: source of the perturbations (explicitly seeded by callers).
            is_valid: optional check of a converged ``q`` (a collision check); rejected
                solutions count as failed attempts.
        """
        t0 = time.perf_counter()
        rng = rng if rng is not None else np.random.default_rng(0)
        self.data.qpos[:] = base_qpos
        tries = list(seeds or []) + [self.nominal]
        span = (self.arm.upper - self.arm.lower)
        for _ in range(restarts):
            tries.append(self.nominal + rng.uniform(-0.25, 0.25, 7) * span * 0.5)
        best: tuple[float, np.ndarray, float, float] | None = None
        total_it = 0
        rejected = 0
        for i, seed in enumerate(tries):
            q, pe, re, it = self._attempt(np.asarray(seed, dtype=float), p_target, r_target)
            total_it += it
            if pe < POS_TOL and re < ROT_TOL:
                if is_valid is None or is_valid(q):
                    return IkResult(True, q, pe, re, total_it, i, (time.perf_counter() - t0) * 1e3)
                rejected += 1
            score = pe + 0.1 * re
            if best is None or score < best[0]:
                best = (score, q, pe, re)
        assert best is not None
        reason = (f"{rejected} solution(s) in collision" if rejected
                  else f"no solution within {POS_TOL * 1000:.0f} mm (best {best[2] * 1000:.0f} mm off)")
        return IkResult(False, best[1], best[2], best[3], total_it, len(tries),
                        (time.perf_counter() - t0) * 1e3, reason)

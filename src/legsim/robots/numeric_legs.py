"""Numeric inverse kinematics of any leg, from MuJoCo's forward kinematics.

For legs that are not of legsim's closed form (an imported robot with offsets between
its joint axes, axes along other directions, or legs of different lengths), the foot
target of the CPG's foot output is solved here. The target is in the trunk's frame
(x forward, y left, z up, the trunk at the file's zero pose), relative to the leg's hip
(its flexion joint's anchor) in x and z and to where the foot stands at the leg's zero
pose in y: ``(x, w, z)`` with ``w`` the outward offset. A two-joint leg solves x and z,
a three-joint leg x, y and z.

The solve is Gauss-Newton on MuJoCo's kinematics (:func:`mujoco.mj_kinematics` and
:func:`mujoco.mj_jacSite` of a private copy of the data, the trunk fixed), from the
leg's previous solution, to 1e-10 m; the joint rates solve ``J dq = v`` in least squares.
"""

from __future__ import annotations

import mujoco
import numpy as np

from legsim.errors import OutOfReach

__all__ = ["NumericLegs"]

_TOL = 1e-10  # m
_MAX_ITER = 50


class NumericLegs:
    """The legs of a :class:`legsim.robots.model.RobotModel`, solved numerically.

    Args:
        robot: the compiled robot.
    """

    def __init__(self, robot):
        self.model = robot.model
        self.data = mujoco.MjData(robot.model)
        self.dof = robot.dof
        self.n_legs = robot.n_legs
        m, d = self.model, self.data
        mujoco.mj_kinematics(m, d)
        self.qadr = np.asarray(robot.joint_qpos).reshape(self.n_legs, self.dof)
        self.vadr = np.asarray(robot.joint_dof).reshape(self.n_legs, self.dof)
        self.feet = np.asarray(robot.foot_sites)
        jid = [mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, n) for n in robot.joint_names]
        jid = np.array(jid).reshape(self.n_legs, self.dof)
        base = int(robot.block_bodies[0])
        self.base_pos = d.xpos[base].copy()
        self.base_rot = d.xmat[base].reshape(3, 3).copy()
        #: (n_legs, 3) the origin of each leg's targets in the trunk frame: hip anchor x, z; zero-pose foot y
        self.origin = np.empty((self.n_legs, 3))
        self.reach = np.empty(self.n_legs)
        for leg in range(self.n_legs):
            hip = self._local(d.xanchor[jid[leg, -2]])
            foot = self._local(d.site_xpos[self.feet[leg]])
            self.origin[leg] = (hip[0], foot[1], hip[2])
            # the farthest the foot gets from the hip: the chain's joint-to-joint lengths summed
            points = [self._local(d.xanchor[j]) for j in jid[leg]] + [foot]
            self.reach[leg] = sum(float(np.linalg.norm(b - a)) for a, b in zip(points[-3:-1], points[-2:]))
        self.side = np.where(np.arange(self.n_legs) % 2 == 0, 1.0, -1.0)  # left legs outward = +y
        self.rows = [0, 1, 2] if self.dof == 3 else [0, 2]
        self.last = np.zeros((self.n_legs, self.dof))  # warm starts
        self._jac = np.zeros((3, m.nv))

    def _local(self, p: np.ndarray) -> np.ndarray:
        return (np.asarray(p) - self.base_pos) @ self.base_rot

    def forward(self, leg: int, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(foot target coordinates (3,) m, their Jacobian (3, dof)) of leg ``leg`` (0-based) at angles ``q``."""
        m, d = self.model, self.data
        d.qpos[self.qadr[leg]] = q
        mujoco.mj_kinematics(m, d)
        mujoco.mj_comPos(m, d)
        mujoco.mj_jacSite(m, d, self._jac, None, int(self.feet[leg]))
        p = self._local(d.site_xpos[self.feet[leg]]) - self.origin[leg]
        p[1] *= self.side[leg]
        J = self.base_rot.T @ self._jac[:, self.vadr[leg]]
        J[1] *= self.side[leg]
        return p, J

    def solve(self, leg: int, t: float | None, target, velocity) -> tuple[list[float], list[float]]:
        """Joint angles and rates (lists, rad and rad/s) that put leg ``leg``'s foot at ``target``
        (x, w, z) m moving at ``velocity`` (m/s).

        Raises:
            OutOfReach: the solve does not reach the target (it is outside the leg's workspace).
        """
        goal = np.asarray(target, dtype=float)
        q = self.last[leg].copy()
        rows = self.rows
        for _ in range(_MAX_ITER):
            p, J = self.forward(leg, q)
            err = (goal - p)[rows]
            if float(np.abs(err).max()) < _TOL:
                break
            step = np.linalg.lstsq(J[rows], err, rcond=None)[0]
            q += step * min(1.0, 0.5 / max(float(np.abs(step).max()), 1e-300))  # at most 0.5 rad a step
        else:
            x, _, z = goal
            miss = float(np.abs((goal - p)[rows]).max())
            raise OutOfReach(
                leg + 1,
                t,
                (float(x), float(z)),
                0.0,
                float(self.reach[leg]),
                reason=f"the numeric inverse kinematics stops {miss * 1e3:.3g} mm short of it (the "
                f"leg reaches at most {self.reach[leg]:.4g} m from its hip)",
            )
        self.last[leg] = q
        dq = np.linalg.lstsq(J[rows], np.asarray(velocity, dtype=float)[rows], rcond=None)[0]
        return q.tolist(), dq.tolist()

    def check_reach(self, leg: int, x: np.ndarray, w: float, z: np.ndarray) -> None:
        """Raise :class:`OutOfReach` if any of the targets (x[k], w, z[k]) cannot be reached."""
        saved = self.last[leg].copy()
        try:
            for xk, zk in zip(np.ravel(x), np.ravel(z)):
                self.solve(leg, None, (xk, w, zk), (0.0, 0.0, 0.0))
        finally:
            self.last[leg] = saved

"""Soil contact over a physics step: the law of :func:`legsim.soil.step_force`, applied exactly.

MuJoCo applies each foot's soil force through two actuators per axis: a force
actuator (``ctrl = s``, explicit) and a damper (``force = -ctrl * v``), whose
velocity MuJoCo's implicit integrators take at the end of the step. Any force of
the form ``s - g v`` is therefore applied with ``v`` the velocity the step
produces (``J(q_k) v_{k+1}``), which is what keeps 1e6 N s/m soils stable at 1 ms.
For the law evaluated at the end of the step this means, per axis:

    in the soil, unsaturated   s = -K (p - a),      g = c + theta h K
    saturated / sliding        s = the bound,       g = 0
    out of the soil            s = 0,               g = 0

Which of these rows applies (contact, saturation, sliding) and the touchdown point
depend on ``v``, known only after the step. :class:`SoilContact` guesses them from
the start-of-step velocity, steps, recomputes the law with the velocity that was
applied and, where the guess was wrong (touchdown, lift-off, a saturation or the
friction cone becoming active), restores the state and steps again with the
corrected rows: an active-set iteration, typically one extra step at a touchdown.
The accepted step is one where the force that acted equals the law at the applied
velocity (to ``RTOL``) and every bound holds exactly.

Scalar Python on purpose: for a handful of feet it is several times faster than
NumPy on tiny arrays. :func:`legsim.soil.step_force` is the reference the tests
compare it with.
"""

from __future__ import annotations

import math

import mujoco
import numpy as np

from legsim.soil import SoilParams

__all__ = ["SoilContact", "RTOL", "MAX_ITERATIONS"]

#: relative (and absolute, in N) tolerance of the acted force against the law
RTOL = 1e-7
#: active-set iterations per step before the step is accepted as unresolved
MAX_ITERATIONS = 8
_SHRINK = 1.0 - 1e-9  # a sliding force is put this much inside the cone


class SoilContact:
    """The soil state of every foot and the step-wise application of the law.

    Args:
        model: the compiled model (soil actuators laid out as in :mod:`legsim.model`).
        data: the run's MjData; the kernel reads and writes views of it.
        first_spring: actuator id of the first soil force actuator ((n_legs, 3) of them,
            then the (n_legs, 3) dampers).
        n_feet: number of feet.
        params: soil constants.
        position_weight: theta of the evaluation point (1: end of step; 0: explicit).
        implicit: whether the integrator applies the damper at the end-of-step
            velocity (all but ``euler``).

    Attributes (per foot, flat lists, refreshed by :meth:`accept`):
        force: 3 n acted force components, N.
        velocity: 3 n velocities the force was applied with, m/s.
        damping: 3 n damping coefficients (B_x, B_x, B_y d^m), N s/m.
        anchor: 2 n touchdown points the springs used, m.
        contact: n flags, in the soil over the step.
        sliding: n flags, on the friction cone over the step.
        slip: n cumulative slip distances (anchor drag), m.
    """

    def __init__(self, model: mujoco.MjModel, data: mujoco.MjData, first_spring: int, n_feet: int,
                 params: SoilParams, position_weight: float, implicit: bool):
        n = n_feet
        self.n = n
        self.p = params
        self.h = float(model.opt.timestep)
        self.theta = float(position_weight)
        self.implicit = implicit
        s0 = first_spring
        self._length = data.actuator_length[s0 : s0 + 3 * n]
        self._vel0 = data.actuator_velocity[s0 : s0 + 3 * n]
        self._ctrl = data.ctrl[s0 : s0 + 6 * n]
        self._data = data
        self._rows = np.arange(s0, s0 + 3 * n)
        pos = self._length.tolist()
        self._stored = [pos[3 * i + a] for i in range(n) for a in (0, 1)]
        self._was = [False] * n
        self.force = [0.0] * (3 * n)
        self.velocity = [0.0] * (3 * n)
        self.damping = [0.0] * (3 * n)
        self.anchor = list(self._stored)
        self.contact = [False] * n
        self.sliding = [False] * n
        self.slip = [0.0] * n
        self._next = list(self._stored)
        self._s = [0.0] * (3 * n)
        self._g = [0.0] * (3 * n)
        self._pos: list[float] = pos
        self._used = [False] * n  # contact flag of the rows written
        self._free = [False] * n  # feet held free for this step (no consistent contact flag)
        self._seen: list[set] = [set() for _ in range(n)]
        self._rows_seen: list[set] = [set() for _ in range(3 * n)]
        self._lock: list[float | None] = [None] * (3 * n)
        self.inexact_steps = 0

    # -- one step ---------------------------------------------------------------------

    def begin(self) -> None:
        """Read the feet after ``mj_step1`` and write the first guess of the step's rows."""
        self._pos = self._length.tolist()
        self._free = [False] * self.n
        self._seen = [set() for _ in range(self.n)]
        self._rows_seen = [set() for _ in range(3 * self.n)]
        self._lock = [None] * (3 * self.n)
        self._apply_law(self._vel0.tolist())

    def rewrite(self) -> None:
        """Write the current actuator rows again (after the state, ctrl included, was restored)."""
        n3 = 3 * self.n
        self._ctrl[:n3] = self._s
        self._ctrl[n3:] = self._g

    def positions(self) -> list[float]:
        """3 n foot positions at the start of the current step, m."""
        return self._pos

    def stored_anchor(self) -> list[float]:
        """2 n stored points the next step starts from, m."""
        return self._stored

    def in_contact(self) -> list[bool]:
        """n flags: the foot was in the soil over the last accepted step."""
        return self._was

    def applied_velocity(self) -> list[float]:
        """3 n foot velocities the last ``mj_step2`` applied the dampers with, m/s."""
        if not self.implicit:
            return self._vel0.tolist()
        return self._moment_times(self._data.qvel).tolist()

    def retry(self, velocity: list[float]) -> bool:
        """After ``mj_step2``: is the step consistent? If not, prepare the rows for another try.

        Args:
            velocity: the applied velocities (:meth:`applied_velocity`).

        Returns:
            True if the force that acted equals the law at ``velocity`` and obeys its
            bounds (accept the step); False if the rows were changed (step again, after
            restoring the state and calling :meth:`rewrite`).
        """
        acted = [s - g * v for s, g, v in zip(self._s, self._g, velocity)]
        law = self._law(velocity)
        ok = self._consistent(acted, law[0])
        for j in range(3 * self.n):
            saturated = self._g[j] == 0.0 and self._used[j // 3]
            self._rows_seen[j].add(saturated)
            if (self._lock[j] is None and len(self._rows_seen[j]) == 2 and saturated
                    and abs(acted[j] - law[0][j]) > RTOL * (1.0 + abs(law[0][j]))):
                # Neither the saturated nor the linear row is consistent (the feet's axes
                # are coupled through the legs): keep the bound, which the force must not
                # cross. The step is then counted as inexact (see accept).
                self._lock[j] = self._s[j]
        for i in range(self.n):
            used = self._used[i]
            self._seen[i].add(used)
            if law[1][i] != used and len(self._seen[i]) == 2 and not self._free[i]:
                # A foot above the soil at the start that the tangential force lifts out
                # whenever it touches: no consistent contact flag exists. It stays free
                # for this step and, if it ends below the surface, enters at the next.
                self._free[i] = True
                ok = False
        if ok:
            return True
        self._apply_law(velocity)
        return False

    def accept(self, velocity: list[float]) -> None:
        """Commit the accepted step: acted forces, anchors, slip."""
        n, h, th = self.n, self.h, self.theta
        self.force = [s - g * v for s, g, v in zip(self._s, self._g, velocity)]
        self.velocity = list(velocity)
        law, contact, anchor, damping, sliding, nxt = self._law(velocity)
        self.contact, self.anchor, self.damping, self.sliding = contact, anchor, damping, sliding
        if any(abs(f - g) > RTOL * (1.0 + abs(g)) for f, g in zip(self.force, law)):
            self.inexact_steps += 1
        was = [False] * n
        for i in range(n):
            j = 3 * i
            pz = self._pos[j + 2]
            ez = pz + th * h * velocity[j + 2]
            if sliding[i]:
                self.slip[i] += math.hypot(nxt[2 * i] - anchor[2 * i], nxt[2 * i + 1] - anchor[2 * i + 1])
            if ez < 0.0 and not contact[i] and pz > 0.0:
                # a free foot that ends inside (see retry): its touchdown point is the crossing
                f = pz / (pz - ez)
                nxt[2 * i] = self._pos[j] + f * th * h * velocity[j]
                nxt[2 * i + 1] = self._pos[j + 1] + f * th * h * velocity[j + 1]
            was[i] = ez < 0.0
        self._stored = nxt
        self._was = was

    # -- the law, scalar ----------------------------------------------------------------

    def _law(self, vel: list[float]):
        """The law of :func:`legsim.soil.step_force` at velocities ``vel`` (flat lists)."""
        p, h, th = self.p, self.h, self.theta
        kx, bx, ky, by, mexp, mu = p.kx, p.bx, p.ky, p.by, p.m, p.friction
        tlo, thi = p.t_limit
        nlo, nhi = p.n_limit
        pos, stored, was, free = self._pos, self._stored, self._was, self._free
        n = self.n
        force = [0.0] * (3 * n)
        damping = [0.0] * (3 * n)
        anchor = [0.0] * (2 * n)
        nxt = [0.0] * (2 * n)
        contact = [False] * n
        sliding = [False] * n
        for i in range(n):
            j = 3 * i
            px, py, pz = pos[j], pos[j + 1], pos[j + 2]
            vx, vy, vz = vel[j], vel[j + 1], vel[j + 2]
            ex, ey, ez = px + th * h * vx, py + th * h * vy, pz + th * h * vz
            if (pz >= 0.0 and ez >= 0.0) or free[i]:
                anchor[2 * i], anchor[2 * i + 1] = ex, ey
                nxt[2 * i], nxt[2 * i + 1] = ex, ey
                continue
            contact[i] = True
            if was[i]:
                ax, ay = stored[2 * i], stored[2 * i + 1]
            else:  # touchdown: anchor where the straight path crosses the surface
                f = pz / (pz - ez) if pz > 0.0 else 0.0
                ax, ay = px + f * (ex - px), py + f * (ey - py)
            cz = by * (-pz) ** mexp if pz < 0.0 else (by if mexp == 0.0 else 0.0)
            fx = -kx * (ex - ax) - bx * vx
            fy = -kx * (ey - ay) - bx * vy
            fz = -ky * ez - cz * vz
            fx = tlo if fx < tlo else (thi if fx > thi else fx)
            fy = tlo if fy < tlo else (thi if fy > thi else fy)
            fz = nlo if fz < nlo else (nhi if fz > nhi else fz)
            bx_i, by_i = ax, ay
            if mu is not None:
                cap = mu * fz if fz > 0.0 else 0.0
                norm = math.hypot(fx, fy)
                if norm > cap:
                    sliding[i] = True
                    scale = cap / norm
                    fx, fy = fx * scale, fy * scale
                    if kx > 0.0:
                        bx_i, by_i = ex + fx / kx, ey + fy / kx
            force[j], force[j + 1], force[j + 2] = fx, fy, fz
            damping[j], damping[j + 1], damping[j + 2] = bx, bx, cz
            anchor[2 * i], anchor[2 * i + 1] = ax, ay
            nxt[2 * i], nxt[2 * i + 1] = bx_i, by_i
        return force, contact, anchor, damping, sliding, nxt

    def _apply_law(self, vel: list[float]) -> None:
        """Write the actuator rows (s, g) that reproduce the law evaluated at ``vel``."""
        force, contact, anchor, damping, sliding, _ = self._law(vel)
        p, h, th = self.p, self.h, self.theta
        tlo, thi = p.t_limit
        nlo, nhi = p.n_limit
        pos = self._pos
        s, g = self._s, self._g
        for i in range(self.n):
            j = 3 * i
            self._used[i] = contact[i]
            if not contact[i]:
                s[j] = s[j + 1] = s[j + 2] = 0.0
                g[j] = g[j + 1] = g[j + 2] = 0.0
                continue
            fz = force[j + 2]
            if fz <= nlo or fz >= nhi:  # a saturated normal force no longer depends on v
                s[j + 2], g[j + 2] = fz, 0.0
            else:
                s[j + 2], g[j + 2] = -p.ky * pos[j + 2], damping[j + 2] + th * h * p.ky
            for a in (0, 1):
                f = force[j + a]
                if sliding[i]:
                    s[j + a], g[j + a] = f * _SHRINK, 0.0
                elif f <= tlo or f >= thi:
                    s[j + a], g[j + a] = f, 0.0
                else:
                    s[j + a] = -p.kx * (pos[j + a] - anchor[2 * i + a])
                    g[j + a] = damping[j + a] + th * h * p.kx
        for j, value in enumerate(self._lock):
            if value is not None and self._used[j // 3]:
                s[j], g[j] = value, 0.0
        n3 = 3 * self.n
        self._ctrl[:n3] = s
        self._ctrl[n3:] = g

    def _consistent(self, acted: list[float], law: list[float]) -> bool:
        p = self.p
        tlo, thi = p.t_limit
        nlo, nhi = p.n_limit
        mu = p.friction
        for i in range(self.n):
            j = 3 * i
            fx, fy, fz = acted[j], acted[j + 1], acted[j + 2]
            for a in range(3):
                if self._lock[j + a] is None and abs(acted[j + a] - law[j + a]) > RTOL * (1.0 + abs(law[j + a])):
                    return False
            if not self._used[i]:
                continue
            if fz < nlo or fz > nhi or fx < tlo or fx > thi or fy < tlo or fy > thi:
                return False
            if mu is not None and math.hypot(fx, fy) > mu * max(fz, 0.0):
                return False
        return True

    # -- foot velocities from the transmission moments --------------------------------

    def _moment_times(self, qvel: np.ndarray) -> np.ndarray:
        """(3 n,) ``J(q_k) qvel`` for the soil actuators, from MuJoCo's sparse actuator moments.

        The sparsity pattern depends on the configuration (MuJoCo drops exact zeros),
        so it is read afresh at every call.
        """
        d = self._data
        adr = d.moment_rowadr[self._rows]
        nnz = d.moment_rownnz[self._rows]
        starts = np.zeros(len(nnz), dtype=np.int64)
        np.cumsum(nnz[:-1], out=starts[1:])
        idx = np.repeat(adr - starts, nnz) + np.arange(int(nnz.sum()))
        return np.add.reduceat(d.actuator_moment[idx] * qvel[d.moment_colind[idx]], starts)

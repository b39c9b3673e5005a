"""Soil contact over a physics step: the law of :func:`legsim.soil.step_force`, applied exactly.

MuJoCo applies each foot's soil force through two actuators per axis: a force
actuator (``ctrl = s``, explicit) and a damper (``force = -ctrl * v``), whose
velocity MuJoCo's implicit integrators take at the end of the step. Any force of
the form ``s - g v`` is therefore applied with ``v`` the velocity the step
produces (``J(q_k) v_{k+1}``), which is what keeps 1e6 N s/m soils stable. For the
law evaluated at the end of the step this means, per axis:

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
velocity (to :data:`RTOL` / :data:`ATOL`) and every bound holds exactly.

**No consistent flag.** The paper's tangential force appears in full the moment a
foot touches the soil (with B_x = 2e6 N s/m, ``B_x v`` is kilonewtons at mm/s), so a
lightly loaded foot above the soil at the start of a step can have no consistent
contact flag: touching, the tangential force lifts it out; free, it sinks in. Such a
foot is held free for that step and, if it ends inside, enters the soil at the next
step with its touchdown point at the crossing. That step does not obey the law
exactly (``soil_exact`` is False, counted in ``contact_inexact_steps``), but its
bounds hold. (Resolving it on the surface instead, with a Filippov fraction of the
contact force, cost several extra steps per step and converged worse in the step.)
With a Coulomb bound (``ground.soil.friction``) the law is continuous and the case
does not arise.

A row that is neither consistent saturated nor linear (the feet's axes are coupled
through the legs, so a pure active set can cycle) keeps its bound, which the force
must not cross; that step is also counted as inexact.

Scalar Python on purpose: for a handful of feet it is several times faster than
NumPy on tiny arrays. :func:`legsim.soil.step_force` is the reference the tests
compare it with.
"""

from __future__ import annotations

import math

import mujoco
import numpy as np

from legsim.soil import SoilParams

__all__ = ["SoilContact", "RTOL", "ATOL", "SLIDE_TOL", "MAX_ITERATIONS"]

#: relative tolerance of the acted force against the law
RTOL = 1e-6
#: N: absolute tolerance. Forces of the form -c v with c ~ 1e6 N s/m are known to the
#: precision of MuJoCo's iterative step (velocities to ~1e-11 m/s), about 1e-5 N.
ATOL = 1e-5
#: active-set iterations per step before the step is accepted as unresolved
MAX_ITERATIONS = 40
#: a sliding foot's force is accepted within this fraction below the cone (never above it)
SLIDE_TOL = 1e-3
_AIM = 1.0 - 0.5 * SLIDE_TOL  # where in that band a sliding foot's force is aimed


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
        exact: the acted forces equal the law at the applied velocity.
        inexact_steps: how many accepted steps were not exact.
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
        self._pos: list[float] = pos
        self._stored = [pos[3 * i + a] for i in range(n) for a in (0, 1)]
        self._was = [False] * n  # the last step ended inside the soil
        self._s = [0.0] * (3 * n)
        self._g = [0.0] * (3 * n)
        self._used = [False] * n  # contact flag of the rows written
        self._free = [False] * n  # feet held free for this step (no consistent flag)
        self._seen: list[set] = [set() for _ in range(n)]  # flags tried in this step
        self._lock: list[float | None] = [None] * (3 * n)
        self._rows_seen: list[set] = [set() for _ in range(3 * n)]
        self._slides: list[list] = [[] for _ in range(n)]  # (c, |F| - mu F_n) of this step's tries
        self._slide_rows = [False] * n  # the rows written are the stick rows scaled by lambda
        self._slide_c = [0.0] * n
        self._slid = [False] * n  # the law at the last applied velocity slides
        self.force = [0.0] * (3 * n)
        self.velocity = [0.0] * (3 * n)
        self.damping = [0.0] * (3 * n)
        self.anchor = list(self._stored)
        self.contact = [False] * n
        self.sliding = [False] * n
        self.slip = [0.0] * n
        self.exact = True
        self.inexact_steps = 0
        self._last = None  # (velocity, law) of the last retry

    # -- one step ---------------------------------------------------------------------

    def begin(self) -> None:
        """Read the feet after ``mj_step1`` and write the first guess of the step's rows."""
        self._pos = self._length.tolist()
        n = self.n
        self._free = [False] * n
        self._seen = [set() for _ in range(n)]
        self._lock = [None] * (3 * n)
        self._rows_seen = [set() for _ in range(3 * n)]
        self._slides = [[] for _ in range(n)]
        self._last = None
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
        """n flags: the last accepted step ended inside the soil."""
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
        self._last = (velocity, law)
        self._slid = law[4]
        ok = self._consistent(acted, law[0])
        self._lock_cycles(acted, law[0])
        for i in range(self.n):
            j = 3 * i
            if law[4][i] and self._slide_rows[i] and self._slide_c[i] > 0.0:
                # (1 / lambda tried, the force's size, the size aimed at)
                cap = math.hypot(law[0][j], law[0][j + 1])
                self._slides[i].append((1.0 / self._slide_c[i], math.hypot(acted[j], acted[j + 1]), cap * _AIM))
            else:
                self._slides[i] = []
            used = self._used[i]
            self._seen[i].add(used)
            if law[1][i] != used and len(self._seen[i]) == 2 and not self._free[i]:
                self._free[i] = True  # no consistent flag (see the module docstring)
                ok = False
        if ok:
            return True
        self._apply_law(velocity)
        return False

    def bounds_hold(self, velocity: list[float]) -> bool:
        """Whether the force that acted in the last try obeys every saturation and the cone."""
        p = self.p
        tlo, thi = p.t_limit
        nlo, nhi = p.n_limit
        acted = [s - g * v for s, g, v in zip(self._s, self._g, velocity)]
        for i in range(self.n):
            if not self._used[i]:
                continue
            fx, fy, fz = acted[3 * i : 3 * i + 3]
            if fz < nlo or fz > nhi or fx < tlo or fx > thi or fy < tlo or fy > thi:
                return False
            if p.friction is not None and math.hypot(fx, fy) > p.friction * max(fz, 0.0) * (1.0 + RTOL) + ATOL:
                return False
        return True

    def clamp_to_bounds(self, velocity: list[float], margin: float = 0.9) -> None:
        """Last resort for a step the iteration did not settle: constant forces inside the bounds.

        Each foot gets the force of its last try, clipped to the saturations, with its
        tangential part scaled to ``margin`` times the cone. Call :meth:`rewrite` after
        restoring the state, then step once more.
        """
        p = self.p
        tlo, thi = p.t_limit
        nlo, nhi = p.n_limit
        acted = [s - g * v for s, g, v in zip(self._s, self._g, velocity)]
        for i in range(self.n):
            j = 3 * i
            if not self._used[i]:
                continue
            fz = min(max(acted[j + 2], nlo), nhi)
            fx, fy = (min(max(f, tlo), thi) for f in acted[j : j + 2])
            if p.friction is not None:
                cap, size = p.friction * max(fz, 0.0) * margin, math.hypot(fx, fy)
                if size > cap:
                    fx, fy = fx * cap / size, fy * cap / size
            self._s[j : j + 3] = [fx, fy, fz]
            self._g[j : j + 3] = [0.0, 0.0, 0.0]

    def accept(self, velocity: list[float]) -> None:
        """Commit the accepted step: acted forces, anchors, slip."""
        n, h, th = self.n, self.h, self.theta
        self.force = [s - g * v for s, g, v in zip(self._s, self._g, velocity)]
        self.velocity = list(velocity)
        last = self._last
        law = last[1] if last is not None and last[0] == velocity else self._law(velocity)
        _, contact, anchor, damping, sliding, nxt = law
        self.contact, self.anchor, self.damping, self.sliding = contact, anchor, damping, sliding
        pure = self._law(velocity, pure=True)[0] if any(self._free) else law[0]
        self._slid = sliding
        self.exact = all(abs(f - g) <= ATOL + RTOL * abs(g) for j, (f, g) in enumerate(zip(self.force, pure))
                         if not (sliding[j // 3] and self._slide_rows[j // 3] and j % 3 < 2))
        for i in range(n):
            if sliding[i] and self._slide_rows[i]:
                j = 3 * i
                size, cap = math.hypot(self.force[j], self.force[j + 1]), math.hypot(pure[j], pure[j + 1])
                self.exact = self.exact and (1.0 - SLIDE_TOL) * cap <= size <= cap * (1.0 + RTOL) + ATOL
        if not self.exact:
            self.inexact_steps += 1
        was = [False] * n
        for i in range(n):
            j = 3 * i
            pz = self._pos[j + 2]
            ez = pz + th * h * velocity[j + 2]
            if sliding[i]:
                self.slip[i] += math.hypot(nxt[2 * i] - anchor[2 * i], nxt[2 * i + 1] - anchor[2 * i + 1])
            if self._free[i] and ez < 0.0 and pz > 0.0:
                # held free but ending inside: it enters at the next step, anchored at the crossing
                f = pz / (pz - ez)
                nxt[2 * i] = self._pos[j] + f * th * h * velocity[j]
                nxt[2 * i + 1] = self._pos[j + 1] + f * th * h * velocity[j + 1]
            was[i] = ez < 0.0
        self._stored = nxt
        self._was = was

    def _slide_guess(self, i: int, lam: float) -> float:
        """The scale lambda of a sliding foot's rows for the next try.

        With the foot's tangential response ``v = w + a F`` the scaled rows give
        ``F = lambda t(w) / (1 + lambda G a)``: ``1/|F|`` is affine in ``1/lambda``, so a
        secant in those variables over this step's tries converges in one or two,
        although ``|F|(lambda)`` is flat until lambda is tiny (the soil damper G = 2e6
        holds the foot).
        """
        hist = self._slides[i]
        if not hist:
            return lam
        if hist[-1][2] <= 0.0:
            return 0.0  # no normal force: no tangential force
        if len(hist) == 1:
            u0, f0, t0 = hist[0]
            return t0 / (u0 * f0) if f0 > 0.0 else lam
        (u0, f0, t0), (u1, f1, t1) = hist[-2], hist[-1]
        r0 = 1.0 / f0 - 1.0 / t0 if f0 > 0.0 else math.inf
        r1 = 1.0 / f1 - 1.0 / t1 if f1 > 0.0 else math.inf
        if math.isfinite(r0) and math.isfinite(r1) and r1 != r0:
            u = u1 - r1 * (u1 - u0) / (r1 - r0)
        else:
            u = u1 * f1 / t1 if f1 > 0.0 else u1
        if u <= 1.0:
            if f1 > t1 and u1 <= 1.0:
                return 1.0 / (8.0 * max(u1, 1.0))  # the stick rows hold too much: step out
            return 1.0  # the force cannot reach the cone: the foot sticks (the stick rows decide)
        if f1 > t1 and u < u1 and abs(u - u1) < 1e-6 * u1:
            u = 8.0 * u1  # flat: the damper still holds the foot, step out
        return 1.0 / u

    def _lock_cycles(self, acted: list[float], law: list[float]) -> None:
        """A row that was tried both saturated and linear and fits neither keeps its bound."""
        for j in range(3 * self.n):
            saturated = self._g[j] == 0.0 and self._used[j // 3]
            self._rows_seen[j].add(saturated)
            if (self._lock[j] is None and len(self._rows_seen[j]) == 2 and saturated
                    and abs(acted[j] - law[j]) > ATOL + RTOL * abs(law[j])):
                self._lock[j] = self._s[j]

    # -- the law, scalar ----------------------------------------------------------------

    def _law(self, vel: list[float], pure: bool = False):
        """The law of :func:`legsim.soil.step_force` at velocities ``vel`` (flat lists).

        Unless ``pure``, feet held free for this step get no force.
        """
        p, h, th = self.p, self.h, self.theta
        kx, bx, ky, by, mexp, mu = p.kx, p.bx, p.ky, p.by, p.m, p.friction
        tlo, thi = p.t_limit
        nlo, nhi = p.n_limit
        pos, stored, was = self._pos, self._stored, self._was
        free = [False] * self.n if pure else self._free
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
            if was[i] and pz <= 0.0:
                ax, ay = stored[2 * i], stored[2 * i + 1]
            elif pz > 0.0:  # touchdown: anchor where the straight path crosses the surface
                f = pz / (pz - ez)
                ax, ay = px + f * (ex - px), py + f * (ey - py)
            else:
                ax, ay = px, py
            cz = by * (-pz) ** mexp if pz < 0.0 else (by if mexp == 0.0 else 0.0)
            fx = -kx * (ex - ax) - bx * vx
            fy = -kx * (ey - ay) - bx * vy
            fz = -ky * ez - cz * vz
            fx = tlo if fx < tlo else (thi if fx > thi else fx)
            fy = tlo if fy < tlo else (thi if fy > thi else fy)
            fz = nlo if fz < nlo else (nhi if fz > nhi else fz)
            nx, ny = ax, ay
            if mu is not None:
                cap = mu * fz if fz > 0.0 else 0.0
                norm = math.hypot(fx, fy)
                if norm > cap:
                    # sliding: the trial force returned radially onto the cone
                    sliding[i] = True
                    fx, fy = fx * cap / norm, fy * cap / norm
                    # the spring (a bristle with its damper in parallel) relaxes by backward
                    # Euler under the sliding force; the anchor takes the rest (the slip)
                    zx, zy = px - ax, py - ay
                    k = h / (kx * h + bx) if kx * h + bx > 0.0 else 0.0
                    zx, zy = zx - k * (fx + kx * zx), zy - k * (fy + kx * zy)
                    nx, ny = ex - zx, ey - zy
            force[j], force[j + 1], force[j + 2] = fx, fy, fz
            damping[j], damping[j + 1], damping[j + 2] = bx, bx, cz
            anchor[2 * i], anchor[2 * i + 1] = ax, ay
            nxt[2 * i], nxt[2 * i + 1] = nx, ny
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
            self._slide_rows[i] = False
            if sliding[i]:
                # The stick rows scaled by lambda = mu F_n / |trial|: MuJoCo then applies
                # lambda * trial(v) at the velocity the step produces, the radial return
                # with its direction consistent by construction; lambda is sized in retry.
                tx = -p.kx * (pos[j] - anchor[2 * i]) - (damping[j] + th * h * p.kx) * vel[j]
                ty = -p.kx * (pos[j + 1] - anchor[2 * i + 1]) - (damping[j + 1] + th * h * p.kx) * vel[j + 1]
                trial = math.hypot(tx, ty)
                cap = math.hypot(force[j], force[j + 1])
                lam = self._slide_guess(i, cap * _AIM / trial if trial > 0.0 else 0.0)
                lam = min(1.0, max(0.0, lam))
                self._slide_rows[i] = True
                self._slide_c[i] = lam
                for a in (0, 1):
                    s[j + a] = -lam * p.kx * (pos[j + a] - anchor[2 * i + a])
                    g[j + a] = lam * (damping[j + a] + th * h * p.kx)
                continue
            for a in (0, 1):
                f = force[j + a]
                if f <= tlo or f >= thi:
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
            on_cone = self._slide_rows[i] and self._slid[i]
            for a in range(3):
                if on_cone and a < 2:
                    continue  # the direction is the trial's by construction; the size is checked below
                if self._lock[j + a] is None and abs(acted[j + a] - law[j + a]) > ATOL + RTOL * abs(law[j + a]):
                    return False
            if on_cone and math.hypot(acted[j], acted[j + 1]) < (1.0 - SLIDE_TOL) * math.hypot(law[j], law[j + 1]):
                return False
            if not self._used[i]:
                continue
            fx, fy, fz = acted[j], acted[j + 1], acted[j + 2]
            if fz < nlo or fz > nhi or fx < tlo or fx > thi or fy < tlo or fy > thi:
                return False
            if mu is not None and math.hypot(fx, fy) > mu * max(fz, 0.0) * (1.0 + RTOL) + ATOL:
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

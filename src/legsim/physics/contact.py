"""Soil contact over a physics step: the law of :func:`legsim.physics.soil.step_force`, applied exactly.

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

**Coupled saturations.** The feet's axes are coupled through the legs, so the plain
iteration can cycle: a row saturated at its lower bound asks for its upper one and
back, or two rows each flip the other. When a row is off the law in two tries of a
step, the rows off the law in that step get their active set from a box QP on their
measured mobility (:meth:`SoilContact._solve_coupled`, :func:`box_qp`): strictly
convex, so that set exists and is unique. Only if that fails
:data:`MAX_COUPLED_SOLVES` times does a cycling row keep its bound (the force does
not cross it, but misses the law; counted as inexact and as unresolved impulse).

The per-step work (the law, the rows, the checks, the foot velocities) is compiled
with numba (:func:`legsim.physics.soil.step_force_kernel` and the kernels here, on flat arrays); the rare paths (the
Coulomb secant, the last-resort clamp) stay in Python. :func:`legsim.physics.soil.step_force`
is the reference the tests compare it with.
"""

from __future__ import annotations

import math

import mujoco
import numpy as np
from numba import njit
from scipy.linalg import solve_triangular
from scipy.optimize import lsq_linear

from legsim.physics.soil import SoilParams, step_force_kernel

__all__ = ["SoilContact", "box_qp", "RTOL", "ATOL", "SLIDE_TOL", "MAX_ITERATIONS", "MAX_COUPLED_SOLVES", "COUPLED_PROBE"]

#: relative tolerance of the acted force against the law
RTOL = 1e-6
#: N: absolute tolerance. Forces of the form -c v with c ~ 1e6 N s/m are known to the
#: precision of MuJoCo's iterative step (velocities to ~1e-11 m/s), about 1e-5 N.
ATOL = 1e-5
#: active-set iterations per step before the step is accepted as unresolved
MAX_ITERATIONS = 40
#: coupled box solves per step before cycling rows keep their bound
MAX_COUPLED_SOLVES = 4
#: N: the force step of the trial steps that measure the feet's mobility
COUPLED_PROBE = 1.0
#: a sliding foot's force is accepted within this fraction below the cone (never above it)
SLIDE_TOL = 1e-3
_AIM = 1.0 - 0.5 * SLIDE_TOL  # where in that band a sliding foot's force is aimed


# -- compiled kernels (flat arrays: 3 n forces and velocities, 2 n anchors, n flags) -------
#
# prm = [kx, bx, ky, by, m, mu (< 0: no bound), tlo, thi, nlo, nhi, h, theta]


@njit(cache=True)
def _rows_kernel(pos, force, contact, anchor, damping, sliding, lock, locked, prm, s, g, used):
    """The actuator rows (s, g) reproducing the law; sliding feet are left to the caller."""
    kx, ky = prm[0], prm[2]
    tlo, thi, nlo, nhi, h, th = prm[6], prm[7], prm[8], prm[9], prm[10], prm[11]
    n = contact.shape[0]
    for i in range(n):
        j = 3 * i
        used[i] = contact[i]
        if not contact[i]:
            for a in range(3):
                s[j + a] = 0.0
                g[j + a] = 0.0
            continue
        fz = force[j + 2]
        if fz <= nlo or fz >= nhi:  # a saturated normal force no longer depends on v
            s[j + 2], g[j + 2] = fz, 0.0
        else:
            s[j + 2], g[j + 2] = -ky * pos[j + 2], damping[j + 2] + th * h * ky
        if sliding[i]:
            continue
        for a in range(2):
            f = force[j + a]
            if f <= tlo or f >= thi:
                s[j + a], g[j + a] = f, 0.0
            else:
                s[j + a] = -kx * (pos[j + a] - anchor[2 * i + a])
                g[j + a] = damping[j + a] + th * h * kx
    for j in range(3 * n):
        if locked[j] and used[j // 3]:
            s[j], g[j] = lock[j], 0.0


@njit(cache=True)
def _apply_kernel(pos, vel, stored, was, free, prm, lock, locked, s, g, used, slide_rows, ctrl):
    """Law at vel, its rows into s, g and MuJoCo's ctrl; returns the law when a foot slides, else None."""
    law = step_force_kernel(pos, vel, stored, was, free, prm)
    force, contact, anchor, damping, sliding = law[0], law[1], law[2], law[3], law[4]
    _rows_kernel(pos, force, contact, anchor, damping, sliding, lock, locked, prm, s, g, used)
    slide_rows[:] = False
    n3 = s.shape[0]
    ctrl[:n3] = s
    ctrl[n3:] = g
    return law, sliding.any()


@njit(cache=True)
def _begin_kernel(length, free, seen_in, seen_out, locked, seen_sat, seen_lin, seen_bad):
    """The start of a step: the feet's positions, and this step's active-set memory cleared."""
    seen_bad[:] = False
    free[:] = False
    seen_in[:] = False
    seen_out[:] = False
    locked[:] = False
    seen_sat[:] = False
    seen_lin[:] = False
    return length.copy()


@njit(cache=True)
def _close(a, b):
    return abs(a - b) <= ATOL + RTOL * abs(b)


@njit(cache=True)
def _foot_matches(acted, law, locked, j, on_cone, honour_locks):
    """Foot j // 3's acted force equals the law (on the cone: within SLIDE_TOL below it, same direction)."""
    for a in range(3):
        if on_cone and a < 2:
            continue  # the direction is the trial's by construction; the size is checked below
        if honour_locks and locked[j + a]:
            continue
        if not _close(acted[j + a], law[j + a]):
            return False
    if on_cone:
        size = math.sqrt(acted[j] ** 2 + acted[j + 1] ** 2)
        cap = math.sqrt(law[j] ** 2 + law[j + 1] ** 2)
        if size < (1.0 - SLIDE_TOL) * cap or size > cap * (1.0 + RTOL) + ATOL:
            return False
    return True


@njit(cache=True)
def _in_bounds(acted, j, prm):
    """Foot j // 3's acted force obeys every saturation and the cone (to RTOL / ATOL)."""
    mu, tlo, thi, nlo, nhi = prm[5], prm[6], prm[7], prm[8], prm[9]
    fx, fy, fz = acted[j], acted[j + 1], acted[j + 2]
    if fz < nlo or fz > nhi or fx < tlo or fx > thi or fy < tlo or fy > thi:
        return False
    return not (mu >= 0.0 and math.sqrt(fx * fx + fy * fy) > mu * max(fz, 0.0) * (1.0 + RTOL) + ATOL)


@njit(cache=True)
def _bounds_kernel(acted, used, prm):
    """Every foot in contact obeys its bounds."""
    for i in range(used.shape[0]):
        if used[i] and not _in_bounds(acted, 3 * i, prm):
            return False
    return True


@njit(cache=True)
def _consistent_kernel(acted, law, locked, used, slide_rows, slid, prm):
    """The acted force equals the law (sliding feet: on the cone) and obeys every bound."""
    for i in range(used.shape[0]):
        j = 3 * i
        if not _foot_matches(acted, law, locked, j, slide_rows[i] and slid[i], True):
            return False
    return _bounds_kernel(acted, used, prm)


@njit(cache=True)
def _lock_kernel(acted, law, s, g, used, seen_saturated, seen_linear, seen_bad, lock, locked, may_lock):
    """Whether rows cycle: a row off the law now that was off it in an earlier try of this step.

    ``seen_bad`` collects every row off the law in this step. With ``may_lock`` (the last
    resort) a row tried both saturated and linear that fits neither keeps its bound.
    """
    cycling = False
    for j in range(s.shape[0]):
        saturated = g[j] == 0.0 and used[j // 3]
        if saturated:
            seen_saturated[j] = True
        else:
            seen_linear[j] = True
        if locked[j] or _close(acted[j], law[j]) or not used[j // 3]:
            continue
        if seen_bad[j]:
            cycling = True
        seen_bad[j] = True
        if may_lock and seen_saturated[j] and seen_linear[j] and saturated:
            lock[j] = s[j]
            locked[j] = True
    return cycling


@njit(cache=True)
def _moment_kernel(moment, rowadr, rownnz, colind, first, count, qvel):
    """(count,) J qvel for actuators first .. first + count - 1, from MuJoCo's sparse moments."""
    out = np.zeros(count)
    for r in range(count):
        a, k = rowadr[first + r], rownnz[first + r]
        acc = 0.0
        for c in range(a, a + k):
            acc += moment[c] * qvel[colind[c]]
        out[r] = acc
    return out


@njit(cache=True)
def _retry_kernel(pos, vel, stored, was, free, prm, s, g, used, locked, lock, seen_sat, seen_lin, seen_bad,
                  seen_in, seen_out, slide_rows, may_lock):
    """One check of a step: (consistent, acted force, law, cycling rows); updates locks and held-free feet."""
    acted = s - g * vel
    law = step_force_kernel(pos, vel, stored, was, free, prm)
    ok = _consistent_kernel(acted, law[0], locked, used, slide_rows, law[4], prm)
    cycling = _lock_kernel(acted, law[0], s, g, used, seen_sat, seen_lin, seen_bad, lock, locked, may_lock)
    contact = law[1]
    for i in range(used.shape[0]):
        if used[i]:
            seen_in[i] = True
        else:
            seen_out[i] = True
        if contact[i] != used[i] and not free[i] and seen_in[i] and seen_out[i]:
            free[i] = True  # no consistent flag (see the module docstring)
            ok = False
    return ok, acted, law, cycling


@njit(cache=True)
def _accept_kernel(pos, vel, stored, was, free, prm, s, g, law, slide_rows, slip):
    """Commit a step: (acted force, exact, unresolved force, next stored anchors, next inside flags).

    The unresolved force (N) sums how far the feet not held free are from the law (zero
    when exact); slip is updated in place.
    """
    h, th = prm[10], prm[11]
    n = was.shape[0]
    force = s - g * vel
    anchor, sliding, nxt = law[2], law[4], law[5].copy()
    if free.any():
        pure = step_force_kernel(pos, vel, stored, was, np.zeros(n, dtype=np.bool_), prm)[0]
    else:
        pure = law[0]
    exact = True
    unresolved = 0.0
    no_locks = np.zeros(3 * n, dtype=np.bool_)  # exactness is against the law itself
    for i in range(n):
        j = 3 * i
        if not _foot_matches(force, pure, no_locks, j, sliding[i] and slide_rows[i], False):
            exact = False
            if not free[i]:  # (a foot held free follows the documented rule)
                unresolved += abs(force[j] - pure[j]) + abs(force[j + 1] - pure[j + 1]) + abs(force[j + 2] - pure[j + 2])
        if sliding[i]:
            slip[i] += math.sqrt((nxt[2 * i] - anchor[2 * i]) ** 2 + (nxt[2 * i + 1] - anchor[2 * i + 1]) ** 2)
    inside = np.zeros(n, dtype=np.bool_)
    for i in range(n):
        j = 3 * i
        pz = pos[j + 2]
        ez = pz + th * h * vel[j + 2]
        if free[i] and ez < 0.0 and pz > 0.0:
            # held free but ending inside: it enters at the next step, anchored at the crossing
            f = pz / (pz - ez)
            nxt[2 * i] = pos[j] + f * th * h * vel[j]
            nxt[2 * i + 1] = pos[j + 1] + f * th * h * vel[j + 1]
        inside[i] = ez < 0.0
    return force, exact, unresolved, nxt, inside


def box_qp(hessian: np.ndarray, linear: np.ndarray, lo: np.ndarray, hi: np.ndarray) -> np.ndarray | None:
    """argmin over lo <= f <= hi of ``f.H f / 2 - c.f`` for a symmetric positive definite H.

    Args:
        hessian: (n, n) H.
        linear: (n,) c.
        lo, hi: (n,) bounds (may be infinite).

    Returns:
        (n,) the minimiser, exact to rounding (bounded-variable least squares on the
        Cholesky factor, ``|L^T f - L^-1 c|^2``), or None if H is not positive definite.
    """
    try:
        factor = np.linalg.cholesky(hessian)
    except np.linalg.LinAlgError:
        return None
    rhs = solve_triangular(factor, linear, lower=True)
    return lsq_linear(factor.T, rhs, bounds=(lo, hi), method="bvls", tol=1e-14).x


class SoilContact:
    """The soil state of every foot and the step-wise application of the law.

    Args:
        model: the compiled model (soil actuators laid out as in :mod:`legsim.robots.model`).
        data: the run's MjData; the kernel reads and writes views of it.
        first_spring: actuator id of the first soil force actuator ((n_legs, 3) of them,
            then the (n_legs, 3) dampers).
        n_feet: number of feet.
        params: soil constants.
        position_weight: theta of the evaluation point (1: end of step; 0: explicit).
        implicit: whether the integrator applies the damper at the end-of-step
            velocity (all but ``euler``).

    Attributes (flat arrays, refreshed by :meth:`accept`):
        force: (3 n,) acted force components, N.
        velocity: (3 n,) velocities the force was applied with, m/s.
        damping: (3 n,) damping coefficients (B_x, B_x, B_y d^m), N s/m.
        anchor: (2 n,) touchdown points the springs used, m.
        contact: (n,) in the soil over the step.
        sliding: (n,) on the friction cone over the step.
        slip: (n,) cumulative slip distances (anchor drag), m.
        exact: the acted forces equal the law at the applied velocity.
        inexact_steps: how many accepted steps were not exact.
        unresolved_impulse: N s, summed over the inexact steps: how far the force that
            acted was from the law on the feet not held free (rows kept at a bound).
    """

    def __init__(self, model: mujoco.MjModel, data: mujoco.MjData, first_spring: int, n_feet: int,
                 params: SoilParams, position_weight: float, implicit: bool):
        n = n_feet
        self.n = n
        self.p = params
        self.h = float(model.opt.timestep)
        self.theta = float(position_weight)
        self.implicit = implicit
        mu = -1.0 if params.friction is None else float(params.friction)
        self._prm = np.array([params.kx, params.bx, params.ky, params.by, params.m, mu, params.t_limit[0],
                              params.t_limit[1], params.n_limit[0], params.n_limit[1], self.h, self.theta])
        s0 = first_spring
        self._first = s0
        self._length = data.actuator_length[s0 : s0 + 3 * n]
        self._vel0 = data.actuator_velocity[s0 : s0 + 3 * n]
        self._ctrl = data.ctrl[s0 : s0 + 6 * n]
        self._data = data
        pos = self._length.copy()
        self._pos = pos
        self._stored = pos.reshape(n, 3)[:, :2].ravel().copy()
        self._was = np.zeros(n, dtype=bool)  # the last step ended inside the soil
        self._s = np.zeros(3 * n)
        self._g = np.zeros(3 * n)
        self._used = np.zeros(n, dtype=bool)  # contact flag of the rows written
        self._free = np.zeros(n, dtype=bool)  # feet held free for this step (no consistent flag)
        self._seen_in = np.zeros(n, dtype=bool)  # contact flags tried in this step
        self._seen_out = np.zeros(n, dtype=bool)
        self._lock = np.zeros(3 * n)
        self._locked = np.zeros(3 * n, dtype=bool)
        self._seen_sat = np.zeros(3 * n, dtype=bool)
        self._seen_lin = np.zeros(3 * n, dtype=bool)
        self._seen_bad = np.zeros(3 * n, dtype=bool)  # rows off the law in a try of this step
        self._slides: list[list] = [[] for _ in range(n)]  # (1/lambda, |F|, aim) of this step's tries
        self._slide_rows = np.zeros(n, dtype=bool)  # the rows written are the stick rows scaled by lambda
        self._slide_c = np.zeros(n)
        self._last = None  # (velocity, law) of the last retry
        self._step_again = None
        self._solves = 0  # coupled solves in this step
        self.probe_steps = 0
        self.force = np.zeros(3 * n)
        self.velocity = np.zeros(3 * n)
        self.damping = np.zeros(3 * n)
        self.anchor = self._stored.copy()
        self.contact = np.zeros(n, dtype=bool)
        self.sliding = np.zeros(n, dtype=bool)
        self.slip = np.zeros(n)
        self.exact = True
        self.inexact_steps = 0
        self.unresolved_impulse = 0.0

    # -- one step ---------------------------------------------------------------------

    def begin(self) -> None:
        """Read the feet after ``mj_step1`` and write the first guess of the step's rows."""
        self._pos = _begin_kernel(self._length, self._free, self._seen_in, self._seen_out, self._locked,
                                  self._seen_sat, self._seen_lin, self._seen_bad)
        if self.p.friction is not None:
            self._slides = [[] for _ in range(self.n)]
        self._last = None
        self._solves = 0
        self._apply_law(self._vel0.copy())

    def rewrite(self) -> None:
        """Write the current actuator rows again (after the state, ctrl included, was restored)."""
        n3 = 3 * self.n
        self._ctrl[:n3] = self._s
        self._ctrl[n3:] = self._g

    def positions(self) -> np.ndarray:
        """(3 n,) foot positions at the start of the current step, m."""
        return self._pos

    def stored_anchor(self) -> np.ndarray:
        """(2 n,) stored points the next step starts from, m."""
        return self._stored

    def in_contact(self) -> np.ndarray:
        """(n,) the last accepted step ended inside the soil."""
        return self._was

    def applied_velocity(self) -> np.ndarray:
        """(3 n,) foot velocities the last ``mj_step2`` applied the dampers with, m/s.

        MuJoCo's sparse actuator moments are read afresh at every call: their sparsity
        pattern depends on the configuration (exact zeros are dropped).
        """
        if not self.implicit:
            return self._vel0.copy()
        d = self._data
        return _moment_kernel(d.actuator_moment, d.moment_rowadr, d.moment_rownnz, d.moment_colind,
                              self._first, 3 * self.n, d.qvel)

    def retry(self, velocity: np.ndarray) -> bool:
        """After ``mj_step2``: is the step consistent? If not, prepare the rows for another try.

        Args:
            velocity: the applied velocities (:meth:`applied_velocity`).

        Returns:
            True if the force that acted equals the law at ``velocity`` and obeys its
            bounds (accept the step); False if the rows were changed (step again, after
            restoring the state and calling :meth:`rewrite`).
        """
        may_lock = self._step_again is None or self._solves >= MAX_COUPLED_SOLVES
        ok, acted, law, cycling = _retry_kernel(self._pos, velocity, self._stored, self._was, self._free, self._prm,
                                                self._s, self._g, self._used, self._locked, self._lock,
                                                self._seen_sat, self._seen_lin, self._seen_bad, self._seen_in,
                                                self._seen_out, self._slide_rows, may_lock)
        self._last = (velocity, law)
        if self.p.friction is not None:
            for i in np.nonzero(law[4] | self._slide_rows)[0]:
                j = 3 * i
                if law[4][i] and self._slide_rows[i] and self._slide_c[i] > 0.0:
                    cap = math.hypot(law[0][j], law[0][j + 1])
                    self._slides[i].append((1.0 / self._slide_c[i], math.hypot(acted[j], acted[j + 1]), cap * _AIM))
                else:
                    self._slides[i] = []
        if ok:
            return True
        if not may_lock and cycling:
            rows = np.nonzero(self._seen_bad)[0]
            rows = rows[self._used[rows // 3] & ~law[4][rows // 3] & ~self._slide_rows[rows // 3]]
            if rows.size:
                self._solves += 1
                self._solve_coupled(rows, velocity, law)
                return False
        self._apply_law(velocity)
        return False

    def attach_stepper(self, step_again) -> None:
        """Let the contact take trial steps of its own: ``step_again()`` restores the state
        the current step started from, calls ``mj_step1``, :meth:`rewrite` and ``mj_step2``
        (the same controls otherwise). Without it, cycling rows keep their bound at once."""
        self._step_again = step_again

    def _solve_coupled(self, rows: np.ndarray, velocity: np.ndarray, law) -> None:
        """Rows that cycle between saturated and linear: their active set from a box QP.

        With the other rows as the law at ``velocity`` gives them, the applied velocities
        of the rows ``R`` are affine in their forces, ``v = w + A f`` (measured with
        ``len(R) + 1`` trial steps of constant forces, 1 N apart). The law on them,
        ``f = clip(sigma - gamma v, lo, hi)``, is then the minimiser of
        ``f.(diag(1/gamma) + A) f / 2 - (sigma/gamma - w).f`` over the box (its KKT
        conditions are exactly the law, and the problem is strictly convex: A is the
        feet's mobility, symmetric positive semi-definite), solved exactly by bounded
        least squares. Each row is written saturated or linear as that solution says,
        and the step is taken again by the caller as usual: MuJoCo's implicit solve then
        gives the forces to its own precision.
        """
        p, th, h = self.p, self.theta, self.h
        _, _, anchor, damping, _, _ = law
        axis = rows % 3
        foot = rows // 3
        normal = axis == 2
        k = np.where(normal, p.ky, p.kx)
        ref = np.where(normal, 0.0, anchor[2 * foot + np.minimum(axis, 1)])
        sigma = -k * (self._pos[rows] - ref)
        gamma = damping[rows] + th * h * k
        lo = np.where(normal, p.n_limit[0], p.t_limit[0])
        hi = np.where(normal, p.n_limit[1], p.t_limit[1])
        self._apply_law(velocity)
        start = np.clip(sigma - gamma * velocity[rows], lo, hi)
        start = np.where(np.isfinite(start), start, 0.0)
        n = rows.size
        forces = np.repeat(start[None, :], n + 1, axis=0)
        forces[1:] += np.eye(n) * COUPLED_PROBE
        speeds = np.empty((n + 1, n))
        s_rows, g_rows = self._s[rows].copy(), self._g[rows].copy()
        for r in range(n + 1):
            self._s[rows], self._g[rows] = forces[r], 0.0
            self._step_again()
            speeds[r] = self.applied_velocity()[rows]
        self.probe_steps += n + 1
        mobility = (speeds[1:] - speeds[0]).T / COUPLED_PROBE  # [:, r] = dv / df_r
        offset = speeds[0] - mobility @ forces[0]
        f = box_qp(np.diag(1.0 / gamma) + 0.5 * (mobility + mobility.T), sigma / gamma - offset, lo, hi)
        if f is None:  # not positive definite: leave the rows to the plain iteration
            self._s[rows], self._g[rows] = s_rows, g_rows
            self.rewrite()
            return
        tol = 1e-9 * (1.0 + np.abs(f))
        at_lo, at_hi = np.abs(f - lo) <= tol, np.abs(f - hi) <= tol
        saturated = at_lo | at_hi
        self._s[rows] = np.where(at_lo, lo, np.where(at_hi, hi, sigma))
        self._g[rows] = np.where(saturated, 0.0, gamma)
        self.rewrite()

    def bounds_hold(self, velocity: np.ndarray) -> bool:
        """Whether the force that acted in the last try obeys every saturation and the cone."""
        return _bounds_kernel(self._s - self._g * velocity, self._used, self._prm)

    def clamp_to_bounds(self, velocity: np.ndarray, margin: float = 0.999) -> None:
        """Last resort for a step the iteration did not settle: constant forces inside the bounds.

        Each foot gets the force of its last try, clipped to the saturations, with its
        tangential part scaled to ``margin`` times the cone. Call :meth:`rewrite` after
        restoring the state, then step once more.
        """
        p = self.p
        tlo, thi = p.t_limit
        nlo, nhi = p.n_limit
        acted = self._s - self._g * velocity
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
            self._g[j : j + 3] = 0.0

    def accept(self, velocity: np.ndarray) -> None:
        """Commit the accepted step: acted forces, anchors, slip."""
        last = self._last
        if last is not None and last[0] is velocity:
            law = last[1]
        else:
            law = step_force_kernel(self._pos, velocity, self._stored, self._was, self._free, self._prm)
        self.force, self.exact, unresolved, self._stored, self._was = _accept_kernel(
            self._pos, velocity, self._stored, self._was, self._free, self._prm, self._s, self._g, law,
            self._slide_rows, self.slip)
        self.velocity = velocity
        _, self.contact, self.anchor, self.damping, self.sliding, _ = law
        if not self.exact:
            self.inexact_steps += 1
            self.unresolved_impulse += unresolved * self.h

    def _apply_law(self, vel: np.ndarray) -> None:
        """Write the actuator rows (s, g) that reproduce the law evaluated at ``vel``."""
        law, slides = _apply_kernel(self._pos, vel, self._stored, self._was, self._free, self._prm, self._lock,
                                    self._locked, self._s, self._g, self._used, self._slide_rows, self._ctrl)
        if slides:
            force, _, anchor, damping, sliding, _ = law
            self._write_sliding_rows(vel, force, anchor, damping, sliding)
            self.rewrite()

    def _write_sliding_rows(self, vel, force, anchor, damping, sliding) -> None:
        """Rows of the sliding feet: the stick rows scaled by lambda = mu F_n / |trial|.

        MuJoCo then applies lambda * trial(v) at the velocity the step produces, the
        radial return with its direction consistent by construction; lambda is sized by
        :meth:`_slide_guess` over this step's tries.
        """
        p, h, th = self.p, self.h, self.theta
        pos, s, g = self._pos, self._s, self._g
        for i in np.nonzero(sliding)[0]:
            j = 3 * i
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
            for a in range(3):
                if self._locked[j + a]:
                    s[j + a], g[j + a] = self._lock[j + a], 0.0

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

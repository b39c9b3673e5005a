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
measured mobility (:func:`coupled_setup`, :func:`coupled_finish`, MuJoCo's ``mju_boxQP``): strictly
convex, so that set exists and is unique. Only if that fails
:data:`MAX_COUPLED_SOLVES` times does a cycling row keep its bound (the force does
not cross it, but misses the law; counted as inexact and as unresolved impulse).

Every step of it is compiled with numba on one :class:`SoilBuffers` record
(:func:`legsim.physics.soil.step_force_flat` and the functions here: the law, the
rows, the checks, the Coulomb secant, the coupled solve, the last-resort clamp), so
that :mod:`legsim.physics.engine` runs them inside its compiled loop and
:class:`SoilContact` from Python. :func:`legsim.physics.soil.step_force` is the
reference the tests compare the law with.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import NamedTuple

import mujoco
import numpy as np
from numba import njit

from legsim.compiled import copy_to, step_kernel
from legsim.physics.native import call_box_qp, functions
from legsim.physics.soil import (
    LAW_BEKKER,
    LAW_PAPER,
    LAW_RFT,
    LAWS,
    P_BK_AREA,
    P_H,
    P_KX,
    P_KY,
    P_LAW,
    P_MU,
    P_NHI,
    P_NLO,
    P_THETA,
    P_THI,
    P_TLO,
    PRM_COLUMNS,
    Law,
    SoilParams,
    law_buffers,
    rut_depth,
    step_force_into,
    to_frame,
    to_world,
)

__all__ = [
    "SoilContact",
    "SoilBuffers",
    "soil_buffers",
    "soil_row",
    "copy_frames",
    "box_qp",
    "box_qp_kernel",
    "begin_step",
    "check_step",
    "carry_contact",
    "coupled_setup",
    "set_trial",
    "coupled_finish",
    "accept_step",
    "bounds_hold",
    "clamp_to_bounds",
    "applied_velocity",
    "rows_velocity_into",
    "accept_law",
    "box_qp_solve",
    "box_qp_into",
    "Coupled",
    "coupled_buffers",
    "write_ctrl",
    "leave_soil",
    "ACCEPT",
    "RESTEP",
    "COUPLED",
    "C_EXACT",
    "C_INEXACT",
    "C_IMPULSE",
    "C_PROBES",
    "C_SOLVES",
    "RTOL",
    "ATOL",
    "SLIDE_TOL",
    "MAX_ITERATIONS",
    "MAX_COUPLED_SOLVES",
    "COUPLED_PROBE",
]

#: columns of ``SoilBuffers.counters``: the last step exact (1/0), inexact steps, unresolved impulse
#: (N s), the coupled solve's trial steps, coupled solves in this step
C_EXACT, C_INEXACT, C_IMPULSE, C_PROBES, C_SOLVES = range(5)

#: relative tolerance of the acted force against the law
RTOL = 1e-6
#: N: absolute tolerance. Forces of the form -c v with c ~ 1e6 N s/m are known to the
#: precision of MuJoCo's iterative step (velocities to ~1e-11 m/s), about 1e-5 N.
ATOL = 1e-5
#: active-set iterations per step before the step is accepted as unresolved (80: with three to
#: five feet sliding together each foot's secant holds the others' lambda fixed, and some steps
#: settle only after 40 tries; no step of a run without a Coulomb bound takes so many)
MAX_ITERATIONS = 80
#: coupled box solves per step before cycling rows keep their bound
MAX_COUPLED_SOLVES = 4
#: N s/m: least slope of a nonlinear law's row in the coupled solve (a Hunt-Crossley row at the
#: surface has none)
GAMMA_FLOOR = 1e-6
#: N: the force step of the trial steps that measure the feet's mobility
COUPLED_PROBE = 1.0
#: a sliding foot's force is accepted within this fraction below the cone (never above it)
SLIDE_TOL = 1e-3
_AIM = 1.0 - 0.5 * SLIDE_TOL  # where in that band a sliding foot's force is aimed


# -- compiled kernels (flat arrays: 3 n forces and velocities, 2 n anchors, n flags) -------
#
# prm = [kx, bx, ky, by, m, mu (< 0: no bound), tlo, thi, nlo, nhi, h, theta]


@step_kernel
def _rows_kernel(pos, vel, force, contact, anchor, damping, sliding, lock, locked, prm, s, g, used, stiff, trial):
    """The actuator rows (s, g) reproducing the law evaluated at ``vel``; sliding feet are left to the caller.

    The paper's law is affine in the velocity, so its rows are exact whatever ``vel``. A
    nonlinear law (``prm[i, P_LAW] != LAW_PAPER``) gets its tangent at ``vel``: ``g = c + theta h K_t``
    with ``K_t`` the stiffness of its position part there, ``s = f(vel) + g vel``, so that
    ``s - g v`` is the law to first order about ``vel`` (a Newton step of the re-steps).
    """
    n = contact.shape[0]
    for i in range(n):
        kx, ky = prm[i, P_KX], prm[i, P_KY]
        tlo, thi, nlo, nhi = prm[i, P_TLO], prm[i, P_THI], prm[i, P_NLO], prm[i, P_NHI]
        h, th = prm[i, P_H], prm[i, P_THETA]
        linear = prm[i, P_LAW] == LAW_PAPER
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
        elif linear:
            s[j + 2], g[j + 2] = -ky * pos[j + 2], damping[j + 2] + th * h * ky
        else:
            g[j + 2] = damping[j + 2] + th * h * stiff[j + 2]
            s[j + 2] = trial[j + 2] + g[j + 2] * vel[j + 2]
        if sliding[i]:
            continue
        for a in range(2):
            f = force[j + a]
            if f <= tlo or f >= thi:
                s[j + a], g[j + a] = f, 0.0
            elif linear:
                s[j + a] = -kx * (pos[j + a] - anchor[2 * i + a])
                g[j + a] = damping[j + a] + th * h * kx
            else:
                g[j + a] = damping[j + a] + th * h * stiff[j + a]
                s[j + a] = trial[j + a] + g[j + a] * vel[j + a]
    for j in range(3 * n):
        if locked[j] and used[j // 3]:
            s[j], g[j] = lock[j], 0.0


@step_kernel
def _apply_kernel(
    law, pos, vel, stored, was, free, prm, deep, ruts, frames, lock, locked, s, g, used, slide_rows, ctrl
):
    """Law at vel into ``law``, its rows into s, g and MuJoCo's ctrl; whether a foot slides."""
    step_force_into(law, pos, vel, stored, was, free, prm, deep, ruts, frames)
    sliding = law.sliding
    _rows_kernel(
        pos,
        vel,
        law.force,
        law.contact,
        law.anchor,
        law.damping,
        sliding,
        lock,
        locked,
        prm,
        s,
        g,
        used,
        law.stiff,
        law.trial,
    )
    slide_rows[:] = False
    n3 = s.shape[0]
    for j in range(n3):
        ctrl[j] = s[j]
        ctrl[n3 + j] = g[j]
    for i in range(sliding.shape[0]):
        if sliding[i]:
            return True
    return False


@step_kernel
def _begin_kernel(pos, length, free, seen_in, seen_out, locked, seen_sat, seen_lin, seen_bad):
    """The start of a step: the feet's positions into ``pos``, and this step's active-set memory cleared."""
    seen_bad[:] = False
    free[:] = False
    seen_in[:] = False
    seen_out[:] = False
    locked[:] = False
    seen_sat[:] = False
    seen_lin[:] = False
    copy_to(pos, length)


@step_kernel
def _close(a, b):
    return abs(a - b) <= ATOL + RTOL * abs(b)


@step_kernel
def _foot_matches(acted, law, locked, j, on_cone, honour_locks):
    """Foot j // 3's acted force equals the law (on the cone: within SLIDE_TOL below it, same direction)."""
    for a in range(3):
        if on_cone and a < 2:
            continue  # the size and direction are checked below
        if honour_locks and locked[j + a]:
            continue
        if not _close(acted[j + a], law[j + a]):
            return False
    if on_cone:
        size = math.sqrt(acted[j] ** 2 + acted[j + 1] ** 2)
        cap = math.sqrt(law[j] ** 2 + law[j + 1] ** 2)
        if size < (1.0 - SLIDE_TOL) * cap or size > cap * (1.0 + RTOL) + ATOL:
            return False
        for a in range(2):  # the law's direction (the scaled rows' by construction; a wrong row never passes)
            if cap > 0.0 and not _close(acted[j + a], law[j + a] * size / cap):
                return False
    return True


@step_kernel
def _in_bounds(acted, j, prm):
    """Foot j // 3's acted force obeys every saturation and the cone (to RTOL / ATOL)."""
    i = j // 3
    mu, tlo, thi, nlo, nhi = prm[i, P_MU], prm[i, P_TLO], prm[i, P_THI], prm[i, P_NLO], prm[i, P_NHI]
    fx, fy, fz = acted[j], acted[j + 1], acted[j + 2]
    if fz < nlo or fz > nhi or fx < tlo or fx > thi or fy < tlo or fy > thi:
        return False
    return not (mu >= 0.0 and math.sqrt(fx * fx + fy * fy) > mu * max(fz, 0.0) * (1.0 + RTOL) + ATOL)


@step_kernel
def _bounds_kernel(acted, used, prm):
    """Every foot in contact obeys its bounds."""
    for i in range(used.shape[0]):
        if used[i] and not _in_bounds(acted, 3 * i, prm):
            return False
    return True


@step_kernel
def _consistent_kernel(acted, law, locked, used, slide_rows, slid, prm):
    """The acted force equals the law (sliding feet: on the cone) and obeys every bound."""
    for i in range(used.shape[0]):
        j = 3 * i
        if not _foot_matches(acted, law, locked, j, slide_rows[i] and slid[i], True):
            return False
    return _bounds_kernel(acted, used, prm)


@step_kernel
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


@step_kernel
def _moment_kernel(out, moment, rowadr, rownnz, colind, first, qvel):
    """J qvel for actuators first .. first + count - 1 into ``out`` (count,), from MuJoCo's sparse moments."""
    for r in range(out.shape[0]):
        a, k = rowadr[first + r], rownnz[first + r]
        acc = 0.0
        for c in range(a, a + k):
            acc += moment[c] * qvel[colind[c]]
        out[r] = acc


@step_kernel
def _retry_kernel(
    law,
    acted,
    pos,
    vel,
    stored,
    was,
    free,
    prm,
    deep,
    ruts,
    frames,
    s,
    g,
    used,
    locked,
    lock,
    seen_sat,
    seen_lin,
    seen_bad,
    seen_in,
    seen_out,
    slide_rows,
    may_lock,
):
    """One check of a step, the acted force into ``acted`` and the law into ``law``: (consistent,
    cycling rows); updates locks and held-free feet."""
    for j in range(acted.shape[0]):
        acted[j] = s[j] - g[j] * vel[j]
    step_force_into(law, pos, vel, stored, was, free, prm, deep, ruts, frames)
    ok = _consistent_kernel(acted, law.force, locked, used, slide_rows, law.sliding, prm)
    cycling = _lock_kernel(acted, law.force, s, g, used, seen_sat, seen_lin, seen_bad, lock, locked, may_lock)
    contact = law.contact
    for i in range(used.shape[0]):
        if used[i]:
            seen_in[i] = True
        else:
            seen_out[i] = True
        if contact[i] != used[i] and not free[i] and seen_in[i] and seen_out[i]:
            free[i] = True  # no consistent flag (see the module docstring)
            ok = False
    return ok, cycling


@step_kernel
def _accept_kernel(
    force,
    nxt,
    inside,
    pure_law,
    no_free,
    no_locks,
    pos,
    vel,
    stored,
    was,
    free,
    prm,
    deep,
    ruts,
    frames,
    s,
    g,
    law,
    slide_rows,
    slip,
):
    """Commit a step: the acted force into ``force``, the next stored anchors into ``nxt``, the next
    inside flags into ``inside``; returns (exact, unresolved force).

    The unresolved force (N) sums how far the feet not held free are from the law (zero
    when exact); slip is updated in place. With feet held free, ``pure_law`` receives the law
    without them (``no_free``, ``no_locks``: all False).
    """
    n = was.shape[0]
    h, th = prm[0, P_H], prm[0, P_THETA]
    for j in range(force.shape[0]):
        force[j] = s[j] - g[j] * vel[j]
    anchor, sliding = law.anchor, law.sliding
    copy_to(nxt, law.nxt)
    any_free = False
    for i in range(n):
        any_free = any_free or free[i]
    pure = law.force
    if any_free:
        step_force_into(pure_law, pos, vel, stored, was, no_free, prm, deep, ruts, frames)
        pure = pure_law.force
    exact = True
    unresolved = 0.0
    for i in range(n):  # (exactness is against the law itself: no locks)
        j = 3 * i
        if not _foot_matches(force, pure, no_locks, j, sliding[i] and slide_rows[i], False):
            exact = False
            if not free[i]:  # (a foot held free follows the documented rule)
                unresolved += (
                    abs(force[j] - pure[j]) + abs(force[j + 1] - pure[j + 1]) + abs(force[j + 2] - pure[j + 2])
                )
        if sliding[i]:
            slip[i] += math.sqrt((nxt[2 * i] - anchor[2 * i]) ** 2 + (nxt[2 * i + 1] - anchor[2 * i + 1]) ** 2)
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
    return exact, unresolved


class Coupled(NamedTuple):
    """The coupled solve's scratch for up to m = 3 n rows (k of them in use): ``rows`` (m,) int64,
    ``sigma``, ``gamma``, ``lo``, ``hi``, ``offset``, ``linear`` (m,); ``forces``, ``speeds`` (m + 1, m)
    the trial steps' constant forces and the rows' measured speeds; ``mob``, ``hess`` (m * m,) k x k
    row-major matrices; the box QP's ``scale``, ``low``, ``high``, ``grad``, ``res``, ``out`` (m,),
    ``h`` (m * m,), ``r`` (m * (m + 7),) and ``free_index`` (m,) int32 (its free rows); ``law`` the law of the solve."""

    rows: np.ndarray
    sigma: np.ndarray
    gamma: np.ndarray
    lo: np.ndarray
    hi: np.ndarray
    offset: np.ndarray
    linear: np.ndarray
    forces: np.ndarray
    speeds: np.ndarray
    mob: np.ndarray
    hess: np.ndarray
    scale: np.ndarray
    low: np.ndarray
    high: np.ndarray
    grad: np.ndarray
    res: np.ndarray
    out: np.ndarray
    h: np.ndarray
    r: np.ndarray
    free_index: np.ndarray
    law: Law


def coupled_buffers(rows: int, feet: int) -> Coupled:
    """Zeroed :class:`Coupled` scratch for up to ``rows`` rows (the law's for ``feet`` feet)."""
    m = rows
    z = np.zeros
    return Coupled(
        z(m, dtype=np.int64),
        z(m),
        z(m),
        z(m),
        z(m),
        z(m),
        z(m),
        z((m + 1, m)),
        z((m + 1, m)),
        z(m * m),
        z(m * m),
        z(m),
        z(m),
        z(m),
        z(m),
        z(m),
        z(m),
        z(m * m),
        z(m * (m + 7)),
        z(m, dtype=np.int32),
        law_buffers(feet),
    )


@step_kernel
def box_qp_into(fn, q, k, hessian, linear, lo, hi):
    """argmin over lo <= f <= hi of ``f.H f / 2 - c.f`` (H symmetric positive definite), by ``mju_boxQP``,
    into ``q.out[:k]``; returns ok.

    Args:
        fn: the address of MuJoCo's ``mju_boxQP`` (:func:`legsim.physics.native.functions`).
        q: the :class:`Coupled` scratch (its box QP fields). k: the size.
        hessian: (k * k,) H row-major. linear: (k,) c. lo, hi: (k,) bounds (may be infinite).

    The problem is solved on H scaled to a unit diagonal (the feet's mobilities and the soil's
    1 / damping differ by orders of magnitude).
    """
    scale, h, g, low, high, res, out = q.scale, q.h, q.grad, q.low, q.high, q.res, q.out
    for i in range(k):
        if not hessian[i * k + i] > 0.0:
            for j in range(k):
                out[j] = 0.0
            return False
        scale[i] = 1.0 / math.sqrt(hessian[i * k + i])
    for i in range(k):
        for j in range(k):
            h[i * k + j] = hessian[i * k + j] * scale[i] * scale[j]
    for i in range(k):
        g[i] = -linear[i] * scale[i]
        low[i] = lo[i] / scale[i]
        high[i] = hi[i] / scale[i]
    for i in range(k):
        res[i] = min(max(0.0, low[i]), high[i])
    for i in range(k * (k + 7)):
        q.r[i] = 0.0
    for i in range(k):
        q.free_index[i] = 0
    rank = call_box_qp(
        fn,
        res.ctypes.data,
        q.r.ctypes.data,
        q.free_index.ctypes.data,
        h.ctypes.data,
        g.ctypes.data,
        k,
        low.ctypes.data,
        high.ctypes.data,
    )
    for i in range(k):  # exactly on a bound where the solver put it there
        out[i] = res[i] * scale[i]
        if res[i] <= low[i]:
            out[i] = lo[i]
        elif res[i] >= high[i]:
            out[i] = hi[i]
    return rank >= 0


@njit(cache=True, nogil=True)
def box_qp_solve(fn, hessian, linear, lo, hi):
    """:func:`box_qp_into` on new arrays: hessian (n, n), linear, lo, hi (n,); returns ((n,) the
    minimiser, ok)."""
    n = linear.shape[0]
    q = coupled_buffers_kernel(n)
    flat = np.ascontiguousarray(hessian).reshape(n * n)
    ok = box_qp_into(fn, q, n, flat, linear, lo, hi)
    return q.out.copy(), ok


@njit(cache=True)
def coupled_buffers_kernel(m):
    """:func:`coupled_buffers` inside compiled code (a law for one foot)."""
    z3, z1, b1 = np.zeros(3), np.zeros(1), np.zeros(1, dtype=np.bool_)
    law = Law(z3, b1, np.zeros(2), z3.copy(), b1.copy(), np.zeros(2), z3.copy(), z3.copy(), z1)
    return Coupled(
        np.zeros(m, dtype=np.int64),
        np.zeros(m),
        np.zeros(m),
        np.zeros(m),
        np.zeros(m),
        np.zeros(m),
        np.zeros(m),
        np.zeros((m + 1, m)),
        np.zeros((m + 1, m)),
        np.zeros(m * m),
        np.zeros(m * m),
        np.zeros(m),
        np.zeros(m),
        np.zeros(m),
        np.zeros(m),
        np.zeros(m),
        np.zeros(m),
        np.zeros(m * m),
        np.zeros(m * (m + 7)),
        np.zeros(m, dtype=np.int32),
        law,
    )


@njit(cache=True)
def box_qp_kernel(fn, hessian, linear, lo, hi):
    """:func:`box_qp_solve`, from Python."""
    return box_qp_solve(fn, hessian, linear, lo, hi)


def box_qp(hessian: np.ndarray, linear: np.ndarray, lo: np.ndarray, hi: np.ndarray) -> np.ndarray | None:
    """argmin over lo <= f <= hi of ``f.H f / 2 - c.f`` for a symmetric positive definite H.

    Args:
        hessian: (n, n) H.
        linear: (n,) c.
        lo, hi: (n,) bounds (may be infinite).

    Returns:
        (n,) the minimiser (MuJoCo's ``mju_boxQP``, :func:`box_qp_kernel`), or None if
        H is not positive definite.
    """
    h = np.ascontiguousarray(hessian, dtype=float)
    try:
        np.linalg.cholesky(h)
    except np.linalg.LinAlgError:
        return None
    f, ok = box_qp_kernel(
        functions().box_qp, h, np.asarray(linear, dtype=float), np.asarray(lo, dtype=float), np.asarray(hi, dtype=float)
    )
    return f if ok else None


# -- the soil state of a run, and the steps of the active set on it ----------------------


class SoilBuffers(NamedTuple):
    """Every array the active set works on (flat, n feet); compiled functions take it whole
    (those a step calls are :data:`legsim.compiled.step_kernel` functions: the record is not
    reference-counted at each call, and nothing is allocated per step).

    Inputs of the step: ``prm`` (n, PRM_COLUMNS) each foot's soil constants (see :func:`step_force_flat`),
    ``pos`` (3 n,) the feet at the start of the step, ``stored`` (2 n,) anchors and
    ``was`` (n,) inside-flags the step starts from. The rows written: ``s``, ``g``
    (3 n,), ``used`` (n,) their contact flags. This step's memory: ``free`` (held-free
    feet), ``seen_in``/``seen_out`` (n,), ``lock``/``locked``, ``seen_sat``/``seen_lin``/
    ``seen_bad`` (3 n,), the sliding feet's ``slide_rows``, ``slide_c`` (n,) and their
    secant history ``hist`` (n, 2, 3) of (1/lambda, |F|, aim) with ``hist_n`` (n,)
    entries. Outputs of the accepted step: ``force``, ``velocity``, ``damping`` (3 n,),
    ``anchor`` (2 n,), ``contact``, ``sliding``, ``slip`` (n,). ``counters`` (5,):
    exact (1/0), inexact steps, unresolved impulse (N s), trial steps of the coupled
    solve, coupled solves in this step. ``deep`` (n,): each stance's deepest sinkage so far, m
    (the Bekker law's memory, committed with the step like ``stored``); ``ruts`` (n, 4): each
    foot's last footprint, world x, y, z and its deepest sinkage (NaN x: none), recorded as it
    leaves the soil; ``frames`` (n, 7): each foot's soil frame, world origin
    and quaternion (w, x, y, z) (the identity on flat ground; on terrain the MuJoCo mocap frames,
    written while the feet are free). The step's scratch: ``law`` (:class:`legsim.physics.soil.Law`)
    the law at the last check's velocity, which the accepted step commits; ``rows_law`` the law
    the rows were last written from (and the law without held-free feet at the commit);
    ``acted`` (3 n,) the force that acted in the last try; ``start_vel`` (3 n,) the velocities of
    the first guess; ``next_stored`` (2 n,), ``inside`` (n,) the commit's next anchors and
    flags; ``no_free`` (n,), ``no_locks`` (3 n,) all False; ``coupled`` (:class:`Coupled`) the
    coupled solve's; ``last_start`` (3 n,) the last step's start velocities (NaN before the first).
    """

    prm: np.ndarray
    pos: np.ndarray
    stored: np.ndarray
    was: np.ndarray
    s: np.ndarray
    g: np.ndarray
    used: np.ndarray
    free: np.ndarray
    seen_in: np.ndarray
    seen_out: np.ndarray
    lock: np.ndarray
    locked: np.ndarray
    seen_sat: np.ndarray
    seen_lin: np.ndarray
    seen_bad: np.ndarray
    slide_rows: np.ndarray
    slide_c: np.ndarray
    hist: np.ndarray
    hist_n: np.ndarray
    force: np.ndarray
    velocity: np.ndarray
    damping: np.ndarray
    anchor: np.ndarray
    contact: np.ndarray
    sliding: np.ndarray
    slip: np.ndarray
    counters: np.ndarray
    deep: np.ndarray
    ruts: np.ndarray
    frames: np.ndarray
    law: Law
    rows_law: Law
    acted: np.ndarray
    start_vel: np.ndarray
    next_stored: np.ndarray
    inside: np.ndarray
    no_free: np.ndarray
    no_locks: np.ndarray
    coupled: Coupled
    last_start: np.ndarray


def soil_row(params: SoilParams, h: float, theta: float) -> np.ndarray:
    """(PRM_COLUMNS,) one soil's row of ``SoilBuffers.prm`` (see :func:`legsim.physics.soil.step_force_flat`):
    ``[kx, bx, ky, by, m, mu, tlo, thi, nlo, nhi, h, theta, law, constants...]`` with the law's
    constants from column 13: Hunt-Crossley ``k, n, alpha``; Bekker ``A, k_c / b + k_phi, n,
    k_0, A_u, A c, tan(phi), K``."""
    mu = -1.0 if params.friction is None else float(params.friction)
    row = np.zeros(PRM_COLUMNS)
    row[:13] = [
        params.kx,
        params.bx,
        params.ky,
        params.by,
        params.m,
        mu,
        params.t_limit[0],
        params.t_limit[1],
        params.n_limit[0],
        params.n_limit[1],
        h,
        theta,
        LAWS[params.law],
    ]
    row[13 : 13 + len(params.constants)] = params.constants
    return row


def soil_buffers(n: int, params: SoilParams, h: float, theta: float, pos: np.ndarray) -> SoilBuffers:
    """Fresh buffers for n feet at positions ``pos`` (3 n,) (all out of the soil), every foot on ``params``."""
    prm = np.repeat(soil_row(params, h, theta).reshape(1, -1), n, axis=0)
    z3, b1, b3 = np.zeros(3 * n), np.zeros(n, dtype=np.bool_), np.zeros(3 * n, dtype=np.bool_)
    return SoilBuffers(
        prm=prm,
        pos=pos.copy(),
        stored=pos.reshape(n, 3)[:, :2].ravel().copy(),
        was=b1.copy(),
        s=z3.copy(),
        g=z3.copy(),
        used=b1.copy(),
        free=b1.copy(),
        seen_in=b1.copy(),
        seen_out=b1.copy(),
        lock=z3.copy(),
        locked=b3.copy(),
        seen_sat=b3.copy(),
        seen_lin=b3.copy(),
        seen_bad=b3.copy(),
        slide_rows=b1.copy(),
        slide_c=np.zeros(n),
        hist=np.zeros((n, 2, 3)),
        hist_n=np.zeros(n, dtype=np.int64),
        force=z3.copy(),
        velocity=z3.copy(),
        damping=z3.copy(),
        anchor=pos.reshape(n, 3)[:, :2].ravel().copy(),
        contact=b1.copy(),
        sliding=b1.copy(),
        slip=np.zeros(n),
        counters=np.array([1.0, 0.0, 0.0, 0.0, 0.0]),
        deep=np.zeros(n),
        ruts=np.full((n, 4), np.nan),
        frames=np.tile(np.array([0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0]), (n, 1)),
        law=law_buffers(n),
        rows_law=law_buffers(n),
        acted=z3.copy(),
        start_vel=z3.copy(),
        next_stored=np.zeros(2 * n),
        inside=b1.copy(),
        no_free=b1.copy(),
        no_locks=b3.copy(),
        coupled=coupled_buffers(3 * n, n),
        last_start=np.full(3 * n, np.nan),
    )


@step_kernel
def copy_frames(b, mocap_pos, mocap_quat):
    """The feet's soil frames (MuJoCo's mocap bodies, one per foot in order) into ``b.frames``."""
    for i in range(b.frames.shape[0]):
        for a in range(3):
            b.frames[i, a] = mocap_pos[i, a]
        for a in range(4):
            b.frames[i, 3 + a] = mocap_quat[i, a]


@step_kernel
def write_ctrl(b, ctrl):
    """The rows (s, g) into MuJoCo's soil controls: (3 n,) force actuators, then (3 n,) dampers."""
    n3 = b.s.shape[0]
    for j in range(n3):
        ctrl[j] = b.s[j]
        ctrl[n3 + j] = b.g[j]


@step_kernel
def slide_guess(b, i, lam):
    """The scale lambda of sliding foot i's rows for the next try.

    With the foot's tangential response ``v = w + a F`` the scaled rows give
    ``F = lambda t(w) / (1 + lambda G a)``: ``1/|F|`` is affine in ``1/lambda``, so a
    secant in those variables over this step's tries converges in one or two,
    although ``|F|(lambda)`` is flat until lambda is tiny (the soil damper G = 2e6
    holds the foot). A force still above the cone is never sent back to the stick rows
    (lambda = 1) by a secant that points there: the aim moves with lambda too (a lighter
    foot's normal force falls as it slides more), and the foot would cycle between the two.
    """
    k = b.hist_n[i]
    if k == 0:
        return lam
    last = b.hist[i, k - 1]
    if last[2] <= 0.0:
        return 0.0  # no normal force: no tangential force
    if k == 1:
        u0, f0, t0 = last[0], last[1], last[2]
        return t0 / (u0 * f0) if f0 > 0.0 else lam
    u0, f0, t0 = b.hist[i, 0, 0], b.hist[i, 0, 1], b.hist[i, 0, 2]
    u1, f1, t1 = b.hist[i, 1, 0], b.hist[i, 1, 1], b.hist[i, 1, 2]
    r0 = 1.0 / f0 - 1.0 / t0 if f0 > 0.0 else math.inf
    r1 = 1.0 / f1 - 1.0 / t1 if f1 > 0.0 else math.inf
    if math.isfinite(r0) and math.isfinite(r1) and r1 != r0:
        u = u1 - r1 * (u1 - u0) / (r1 - r0)
    else:
        u = u1 * f1 / t1 if f1 > 0.0 else u1
    if u <= 1.0:
        if f1 > t1:  # still above the cone: not back to the stick rows, step out
            return 1.0 / (8.0 * max(u1, 1.0))
        return 1.0  # the force cannot reach the cone: the foot sticks (the stick rows decide)
    if f1 > t1 and u < u1 and abs(u - u1) < 1e-6 * u1:
        u = 8.0 * u1  # flat: the damper still holds the foot, step out
    return 1.0 / u


@step_kernel
def remember_slide(b, i, u, size, aim):
    """Append (1/lambda, |F|, aim) to foot i's secant history (the last two are kept)."""
    if b.hist_n[i] == 2:
        copy_to(b.hist[i, 0], b.hist[i, 1])
        b.hist_n[i] = 1
    k = b.hist_n[i]
    b.hist[i, k, 0], b.hist[i, k, 1], b.hist[i, k, 2] = u, size, aim
    b.hist_n[i] = k + 1


@step_kernel
def write_sliding_rows(b, vel, force, anchor, damping, sliding):
    """Rows of the sliding feet: the stick rows scaled by lambda = mu F_n / |trial|.

    The trial is the spring and damper's force before the saturations, which the law returns
    onto the cone (:func:`legsim.physics.soil.coulomb_bound`): MuJoCo then applies lambda *
    trial(v) at the velocity the step produces, the radial return with the law's direction
    by construction (checked on acceptance, :func:`_foot_matches`). lambda is sized by
    :func:`slide_guess` over this step's tries.
    """
    pos, s, g = b.pos, b.s, b.g
    for i in range(sliding.shape[0]):
        if not sliding[i]:
            continue
        kx, h, th = b.prm[i, P_KX], b.prm[i, P_H], b.prm[i, P_THETA]
        j = 3 * i
        tx = -kx * (pos[j] - anchor[2 * i]) - (damping[j] + th * h * kx) * vel[j]
        ty = -kx * (pos[j + 1] - anchor[2 * i + 1]) - (damping[j + 1] + th * h * kx) * vel[j + 1]
        trial = math.sqrt(tx * tx + ty * ty)
        cap = math.sqrt(force[j] ** 2 + force[j + 1] ** 2)
        lam = slide_guess(b, i, cap * _AIM / trial if trial > 0.0 else 0.0)
        lam = min(1.0, max(0.0, lam))
        b.slide_rows[i] = True
        b.slide_c[i] = lam
        for a in range(2):
            s[j + a] = -lam * kx * (pos[j + a] - anchor[2 * i + a])
            g[j + a] = lam * (damping[j + a] + th * h * kx)
        for a in range(3):
            if b.locked[j + a]:
                s[j + a], g[j + a] = b.lock[j + a], 0.0


@step_kernel
def apply_law(b, vel, ctrl):
    """Write the rows (s, g) that reproduce the law evaluated at ``vel`` (into ``b.rows_law``), and
    MuJoCo's controls."""
    law = b.rows_law
    slides = _apply_kernel(
        law,
        b.pos,
        vel,
        b.stored,
        b.was,
        b.free,
        b.prm,
        b.deep,
        b.ruts,
        b.frames,
        b.lock,
        b.locked,
        b.s,
        b.g,
        b.used,
        b.slide_rows,
        ctrl,
    )
    if slides:
        write_sliding_rows(b, vel, law.force, law.anchor, law.damping, law.sliding)
        write_ctrl(b, ctrl)


@step_kernel
def begin_step(b, length, vel0, ctrl, extrapolate):
    """After ``mj_step1``: read the feet (``length`` (3 n,)), clear this step's memory, write the
    first guess: the law at the start-of-step velocities ``vel0`` (3 n,), or with ``extrapolate`` at
    ``2 vel0 - vel0_last`` (the last step's start velocities, ``b.last_start``: the velocity the
    step will end with, if it changes as the last one did), into ``b.start_vel``."""
    _begin_kernel(b.pos, length, b.free, b.seen_in, b.seen_out, b.locked, b.seen_sat, b.seen_lin, b.seen_bad)
    b.hist_n[:] = 0
    b.counters[C_SOLVES] = 0.0
    for j in range(vel0.shape[0]):
        last = b.last_start[j]  # (NaN: no step before)
        b.start_vel[j] = 2.0 * vel0[j] - last if extrapolate and last == last else vel0[j]
        b.last_start[j] = vel0[j]
    apply_law(b, b.start_vel, ctrl)


#: outcomes of :func:`check_step`
ACCEPT, RESTEP, COUPLED = 0, 1, 2


@step_kernel
def check_step(b, vel, ctrl, max_solves):
    """After ``mj_step2``: is the step the law? ACCEPT; else the rows for another try (RESTEP),
    or COUPLED: cycling rows to solve with :func:`coupled_setup` (at most ``max_solves`` times
    per step; then a cycling row keeps its bound). The law it evaluated at ``vel`` is left in
    ``b.law``: what :func:`accept_law` commits when the step is accepted as it is."""
    may_lock = b.counters[C_SOLVES] >= max_solves
    law, acted = b.law, b.acted
    ok, cycling = _retry_kernel(
        law,
        acted,
        b.pos,
        vel,
        b.stored,
        b.was,
        b.free,
        b.prm,
        b.deep,
        b.ruts,
        b.frames,
        b.s,
        b.g,
        b.used,
        b.locked,
        b.lock,
        b.seen_sat,
        b.seen_lin,
        b.seen_bad,
        b.seen_in,
        b.seen_out,
        b.slide_rows,
        may_lock,
    )
    bounded = False
    for i in range(b.prm.shape[0]):
        bounded = bounded or b.prm[i, P_MU] >= 0.0
    if bounded:  # the secant history of the sliding feet
        for i in range(b.used.shape[0]):
            j = 3 * i
            if law.sliding[i] and b.slide_rows[i] and b.slide_c[i] > 0.0:
                cap = math.sqrt(law.force[j] ** 2 + law.force[j + 1] ** 2)
                remember_slide(b, i, 1.0 / b.slide_c[i], math.sqrt(acted[j] ** 2 + acted[j + 1] ** 2), cap * _AIM)
            elif law.sliding[i] or b.slide_rows[i]:
                b.hist_n[i] = 0
    if ok:
        return ACCEPT
    if not may_lock and cycling:
        for j in range(b.seen_bad.shape[0]):
            i = j // 3
            # (a sliding foot's normal row too: its tangential force, pushing through the leg, can
            # lift the foot off the normal force it needs, which then flips saturated and linear)
            if b.seen_bad[j] and b.used[i] and (j % 3 == 2 or not (law.sliding[i] or b.slide_rows[i])):
                return COUPLED
    apply_law(b, vel, ctrl)
    return RESTEP


@step_kernel
def coupled_setup(b, vel, ctrl):
    """The cycling rows' law in linear form and the forces of the trial steps that measure them.

    The other rows are written as the law at ``vel`` gives them. Returns k, the number of rows
    off the law in this step (feet in contact; of a foot on the cone only its normal row: its
    tangential rows stay the scaled stick rows, fixed rows while the trial steps measure the
    normal's mobility, and its secant then moves them to the cone of the solved normal force),
    written into ``b.coupled``:
    ``rows[:k]``, the law on them ``f = clip(sigma - gamma v, lo, hi)`` (``sigma``, ``gamma``,
    ``lo``, ``hi`` [:k]), and ``forces[:k + 1, :k]`` the constant forces of the k + 1 trial steps,
    COUPLED_PROBE apart. Write each with :func:`set_trial` before its step.
    """
    q = b.coupled
    law = q.law
    step_force_into(law, b.pos, vel, b.stored, b.was, b.free, b.prm, b.deep, b.ruts, b.frames)
    anchor, damping, sliding = law.anchor, law.damping, law.sliding
    rows, sigma, gamma, lo, hi, forces = q.rows, q.sigma, q.gamma, q.lo, q.hi, q.forces
    k = 0
    for j in range(b.seen_bad.shape[0]):
        i = j // 3
        if b.seen_bad[j] and b.used[i] and (j % 3 == 2 or not (sliding[i] or b.slide_rows[i])):
            rows[k] = j
            k += 1
    apply_law(b, vel, ctrl)
    h, th = b.prm[0, P_H], b.prm[0, P_THETA]
    for r in range(k):
        j = rows[r]
        axis, i = j % 3, j // 3
        if axis == 2:
            stiff, ref, lo[r], hi[r] = b.prm[i, P_KY], 0.0, b.prm[i, P_NLO], b.prm[i, P_NHI]
        else:
            stiff, ref, lo[r], hi[r] = b.prm[i, P_KX], anchor[2 * i + axis], b.prm[i, P_TLO], b.prm[i, P_THI]
        if b.prm[i, P_LAW] == LAW_PAPER:
            sigma[r] = -stiff * (b.pos[j] - ref)
            gamma[r] = damping[j] + th * h * stiff
        else:  # a nonlinear law: its tangent at vel (see _rows_kernel), kept above zero for the QP
            gamma[r] = max(damping[j] + th * h * law.stiff[j], GAMMA_FLOOR)
            sigma[r] = law.trial[j] + gamma[r] * vel[j]
        start = min(max(sigma[r] - gamma[r] * vel[j], lo[r]), hi[r])
        for t in range(k + 1):
            forces[t, r] = start if math.isfinite(start) else 0.0
    for r in range(k):
        forces[r + 1, r] += COUPLED_PROBE
    b.counters[C_SOLVES] += 1.0
    return k


@step_kernel
def set_trial(b, k, t, ctrl):
    """The coupled rows (``b.coupled.rows[:k]``) as the constant forces of trial step t
    (``b.coupled.forces[t, :k]``), the others as they are; into ctrl."""
    rows, forces = b.coupled.rows, b.coupled.forces
    for r in range(k):
        b.s[rows[r]] = forces[t, r]
        b.g[rows[r]] = 0.0
    write_ctrl(b, ctrl)
    b.counters[C_PROBES] += 1.0


@step_kernel
def coupled_finish(b, k, fn, ctrl):
    """The cycling rows' active set from the box QP on their measured mobility; rows into ctrl.

    With the other rows as they are, the rows' applied velocities are affine in their
    forces, ``v = w + A f`` (``b.coupled.speeds[:k + 1, :k]`` measured at its ``forces``). The law
    on them, ``f = clip(sigma - gamma v, lo, hi)``, is the minimiser of
    ``f.(diag(1/gamma) + A) f / 2 - (sigma/gamma - w).f`` over the box (its KKT
    conditions are exactly the law; A, the feet's mobility, is symmetric positive
    semi-definite, so the problem is strictly convex). Each row is written saturated
    or linear as the solution says; MuJoCo's implicit step then gives the forces.
    """
    q = b.coupled
    rows, sigma, gamma, lo, hi, forces, speeds = q.rows, q.sigma, q.gamma, q.lo, q.hi, q.forces, q.speeds
    mob, offset, hess, linear = q.mob, q.offset, q.hess, q.linear
    for r in range(k):
        for c in range(k):
            mob[c * k + r] = (speeds[r + 1, c] - speeds[0, c]) / COUPLED_PROBE
    for c in range(k):
        offset[c] = speeds[0, c]
    for c in range(k):
        for r in range(k):
            offset[c] -= mob[c * k + r] * forces[0, r]
    for r in range(k):
        for c in range(k):
            hess[r * k + c] = 0.5 * (mob[r * k + c] + mob[c * k + r])
        hess[r * k + r] += 1.0 / gamma[r]
    for r in range(k):
        linear[r] = sigma[r] / gamma[r] - offset[r]
    ok = box_qp_into(fn, q, k, hess, linear, lo, hi)
    f = q.out
    for r in range(k):
        j = rows[r]
        if ok and f[r] <= lo[r]:
            b.s[j], b.g[j] = lo[r], 0.0
        elif ok and f[r] >= hi[r]:
            b.s[j], b.g[j] = hi[r], 0.0
        else:  # linear (also where the solve failed: the plain iteration goes on from there)
            b.s[j], b.g[j] = sigma[r], gamma[r]
    write_ctrl(b, ctrl)


@step_kernel
def _acted(b, vel):
    """The force that acted in the last try, ``s - g vel``, into ``b.acted``."""
    for j in range(b.acted.shape[0]):
        b.acted[j] = b.s[j] - b.g[j] * vel[j]


@step_kernel
def bounds_hold(b, vel):
    """Whether the force that acted in the last try obeys every saturation and the cone."""
    _acted(b, vel)
    return _bounds_kernel(b.acted, b.used, b.prm)


@step_kernel
def clamp_to_bounds(b, vel, margin, ctrl):
    """Last resort for a step the iteration did not settle: constant forces inside the bounds.

    Each foot gets the force of its last try, clipped to the saturations, with its
    tangential part scaled to ``margin`` times the cone; restore the state and step
    once more.
    """
    _acted(b, vel)
    acted = b.acted
    for i in range(b.used.shape[0]):
        j = 3 * i
        if not b.used[i]:
            continue
        mu, tlo, thi, nlo, nhi = b.prm[i, P_MU], b.prm[i, P_TLO], b.prm[i, P_THI], b.prm[i, P_NLO], b.prm[i, P_NHI]
        fz = min(max(acted[j + 2], nlo), nhi)
        fx = min(max(acted[j], tlo), thi)
        fy = min(max(acted[j + 1], tlo), thi)
        if mu >= 0.0:
            cap, size = mu * max(fz, 0.0) * margin, math.sqrt(fx * fx + fy * fy)
            if size > cap:
                fx, fy = fx * cap / size, fy * cap / size
        b.s[j], b.s[j + 1], b.s[j + 2] = fx, fy, fz
        b.g[j], b.g[j + 1], b.g[j + 2] = 0.0, 0.0, 0.0
    write_ctrl(b, ctrl)


@step_kernel
def accept_step(b, vel):
    """Commit the accepted step: acted forces, anchors, slip, exactness and its counters."""
    step_force_into(b.law, b.pos, vel, b.stored, b.was, b.free, b.prm, b.deep, b.ruts, b.frames)
    accept_law(b, vel)


@step_kernel
def accept_law(b, vel):
    """:func:`accept_step` with the law at ``vel`` already evaluated into ``b.law``
    (:func:`check_step`'s, when nothing changed since: the same numbers)."""
    law, nxt, inside = b.law, b.next_stored, b.inside
    exact, unresolved = _accept_kernel(
        b.force,
        nxt,
        inside,
        b.rows_law,
        b.no_free,
        b.no_locks,
        b.pos,
        vel,
        b.stored,
        b.was,
        b.free,
        b.prm,
        b.deep,
        b.ruts,
        b.frames,
        b.s,
        b.g,
        law,
        b.slide_rows,
        b.slip,
    )
    for i in range(inside.shape[0]):  # a foot leaving the soil leaves its footprint (where, deepest sinkage)
        if b.was[i] and not inside[i]:
            _footprint(b, i, max(b.deep[i], law.deep[i]))
    copy_to(b.stored, nxt)
    copy_to(b.was, inside)
    copy_to(b.deep, law.deep)
    for i in range(inside.shape[0]):  # held free but entering: it enters afresh, so into any rut there
        code = b.prm[i, P_LAW]
        if b.free[i] and inside[i] and (code == LAW_BEKKER or code == LAW_RFT):
            x, y, z = to_world(b.frames, i, nxt[2 * i], nxt[2 * i + 1], 0.0)
            b.deep[i] = rut_depth(b.ruts, x, y, z, math.sqrt(b.prm[i, P_BK_AREA] / math.pi))
    copy_to(b.velocity, vel)
    copy_to(b.contact, law.contact)
    copy_to(b.anchor, law.anchor)
    copy_to(b.damping, law.damping)
    copy_to(b.sliding, law.sliding)
    b.counters[C_EXACT] = 1.0 if exact else 0.0
    if not exact:
        b.counters[C_INEXACT] += 1.0
        b.counters[C_IMPULSE] += unresolved * b.prm[0, P_H]


@step_kernel
def _footprint(b, i, deepest):
    """Foot i's footprint (where its step started, world m; its deepest sinkage, m) into ``b.ruts``."""
    x, y, z = to_world(b.frames, i, b.pos[3 * i], b.pos[3 * i + 1], b.pos[3 * i + 2])
    b.ruts[i, 0], b.ruts[i, 1], b.ruts[i, 2] = x, y, z
    b.ruts[i, 3] = deepest


@step_kernel
def leave_soil(b, i):
    """End foot i's contact between two steps, where its frame moved to the surface it is at
    now (it slid off a riser's face or tread: :func:`legsim.robots.terrain.refit_frame`): it
    leaves its footprint and the next step starts its contact afresh in the new frame. The
    force of the accepted step is unchanged."""
    _footprint(b, i, b.deep[i])
    b.was[i] = False
    b.deep[i] = 0.0


@step_kernel
def carry_contact(b, i, pos, quat):
    """Carry foot i's contact into its new soil frame (origin ``pos`` (3,), quaternion ``quat``
    (4,) w, x, y, z), between two steps, from ``b.frames[i]``, its frame until now (a foot sliding
    on a height field whose frame follows the field: :func:`legsim.robots.terrain.follow_surface`):
    its anchor, the same world point, in the new frame's tangent plane, and its frame. It stays
    in contact; the force of the accepted step is unchanged."""
    ax, ay, az = to_world(b.frames, i, b.stored[2 * i], b.stored[2 * i + 1], 0.0)
    for a in range(3):
        b.frames[i, a] = pos[a]
    for a in range(4):
        b.frames[i, 3 + a] = quat[a]
    b.stored[2 * i], b.stored[2 * i + 1], _ = to_frame(b.frames, i, ax, ay, az)


@step_kernel
def rows_velocity_into(out, moment, rowadr, rownnz, colind, first, qvel):
    """The soil rows' velocities ``J(q_k) v_(k+1)`` the last ``mj_step2`` applied the dampers with,
    into ``out`` (count,).

    MuJoCo's sparse actuator moments are read afresh at every call: their sparsity
    pattern depends on the configuration (exact zeros are dropped). (Compiled code
    calls this; Python calls :func:`applied_velocity`.)
    """
    _moment_kernel(out, moment, rowadr, rownnz, colind, first, qvel)


# Python's entry points to compiled functions that return arrays and that the engine's
# compiled code also contains are separate functions: numba's cache mis-boxes the arrays
# a function returns to Python when its code was first loaded as part of another's.


@njit(cache=True)
def applied_velocity(moment, rowadr, rownnz, colind, first, count, qvel):
    """(count,) :func:`rows_velocity_into` in a new array, from Python."""
    out = np.zeros(count)
    rows_velocity_into(out, moment, rowadr, rownnz, colind, first, qvel)
    return out


class SoilContact:
    """The soil state of every foot and the step-wise application of the law (a Python driver
    over :class:`SoilBuffers` and the compiled steps above; :mod:`legsim.physics.engine` runs
    the same steps compiled).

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

    Attributes (views of the buffers, refreshed by :meth:`accept`): force, velocity,
    damping (3 n,), anchor (2 n,), contact, sliding, slip (n,); exact, inexact_steps,
    unresolved_impulse (N s, how far the force that acted was from the law on the feet
    not held free), probe_steps (the coupled solve's trial steps).
    """

    def __init__(
        self,
        model: mujoco.MjModel,
        data: mujoco.MjData,
        first_spring: int,
        n_feet: int,
        params: SoilParams,
        position_weight: float,
        implicit: bool,
    ):
        n = n_feet
        self.n = n
        self.p = params
        self.h = float(model.opt.timestep)
        self.implicit = implicit
        s0 = first_spring
        self.first = s0
        self._length = data.actuator_length[s0 : s0 + 3 * n]
        self._vel0 = data.actuator_velocity[s0 : s0 + 3 * n]
        self._ctrl = data.ctrl[s0 : s0 + 6 * n]
        self._data = data
        self.buffers = soil_buffers(n, params, self.h, float(position_weight), self._length.copy())
        self._step_again: Callable[[], None] | None = None
        self._box_qp = functions().box_qp

    # views of the buffers
    force = property(lambda self: self.buffers.force)
    velocity = property(lambda self: self.buffers.velocity)
    damping = property(lambda self: self.buffers.damping)
    anchor = property(lambda self: self.buffers.anchor)
    contact = property(lambda self: self.buffers.contact)
    sliding = property(lambda self: self.buffers.sliding)
    slip = property(lambda self: self.buffers.slip)
    exact = property(lambda self: bool(self.buffers.counters[C_EXACT]))
    inexact_steps = property(lambda self: int(self.buffers.counters[C_INEXACT]))
    unresolved_impulse = property(lambda self: float(self.buffers.counters[C_IMPULSE]))
    probe_steps = property(lambda self: int(self.buffers.counters[C_PROBES]))

    def begin(self) -> None:
        """Read the feet after ``mj_step1`` and write the first guess of the step's rows."""
        begin_step(self.buffers, self._length, self._vel0, self._ctrl, False)

    def rewrite(self) -> None:
        """Write the current actuator rows again (after the state, ctrl included, was restored)."""
        write_ctrl(self.buffers, self._ctrl)

    def positions(self) -> np.ndarray:
        """(3 n,) foot positions at the start of the current step, m."""
        return self.buffers.pos

    def stored_anchor(self) -> np.ndarray:
        """(2 n,) stored points the next step starts from, m."""
        return self.buffers.stored

    def in_contact(self) -> np.ndarray:
        """(n,) the last accepted step ended inside the soil."""
        return self.buffers.was

    def applied_velocity(self) -> np.ndarray:
        """(3 n,) foot velocities the last ``mj_step2`` applied the dampers with, m/s."""
        if not self.implicit:
            return self._vel0.copy()
        d = self._data
        return applied_velocity(
            d.actuator_moment, d.moment_rowadr, d.moment_rownnz, d.moment_colind, self.first, 3 * self.n, d.qvel
        )

    def attach_stepper(self, step_again) -> None:
        """Let the contact take trial steps of its own: ``step_again()`` restores the state
        the current step started from, calls ``mj_step1``, :meth:`rewrite` and ``mj_step2``
        (the same controls otherwise). Without it, cycling rows keep their bound at once."""
        self._step_again = step_again

    def retry(self, velocity: np.ndarray) -> bool:
        """After ``mj_step2``: is the step consistent? If not, prepare the rows for another try.

        Args:
            velocity: the applied velocities (:meth:`applied_velocity`).

        Returns:
            True if the force that acted equals the law at ``velocity`` and obeys its
            bounds (accept the step); False if the rows were changed (step again, after
            restoring the state and calling :meth:`rewrite`).
        """
        b = self.buffers
        outcome = check_step(b, velocity, self._ctrl, MAX_COUPLED_SOLVES if self._step_again is not None else 0)
        if outcome == ACCEPT:
            return True
        if outcome == COUPLED:
            if self._step_again is None:  # (check_step couples rows only when it may take trial steps)
                raise RuntimeError("coupled soil rows need trial steps: call attach_stepper first")
            k = coupled_setup(b, velocity, self._ctrl)
            rows = b.coupled.rows[:k]
            for t in range(k + 1):
                set_trial(b, k, t, self._ctrl)
                self._step_again()
                b.coupled.speeds[t, :k] = self.applied_velocity()[rows]
            coupled_finish(b, k, self._box_qp, self._ctrl)
        return False

    def bounds_hold(self, velocity: np.ndarray) -> bool:
        """Whether the force that acted in the last try obeys every saturation and the cone."""
        return bounds_hold(self.buffers, velocity)

    def clamp_to_bounds(self, velocity: np.ndarray, margin: float = 0.999) -> None:
        """Last resort: constant forces inside the bounds (:func:`clamp_to_bounds`); then restore and step."""
        clamp_to_bounds(self.buffers, velocity, margin, self._ctrl)

    def accept(self, velocity: np.ndarray) -> None:
        """Commit the accepted step: acted forces, anchors, slip."""
        accept_step(self.buffers, velocity)

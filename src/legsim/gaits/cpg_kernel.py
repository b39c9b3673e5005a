"""The CPG's stepper compiled: the network of :mod:`legsim.gaits.cpg`, one Heun step at a time.

This is the fast form of :func:`legsim.gaits.cpg.hopf_rhs`, :func:`~legsim.gaits.cpg.heun_step`
and :func:`~legsim.gaits.cpg.feedback_drive` with the foot or joint output of
:class:`legsim.gaits.cpg.CPGGait`, for the run core (:mod:`legsim.physics.engine`), which
steps it inside its compiled loop with the feet's contact flags of the step (an online CPG
with contact feedback), and for the offline references (:meth:`CPGGait.reference`), which
step it without feedback. The tests check it against the pure functions.

Each oscillator is a complex number ``zeta = x + i y``; with ``e_j = exp(2 pi i phi_j)`` and
``S = sum_j e_j zeta_j``, the coupling of oscillator i is ``k (S / e_i - n zeta_i)``, O(n)
instead of the O(n^2) of :func:`~legsim.gaits.cpg.coupling_matrix`.

Tables (:class:`CPGTables`, fixed for a run) and state (:class:`CPGState`, advanced) are
flat arrays with named columns, so that compiled code takes them whole.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np
from numba import njit

from legsim import kernel_cache
from legsim.compiled import copy_to, step_kernel

kernel_cache.refresh()  # before any kernel compiles (see legsim.kernel_cache)

__all__ = [
    "CPGTables",
    "CPGState",
    "cpg_tables",
    "cpg_state",
    "cpg_step",
    "cpg_step_entry",
    "cpg_run",
    "OSC_ALPHA",
    "OSC_MU",
    "OSC_B",
    "OSC_W_STANCE",
    "OSC_W_SWING",
    "OSC_K",
    "OSC_KN",
    "PATH_HALF",
    "PATH_CLEARANCE",
    "PATH_DEPTH",
    "PATH_X0",
    "PATH_HEIGHTS",
    "OK",
    "OUT_OF_REACH",
    "FOOT_TARGETS",
]

# columns of CPGTables.osc (per schedule part)
OSC_ALPHA, OSC_MU, OSC_B, OSC_W_STANCE, OSC_W_SWING, OSC_K, OSC_KN = range(7)
# columns of a foot path row (CPGTables.path, CPGState.path_from / path_to): then the legs' heights
PATH_HALF, PATH_CLEARANCE, PATH_DEPTH, PATH_X0, PATH_HEIGHTS = range(5)

#: what :func:`cpg_step` returns: references written, a foot target out of reach (details in
#: ``state.err``: leg (1-based), t, x, z, min and max reach), or foot targets written for a
#: numeric solver (``state.foot``: x, y, z, vx, vy, vz per leg)
OK, OUT_OF_REACH, FOOT_TARGETS = 0, 1, 2


class CPGTables(NamedTuple):
    """A CPG gait's fixed numbers. ``start`` (S,) s: the schedule parts' start times;
    ``osc`` (S, 7): their oscillators (``OSC_*`` columns: alpha, mu, b, omega_stance,
    omega_swing in rad/s, coupling k and k n in 1/s); ``e`` (S, n) complex: exp(2 pi i phi);
    ``einv`` (S, n): its conjugate; ``path`` (S, 4 + n): the foot path (``PATH_*``: half step,
    clearance, stance depth, x0, then each leg's hip height, m); ``lateral`` (n,) m: each
    foot's lateral target on three-joint legs.

    ``flags`` (int64): [foot output, three-joint legs, feedback, closed-form legs];
    ``num``: [ramp time s, hip amplitude rad, knee lift (signed) rad, hip0, knee0, abd0 rad,
    feedback gain 1/s, slowdown - 1, blend time s, upper m, lower m, min reach m, max reach m,
    knee sign of the closed form, stance width m]."""

    start: np.ndarray
    osc: np.ndarray
    e: np.ndarray
    einv: np.ndarray
    path: np.ndarray
    lateral: np.ndarray
    flags: np.ndarray
    num: np.ndarray


class CPGState(NamedTuple):
    """The network's state: ``z`` (n,) complex oscillators; ``ints`` [step k, schedule part,
    blending (1/0)]; ``times`` [next switch s, blend start s]; ``path_from`` / ``path_to`` (4 + n,)
    the blend's ends; ``cur`` (7,) the current part's oscillator row; ``e``/``einv`` (n,) its
    pattern; scratch ``k1``, ``k2``, ``zt`` (n,) and ``path``, ``rate`` (4 + n,); ``err`` (6,) an
    out-of-reach target; ``foot`` (n, 6) targets for a numeric solver."""

    z: np.ndarray
    ints: np.ndarray
    times: np.ndarray
    path_from: np.ndarray
    path_to: np.ndarray
    cur: np.ndarray
    e: np.ndarray
    einv: np.ndarray
    k1: np.ndarray
    k2: np.ndarray
    zt: np.ndarray
    err: np.ndarray
    foot: np.ndarray
    path: np.ndarray
    rate: np.ndarray


def cpg_tables(
    segments,
    cfg,
    n_legs: int,
    dof: int,
    geometry,
    hip0: float,
    knee0: float,
    abd0: float,
    knee_sign: float,
    lateral,
    blend_time: float,
) -> CPGTables:
    """The tables of a :class:`legsim.gaits.cpg.CPGGait`'s schedule parts (``segments``) and settings."""
    S, n = len(segments), n_legs
    osc = np.zeros((S, 7))
    e = np.zeros((S, n), dtype=np.complex128)
    path = np.zeros((S, PATH_HEIGHTS + n))
    for s, seg in enumerate(segments):
        o, k = seg.osc, seg.coupling
        osc[s] = [o.alpha, o.mu, o.b, o.omega_stance, o.omega_swing, k, k * n]
        e[s] = [complex(math.cos(2 * math.pi * p), math.sin(2 * math.pi * p)) for p in seg.offsets]
        p = seg.path
        path[s, :PATH_HEIGHTS] = [p.half, p.clearance, p.depth, p.x0]
        path[s, PATH_HEIGHTS:] = p.heights
    closed = geometry is not None
    upper, lower = (geometry.upper, geometry.lower) if closed else (0.0, 0.0)
    lo, hi = geometry.reach if closed else (0.0, 0.0)
    sgn = (-1.0 if geometry.knee == "forward" else 1.0) if closed else 0.0
    flags = np.array([cfg.output == "foot", dof == 3, bool(cfg.feedback), closed], dtype=np.int64)
    num = np.array(
        [
            cfg.ramp_time,
            cfg.hip_amplitude,
            knee_sign * cfg.knee_lift,
            hip0,
            knee0,
            abd0,
            cfg.feedback_gain,
            cfg.feedback_slowdown - 1.0,
            blend_time,
            upper,
            lower,
            lo,
            hi,
            sgn,
            cfg.stance_width,
        ]
    )
    return CPGTables(
        np.array([seg.start for seg in segments], dtype=float),
        osc,
        e,
        e.conj(),
        path,
        np.asarray(lateral, dtype=float),
        flags,
        num,
    )


def cpg_state(tables: CPGTables, z0: np.ndarray) -> CPGState:
    """A fresh state at t = 0 from the oscillators ``z0`` (n, 2)."""
    n = z0.shape[0]
    width = tables.path.shape[1]
    c = np.zeros(n, dtype=np.complex128)
    return CPGState(
        z=(z0[:, 0] + 1j * z0[:, 1]).astype(np.complex128),
        ints=np.array([0, -1, 0], dtype=np.int64),
        times=np.array([0.0, 0.0]),
        path_from=np.zeros(width),
        path_to=np.zeros(width),
        cur=np.zeros(7),
        e=c.copy(),
        einv=c.copy(),
        k1=c.copy(),
        k2=c.copy(),
        zt=c.copy(),
        err=np.zeros(6),
        foot=np.zeros((n, 6)),
        path=np.zeros(width),
        rate=np.zeros(width),
    )


@step_kernel
def _path_at(tb, st, t, out, rate):
    """The foot path at ``t`` into ``out``, its rate into ``rate``; False if no blend is under way."""
    u = (t - st.times[1]) / tb.num[8]
    if u >= 1.0 or st.ints[2] == 0:
        copy_to(out, st.path_to)
        return False
    w, dw = u * u * (3 - 2 * u), 6 * u * (1 - u) / tb.num[8]
    for i in range(out.shape[0]):
        a, b = st.path_from[i], st.path_to[i]
        out[i] = a + w * (b - a)
        rate[i] = dw * (b - a)
    return True


@step_kernel
def _switch(tb, st, t):
    """The next part of the schedule starts at ``t``: its oscillators, and the foot path blends to its own."""
    seg = st.ints[1] + 1
    st.ints[1] = seg
    if seg > 0:  # from where the path is now (the previous blend's point at t; st.path as scratch)
        _path_at(tb, st, t, st.path, st.rate)
        copy_to(st.path_from, st.path)
        st.ints[2] = 1
    else:
        copy_to(st.path_from, tb.path[seg])
        st.ints[2] = 0
    copy_to(st.path_to, tb.path[seg])
    st.times[1] = t
    copy_to(st.cur, tb.osc[seg])
    copy_to(st.e, tb.e[seg])
    copy_to(st.einv, tb.einv[seg])
    st.times[0] = tb.start[seg + 1] if seg + 1 < tb.start.shape[0] else math.inf


@step_kernel
def _rhs(tb, st, z, contact, feedback, out):
    """dz/dt of every oscillator (complex, 1/s), with the contact feedback if ``feedback``."""
    alpha, mu, b, wst, wsw, k, kn = st.cur[0], st.cur[1], st.cur[2], st.cur[3], st.cur[4], st.cur[5], st.cur[6]
    S = 0j
    for j in range(z.shape[0]):
        S += st.e[j] * z[j]
    gain, slow = tb.num[6], tb.num[7]
    for i in range(z.shape[0]):
        zi = z[i]
        x, y = zi.real, zi.imag
        by = b * y
        e = math.exp(-(500.0 if by > 500.0 else (-500.0 if by < -500.0 else by)))
        w = (wst + wsw * e) / (1.0 + e)
        dz = complex(alpha * (mu - x * x - y * y), w) * zi + k * S * st.einv[i] - kn * zi
        if feedback and x > 0.0:
            if contact[i]:
                if y < 0.0:
                    dz += complex(0.0, gain)
            elif y > 0.0:
                dz += complex(0.0, slow * w) * zi
        out[i] = dz


@step_kernel
def _output(tb, st, t, q, dq):
    """The references at ``t`` of the state ``st.z`` with rates from ``st.k1``: joint angles (rad)
    and rates (rad/s) into ``q``, ``dq`` (J,); OK, OUT_OF_REACH or FOOT_TARGETS."""
    T = tb.num[0]
    if T > 0 and t < T:
        u = t / T
        a, da = u * u * (3 - 2 * u), 6 * u * (1 - u) / T
    else:
        a, da = 1.0, 0.0
    three = tb.flags[1] != 0
    n = st.z.shape[0]
    j = 0
    if tb.flags[0] == 0:  # joint output
        A, lift, hip0, knee0, abd0 = tb.num[1], tb.num[2], tb.num[3], tb.num[4], tb.num[5]
        for i in range(n):
            x, y = st.z[i].real, st.z[i].imag
            dzr, dzi = st.k1[i].real, st.k1[i].imag
            ym = y if y < 0.0 else 0.0
            dym = dzi if y < 0.0 else 0.0
            if three:
                q[j], dq[j] = abd0, 0.0
                j += 1
            q[j] = hip0 + a * A * x
            dq[j] = A * (da * x + a * dzr)
            q[j + 1] = knee0 + lift * a * ym * ym
            dq[j + 1] = lift * (da * ym * ym + 2 * a * ym * dym)
            j += 2
        return OK
    path, rate = st.path, st.rate
    rate[:] = 0.0
    blending = _path_at(tb, st, t, path, rate)
    half, C, D, x0 = path[PATH_HALF], path[PATH_CLEARANCE], path[PATH_DEPTH], path[PATH_X0]
    dhalf, dC, dD, dx0 = rate[PATH_HALF], rate[PATH_CLEARANCE], rate[PATH_DEPTH], rate[PATH_X0]
    L1, L2, lo, hi, sgn = tb.num[9], tb.num[10], tb.num[11], tb.num[12], tb.num[13]
    lo2, hi2 = lo * lo, hi * hi
    closed = tb.flags[3] != 0
    for i in range(n):
        x, y = st.z[i].real, st.z[i].imag
        dzr, dzi = st.k1[i].real, st.k1[i].imag
        ym = y if y < 0.0 else 0.0
        dym = dzi if y < 0.0 else 0.0
        yp = y - ym  # stance part
        dyp = dzi - dym
        px = x0 + a * half * x
        pz = -path[PATH_HEIGHTS + i] + a * (C * ym * ym - D * yp * yp)
        vx = half * (da * x + a * dzr)
        vz = C * (da * ym * ym + 2 * a * ym * dym) - D * (da * yp * yp + 2 * a * yp * dyp)
        if blending:  # between two parts of the schedule
            vx += dx0 + a * dhalf * x
            vz += -rate[PATH_HEIGHTS + i] + a * (dC * ym * ym - dD * yp * yp)
        if not closed:  # a numeric solver turns them into angles (y outward)
            st.foot[i, 0], st.foot[i, 1], st.foot[i, 2] = px, tb.num[14], pz
            st.foot[i, 3], st.foot[i, 4], st.foot[i, 5] = vx, 0.0, vz
            continue
        if three:  # the abduction turns the leg's plane through the target (x, W, z): the plane's (x, -r)
            py = tb.lateral[i]
            r2 = py * py + pz * pz
            q[j] = math.atan2(py, -pz)
            dq[j] = py * vz / r2  # (the lateral target is constant)
            j += 1
            r = math.sqrt(r2)
            vz = -pz * vz / r  # d(-r)/dt
            pz = -r
        d2 = px * px + pz * pz
        if d2 > hi * hi * (1 + 1e-12) or d2 < lo * lo * (1 - 1e-12):
            st.err[0], st.err[1], st.err[2], st.err[3], st.err[4], st.err[5] = i + 1, t, px, pz, lo, hi
            return OUT_OF_REACH
        kn = sgn * 2 * math.atan2(math.sqrt(max(hi2 - d2, 0.0)), math.sqrt(max(d2 - lo2, 0.0)))
        hp = math.atan2(px, -pz) - math.atan2(L2 * math.sin(kn), L1 + L2 * math.cos(kn))
        sa, ca = math.sin(hp + kn), math.cos(hp + kn)  # joint rates: J dq = v
        j11, j12 = L1 * math.cos(hp) + L2 * ca, L2 * ca
        j21, j22 = L1 * math.sin(hp) + L2 * sa, L2 * sa
        det = j11 * j22 - j12 * j21
        if abs(det) < 1e-12:
            dh = dk = 0.0
        else:
            dh = (j22 * vx - j12 * vz) / det
            dk = (-j21 * vx + j11 * vz) / det
        q[j], dq[j], q[j + 1], dq[j + 1] = hp, dh, kn, dk
        j += 2
    return OK if closed else FOOT_TARGETS


@step_kernel
def cpg_step(tb, st, dt, contact, q, dq):
    """The references at the current time ``k dt`` into ``q``, ``dq`` (J,), then one Heun step of
    the network (with contact feedback from ``contact`` (n,) bool if the gait has it on).

    Returns OK, OUT_OF_REACH (the state is not advanced) or FOOT_TARGETS (a numeric solver's
    turn: ``st.foot``; the state is advanced)."""
    t = st.ints[0] * dt
    while t >= st.times[0] - 1e-12:
        _switch(tb, st, t)
    feedback = tb.flags[2] != 0
    z, k1, k2, zt = st.z, st.k1, st.k2, st.zt
    _rhs(tb, st, z, contact, feedback, k1)
    code = _output(tb, st, t, q, dq)
    if code == OUT_OF_REACH:
        return code
    for i in range(z.shape[0]):
        zt[i] = z[i] + dt * k1[i]
    _rhs(tb, st, zt, contact, feedback, k2)
    hh = 0.5 * dt
    for i in range(z.shape[0]):
        z[i] = z[i] + hh * (k1[i] + k2[i])
    st.ints[0] += 1
    return code


@njit(cache=True)
def cpg_step_entry(tb, st, dt, contact, q, dq):
    """:func:`cpg_step`, from Python."""
    return cpg_step(tb, st, dt, contact, q, dq)


@njit(cache=True)
def cpg_run(tb, st, dt, n, q, dq):
    """``n`` steps without contacts into ``q``, ``dq`` (n, J); returns (code, steps written).
    Stops at the first step that is not OK (OUT_OF_REACH, or FOOT_TARGETS: call step by step)."""
    contact = np.zeros(st.z.shape[0], dtype=np.bool_)
    for k in range(n):
        code = cpg_step(tb, st, dt, contact, q[k], dq[k])
        if code != OK:
            return code, k
    return OK, n

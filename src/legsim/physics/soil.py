"""Soil contact: the paper's foot-ground law, equations (1) and (2), as pure functions.

For a foot point at ``p = (x, y_lat, h)`` (world frame, z-up, ``h`` the height
above the ground plane, negative inside the soil) with velocity ``v``:

* contact when ``h < 0``;
* tangential, on each horizontal axis ``a``:
  ``F_a = -K_x (p_a - p0_a) - B_x v_a``, with ``p0`` the touchdown point;
* normal: ``F_z = -K_y h - B_y (-h)^m v_z``;
* each component passes through its saturation (``tangential_limit`` on each
  horizontal component, ``normal_limit`` on the normal one); zero out of contact.

Two forms:

* :func:`soil_force`, the continuous law at one instant, with the paper's "Store
  Initial State" anchor (:func:`update_anchor`: the stored point tracks the foot
  out of the soil and holds in it);
* :func:`step_force`, the law over one physics step as the simulation applies it:
  evaluated at the end of the step, anchored at the surface crossing, with an
  optional Coulomb bound (:func:`coulomb_bound`). It is the reference that
  :mod:`legsim.physics.contact` (the kernel the simulation runs) is tested against.

Everything here is a pure function of its arguments.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numba import njit

__all__ = [
    "SoilParams", "SoilState", "step_force_kernel", "step_force_flat", "spring_energy_kernel", "in_contact", "update_anchor", "soil_terms", "soil_force", "saturate",
    "coulomb_bound", "touchdown_point", "StepForce", "step_force", "spring_energy",
]


@dataclass(frozen=True)
class SoilParams:
    """Constants of the soil law (the ``[ground.soil]`` section).

    Attributes:
        kx: tangential stiffness K_x, N/m.
        bx: tangential damping B_x, N s/m.
        ky: normal stiffness K_y, N/m.
        by: normal damping B_y, N s / m^(1+m).
        m: normal damping exponent, dimensionless.
        t_limit: (low, high) saturation of each tangential component, N.
        n_limit: (low, high) saturation of the normal component, N.
        friction: Coulomb coefficient mu bounding |F_t| <= mu F_n, or None for the
            paper's unbounded law.
    """

    kx: float
    bx: float
    ky: float
    by: float
    m: float
    t_limit: tuple[float, float] = (-np.inf, np.inf)
    n_limit: tuple[float, float] = (0.0, np.inf)
    friction: float | None = None

    @classmethod
    def from_config(cls, soil) -> "SoilParams":
        """Build from a :class:`legsim.config.SoilConfig`."""
        return cls(
            kx=soil.tangential_stiffness,
            bx=soil.tangential_damping,
            ky=soil.normal_stiffness,
            by=soil.normal_damping,
            m=soil.normal_exponent,
            t_limit=tuple(soil.tangential_limit),
            n_limit=tuple(soil.normal_limit),
            friction=soil.friction,
        )


@dataclass
class SoilState:
    """What the law remembers between steps, per foot.

    Attributes:
        anchor: (n_feet, 2) stored horizontal point in m (touchdown point while in contact).
        contact: (n_feet,) bool, contact at the last evaluation.
    """

    anchor: np.ndarray
    contact: np.ndarray

    @classmethod
    def initial(cls, foot_pos: np.ndarray) -> "SoilState":
        """State before the first step: anchors at the feet's horizontal positions."""
        foot_pos = np.asarray(foot_pos, dtype=float)
        return cls(anchor=foot_pos[:, :2].copy(), contact=foot_pos[:, 2] < 0.0)


def in_contact(foot_pos: np.ndarray) -> np.ndarray:
    """(n,) bool: which feet are inside the soil (height < 0). ``foot_pos`` is (n, 3) in m."""
    return np.asarray(foot_pos)[..., 2] < 0.0


def update_anchor(foot_pos: np.ndarray, anchor: np.ndarray) -> np.ndarray:
    """The "Store Initial State" block: track the foot out of contact, hold in contact.

    Args:
        foot_pos: (n, 3) foot positions, m.
        anchor: (n, 2) stored points from the previous evaluation, m.

    Returns:
        (n, 2) stored points to use now (and to keep for the next evaluation).
    """
    foot_pos = np.asarray(foot_pos, dtype=float)
    contact = foot_pos[:, 2] < 0.0
    return np.where(contact[:, None], anchor, foot_pos[:, :2])


def soil_terms(
    foot_pos: np.ndarray, anchor: np.ndarray, p: SoilParams
) -> tuple[np.ndarray, np.ndarray]:
    """Split the unsaturated law into a position part and a damping coefficient.

    The force is ``spring - damping * velocity`` (component-wise). This split is
    what lets the simulation integrate the damping implicitly.

    Args:
        foot_pos: (n, 3) foot positions, m.
        anchor: (n, 2) touchdown points, m.
        p: soil constants.

    Returns:
        spring: (n, 3) position-dependent force, N.
        damping: (n, 3) damping coefficients, N s/m (>= 0).
    """
    foot_pos = np.asarray(foot_pos, dtype=float)
    h = foot_pos[:, 2]
    c = h < 0.0
    spring = np.zeros_like(foot_pos)
    damping = np.zeros_like(foot_pos)
    spring[:, :2] = np.where(c[:, None], -p.kx * (foot_pos[:, :2] - anchor), 0.0)
    spring[:, 2] = np.where(c, -p.ky * h, 0.0)
    damping[:, :2] = np.where(c[:, None], p.bx, 0.0)
    depth = np.where(c, -h, 0.0)
    damping[:, 2] = np.where(c, p.by * depth**p.m, 0.0)
    return spring, damping


def saturate(force: np.ndarray, p: SoilParams) -> np.ndarray:
    """Apply the paper's saturation blocks to (n, 3) forces in N."""
    out = np.array(force, dtype=float, copy=True)
    out[:, :2] = np.clip(out[:, :2], p.t_limit[0], p.t_limit[1])
    out[:, 2] = np.clip(out[:, 2], p.n_limit[0], p.n_limit[1])
    return out


def soil_force(
    foot_pos: np.ndarray, foot_vel: np.ndarray, anchor: np.ndarray, p: SoilParams
) -> np.ndarray:
    """The ground reaction on each foot, equations (1) and (2) with saturation.

    Args:
        foot_pos: (n, 3) foot positions in the world frame, m (z = height).
        foot_vel: (n, 3) foot velocities, m/s.
        anchor: (n, 2) touchdown points (see :func:`update_anchor`), m.
        p: soil constants.

    Returns:
        (n, 3) force exerted by the ground on each foot, world frame, N.
        Zero for feet out of contact.
    """
    spring, damping = soil_terms(foot_pos, anchor, p)
    force = spring - damping * np.asarray(foot_vel, dtype=float)
    contact = in_contact(foot_pos)
    return np.where(contact[:, None], saturate(force, p), 0.0)


# -- the law over one physics step ------------------------------------------------------
#
# A time-stepped simulation applies one force per foot over each step [t_k, t_k + h].
# legsim evaluates the law at the end of the step, as an implicit (backward Euler)
# integrator does: with p the foot position at t_k and v the foot velocity the step
# produces (J(q_k) v_{k+1}), the evaluation point is e = p + h v. The foot is in
# contact over the step if it is inside the soil at its start or at its end; the
# springs and the saturations are evaluated at e; the depth in the damping
# coefficient B_y d^m is the depth at t_k. Evaluated this way the soil never creates
# energy: over a step its springs store at most the work done on them.


def coulomb_bound(tangential: np.ndarray, normal: np.ndarray, mu: float | None) -> tuple[np.ndarray, np.ndarray]:
    """Project tangential forces onto the friction cone ``|F_t| <= mu F_n``.

    Args:
        tangential: (n, 2) tangential forces, N.
        normal: (n,) normal forces, N (the cone is empty for F_n <= 0).
        mu: friction coefficient, or None for no bound.

    Returns:
        (n, 2) bounded forces, and (n,) bool: which feet slide (the bound was active).
    """
    tangential = np.asarray(tangential, dtype=float)
    if mu is None:
        return tangential.copy(), np.zeros(tangential.shape[0], dtype=bool)
    cap = mu * np.maximum(np.asarray(normal, dtype=float), 0.0)
    norm = np.hypot(tangential[:, 0], tangential[:, 1])
    slide = norm > cap
    scale = np.where(slide, cap / np.where(norm > 0, norm, 1.0), 1.0)
    return tangential * scale[:, None], slide


def touchdown_point(foot_pos: np.ndarray, end_pos: np.ndarray) -> np.ndarray:
    """(n, 2) horizontal point where the straight path ``foot_pos -> end_pos`` crosses z = 0.

    ``foot_pos`` and ``end_pos`` are (n, 3), m. A path that starts inside the soil
    (z <= 0) gives its start point.
    """
    foot_pos, end_pos = np.asarray(foot_pos, dtype=float), np.asarray(end_pos, dtype=float)
    z0, z1 = foot_pos[:, 2], end_pos[:, 2]
    drop = z0 - z1
    frac = np.where((z0 > 0) & (drop > 0), z0 / np.where(drop > 0, drop, 1.0), 0.0)
    frac = np.clip(frac, 0.0, 1.0)
    return foot_pos[:, :2] + frac[:, None] * (end_pos[:, :2] - foot_pos[:, :2])


@dataclass(frozen=True)
class StepForce:
    """The soil law over one step, for n feet.

    Attributes:
        force: (n, 3) force that acts on each foot over the step, world frame, N.
        contact: (n,) bool, the evaluation point is inside the soil.
        anchor: (n, 2) touchdown point the spring used, m.
        damping: (n, 3) damping coefficients (B_x, B_x, B_y d^m), N s/m.
        sliding: (n,) bool, the Coulomb bound was active (the trial force, spring plus
            damper, was outside the cone): the tangential force is the trial force
            returned radially onto the cone (``mu F_n`` along the trial force).
        next_anchor: (n, 2) the stored point for the next step, m: unchanged while
            sticking; while sliding, moved with the foot less the spring's own relaxation
            (backward Euler of the spring-damper in series with the Coulomb slider); the
            foot's end point out of contact.
        ends_inside: (n,) bool, the evaluation point is inside the soil: the next step
            keeps ``next_anchor`` (otherwise its touchdown is fresh).
    """

    force: np.ndarray
    contact: np.ndarray
    anchor: np.ndarray
    damping: np.ndarray
    sliding: np.ndarray
    next_anchor: np.ndarray
    ends_inside: np.ndarray


def step_force(
    foot_pos: np.ndarray,
    step_vel: np.ndarray,
    anchor: np.ndarray,
    was_in_contact: np.ndarray,
    p: SoilParams,
    dt: float,
    position_weight: float = 1.0,
) -> StepForce:
    """The ground reaction over one physics step: equations (1) and (2) at the end of the step.

    Args:
        foot_pos: (n, 3) foot positions at the start of the step, m.
        step_vel: (n, 3) foot velocities the force is applied with, m/s (for an
            implicit integrator, the velocity at the end of the step).
        anchor: (n, 2) stored touchdown points, m (used by feet that stay in contact).
        was_in_contact: (n,) bool, the previous step ended inside the soil (its
            ``ends_inside``): the foot keeps ``anchor``.
        p: soil constants.
        dt: the step, s.
        position_weight: theta in the evaluation point ``e = p + theta dt v``:
            1 for backward Euler (legsim's implicit integrators), 0 for an
            explicit spring (the ``euler`` integrator).

    Returns:
        The :class:`StepForce`. A foot that enters the soil in this step anchors at
        the surface crossing of its straight path ``foot_pos -> e``, so its spring
        starts unstretched.
    """
    foot_pos = np.asarray(foot_pos, dtype=float)
    v = np.asarray(step_vel, dtype=float)
    e = foot_pos + position_weight * dt * v
    contact = (e[:, 2] < 0.0) | (foot_pos[:, 2] < 0.0)
    # a foot above the surface at the start touches down afresh in this step
    fresh = contact & (~np.asarray(was_in_contact, dtype=bool) | (foot_pos[:, 2] > 0.0))
    a = np.where(fresh[:, None], touchdown_point(foot_pos, e), np.asarray(anchor, dtype=float))
    depth = np.maximum(0.0, -foot_pos[:, 2])
    damping = np.zeros_like(foot_pos)
    damping[:, :2] = p.bx
    damping[:, 2] = p.by * depth**p.m
    trial = np.empty_like(foot_pos)
    trial[:, :2] = -p.kx * (e[:, :2] - a) - p.bx * v[:, :2]
    trial[:, 2] = -p.ky * e[:, 2] - damping[:, 2] * v[:, 2]
    trial = saturate(trial, p)
    tangential, sliding = coulomb_bound(trial[:, :2], trial[:, 2], p.friction)
    force = np.where(contact[:, None], np.column_stack([tangential, trial[:, 2]]), 0.0)
    sliding &= contact
    next_anchor = np.where(contact[:, None], a, e[:, :2])
    # sliding: the spring (a bristle with its damper in parallel) relaxes by backward Euler,
    # -K_x z' - B_x (z' - z) / dt = F, and the anchor takes the rest of the motion (the slip)
    z = foot_pos[:, :2] - a
    rate = dt / (p.kx * dt + p.bx) if p.kx * dt + p.bx > 0 else 0.0
    z_next = z - rate * (tangential + p.kx * z)
    next_anchor = np.where(sliding[:, None], e[:, :2] - z_next, next_anchor)
    return StepForce(force, contact, np.where(contact[:, None], a, e[:, :2]), np.where(contact[:, None], damping, 0.0),
                     sliding, next_anchor, e[:, 2] < 0.0)


def spring_energy(foot_pos, anchor, contact, p: SoilParams) -> float:
    """Energy stored in the soil springs, J: ``K_y d^2 / 2 + K_x |p_t - a|^2 / 2`` over the feet in contact.

    Args:
        foot_pos: (n, 3) or flat 3 n foot positions, m.
        anchor: (n, 2) or flat 2 n stored touchdown points, m.
        contact: (n,) feet in contact.
        p: soil constants.
    """
    pos = np.reshape(foot_pos, (-1, 3))
    a = np.reshape(anchor, (-1, 2))
    c = np.asarray(contact, dtype=bool)
    depth = np.maximum(0.0, -pos[:, 2])
    stretch = pos[:, :2] - a
    e = 0.5 * p.ky * depth**2 + 0.5 * p.kx * (stretch**2).sum(axis=1)
    return float(e[c].sum())


# -- the compiled form ------------------------------------------------------------------


@njit(cache=True)
def _step_force_entry(pos, vel, stored, was, free, prm):
    return step_force_flat(pos, vel, stored, was, free, prm)


def step_force_kernel(pos, vel, stored, was, free, prm):
    """:func:`step_force` for every foot at once, compiled (:func:`step_force_flat`), to call from
    Python; ``prm`` (12,) is one soil for every foot, (n, 12) a soil per foot.

    (A separate entry point: numba's cache mis-boxes the boolean arrays of a function
    whose compiled code was first loaded as part of the engine's.)
    """
    prm = np.asarray(prm, dtype=float)
    if prm.ndim == 1:
        prm = np.repeat(prm.reshape(1, -1), was.shape[0], axis=0)
    return _step_force_entry(pos, vel, stored, was, free, np.ascontiguousarray(prm))


@njit(cache=True, nogil=True)
def step_force_flat(pos, vel, stored, was, free, prm):
    """:func:`step_force` for every foot at once, compiled: the form the simulation runs.

    Args (flat arrays, n feet):
        pos: (3 n,) foot positions at the start of the step, m.
        vel: (3 n,) velocities the step applies the force with, m/s.
        stored: (2 n,) stored anchors (touchdown points), m.
        was: (n,) the previous step ended inside the soil.
        free: (n,) feet held free for this step: no force.
        prm: (n, 12) each foot's ``[kx, bx, ky, by, m, mu (< 0: no bound), tlo, thi, nlo, nhi, h, theta]``
            (its soil; h and theta are the same on every row).

    Returns:
        (force (3 n,) N, contact (n,), anchor (2 n,) m, damping (3 n,) N s/m,
        sliding (n,), next stored anchors (2 n,) m). Tested against :func:`step_force`.
    """
    n = was.shape[0]
    force = np.zeros(3 * n)
    damping = np.zeros(3 * n)
    anchor = np.zeros(2 * n)
    nxt = np.zeros(2 * n)
    contact = np.zeros(n, dtype=np.bool_)
    sliding = np.zeros(n, dtype=np.bool_)
    for i in range(n):
        kx, bx, ky, by, mexp, mu = prm[i, 0], prm[i, 1], prm[i, 2], prm[i, 3], prm[i, 4], prm[i, 5]
        tlo, thi, nlo, nhi, h, th = prm[i, 6], prm[i, 7], prm[i, 8], prm[i, 9], prm[i, 10], prm[i, 11]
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
        if pz < 0.0:
            cz = by * (-pz) ** mexp
        else:
            cz = by if mexp == 0.0 else 0.0
        fx = -kx * (ex - ax) - bx * vx
        fy = -kx * (ey - ay) - bx * vy
        fz = -ky * ez - cz * vz
        fx = tlo if fx < tlo else (thi if fx > thi else fx)
        fy = tlo if fy < tlo else (thi if fy > thi else fy)
        fz = nlo if fz < nlo else (nhi if fz > nhi else fz)
        nx, ny = ax, ay
        if mu >= 0.0:
            cap = mu * fz if fz > 0.0 else 0.0
            norm = math.sqrt(fx * fx + fy * fy)
            if norm > cap:
                # sliding: the trial force returned radially onto the cone; the spring
                # (bristle) relaxes through its damper, the anchor takes the rest (slip)
                sliding[i] = True
                fx, fy = fx * cap / norm, fy * cap / norm
                zx, zy = px - ax, py - ay
                k = h / (kx * h + bx) if kx * h + bx > 0.0 else 0.0
                zx, zy = zx - k * (fx + kx * zx), zy - k * (fy + kx * zy)
                nx, ny = ex - zx, ey - zy
        force[j], force[j + 1], force[j + 2] = fx, fy, fz
        damping[j], damping[j + 1], damping[j + 2] = bx, bx, cz
        anchor[2 * i], anchor[2 * i + 1] = ax, ay
        nxt[2 * i], nxt[2 * i + 1] = nx, ny
    return force, contact, anchor, damping, sliding, nxt


@njit(cache=True, nogil=True)
def spring_energy_kernel(pos, stored, was, prm):
    """:func:`spring_energy` on flat arrays (pos (3 n,), stored (2 n,), was (n,), prm (n, 12) as
    :func:`step_force_flat`), compiled."""
    e = 0.0
    for i in range(was.shape[0]):
        if not was[i]:
            continue
        kx, ky = prm[i, 0], prm[i, 2]
        depth = max(0.0, -pos[3 * i + 2])
        dx, dy = pos[3 * i] - stored[2 * i], pos[3 * i + 1] - stored[2 * i + 1]
        e += 0.5 * ky * depth * depth + 0.5 * kx * (dx * dx + dy * dy)
    return e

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

Other laws (``ground.soil.law``; the tangential law and saturations as above unless stated):

* ``hunt_crossley``: ``F_n = k d^n (1 + alpha dd/dt)``, ``d = -h`` the penetration; the
  damping rate ``alpha = 3 (1 - e) / (2 v_ref)`` gives the coefficient of restitution ``e``
  for an impact at ``v_ref`` (Hunt and Crossley 1975; :func:`hunt_crossley_alpha`).
* ``bekker``: the pressure-sinkage relation ``p = (k_c / b + k_phi) z^n`` over the foot's
  area ``A = pi b^2`` (b: the foot's radius), ``F_n = A p`` on first loading; below the
  deepest sinkage ``z_max`` of the stance the soil unloads and reloads along a line of
  slope ``k_u = k_0 + A_u z_max`` (Wong), at least the virgin curve's secant and tangent, so
  the foot keeps its rut (:func:`bekker_normal`). The tangential force is Janosi and
  Hanamoto's shear, ``|F_t| = A (c + p tan phi) (1 - exp(-j / K))`` against the slip ``j``
  since touchdown (:func:`janosi_shear`): it saturates by itself (no Coulomb bound).

Every law keeps the paper's normal damper ``B_y d^m dh/dt`` available (``hunt_crossley``
adds its own term); over a step each is evaluated at the end point as above. A nonlinear
law is applied by linearising it about the velocity of the last try (Newton's method in
the active set's re-steps, :mod:`legsim.physics.contact`), accepted when the force that
acted is the law at the velocity that resulted.

Everything here is a pure function of its arguments.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np
from numba import njit

from legsim.compiled import step_kernel

__all__ = [
    "Law",
    "law_buffers",
    "step_force_into",
    "LAWS",
    "LAW_PAPER",
    "LAW_HUNT_CROSSLEY",
    "LAW_BEKKER",
    "PRM_COLUMNS",
    "P_KX",
    "P_BX",
    "P_KY",
    "P_BY",
    "P_M",
    "P_MU",
    "P_TLO",
    "P_THI",
    "P_NLO",
    "P_NHI",
    "P_H",
    "P_THETA",
    "P_LAW",
    "P_HC_K",
    "P_HC_N",
    "P_HC_ALPHA",
    "P_BK_AREA",
    "P_BK_KB",
    "P_BK_N",
    "P_BK_K0",
    "P_BK_AU",
    "P_BK_AC",
    "P_BK_TANPHI",
    "P_BK_MODULUS",
    "P_RFT_AREA",
    "P_RFT_ZETA",
    "P_RFT_A0",
    "P_RFT_A1",
    "P_RFT_C0",
    "P_RFT_SPEED",
    "P_RFT_KU",
    "hunt_crossley_alpha",
    "hunt_crossley_normal",
    "bekker_pressure",
    "bekker_normal",
    "unloading_stiffness",
    "janosi_shear",
    "rut_depth",
    "LAW_RFT",
    "RFT_GENERIC",
    "rft_alpha",
    "rft_plate",
    "to_world",
    "to_frame",
    "normal_up",
    "SoilParams",
    "SoilState",
    "step_force_kernel",
    "step_force_flat",
    "spring_energy_kernel",
    "in_contact",
    "update_anchor",
    "soil_terms",
    "soil_force",
    "saturate",
    "coulomb_bound",
    "touchdown_point",
    "StepForce",
    "step_force",
    "spring_energy",
]


#: ``ground.soil.law`` -> the code the compiled kernels use
LAWS = {"paper": 0, "hunt_crossley": 1, "bekker": 2, "rft": 3}
LAW_PAPER, LAW_HUNT_CROSSLEY, LAW_BEKKER, LAW_RFT = 0, 1, 2, 3

#: the generic coefficients of granular resistive force theory (Li, Zhang and Goldman, Science 339,
#: 1408, 2013): alpha = zeta * (their Fourier series in the element's orientation beta and the
#: intrusion angle gamma of its motion), normalised so that a horizontal plate moving straight
#: down has alpha_z = zeta
RFT_GENERIC = {
    "A00": 0.206,
    "A10": 0.169,
    "B11": 0.212,
    "B01": 0.358,
    "B-11": 0.055,
    "C11": -0.124,
    "C01": 0.253,
    "C-11": 0.007,
    "D10": 0.088,
}


def rft_alpha(beta: float, gamma: float) -> tuple[float, float]:
    """Generic RFT stress per depth per zeta, (alpha_x, alpha_z), of a surface element at angle beta
    (rad, 0: horizontal) moving at intrusion angle gamma (rad, pi/2: straight down, 0: sideways):
    ``alpha_z = A00 + A10 cos 2b + B01 sin g + B11 sin(2b + g) + B-11 sin(-2b + g)``,
    ``alpha_x = C01 cos g + C11 cos(2b + g) + C-11 cos(-2b + g) + D10 sin 2b``."""
    c = RFT_GENERIC
    az = (
        c["A00"]
        + c["A10"] * math.cos(2 * beta)
        + c["B01"] * math.sin(gamma)
        + c["B11"] * math.sin(2 * beta + gamma)
        + c["B-11"] * math.sin(-2 * beta + gamma)
    )
    ax = (
        c["C01"] * math.cos(gamma)
        + c["C11"] * math.cos(2 * beta + gamma)
        + c["C-11"] * math.cos(-2 * beta + gamma)
        + c["D10"] * math.sin(2 * beta)
    )
    return ax, az


def rft_plate(
    depth: float, deepest: float, velocity, area: float, zeta: float, unloading: float, speed: float
) -> tuple[np.ndarray, float]:
    """RFT on the foot's plate (a horizontal disc, beta = 0), N, and the deepest sinkage after, m.

    First loading (``depth >= deepest``) follows the yield stress of the plate's motion,
    ``F_n = A zeta alpha_z(gamma) z``; below the deepest sinkage the soil unloads and reloads
    elastically, ``A zeta z_max - A k_u (z_max - z)`` (``k_u >= zeta``), not below zero. The
    tangential force is the drag ``-A zeta alpha_x(gamma) z`` against the horizontal motion. The
    intrusion angle is that of the velocity biased by ``speed`` (m/s) towards straight down:
    ``sin gamma = (v_r - v_z) / q``, ``cos gamma = |v_t| / q``, ``q = |(v_r - v_z, v_t)|``, so a
    plate at rest yields as one pressed down, and the drag is a friction regularised below v_r.
    """
    vx, vy, vz = (float(v) for v in velocity)
    ax0, az0 = rft_alpha(0.0, 0.0)
    _, az1 = rft_alpha(0.0, math.pi / 2)
    a0, a1, c0 = az0, az1 - az0, ax0  # alpha_z = a0 + a1 sin g, alpha_x = c0 cos g at beta = 0
    z = max(depth, 0.0)
    w, vt = speed - vz, math.hypot(vx, vy)
    q = max(math.hypot(w, vt), 1e-12)
    if z >= deepest:
        fz, deep = area * zeta * (a0 + a1 * w / q) * z, z
    else:
        ku = max(unloading, zeta)
        fz, deep = area * (zeta * deepest - ku * (deepest - z)), deepest
    drag = area * zeta * c0 * z / q
    return np.array([-drag * vx, -drag * vy, max(fz, 0.0)]), deep


#: columns of a soil's row in the kernels (:func:`legsim.physics.contact.soil_row`): the paper
#: law's constants, the bounds, the step and evaluation point, the law, then the law's own constants
PRM_COLUMNS = 21
P_KX, P_BX, P_KY, P_BY, P_M, P_MU, P_TLO, P_THI, P_NLO, P_NHI, P_H, P_THETA, P_LAW = range(13)
#: Hunt-Crossley: k (N/m^n), n, alpha (s/m)
P_HC_K, P_HC_N, P_HC_ALPHA = 13, 14, 15
#: Bekker: plate area (m^2), k_c / b + k_phi, n, k_0, A_u, area times cohesion (N), tan(phi), shear modulus K (m)
P_BK_AREA, P_BK_KB, P_BK_N, P_BK_K0, P_BK_AU, P_BK_AC, P_BK_TANPHI, P_BK_MODULUS = range(13, 21)
#: RFT: plate area (m^2), zeta (N/m^3), alpha_z = a0 + a1 sin g, alpha_x = c0 cos g, the drag's speed (m/s),
#: the unloading stiffness (N/m^3)
P_RFT_AREA, P_RFT_ZETA, P_RFT_A0, P_RFT_A1, P_RFT_C0, P_RFT_SPEED, P_RFT_KU = range(13, 20)


def hunt_crossley_alpha(restitution: float, impact_velocity: float) -> float:
    """Hunt-Crossley damping rate alpha, s/m, for restitution ``e`` at impact speed ``v_ref`` (m/s):
    ``alpha = 3 (1 - e) / (2 v_ref)`` (the first-order relation, accurate for e near 1)."""
    return 1.5 * (1.0 - restitution) / impact_velocity


def hunt_crossley_normal(depth: float, rate: float, k: float, n: float, alpha: float) -> float:
    """Hunt-Crossley normal force, N: ``k d^n (1 + alpha dd/dt)`` for penetration ``d`` (m) >= 0
    and penetration rate ``dd/dt`` (m/s); 0 out of the soil (the force never pulls)."""
    if depth <= 0.0:
        return 0.0
    return max(0.0, k * depth**n * (1.0 + alpha * rate))


def bekker_pressure(z: float, k_c: float, k_phi: float, n: float, b: float) -> float:
    """Bekker's pressure-sinkage relation, Pa: ``(k_c / b + k_phi) z^n`` at sinkage z >= 0 (m),
    plate radius (smaller dimension) b (m), k_c in N/m^(n+1), k_phi in N/m^(n+2)."""
    return (k_c / b + k_phi) * max(z, 0.0) ** n


@step_kernel
def unloading_stiffness(z_max: float, kb: float, n: float, k0: float, au: float) -> float:
    """Slope of the unloading/reloading line below the deepest sinkage, Pa/m: Wong's ``k_0 + A_u z_max``,
    at least the virgin curve's secant ``kb z_max^(n-1)`` (so the line meets zero pressure at or
    below the surface) and its tangent ``n kb z_max^(n-1)`` (so the soil stores at most the work
    done on it). ``kb = k_c / b + k_phi``."""
    if z_max <= 0.0:
        return k0 if k0 > 0.0 else 0.0
    secant = kb * z_max ** (n - 1.0)
    return max(k0 + au * z_max, secant, n * secant)


def bekker_normal(
    z: float, z_max: float, area: float, kb: float, n: float, k0: float, au: float
) -> tuple[float, float]:
    """Bekker normal force with unloading and reloading, N, and the deepest sinkage after it, m.

    On first loading (``z >= z_max``) ``F = A kb z^n``; below ``z_max`` the pressure follows the
    line ``p_max - k_u (z_max - z)`` (:func:`unloading_stiffness`), not below zero: the rut.
    """
    if z >= z_max:
        return area * kb * max(z, 0.0) ** n, max(z, 0.0)
    ku = unloading_stiffness(z_max, kb, n, k0, au)
    return area * max(0.0, kb * z_max**n - ku * (z_max - z)), z_max


def janosi_shear(j: float, normal: float, area: float, cohesion: float, tan_phi: float, modulus: float) -> float:
    """Janosi-Hanamoto shear force, N: ``(A c + F_n tan phi) (1 - exp(-j / K))`` at slip j >= 0 (m),
    normal force F_n (N, its pressure times A), cohesion c (Pa), shear deformation modulus K (m)."""
    if j <= 0.0:
        return 0.0
    return (area * cohesion + max(normal, 0.0) * tan_phi) * (1.0 - math.exp(-j / modulus))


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
    law: str = "paper"
    constants: tuple = ()

    @classmethod
    def from_config(cls, soil, foot_radius: float = 0.02) -> SoilParams:
        """Build from a :class:`legsim.config.SoilConfig` (or a region); ``foot_radius`` (m) is the
        robot's (``robot.legs.foot_radius``), the plate of the Bekker law."""
        law = getattr(soil, "law", "paper")
        constants: tuple[float, ...]
        if law == "hunt_crossley":
            constants = (
                soil.contact_stiffness,
                soil.contact_exponent,
                hunt_crossley_alpha(soil.restitution, soil.impact_velocity),
            )
        elif law == "bekker":
            area = math.pi * foot_radius**2
            constants = (
                area,
                soil.k_c / foot_radius + soil.k_phi,
                soil.sinkage_exponent,
                soil.unloading_k0,
                soil.unloading_au,
                area * soil.cohesion,
                math.tan(math.radians(soil.friction_angle)),
                soil.shear_modulus,
            )
        elif law == "rft":
            ax0, az0 = rft_alpha(0.0, 0.0)
            az1 = rft_alpha(0.0, math.pi / 2)[1]
            constants = (
                math.pi * foot_radius**2,
                soil.rft_zeta,
                az0,
                az1 - az0,
                ax0,
                soil.rft_speed,
                max(soil.rft_unloading, soil.rft_zeta),
            )
        else:
            constants = ()
        return cls(
            kx=soil.tangential_stiffness,
            bx=soil.tangential_damping,
            ky=soil.normal_stiffness,
            by=soil.normal_damping,
            m=soil.normal_exponent,
            t_limit=tuple(soil.tangential_limit),
            n_limit=tuple(soil.normal_limit),
            friction=None if law in ("bekker", "rft") else soil.friction,
            law=law,
            constants=constants,
        )

    def stiffness(self, load: float) -> tuple[float, float]:
        """(normal, tangential) stiffness of the law about a foot carrying ``load`` N at rest, N/m:
        the paper's K_y, K_x; Hunt-Crossley's tangent ``n k d^(n-1)`` at its static depth; Bekker's
        unloading line there (its stiffest branch) and Janosi's initial slope ``tau / K``; RFT's
        elastic line and no tangential spring (its drag, regularised below ``rft_speed``, is a
        damper, N s/m, not a stiffness: backward Euler takes any damper without a resolution
        limit)."""
        if self.law == "hunt_crossley":
            k, n, _ = self.constants
            depth = (load / k) ** (1.0 / n)
            return n * load / depth, self.kx
        if self.law == "rft":
            area, ku = self.constants[0], self.constants[6]
            return area * ku, 0.0
        if self.law == "bekker":
            area, kb, n, k0, au, area_c, tan_phi, modulus = self.constants
            z = (load / (area * kb)) ** (1.0 / n)
            return area * unloading_stiffness(z, kb, n, k0, au), (area_c + load * tan_phi) / modulus
        return self.ky, self.kx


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
    def initial(cls, foot_pos: np.ndarray) -> SoilState:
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


def soil_terms(foot_pos: np.ndarray, anchor: np.ndarray, p: SoilParams) -> tuple[np.ndarray, np.ndarray]:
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


def soil_force(foot_pos: np.ndarray, foot_vel: np.ndarray, anchor: np.ndarray, p: SoilParams) -> np.ndarray:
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


def coulomb_bound(
    tangential: np.ndarray,
    normal: np.ndarray,
    mu: float | None,
    unsaturated: np.ndarray | None = None,
    t_limit: tuple[float, float] = (-math.inf, math.inf),
) -> tuple[np.ndarray, np.ndarray]:
    """Bound tangential forces by the friction cone ``|F_t| <= mu F_n``.

    A foot slides when its (saturated) tangential force leaves the cone. It then carries the
    tangential force *before* the saturations (``unsaturated``, the spring and damper's, whose
    direction opposes the slip) returned radially onto the cone, each component still within
    ``t_limit``. A saturation therefore bounds the size of a sliding foot's force but never turns
    it (saturating first would snap it towards the box's corners: with a stiff damper the trial
    saturates on both axes at almost any slip).

    Args:
        tangential: (n, 2) tangential forces after the saturations, N.
        normal: (n,) normal forces, N (the cone is empty for F_n <= 0).
        mu: friction coefficient, or None for no bound.
        unsaturated: (n, 2) the same forces before the saturations, N (default: ``tangential``).
        t_limit: the saturation of each horizontal component, N.

    Returns:
        (n, 2) bounded forces, and (n,) bool: which feet slide (the bound was active).
    """
    tangential = np.asarray(tangential, dtype=float)
    if mu is None:
        return tangential.copy(), np.zeros(tangential.shape[0], dtype=bool)
    raw = tangential if unsaturated is None else np.asarray(unsaturated, dtype=float)
    cap = mu * np.maximum(np.asarray(normal, dtype=float), 0.0)
    slide = np.hypot(tangential[:, 0], tangential[:, 1]) > cap
    size = np.hypot(raw[:, 0], raw[:, 1])  # (>= the saturated size, so > 0 where sliding)
    returned = np.clip(raw * (cap / np.where(size > 0, size, 1.0))[:, None], *t_limit)
    return np.where(slide[:, None], returned, tangential), slide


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
        deepest: (n,) the stance's deepest sinkage after the step, m (the Bekker law's memory;
            0 for the other laws and out of the soil).
    """

    force: np.ndarray
    contact: np.ndarray
    anchor: np.ndarray
    damping: np.ndarray
    sliding: np.ndarray
    next_anchor: np.ndarray
    ends_inside: np.ndarray
    deepest: np.ndarray


def step_force(
    foot_pos: np.ndarray,
    step_vel: np.ndarray,
    anchor: np.ndarray,
    was_in_contact: np.ndarray,
    p: SoilParams,
    dt: float,
    position_weight: float = 1.0,
    deepest: np.ndarray | None = None,
    ruts: np.ndarray | None = None,
    frame: tuple | None = None,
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

        deepest: (n,) the stance's deepest sinkage so far, m (the Bekker law; default 0).
        ruts: (k, 4) earlier footprints ``x, y, z, deepest sinkage`` in the world (m; the Bekker and RFT
            laws): a foot touching down within its radius of one starts from its deepest sinkage.
        frame: (origins (n, 3), axes (n, 3, 3), columns the frame's axes) of the feet's soil frames in
            the world, to place the touchdown among the footprints (default: the world).

    Returns:
        The :class:`StepForce`. A foot that enters the soil in this step anchors at
        the surface crossing of its straight path ``foot_pos -> e``, so its spring
        starts unstretched.
    """
    if p.law != "paper":
        return _step_force_law(foot_pos, step_vel, anchor, was_in_contact, p, dt, position_weight, deepest, ruts, frame)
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
    raw = trial[:, :2]  # (saturate returns a new array)
    trial = saturate(trial, p)
    tangential, sliding = coulomb_bound(trial[:, :2], trial[:, 2], p.friction, raw, p.t_limit)
    force = np.where(contact[:, None], np.column_stack([tangential, trial[:, 2]]), 0.0)
    sliding &= contact
    next_anchor = np.where(contact[:, None], a, e[:, :2])
    # sliding: the spring (a bristle with its damper in parallel) relaxes by backward Euler,
    # -K_x z' - B_x (z' - z) / dt = F, and the anchor takes the rest of the motion (the slip)
    z = foot_pos[:, :2] - a
    rate = dt / (p.kx * dt + p.bx) if p.kx * dt + p.bx > 0 else 0.0
    z_next = z - rate * (tangential + p.kx * z)
    next_anchor = np.where(sliding[:, None], e[:, :2] - z_next, next_anchor)
    return StepForce(
        force,
        contact,
        np.where(contact[:, None], a, e[:, :2]),
        np.where(contact[:, None], damping, 0.0),
        sliding,
        next_anchor,
        e[:, 2] < 0.0,
        np.zeros(foot_pos.shape[0]),
    )


def _rut_at(ruts, point, radius) -> float:
    """The deepest sinkage of the footprints (k, 4) within ``radius`` of the world ``point``, else 0."""
    best = 0.0
    for rx, ry, rz, rd in [] if ruts is None else np.asarray(ruts, dtype=float):
        if not np.isnan(rx) and np.linalg.norm(point - np.array([rx, ry, rz])) < radius:
            best = max(best, rd)
    return best


def _step_force_law(
    foot_pos, step_vel, anchor, was_in_contact, p: SoilParams, dt, theta, deepest, ruts, frame=None
) -> StepForce:
    """:func:`step_force` for the Hunt-Crossley, Bekker and RFT laws, foot by foot, from their pure functions."""
    pos, v = np.asarray(foot_pos, dtype=float), np.asarray(step_vel, dtype=float)
    n = pos.shape[0]
    deep0 = np.zeros(n) if deepest is None else np.asarray(deepest, dtype=float)
    e = pos + theta * dt * v
    contact = (e[:, 2] < 0.0) | (pos[:, 2] < 0.0)
    fresh = contact & (~np.asarray(was_in_contact, dtype=bool) | (pos[:, 2] > 0.0))
    a = np.where(fresh[:, None], touchdown_point(pos, e), np.asarray(anchor, dtype=float))
    local = np.column_stack([a, np.zeros(n)])  # the touchdown point in the world, among the footprints
    touch = local if frame is None else frame[0] + np.einsum("nij,nj->ni", frame[1], local)
    force, damping = np.zeros((n, 3)), np.zeros((n, 3))
    deep = np.zeros(n)
    sliding = np.zeros(n, dtype=bool)
    for i in np.flatnonzero(contact):
        d0, d_end = max(0.0, -pos[i, 2]), -e[i, 2]
        paper_c = p.by * d0**p.m if pos[i, 2] < 0.0 else (p.by if p.m == 0.0 else 0.0)
        rate = -v[i, 2]  # penetration rate
        # the stance's deepest sinkage: kept, or on a fresh touchdown an earlier footprint's (Bekker, RFT)
        keep = deep0[i]
        if fresh[i] and p.law != "hunt_crossley":
            keep = _rut_at(ruts, touch[i], math.sqrt(p.constants[0] / math.pi))
        if p.law == "rft":
            area, zeta, a0, a1, c0, speed, ku = p.constants
            f, deep[i] = rft_plate(d_end, keep, v[i], area, zeta, ku, speed)
            fz = float(np.clip(f[2] + paper_c * rate, *p.n_limit))
            ft = np.clip(f[:2] - p.bx * v[i, :2], *p.t_limit)
            force[i] = (ft[0], ft[1], fz)
            continue
        if p.law == "hunt_crossley":
            k, nn, alpha = p.constants
            spring = k * max(d_end, 0.0) ** nn if d_end > 0.0 else 0.0
            c = k * alpha * d0**nn
            fz = spring + c * rate + paper_c * rate  # k d^n (1 + alpha dd/dt), dd/dt at the start depth's coefficient
            damping[i] = (p.bx, p.bx, c + paper_c)
        else:
            area, kb, nn, k0, au, area_c, tan_phi, modulus = p.constants
            spring, deep[i] = bekker_normal(d_end, keep, area, kb, nn, k0, au)
            fz = spring + paper_c * rate
            damping[i] = (p.bx, p.bx, paper_c)
        fz = float(np.clip(fz, *p.n_limit))
        if p.law == "bekker":
            j = e[i, :2] - a[i]
            size = float(np.hypot(*j))
            shear = janosi_shear(size, fz, 1.0, area_c, tan_phi, modulus)
            ft = -shear * j / size if size > 1e-12 else np.zeros(2)
            ft = ft - p.bx * v[i, :2]
        else:
            ft = -p.kx * (e[i, :2] - a[i]) - p.bx * v[i, :2]
        raw, ft = ft, np.clip(ft, *p.t_limit)
        if p.friction is not None:
            bounded, slide = coulomb_bound(ft[None, :], np.array([fz]), p.friction, raw[None, :], p.t_limit)
            ft, sliding[i] = bounded[0], bool(slide[0])
        force[i] = (ft[0], ft[1], fz)
    next_anchor = np.where(contact[:, None], a, e[:, :2])
    if sliding.any():  # as the paper law: the bristle relaxes, the anchor takes the slip
        z = pos[:, :2] - a
        rate = dt / (p.kx * dt + p.bx) if p.kx * dt + p.bx > 0 else 0.0
        z_next = z - rate * (force[:, :2] + p.kx * z)
        next_anchor = np.where(sliding[:, None], e[:, :2] - z_next, next_anchor)
    return StepForce(
        force, contact, np.where(contact[:, None], a, e[:, :2]), damping, sliding, next_anchor, e[:, 2] < 0.0, deep
    )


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
def _step_force_entry(pos, vel, stored, was, free, prm, deep, ruts, frames):
    return step_force_flat(pos, vel, stored, was, free, prm, deep, ruts, frames)


def step_force_kernel(pos, vel, stored, was, free, prm, deep=None, ruts=None, frames=None):
    """:func:`step_force` for every foot at once, compiled (:func:`step_force_flat`), to call from
    Python; ``prm`` (PRM_COLUMNS,) is one soil for every foot, (n, PRM_COLUMNS) a soil per foot;
    ``deep`` (n,) the stances' deepest sinkage so far (default none); ``ruts`` (n, 4) the feet's last
    footprints ``x, y, z, deepest sinkage`` in the world (default none, NaN rows: none); ``frames``
    (n, 7) the feet's soil frames, origin and quaternion (default: the world).

    (A separate entry point: numba's cache mis-boxes the boolean arrays of a function
    whose compiled code was first loaded as part of the engine's.)
    """
    prm = np.asarray(prm, dtype=float)
    if prm.ndim == 1:
        prm = np.repeat(prm.reshape(1, -1), was.shape[0], axis=0)
    deep = np.zeros(was.shape[0]) if deep is None else np.asarray(deep, dtype=float)
    n = was.shape[0]
    ruts = np.full((n, 4), np.nan) if ruts is None else np.ascontiguousarray(ruts, dtype=float)
    frames = (
        np.tile(np.array([0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0]), (n, 1))
        if frames is None
        else np.ascontiguousarray(frames, dtype=float)
    )
    return _step_force_entry(pos, vel, stored, was, free, np.ascontiguousarray(prm), deep, ruts, frames)


@step_kernel
def to_world(frames, i, x, y, z):
    """World coordinates (m) of the point (x, y, z) of foot i's soil frame (``frames`` (n, 7): origin,
    quaternion w, x, y, z)."""
    ox, oy, oz, w, a, b, c = (
        frames[i, 0],
        frames[i, 1],
        frames[i, 2],
        frames[i, 3],
        frames[i, 4],
        frames[i, 5],
        frames[i, 6],
    )
    # v + 2 w (q x v) + 2 q x (q x v), q = (a, b, c)
    tx, ty, tz = 2.0 * (b * z - c * y), 2.0 * (c * x - a * z), 2.0 * (a * y - b * x)
    return (
        ox + x + w * tx + (b * tz - c * ty),
        oy + y + w * ty + (c * tx - a * tz),
        oz + z + w * tz + (a * ty - b * tx),
    )


@step_kernel
def to_frame(frames, i, x, y, z):
    """Coordinates in foot i's soil frame (m) of the world point (x, y, z): :func:`to_world`'s inverse."""
    dx, dy, dz = x - frames[i, 0], y - frames[i, 1], z - frames[i, 2]
    w, a, b, c = frames[i, 3], -frames[i, 4], -frames[i, 5], -frames[i, 6]  # the inverse rotation
    tx, ty, tz = 2.0 * (b * dz - c * dy), 2.0 * (c * dx - a * dz), 2.0 * (a * dy - b * dx)
    return (
        dx + w * tx + (b * tz - c * ty),
        dy + w * ty + (c * tx - a * tz),
        dz + w * tz + (a * ty - b * tx),
    )


@step_kernel
def normal_up(frames, i):
    """The world up component of foot i's soil frame's z axis, the surface's normal (``frames``
    (n, 7): origin, quaternion w, x, y, z): 1 on level ground, about 0 on a riser's face."""
    qx, qy = frames[i, 4], frames[i, 5]
    return 1.0 - 2.0 * (qx * qx + qy * qy)


@step_kernel
def rut_depth(ruts, x, y, z, radius):
    """The deepest sinkage of the footprints in ``ruts`` (k, 4: world x, y, z, deepest, m; NaN x:
    none) whose centre lies within ``radius`` (m) of the world point (x, y, z), else 0: where a foot
    touching down there starts."""
    best = 0.0
    for k in range(ruts.shape[0]):
        rx = ruts[k, 0]
        if rx != rx:  # NaN: no footprint
            continue
        dx, dy, dz = x - rx, y - ruts[k, 1], z - ruts[k, 2]
        if dx * dx + dy * dy + dz * dz < radius * radius and ruts[k, 3] > best:
            best = ruts[k, 3]
    return best


@step_kernel
def _normal_law(law, prm, i, d_end, d_start, deepest):
    """A nonlinear law's normal force at penetration ``d_end`` (m): (its position part, N; the tangent
    stiffness of that part, N/m; the deepest sinkage after, m; its own damping coefficient, N s/m,
    evaluated at the start depth ``d_start`` as the paper's damper)."""
    if law == LAW_HUNT_CROSSLEY:
        k, n, alpha = prm[i, P_HC_K], prm[i, P_HC_N], prm[i, P_HC_ALPHA]
        ds = d_start if d_start > 0.0 else 0.0
        c = k * alpha * ds**n
        if d_end <= 0.0:
            return 0.0, 0.0, 0.0, c
        return k * d_end**n, n * k * d_end ** (n - 1.0), 0.0, c
    area, kb, n = prm[i, P_BK_AREA], prm[i, P_BK_KB], prm[i, P_BK_N]
    z = d_end if d_end > 0.0 else 0.0
    if z >= deepest:
        return area * kb * z**n, (n * area * kb * z ** (n - 1.0) if z > 0.0 else 0.0), z, 0.0
    ku = unloading_stiffness(deepest, kb, n, prm[i, P_BK_K0], prm[i, P_BK_AU])
    f = area * (kb * deepest**n - ku * (deepest - z))
    if f <= 0.0:
        return 0.0, 0.0, deepest, 0.0
    return f, area * ku, deepest, 0.0


@step_kernel
def _rft_kernel(prm, i, d_end, deepest, vx, vy, vz):
    """:func:`rft_plate` of soil row i, with its slopes for the Newton rows: (fx, fy, fz, dfz/dd,
    -dfx/dvx, -dfy/dvy, -dfz/dvz, deepest after)."""
    area, zeta, a0, a1, c0 = (
        prm[i, P_RFT_AREA],
        prm[i, P_RFT_ZETA],
        prm[i, P_RFT_A0],
        prm[i, P_RFT_A1],
        prm[i, P_RFT_C0],
    )
    speed, ku = prm[i, P_RFT_SPEED], prm[i, P_RFT_KU]
    z = d_end if d_end > 0.0 else 0.0
    w = speed - vz
    vt = math.sqrt(vx * vx + vy * vy)
    q = math.sqrt(w * w + vt * vt)
    if q < 1e-12:
        q = 1e-12
    czz = 0.0
    if z >= deepest:
        fz = area * zeta * (a0 + a1 * w / q) * z
        kzz = area * zeta * (a0 + a1 * w / q)
        czz = area * zeta * a1 * z * vt * vt / (q * q * q)  # -d fz / d vz
        deep = z
    else:
        fz = area * (zeta * deepest - ku * (deepest - z))
        kzz = area * ku
        deep = deepest
    if fz <= 0.0:
        fz, kzz, czz = 0.0, 0.0, 0.0
    drag = area * zeta * c0 * z / q
    q3 = q * q * q
    cxx = area * zeta * c0 * z * (1.0 / q - vx * vx / q3)
    cyy = area * zeta * c0 * z * (1.0 / q - vy * vy / q3)
    return -drag * vx, -drag * vy, fz, kzz, cxx, cyy, czz, deep


class Law(NamedTuple):
    """The law of every foot at one velocity (:func:`step_force_into` writes it; n feet): ``force``
    (3 n,) N, ``contact`` (n,), ``anchor`` (2 n,) m, ``damping`` (3 n,) N s/m, ``sliding`` (n,),
    ``nxt`` (2 n,) the next stored anchors, m, ``stiff`` (3 n,) the tangent stiffness of the
    law's position part at the evaluation point, N/m, ``trial`` (3 n,) the unsaturated trial
    force, N, ``deep`` (n,) the next deepest sinkage, m."""

    force: np.ndarray
    contact: np.ndarray
    anchor: np.ndarray
    damping: np.ndarray
    sliding: np.ndarray
    nxt: np.ndarray
    stiff: np.ndarray
    trial: np.ndarray
    deep: np.ndarray


def law_buffers(n: int) -> Law:
    """Zeroed buffers of the law of n feet."""
    z3, z2, b1 = np.zeros(3 * n), np.zeros(2 * n), np.zeros(n, dtype=np.bool_)
    return Law(z3.copy(), b1.copy(), z2.copy(), z3.copy(), b1.copy(), z2.copy(), z3.copy(), z3.copy(), np.zeros(n))


@njit(cache=True, nogil=True)
def step_force_flat(pos, vel, stored, was, free, prm, deep, ruts, frames):
    """:func:`step_force` for every foot at once, compiled: the form the simulation runs.

    Args (flat arrays, n feet):
        pos: (3 n,) foot positions at the start of the step, m.
        vel: (3 n,) velocities the step applies the force with, m/s.
        stored: (2 n,) stored anchors (touchdown points), m.
        was: (n,) the previous step ended inside the soil.
        free: (n,) feet held free for this step: no force.
        prm: (n, PRM_COLUMNS) each foot's ``[kx, bx, ky, by, m, mu (< 0: no bound), tlo, thi, nlo, nhi,
            h, theta, law, constants...]`` (its soil; h and theta are the same on every row; the law's
            constants as :func:`legsim.physics.contact.soil_row` lays them out).
        deep: (n,) each stance's deepest sinkage so far, m (the Bekker law's rut).
        ruts: (n, 4) the feet's last footprints (world x, y, z, deepest sinkage, m; NaN x: none): a
            Bekker or RFT foot touching down within its radius of one starts from its deepest sinkage.
        frames: (n, 7) each foot's soil frame in the world (origin, quaternion w, x, y, z).

    Returns:
        (force (3 n,) N, contact (n,), anchor (2 n,) m, damping (3 n,) N s/m,
        sliding (n,), next stored anchors (2 n,) m, tangent stiffness (3 n,) N/m of the
        law's position part at the evaluation point, the unsaturated trial force (3 n,) N,
        next deepest sinkage (n,) m). Tested against :func:`step_force`. (New arrays:
        :func:`step_force_into` writes the same into buffers, the form a step runs.)
    """
    n = was.shape[0]
    z3, z2 = np.zeros(3 * n), np.zeros(2 * n)
    out = Law(
        z3,
        np.zeros(n, dtype=np.bool_),
        z2,
        z3.copy(),
        np.zeros(n, dtype=np.bool_),
        z2.copy(),
        z3.copy(),
        z3.copy(),
        np.zeros(n),
    )
    step_force_into(out, pos, vel, stored, was, free, prm, deep, ruts, frames)
    return out.force, out.contact, out.anchor, out.damping, out.sliding, out.nxt, out.stiff, out.trial, out.deep


@step_kernel
def step_force_into(out, pos, vel, stored, was, free, prm, deep, ruts, frames):
    """:func:`step_force_flat` into the buffers of ``out`` (a :class:`Law`), every entry written."""
    force, contact, anchor, damping, sliding = out.force, out.contact, out.anchor, out.damping, out.sliding
    nxt, stiff, trial, deep_next = out.nxt, out.stiff, out.trial, out.deep
    n = was.shape[0]
    for i in range(n):
        contact[i], sliding[i], deep_next[i] = False, False, 0.0
        for a in range(3):
            force[3 * i + a], damping[3 * i + a], stiff[3 * i + a], trial[3 * i + a] = 0.0, 0.0, 0.0, 0.0
    for i in range(n):
        kx, bx, ky, by, mexp, mu = prm[i, P_KX], prm[i, P_BX], prm[i, P_KY], prm[i, P_BY], prm[i, P_M], prm[i, P_MU]
        tlo, thi, nlo, nhi = prm[i, P_TLO], prm[i, P_THI], prm[i, P_NLO], prm[i, P_NHI]
        h, th = prm[i, P_H], prm[i, P_THETA]
        law = int(prm[i, P_LAW])
        j = 3 * i
        px, py, pz = pos[j], pos[j + 1], pos[j + 2]
        vx, vy, vz = vel[j], vel[j + 1], vel[j + 2]
        ex, ey, ez = px + th * h * vx, py + th * h * vy, pz + th * h * vz
        if (pz >= 0.0 and ez >= 0.0) or free[i]:
            anchor[2 * i], anchor[2 * i + 1] = ex, ey
            nxt[2 * i], nxt[2 * i + 1] = ex, ey
            continue
        contact[i] = True
        deepest = 0.0
        if was[i] and pz <= 0.0:
            ax, ay = stored[2 * i], stored[2 * i + 1]
            deepest = deep[i]
        else:
            if pz > 0.0:  # touchdown: anchor where the straight path crosses the surface
                f = pz / (pz - ez)
                ax, ay = px + f * (ex - px), py + f * (ey - py)
            else:
                ax, ay = px, py
            if law == LAW_BEKKER or law == LAW_RFT:  # into an earlier footprint: its rut
                wx, wy, wz = to_world(frames, i, ax, ay, 0.0)
                deepest = rut_depth(ruts, wx, wy, wz, math.sqrt(prm[i, P_BK_AREA] / math.pi))
        if pz < 0.0:
            cz = by * (-pz) ** mexp
        else:
            cz = by if mexp == 0.0 else 0.0
        damping_x = damping_y = bx
        if law == LAW_PAPER:
            fx = -kx * (ex - ax) - bx * vx
            fy = -kx * (ey - ay) - bx * vy
            fz = -ky * ez - cz * vz
            kzz, kxx, kyy = ky, kx, kx
            deep_next[i] = 0.0
        elif law == LAW_RFT:
            fx, fy, fz, kzz, cxx, cyy, czz, deep_next[i] = _rft_kernel(prm, i, -ez, deepest, vx, vy, vz)
            fx, fy, fz = fx - bx * vx, fy - bx * vy, fz - cz * vz
            kxx = kyy = 0.0
            cz += czz
            damping_x, damping_y = bx + cxx, bx + cyy
        else:
            fn, kzz, deep_next[i], c_law = _normal_law(law, prm, i, -ez, -pz, deepest)
            cz += c_law
            fz = fn - cz * vz
            if law == LAW_BEKKER:  # Janosi-Hanamoto shear on the slip since touchdown
                jx, jy = ex - ax, ey - ay
                jm = math.sqrt(jx * jx + jy * jy)
                area_c, tan_phi, modulus = prm[i, P_BK_AC], prm[i, P_BK_TANPHI], prm[i, P_BK_MODULUS]
                fnb = fz if fz > nlo else nlo
                fnb = fnb if fnb < nhi else nhi
                tau = area_c + (fnb if fnb > 0.0 else 0.0) * tan_phi
                if jm > 1e-12:
                    ej = math.exp(-jm / modulus)
                    t = tau * (1.0 - ej)
                    dt_dj = tau * ej / modulus
                    ux, uy = jx / jm, jy / jm
                    fx, fy = -t * ux - bx * vx, -t * uy - bx * vy
                    kxx = dt_dj * ux * ux + t / jm * (1.0 - ux * ux)
                    kyy = dt_dj * uy * uy + t / jm * (1.0 - uy * uy)
                else:
                    fx, fy = -bx * vx, -bx * vy
                    kxx = kyy = tau / modulus
            else:
                fx = -kx * (ex - ax) - bx * vx
                fy = -kx * (ey - ay) - bx * vy
                kxx, kyy = kx, kx
        trial[j], trial[j + 1], trial[j + 2] = fx, fy, fz
        stiff[j], stiff[j + 1], stiff[j + 2] = kxx, kyy, kzz
        fx = tlo if fx < tlo else (thi if fx > thi else fx)
        fy = tlo if fy < tlo else (thi if fy > thi else fy)
        fz = nlo if fz < nlo else (nhi if fz > nhi else fz)
        nx, ny = ax, ay
        if mu >= 0.0:
            cap = mu * fz if fz > 0.0 else 0.0
            norm = math.sqrt(fx * fx + fy * fy)
            if norm > cap:
                # sliding: the trial force before its saturations returned radially onto the
                # cone, each component within its saturation (:func:`coulomb_bound`); the spring
                # (bristle) relaxes through its damper, the anchor takes the rest (slip)
                sliding[i] = True
                rx, ry = trial[j], trial[j + 1]
                raw = math.sqrt(rx * rx + ry * ry)  # (>= norm > cap >= 0)
                fx, fy = rx * cap / raw, ry * cap / raw
                fx = tlo if fx < tlo else (thi if fx > thi else fx)
                fy = tlo if fy < tlo else (thi if fy > thi else fy)
                zx, zy = px - ax, py - ay
                k = h / (kx * h + bx) if kx * h + bx > 0.0 else 0.0
                zx, zy = zx - k * (fx + kx * zx), zy - k * (fy + kx * zy)
                nx, ny = ex - zx, ey - zy
        force[j], force[j + 1], force[j + 2] = fx, fy, fz
        damping[j], damping[j + 1], damping[j + 2] = damping_x, damping_y, cz
        anchor[2 * i], anchor[2 * i + 1] = ax, ay
        nxt[2 * i], nxt[2 * i + 1] = nx, ny


@step_kernel
def spring_energy_kernel(pos, stored, was, prm, deep):
    """:func:`spring_energy` on flat arrays (pos (3 n,), stored (2 n,), was (n,), prm (n, PRM_COLUMNS)
    and deep (n,) as :func:`step_force_flat`), compiled: the energy the soil would give back.

    Per law: the paper's springs ``K_y d^2 / 2 + K_x |s|^2 / 2``; Hunt-Crossley's
    ``k d^(n+1) / (n+1)`` and the paper's tangential spring; Bekker's elastic rebound
    ``A k_u (z - z_0)^2 / 2`` down the unloading line (``z_0`` where it meets zero pressure)
    and Janosi's shear as a spring, ``tau (j - K (1 - exp(-j / K)))``.
    """
    e = 0.0
    for i in range(was.shape[0]):
        if not was[i]:
            continue
        kx, ky, law = prm[i, P_KX], prm[i, P_KY], int(prm[i, P_LAW])
        depth = max(0.0, -pos[3 * i + 2])
        dx, dy = pos[3 * i] - stored[2 * i], pos[3 * i + 1] - stored[2 * i + 1]
        if law == LAW_PAPER:
            e += 0.5 * ky * depth * depth + 0.5 * kx * (dx * dx + dy * dy)
        elif law == LAW_HUNT_CROSSLEY:
            k, n = prm[i, P_HC_K], prm[i, P_HC_N]
            e += k * depth ** (n + 1.0) / (n + 1.0) + 0.5 * kx * (dx * dx + dy * dy)
        elif law == LAW_RFT:
            area, zeta, ku = prm[i, P_RFT_AREA], prm[i, P_RFT_ZETA], prm[i, P_RFT_KU]
            zmax = max(deep[i], depth)
            z0 = zmax - zeta * zmax / ku
            if depth > z0:
                e += 0.5 * area * ku * (depth - z0) ** 2
        else:
            area, kb, n = prm[i, P_BK_AREA], prm[i, P_BK_KB], prm[i, P_BK_N]
            zmax = max(deep[i], depth)
            ku = unloading_stiffness(zmax, kb, n, prm[i, P_BK_K0], prm[i, P_BK_AU])
            fn = 0.0
            if ku > 0.0:
                z0 = zmax - kb * zmax**n / ku
                if depth > z0:
                    e += 0.5 * area * ku * (depth - z0) ** 2
                    fn = area * ku * (depth - z0)
            j = math.sqrt(dx * dx + dy * dy)
            tau, modulus = prm[i, P_BK_AC] + fn * prm[i, P_BK_TANPHI], prm[i, P_BK_MODULUS]
            e += tau * (j - modulus * (1.0 - math.exp(-j / modulus)))
    return e

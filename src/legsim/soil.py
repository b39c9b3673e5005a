"""Soil contact: the paper's foot-ground law, equations (1) and (2), as pure functions.

For a foot point at ``p = (x, y_lat, h)`` (world frame, z-up, ``h`` the height
above the ground plane, negative inside the soil) with velocity ``v``:

* contact when ``h < 0``;
* tangential, on each horizontal axis ``a``:
  ``F_a = -K_x (p_a - p0_a) - B_x v_a``, with ``p0`` the touchdown point;
* normal: ``F_z = -K_y h - B_y (-h)^m v_z``;
* each component passes through its saturation (``tangential_limit`` on each
  horizontal component, ``normal_limit`` on the normal one); zero out of contact.

The touchdown point follows the paper's "Store Initial State" block: while the
foot is out of the soil the stored point tracks the foot; while in contact it
holds the last value it had, i.e. the foot position just before touchdown.

Everything here is a pure function of its arguments; the simulation loop keeps
the state (:class:`SoilState`) and writes the forces into MuJoCo.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

__all__ = ["SoilParams", "SoilState", "in_contact", "update_anchor", "soil_terms", "soil_force", "saturate"]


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
    """

    kx: float
    bx: float
    ky: float
    by: float
    m: float
    t_limit: tuple[float, float] = (-np.inf, np.inf)
    n_limit: tuple[float, float] = (0.0, np.inf)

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

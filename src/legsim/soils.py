"""Soil presets: a law and its constants for a few real soils (``ground.soil.preset``).

``firm_ground`` is the paper's law with the paper's constants; ``dry_sand``, ``clay`` and
``snow`` use the ``bekker`` law (Bekker's pressure-sinkage relation with unloading, and
Janosi-Hanamoto shear) with the constants of :data:`LAW_PRESETS`. :func:`from_bekker`, below,
maps a Bekker soil onto the paper's law instead (a secant spring at one load), which is how
these presets were made before the Bekker law existed; it stays for comparisons.

The paper's law (its equations 1 and 2) is a linear spring with a nonlinear damper. Real
soils are usually characterised by Bekker's pressure-sinkage relation

    p(z) = (k_c / b + k_phi) z^n        (z: sinkage, m; b: the smaller plate dimension, m)

and a Mohr-Coulomb shear strength ``tau = c + sigma tan(phi)``. :func:`from_bekker` maps
one onto the other for a foot of width ``b`` and area ``A`` carrying ``load`` N:

* ``K_y = load / z_s`` with ``z_s`` the Bekker sinkage under that load (a secant spring:
  the law sinks the foot exactly as deep as Bekker's relation at that load); ``K_x = K_y``
  (the paper's choice);
* the dampers keep the paper's damping ratios at the static sinkage of its own soil, for
  the foot's share of the mass (Bekker's relation has no rate term, so that is a modelling
  choice, stated as such): ``B_y z_s^m = zeta_n 2 sqrt(K_y M)``, ``B_x = zeta_t 2 sqrt(K_x M)``;
* ``friction = tan(phi)`` (the cohesion ``c`` is left out: the law's Coulomb bound has no
  constant term).

Bekker's constants are those of J. Y. Wong, *Theory of Ground Vehicles*, 4th ed., Wiley
2008, Table 2.3 (LLL dry sand; clayey soil, Thailand, 38 % moisture). The presets are
computed for the paper's quadruped (41.63 kg, a quarter of its weight per foot) on feet of
4 cm diameter; ``benchmarks/soil_presets.py`` prints the derivation.
"""

from __future__ import annotations

import math
from typing import Any

__all__ = [
    "BEKKER",
    "PAPER",
    "PRESET_NAMES",
    "SOIL_PRESETS",
    "LAW_PRESETS",
    "PRESET_SOURCES",
    "from_bekker",
    "FOOT_DIAMETER",
    "REFERENCE_MASS",
]

#: the paper's constants (its section on the foot-ground law): the default soil
PAPER = {
    "tangential_stiffness": 1.2e6,
    "tangential_damping": 2.0e6,
    "normal_stiffness": 1.2e6,
    "normal_damping": 2.0e6,
    "normal_exponent": 0.9,
}

#: Bekker constants (Wong 2008, Table 2.3): n, k_c (N/m^(n+1)), k_phi (N/m^(n+2)), c (Pa), phi (deg)
BEKKER: dict[str, dict[str, Any]] = {
    "dry_sand": {
        "n": 1.1,
        "k_c": 0.99e3,
        "k_phi": 1528.43e3,
        "c": 1.04e3,
        "phi": 28.0,
        "source": "LLL dry sand (Wong 2008, Table 2.3)",
    },
    "clay": {
        "n": 0.5,
        "k_c": 13.19e3,
        "k_phi": 692.15e3,
        "c": 4.14e3,
        "phi": 13.0,
        "source": "clayey soil, Thailand, 38 % moisture (Wong 2008, Table 2.3)",
    },
}

#: m: the foot plate the presets assume (a disc)
FOOT_DIAMETER = 0.04
#: kg: the robot the presets are computed for (the paper's quadruped)
REFERENCE_MASS = 41.6296


def _paper_ratios(load: float, foot_mass: float) -> tuple[float, float]:
    """The paper soil's damping ratios (normal at its static sinkage, tangential) for that foot."""
    z = load / PAPER["normal_stiffness"]
    crit_n = 2.0 * math.sqrt(PAPER["normal_stiffness"] * foot_mass)
    crit_t = 2.0 * math.sqrt(PAPER["tangential_stiffness"] * foot_mass)
    return PAPER["normal_damping"] * z ** PAPER["normal_exponent"] / crit_n, PAPER["tangential_damping"] / crit_t


def from_bekker(
    n: float,
    k_c: float,
    k_phi: float,
    phi: float,
    width: float = FOOT_DIAMETER,
    area: float | None = None,
    mass: float = REFERENCE_MASS,
    feet: int = 4,
    gravity: float = 9.81,
) -> dict:
    """The law's constants (the ``[ground.soil]`` fields) for a Bekker soil (see the module docstring).

    Args:
        n, k_c, k_phi: Bekker's exponent (-) and moduli (N/m^(n+1), N/m^(n+2)); phi: friction angle, deg.
        width: foot width b, m; area: foot area, m^2 (default: a disc of diameter ``width``).
        mass: robot mass, kg, shared by ``feet`` feet under ``gravity``, m/s^2.

    Returns:
        dict of the soil fields, with ``static_sinkage_m`` (the sinkage under the load) beside them.
    """
    area = math.pi * width**2 / 4.0 if area is None else area
    load = mass * gravity / feet
    sinkage = (load / (area * (k_c / width + k_phi))) ** (1.0 / n)
    k = load / sinkage
    foot_mass = mass / feet
    zeta_n, zeta_t = _paper_ratios(load, foot_mass)
    m = PAPER["normal_exponent"]
    return {
        "tangential_stiffness": k,
        "tangential_damping": zeta_t * 2.0 * math.sqrt(k * foot_mass),
        "normal_stiffness": k,
        "normal_damping": zeta_n * 2.0 * math.sqrt(k * foot_mass) / sinkage**m,
        "normal_exponent": m,
        "friction": math.tan(math.radians(phi)),
        "static_sinkage_m": sinkage,
    }


def _preset(name: str) -> dict:
    b = BEKKER[name]
    out = from_bekker(b["n"], b["k_c"], b["k_phi"], b["phi"])
    out.pop("static_sinkage_m")
    return {k: float(f"{v:.4g}") for k, v in out.items()}


#: Bekker and Janosi constants of the law presets (``law = "bekker"``): n, k_c (N/m^(n+1)), k_phi
#: (N/m^(n+2)), c (Pa), phi (deg) from Wong 2008, Table 2.3; the shear deformation modulus K (m)
#: and the unloading slope k_u = k_0 + A_u z_max (Pa/m, Pa/m^2) from Wong's chapter 2 (K: about
#: 1 cm on firm sandy terrain, 2.5 cm on loose sand, 0.6 cm on undisturbed clay; A_u of LETE
#: sand 503 MN/m^4); snow is Wong's "snow (U.S.)". These are quoted from memory of the book:
#: check them against it before publishing with them.
LAW_PRESETS: dict[str, dict[str, Any]] = {
    "dry_sand": {
        "law": "bekker",
        "sinkage_exponent": 1.1,
        "k_c": 0.99e3,
        "k_phi": 1528.43e3,
        "cohesion": 1.04e3,
        "friction_angle": 28.0,
        "shear_modulus": 0.025,
        "unloading_k0": 0.0,
        "unloading_au": 5.03e8,
    },
    "clay": {
        "law": "bekker",
        "sinkage_exponent": 0.5,
        "k_c": 13.19e3,
        "k_phi": 692.15e3,
        "cohesion": 4.14e3,
        "friction_angle": 13.0,
        "shear_modulus": 0.006,
        "unloading_k0": 8.6e7,
        "unloading_au": 0.0,
    },
    "snow": {
        "law": "bekker",
        "sinkage_exponent": 1.6,
        "k_c": 4.37e3,
        "k_phi": 196.72e3,
        "cohesion": 1.03e3,
        "friction_angle": 19.7,
        "shear_modulus": 0.04,
        "unloading_k0": 0.0,
        "unloading_au": 5.03e8,
    },
}
#: where each preset's constants come from
PRESET_SOURCES = {
    "firm_ground": "the paper's own soil (its equations 1 and 2 and constants)",
    "dry_sand": BEKKER["dry_sand"]["source"] + "; K and unloading: Wong 2008, chapter 2",
    "clay": BEKKER["clay"]["source"] + "; K and unloading: Wong 2008, chapter 2",
    "snow": "snow (U.S.), Wong 2008, Table 2.3; K and unloading: assumed (see LAW_PRESETS)",
}

#: ``ground.soil.preset`` -> the soil fields it sets, its law among them (fields given beside it win)
SOIL_PRESETS = {
    "firm_ground": {"law": "paper", **PAPER},  # the paper's own soil: firm (static sinkage 0.085 mm)
    # (the paper's dampers off: Bekker's soil has no rate term)
    **{name: {**values, "normal_damping": 0.0, "tangential_damping": 0.0} for name, values in LAW_PRESETS.items()},
}
PRESET_NAMES = tuple(SOIL_PRESETS)

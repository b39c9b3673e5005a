"""Soil regions: which soil is under a foot (``[[ground.soil.regions]]``), compiled.

Row 0 of the soil table is the ground's own soil, row k the k-th region's. A foot's soil is
chosen while it is out of the soil (with its frame, at the end of each step) from the
region containing its point (x, y), the first in the list; it keeps that soil for the whole
stance, so a touchdown across a boundary takes the soil on the side the foot came down.
"""

from __future__ import annotations

import numpy as np

from legsim.compiled import copy_to, step_kernel
from legsim.physics.soil import P_MU, normal_up

__all__ = ["SoilTable", "soil_table", "inside_polygon", "region_at", "choose_soils", "FACE_NORMAL_Z", "face_bounds"]

#: a soil frame whose normal's up component is below this is a riser's face (the normal within
#: 30 deg of horizontal: a surface steeper than 60 deg)
FACE_NORMAL_Z = 0.5


class SoilTable:
    """The soils of a run: ``rows`` (R + 1, PRM_COLUMNS) as :func:`legsim.physics.contact.soil_row`,
    outlines ``start`` (R + 1,) int64 (region k's vertices are ``xy[start[k - 1]:start[k]]``,
    with ``start[0] = 0``), ``xy`` (V, 2), m; ``names`` (R + 1,), ``params`` the SoilParams."""

    def __init__(self, rows, start, xy, names, params):
        self.rows, self.start, self.xy, self.names, self.params = rows, start, xy, names, params

    @property
    def has_regions(self) -> bool:
        return len(self.names) > 1


def soil_table(soil_config, h: float, theta: float, foot_radius: float = 0.02) -> SoilTable:
    """The table of a :class:`legsim.config.SoilConfig` (``foot_radius``, m: the robot's feet)."""
    from legsim.physics.contact import soil_row
    from legsim.physics.soil import SoilParams

    params = [SoilParams.from_config(soil_config, foot_radius)] + [
        SoilParams.from_config(r, foot_radius) for r in soil_config.regions
    ]
    rows = np.array([soil_row(p, h, theta) for p in params])
    outlines = [r.vertices() for r in soil_config.regions]
    start = np.zeros(len(outlines) + 1, dtype=np.int64)
    start[1:] = np.cumsum([len(o) for o in outlines])
    xy = np.array([v for o in outlines for v in o], dtype=float).reshape(-1, 2)
    names = soil_config.region_names()
    return SoilTable(rows, start, xy, names, params)


@step_kernel
def inside_polygon(xy, a, b, x, y):
    """Whether (x, y) lies in the polygon ``xy[a:b]`` (even-odd rule; a point on the lower or
    left edge is inside, on the upper or right edge outside: each point of a tiling in one)."""
    inside = False
    j = b - 1
    for i in range(a, b):
        xi, yi, xj, yj = xy[i, 0], xy[i, 1], xy[j, 0], xy[j, 1]
        if (yi > y) != (yj > y):
            cross = xi + (y - yi) * (xj - xi) / (yj - yi)
            if x < cross:
                inside = not inside
        j = i
    return inside


@step_kernel
def region_at(start, xy, x, y):
    """The soil row under (x, y): the first region containing it, else 0 (the ground's soil)."""
    for k in range(1, start.shape[0]):
        if inside_polygon(xy, start[k - 1], start[k], x, y):
            return k
    return 0


@step_kernel
def choose_soils(start, xy, rows, site_xpos, feet, movable, prm, region):
    """Each ``movable`` foot (out of the soil) takes the soil under it: ``prm[i]`` its row,
    ``region[i]`` its index."""
    for i in range(feet.shape[0]):
        if movable[i]:
            k = region_at(start, xy, site_xpos[feet[i], 0], site_xpos[feet[i], 1])
            region[i] = k
            copy_to(prm[i], rows[k])


@step_kernel
def face_bounds(frames, inside, rows, region, face_mu, prm):
    """The Coulomb bound of each foot not ``inside`` the soil (out of it, or whose contact ends
    because its frame moved to the surface it slid onto) by its soil frame (``frames`` (L, 7):
    origin, quaternion w, x, y, z): ``face_mu`` on a riser's face (``ground.terrain.face_friction``),
    else its soil's, ``rows[region[i]]``'s, into ``prm[i]``."""
    for i in range(inside.shape[0]):
        if not inside[i]:
            prm[i, P_MU] = face_mu if normal_up(frames, i) < FACE_NORMAL_Z else rows[region[i], P_MU]

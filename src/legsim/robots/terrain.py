"""Terrain: the ground's shape, in the MuJoCo model and as a surface the soil law reads.

One :class:`Terrain` describes the surface ``z = height(x, y)`` (world frame, m) and its
unit normal, for four kinds:

* flat: ``z = 0``;
* plane (``type = "slope"``): ``z = g . (x, y)`` with ``g = tan(slope) (cos dir, sin dir)``;
* steps: ``z`` piecewise constant along x (treads), breakpoints ``x_1 < ... < x_k``;
* grid (``"heightfield"``, ``"rough"``): MuJoCo's height field, read back from the
  compiled model, on MuJoCo's own triangles: each cell ``[c, c+1] x [r, r+1]`` is cut
  along the diagonal from ``(c, r)`` to ``(c+1, r+1)`` (the prisms of its collision
  code), so the feet's soil surface is the surface blocks and knees collide with and
  the one drawn. Outside the grid the border cells' planes are continued.

The compiled query :func:`surface` returns ``(z, nx, ny, nz)``; :func:`place_frames`
puts each free foot's soil frame (a mocap body the soil actuators are expressed in) on
the surface under it, its z axis along the normal.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from numba import njit

from legsim import kernel_cache
from legsim.compiled import step_kernel
from legsim.errors import ConfigError

kernel_cache.refresh()  # before any kernel compiles (see legsim.kernel_cache)

__all__ = [
    "Terrain",
    "FLAT",
    "PLANE",
    "STEPS",
    "GRID",
    "build_terrain",
    "surface",
    "surface_many",
    "frame_quat",
    "place_frames",
    "refit_frame",
    "follow_surface",
    "SURFACE_TOLERANCE",
    "mean_clearance",
    "heights_from_file",
    "rough_heights",
]

FLAT, PLANE, STEPS, GRID = 0, 1, 2, 3
#: how far (m) the height field under a sliding foot may be off its frame's plane before the
#: frame follows the field (:func:`follow_surface`): a tenth of the walks' sinkage (~0.5 mm)
SURFACE_TOLERANCE = 5e-5
#: the most heights a height field may have (MuJoCo's model holds them as float32)
MAX_NODES = 4_000_000


@dataclass(frozen=True)
class Terrain:
    """A terrain surface (see the module docstring).

    Attributes:
        kind: FLAT, PLANE, STEPS or GRID.
        prm: plane ``[gx, gy]``; steps ``[k, x_1..x_k, z_0..z_k]``; grid ``[x0, y0, dx, dy]``
            (world position of grid node (r = 0, c = 0) and the spacings, m).
        grid: (nrow, ncol) heights of the grid nodes, m (row r at y0 + r dy); (1, 1) otherwise.
        base: grid: the height field geom's z offset, m (its lowest node).
    """

    kind: int
    prm: np.ndarray
    grid: np.ndarray
    base: float = 0.0

    @property
    def flat(self) -> bool:
        return self.kind == FLAT

    def height(self, x, y) -> np.ndarray:
        """Surface height under world points (x, y) (arrays of one shape), m."""
        return surface_many(self.kind, self.prm, self.grid, np.asarray(x, float), np.asarray(y, float))[..., 0]

    def outside(self, x, y) -> np.ndarray:
        """Whether world points (x, y) lie beyond a height field's grid (where MuJoCo has no
        ground and the feet's surface only continues the border cells); False for the other kinds."""
        x, y = np.asarray(x, float), np.asarray(y, float)
        if self.kind != GRID:
            return np.zeros(np.broadcast(x, y).shape, dtype=bool)
        x0, y0, dx, dy = self.prm
        nrow, ncol = self.grid.shape
        return (x < x0) | (x > x0 + (ncol - 1) * dx) | (y < y0) | (y > y0 + (nrow - 1) * dy)

    def normal(self, x, y) -> np.ndarray:
        """Unit normals (..., 3) of the surface under (x, y)."""
        return surface_many(self.kind, self.prm, self.grid, np.asarray(x, float), np.asarray(y, float))[..., 1:]


@step_kernel
def surface(kind, prm, grid, x, y):
    """(z, nx, ny, nz): height (m) and unit normal of the terrain under world point (x, y)."""
    if kind == PLANE:
        gx, gy = prm[0], prm[1]
        s = 1.0 / math.sqrt(1.0 + gx * gx + gy * gy)
        return gx * x + gy * y, -gx * s, -gy * s, s
    if kind == STEPS:
        k = int(prm[0])
        i = 0
        while i < k and x >= prm[1 + i]:
            i += 1
        return prm[1 + k + i], 0.0, 0.0, 1.0
    if kind == GRID:
        x0, y0, dx, dy = prm[0], prm[1], prm[2], prm[3]
        nrow, ncol = grid.shape
        u, w = (x - x0) / dx, (y - y0) / dy
        c = min(max(int(math.floor(u)), 0), ncol - 2)
        r = min(max(int(math.floor(w)), 0), nrow - 2)
        fu, fw = u - c, w - r
        z00, z10, z01, z11 = grid[r, c], grid[r, c + 1], grid[r + 1, c], grid[r + 1, c + 1]
        if fw >= fu:  # triangle (c, r+1), (c, r), (c+1, r+1)
            du, dw = z11 - z01, z01 - z00
        else:  # triangle (c, r), (c+1, r+1), (c+1, r)
            du, dw = z10 - z00, z11 - z10
        z = z00 + fu * du + fw * dw
        gx, gy = du / dx, dw / dy
        s = 1.0 / math.sqrt(1.0 + gx * gx + gy * gy)
        return z, -gx * s, -gy * s, s
    return 0.0, 0.0, 0.0, 1.0


@njit(cache=True)
def _surface_many(kind, prm, grid, x, y, out):
    for i in range(x.shape[0]):
        z, nx, ny, nz = surface(kind, prm, grid, x[i], y[i])
        out[i, 0], out[i, 1], out[i, 2], out[i, 3] = z, nx, ny, nz


def surface_many(kind: int, prm: np.ndarray, grid: np.ndarray, x: np.ndarray, y: np.ndarray) -> np.ndarray:
    """:func:`surface` over arrays: (..., 4) of (z, nx, ny, nz)."""
    x, y = np.broadcast_arrays(x, y)
    out = np.empty((x.size, 4))
    _surface_many(kind, prm, grid, np.ascontiguousarray(x, float).ravel(), np.ascontiguousarray(y, float).ravel(), out)
    return out.reshape(*x.shape, 4)


@step_kernel
def frame_quat(nx, ny, nz, quat):
    """Into ``quat`` (4,) (w, x, y, z): the rotation whose z axis is the normal n and whose x
    axis is world x projected onto the tangent plane (the identity for n = +z; world z
    projected for a normal along x)."""
    ax, ay, az = 1.0 - nx * nx, -nx * ny, -nx * nz
    if ax < 1e-9:  # a normal along x (a riser): world z projected instead
        ax, ay, az = -nz * nx, -nz * ny, 1.0 - nz * nz
    s = 1.0 / math.sqrt(ax * ax + ay * ay + az * az)
    ax, ay, az = ax * s, ay * s, az * s
    bx, by, bz = ny * az - nz * ay, nz * ax - nx * az, nx * ay - ny * ax  # n x a
    # rotation matrix columns a, b, n: R = [[ax, bx, nx], [ay, by, ny], [az, bz, nz]]
    tr = ax + by + nz
    if tr > 0.0:
        t = math.sqrt(tr + 1.0) * 2.0
        quat[0], quat[1], quat[2], quat[3] = 0.25 * t, (bz - ny) / t, (nx - az) / t, (ay - bx) / t
    elif ax > by and ax > nz:
        t = math.sqrt(1.0 + ax - by - nz) * 2.0
        quat[0], quat[1], quat[2], quat[3] = (bz - ny) / t, 0.25 * t, (bx + ay) / t, (nx + az) / t
    elif by > nz:
        t = math.sqrt(1.0 + by - ax - nz) * 2.0
        quat[0], quat[1], quat[2], quat[3] = (nx - az) / t, (bx + ay) / t, 0.25 * t, (ny + bz) / t
    else:
        t = math.sqrt(1.0 + nz - ax - by) * 2.0
        quat[0], quat[1], quat[2], quat[3] = (ay - bx) / t, (nx + az) / t, (ny + bz) / t, 0.25 * t


@step_kernel
def place_frames(kind, prm, grid, site_xpos, feet, movable, mocap_pos, mocap_quat):
    """Put the soil frame of every ``movable`` foot (out of the soil) on the surface under it:
    origin at (x, y, height(x, y)) below the foot point, z axis along the normal. On steps, a
    foot below the tread under it (it crossed a riser in its last step) gets the riser's
    face when that is nearer: origin on the riser at the foot's height, normal horizontal.

    Args:
        site_xpos: (nsite, 3) world site positions; feet: (L,) foot site ids;
        movable: (L,) bool; mocap_pos (L, 3), mocap_quat (L, 4): the frames, written.
    """
    for i in range(feet.shape[0]):
        if not movable[i]:
            continue
        x, y, zf = site_xpos[feet[i], 0], site_xpos[feet[i], 1], site_xpos[feet[i], 2]
        z, nx, ny, nz = surface(kind, prm, grid, x, y)
        mocap_pos[i, 0], mocap_pos[i, 1], mocap_pos[i, 2] = x, y, z
        if kind == STEPS and zf < z:
            riser = _nearest_riser(prm, x, zf)
            if riser >= 0 and abs(x - prm[1 + riser]) < z - zf:  # the riser is the nearer face
                up = prm[2 + int(prm[0]) + riser] > prm[1 + int(prm[0]) + riser]  # higher on its +x side
                mocap_pos[i, 0], mocap_pos[i, 2] = prm[1 + riser], zf
                nx, ny, nz = (-1.0 if up else 1.0), 0.0, 0.0
        frame_quat(nx, ny, nz, mocap_quat[i])


@step_kernel
def refit_frame(kind, prm, grid, foot, frame_pos, quat):
    """On steps, move the soil frame of a foot in the soil that has left its surface's extent
    onto the surface it is at now; True if it moved (the foot's contact starts afresh there).

    A frame is an unbounded plane, a riser's face or a tread is not. A foot in a riser's face
    (origin on the riser, normal horizontal) that slides above the face's top edge goes onto
    the upper tread (it is out of the soil there). In the inside corner at a face's foot a
    point is in two surfaces at once and has one frame: it takes the one it is deeper in, the
    lower tread once it is deeper below the tread than behind the face, the face once a foot
    in the tread is pushed deeper into the riser than it sinks. A foot slides so with a Coulomb
    bound (``ground.soil.friction``); under the paper's unbounded law only its spring's give
    (under a millimetre) moves it, so there the last case alone occurs, at a riser's foot.

    Args:
        kind, prm, grid: the terrain (:class:`Terrain`'s fields); foot: (3,) world position of
            the foot point, m; frame_pos (3,), quat (4,) (w, x, y, z): the foot's soil frame,
            rewritten when it moves.
    """
    if kind != STEPS:
        return False
    x, y, zf = foot[0], foot[1], foot[2]
    k = int(prm[0])
    if abs(1.0 - 2.0 * (quat[1] * quat[1] + quat[2] * quat[2])) < 1e-9:  # a riser's face (normal horizontal)
        for r in range(k):
            if abs(frame_pos[0] - prm[1 + r]) < 1e-12:
                lo, hi = min(prm[1 + k + r], prm[2 + k + r]), max(prm[1 + k + r], prm[2 + k + r])
                if zf >= hi:  # over the top edge
                    frame_pos[0], frame_pos[1], frame_pos[2] = x, y, hi
                elif zf < lo and lo - zf > _behind(prm, r, x):  # deeper in the lower tread
                    frame_pos[0], frame_pos[1], frame_pos[2] = x, y, lo
                else:
                    return False
                frame_quat(0.0, 0.0, 1.0, quat)
                return True
        return False
    here = surface(kind, prm, grid, x, y)[0]  # the tread under the foot
    if here <= frame_pos[2] or zf >= here:  # over its tread or a lower one, or above
        return False
    zq = max(zf, frame_pos[2])  # (a foot in its tread is a little below the face's foot)
    riser = _nearest_riser(prm, x, zq)
    if riser < 0 or _behind(prm, riser, x) <= frame_pos[2] - zf:  # not deeper in the face than in the tread
        return False
    up = prm[2 + k + riser] > prm[1 + k + riser]
    frame_pos[0], frame_pos[1], frame_pos[2] = prm[1 + riser], y, zq
    frame_quat(-1.0 if up else 1.0, 0.0, 0.0, quat)
    return True


@step_kernel
def follow_surface(kind, prm, grid, foot, frame_pos, quat, tolerance):
    """On a height field, move the soil frame of a foot sliding in the soil onto the field under
    it once the field there is more than ``tolerance`` (m) off the frame's plane, along the
    plane's normal; True if it moved (the foot's contact is carried into the new frame:
    :func:`legsim.physics.contact.carry_contact`).

    A stance's frame is the tangent plane at touchdown. Under the paper's unbounded law a foot
    moves in it only by its spring's give (under a millimetre: the plane is off the field by
    micrometres); a foot that slides (a Coulomb bound, ``ground.soil.friction``) can travel
    centimetres, and the plane then leaves the field: a foot that slid 14 cm over the rough
    example's bumps was 46 mm below the field it was on while 0.03 mm into its plane.

    Args:
        kind, prm, grid: the terrain (:class:`Terrain`'s fields); foot: (3,) world position of
            the foot point, m; frame_pos (3,), quat (4,) (w, x, y, z): the foot's soil frame,
            rewritten when it moves; tolerance: m.
    """
    if kind != GRID:
        return False
    w, qx, qy, qz = quat[0], quat[1], quat[2], quat[3]
    nx, ny, nz = 2.0 * (qx * qz + w * qy), 2.0 * (qy * qz - w * qx), 1.0 - 2.0 * (qx * qx + qy * qy)
    x, y = foot[0], foot[1]
    z, sx, sy, sz = surface(kind, prm, grid, x, y)
    if abs(nx * (x - frame_pos[0]) + ny * (y - frame_pos[1]) + nz * (z - frame_pos[2])) <= tolerance:
        return False
    frame_pos[0], frame_pos[1], frame_pos[2] = x, y, z
    frame_quat(sx, sy, sz, quat)
    return True


@step_kernel
def _behind(prm, r, x):
    """How far (m) world x is behind riser r's face, into the block of its higher tread."""
    k = int(prm[0])
    return x - prm[1 + r] if prm[2 + k + r] > prm[1 + k + r] else prm[1 + r] - x


@step_kernel
def _nearest_riser(prm, x, z):
    """Index of the riser nearest x among those whose face spans height z (-1: none). A riser
    whose lower tread is above z is not a face at z: a point there is inside the block under
    that tread."""
    k = int(prm[0])
    best, where = math.inf, -1
    for r in range(k):
        lo, hi = min(prm[1 + k + r], prm[2 + k + r]), max(prm[1 + k + r], prm[2 + k + r])
        if lo <= z < hi and abs(x - prm[1 + r]) < best:
            best, where = abs(x - prm[1 + r]), r
    return where


@step_kernel
def mean_clearance(kind, prm, grid, xpos, bodies):
    """Mean height of the bodies' centres above the terrain under each, m (``xpos`` (nbody, 3))."""
    h = 0.0
    for b in bodies:
        h += xpos[b, 2]
        if kind != FLAT:
            h -= surface(kind, prm, grid, xpos[b, 0], xpos[b, 1])[0]
    return h / bodies.shape[0]


# -- building a terrain from its configuration ------------------------------------


def heights_from_file(path: Path, height_scale: float) -> np.ndarray:
    """(nrow, ncol) heights, m, from a PNG (grey 0..1, the image's bottom row at the smallest
    y), NPY or CSV (row 0 at the smallest y) file.

    Raises:
        ConfigError: a missing or unreadable file, fewer than 2 x 2 values, non-finite heights.
    """
    from legsim.inputs import HEIGHTFIELD_BYTES, check_input_file

    where = f"ground.terrain.file = {str(path)!r}"
    if not path.exists():
        raise ConfigError(f"{where}: no such file (paths are relative to the config file's directory)")
    check_input_file(path, where, HEIGHTFIELD_BYTES, ConfigError)
    suffix = path.suffix.lower()

    def bounded(shape) -> None:  # (checked from the file's header, before its values are read)
        if int(np.prod(shape)) > MAX_NODES:
            raise ConfigError(f"{where}: {tuple(shape)} heights, more than {MAX_NODES:.0e}; resample it coarser")

    try:
        if suffix == ".png":
            from PIL import Image

            with Image.open(path) as im:
                bounded(im.size)
                grey = np.asarray(im.convert("I;16") if im.mode == "I;16" else im.convert("L"), dtype=float)
            data = np.flipud(grey / (65535.0 if grey.max() > 255 else 255.0))
        elif suffix == ".npy":
            bounded(np.load(path, mmap_mode="r", allow_pickle=False).shape)
            data = np.load(path, allow_pickle=False)
        elif suffix == ".csv":
            data = np.loadtxt(path, delimiter=",", ndmin=2)
        else:
            raise ConfigError(f"{where}: give a .png, .npy or .csv file")
    except ConfigError:
        raise
    except Exception as e:  # Pillow's, NumPy's own errors for damaged files
        raise ConfigError(f"{where}: cannot read it ({type(e).__name__}: {e})") from None
    data = np.asarray(data, dtype=float)
    if data.size > MAX_NODES:
        raise ConfigError(f"{where}: {data.shape} heights, more than {MAX_NODES:.0e}; resample it coarser")
    if data.ndim != 2 or min(data.shape) < 2:
        raise ConfigError(f"{where}: heights must be a 2-D grid of at least 2 x 2 values, got shape {data.shape}")
    bad = np.argwhere(~np.isfinite(data))
    if len(bad):
        r, c = bad[0]
        raise ConfigError(
            f"{where}: {len(bad)} heights are not finite numbers (first at row {r}, column {c}: "
            f"{data[r, c]}); fill them in"
        )
    return data * height_scale


def rough_heights(
    size: tuple[float, float], resolution: float, amplitude: float, wavelength: float, octaves: int, seed: int
) -> np.ndarray:
    """Seeded fractal value noise on a grid of spacing ``resolution`` over ``size`` (m): the sum
    of ``octaves`` smooth random fields, octave o with wavelength ``wavelength / 2^o`` and
    weight ``2^-o`` (each a cubic spline through normal deviates on a grid of that
    spacing), scaled to RMS ``amplitude`` (m) with zero mean."""
    from scipy.ndimage import map_coordinates

    rng = np.random.default_rng(seed)
    ncol = int(round(size[0] / resolution)) + 1
    nrow = int(round(size[1] / resolution)) + 1
    if nrow * ncol > MAX_NODES:
        raise ConfigError(
            f"ground.terrain: size {list(size)} m at resolution {resolution} m is {nrow} x {ncol} "
            f"heights, more than {MAX_NODES:.0e}; choose a coarser resolution or a smaller size"
        )
    yy, xx = np.meshgrid(np.linspace(0, size[1], nrow), np.linspace(0, size[0], ncol), indexing="ij")
    z = np.zeros((nrow, ncol))
    for o in range(octaves):
        lam = wavelength / 2**o
        coarse = rng.standard_normal((int(size[1] / lam) + 4, int(size[0] / lam) + 4))
        z += 2.0**-o * map_coordinates(coarse, [yy / lam + 1, xx / lam + 1], order=3, mode="nearest")
    z -= z.mean()
    rms = float(np.sqrt((z * z).mean()))
    return z * (amplitude / rms) if rms > 0 else z


def _steps_prm(t) -> np.ndarray:
    """[k, x_1..x_k, z_0..z_k] for n steps up from ``steps_start``, a landing, n steps down."""
    n, w, h = t.n_steps, t.step_width, t.step_height
    up = [t.steps_start + i * w for i in range(n)]
    top_end = up[-1] + w + t.landing
    down = [top_end + i * w for i in range(n)]
    xs = up + down
    zs = [0.0] + [h * (i + 1) for i in range(n)] + [h * (n - 1 - i) for i in range(n)]
    return np.array([float(len(xs)), *xs, *zs])


def build_terrain(t, base_dir: Path) -> tuple[Terrain, np.ndarray | None]:
    """The terrain of a ``[ground.terrain]`` section and, for a grid, its heights (nrow, ncol), m,
    still to be given to MuJoCo (:func:`legsim.robots.model.build_model` reads them back)."""
    if t.type == "flat":
        return Terrain(FLAT, np.zeros(1), np.zeros((1, 1))), None
    if t.type == "slope":
        g = math.tan(math.radians(t.slope_deg))
        a = math.radians(t.direction_deg)
        return Terrain(PLANE, np.array([g * math.cos(a), g * math.sin(a)]), np.zeros((1, 1))), None
    if t.type == "steps":
        return Terrain(STEPS, _steps_prm(t), np.zeros((1, 1))), None
    if t.type == "heightfield":
        p = Path(t.file)
        heights = heights_from_file(p if p.is_absolute() else base_dir / p, t.height_scale)
    else:
        heights = rough_heights(t.size, t.resolution, t.amplitude, t.wavelength, t.octaves, t.seed)
    nrow, ncol = heights.shape
    prm = np.array(
        [t.center[0] - t.size[0] / 2, t.center[1] - t.size[1] / 2, t.size[0] / (ncol - 1), t.size[1] / (nrow - 1)]
    )
    return Terrain(GRID, prm, heights, float(heights.min())), heights

"""Gaits: joint reference trajectories for every hip and knee.

A gait maps time to reference angles and rates for all leg joints, in legsim's
angle convention (radians; hip from the downward vertical, knee relative to the
extension of the upper segment, positive = distal end forward; see README).

Sources:

* :class:`TableGait`: the paper's per-joint (time, angle) tables, read from CSV,
  NumPy ``.npz`` or MATLAB ``.mat`` files, with unit and convention conversion,
  copying of legs, interpolation and repetition of a one-cycle table.
* :class:`TrotGait`: a built-in parametric trot (diagonal pairs in antiphase).
* :class:`StandGait`: hold the nominal posture.
* :class:`legsim.cpg.CPGGait`: references produced online by coupled oscillators.

Paper convention, converted by ``convention = "paper"``: the hip angle is
measured from the horizontal body line pointing forward, counter-clockwise seen
from the robot's right side (a leg hanging straight down is -pi/2); the knee
angle is measured from the extension of the upper leg with the same sense.
Hence ``hip_legsim = hip_paper + pi/2`` and ``knee_legsim = knee_paper``.
"""

from __future__ import annotations

import csv
import math
from dataclasses import dataclass
from pathlib import Path
from typing import Protocol

import numpy as np

from legsim.errors import ConfigError, GaitTableError

__all__ = [
    "Gait",
    "JointTable",
    "TableGait",
    "TrotGait",
    "StandGait",
    "nominal_posture",
    "read_tables",
    "write_table",
    "make_gait",
]


class Gait(Protocol):
    """Anything that gives joint references over time.

    A gait whose ``online`` attribute is true (the CPG) also offers
    ``stepper(dt)``, an object advanced once per physics step with the feet's
    contact flags; the simulation then uses it instead of :meth:`reference`.
    ``settle_time`` (s) is when the gait has reached its steady pattern, from
    which gait statistics (duty factor, stride frequency) are measured.
    """

    joint_names: tuple[str, ...]
    settle_time: float

    def reference(self, t: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """References at times ``t`` (k,) in s: angles (k, n_joints) rad and rates (k, n_joints) rad/s."""
        ...


def nominal_posture(posture, legs) -> tuple[float, float]:
    """(hip, knee) in rad: the configured posture; knee defaults to foot-under-hip.

    Args:
        posture: :class:`legsim.config.PostureConfig`.
        legs: :class:`legsim.config.LegsConfig` (segment lengths, knee direction).
    """
    hip = posture.hip if legs.knee == "forward" else -posture.hip
    if posture.knee is not None:
        return hip, posture.knee
    s = legs.upper_length * math.sin(hip) / legs.lower_length
    if abs(s) > 1:
        raise ConfigError(
            f"gait.posture.hip = {posture.hip}: the foot cannot be put under the hip with "
            f"upper/lower lengths {legs.upper_length}/{legs.lower_length} m; give gait.posture.knee"
        )
    return hip, -math.asin(s) - hip


@dataclass(frozen=True)
class StandGait:
    """Hold the nominal posture on every leg."""

    joint_names: tuple[str, ...]
    hip: float
    knee: float
    settle_time = 0.0  # s: steady from the start

    def reference(self, t: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        t = np.asarray(t, dtype=float)
        q = np.array([self.hip if n.startswith("hip") else self.knee for n in self.joint_names])
        return np.broadcast_to(q, (t.size, q.size)).copy(), np.zeros((t.size, q.size))


def trot_phase_offsets(n_legs: int) -> np.ndarray:
    """(n_legs,) phase offsets in rad: diagonal legs together, neighbours in antiphase."""
    legs = np.arange(n_legs)
    pair, side = legs // 2, legs % 2
    return np.pi * ((pair + side) % 2)


def _ramp(t: np.ndarray, duration: float) -> tuple[np.ndarray, np.ndarray]:
    """Smooth 0 -> 1 ramp ``3x^2 - 2x^3`` (x = t / duration) and its rate, 1/s."""
    if duration <= 0:
        return np.ones_like(t), np.zeros_like(t)
    x = np.clip(t / duration, 0.0, 1.0)
    return x * x * (3 - 2 * x), 6 * x * (1 - x) / duration


@dataclass(frozen=True)
class TrotGait:
    """Parametric trot in joint space.

    Leg i runs through the cycle with phase ``u = frac(f t + psi_i / 2 pi)``;
    ``u < beta`` (the duty factor) is stance, the rest swing. With
    ``s`` the progress through the current phase (0 to 1) and the smooth
    ramp ``a(t)`` from 0 to 1 over ``ramp_time`` (``3x^2 - 2x^3``)::

        stance: hip = hip0 + a A cos(pi s),   knee = knee0
        swing:  hip = hip0 - a A cos(pi s),   knee = knee0 + sigma a A_lift sin^2(pi s)

    so the foot pushes back in stance and swings forward with the knee flexed
    (``sigma = -1`` for a forward knee, +1 backward). Positions and rates are
    continuous. Diagonal legs (1-4, 2-3) share a phase, the pairs are half a
    cycle apart. At t = 0 the references equal the posture with zero rate, so a
    run starts without a transient (the paper's JIC blocks).
    """

    joint_names: tuple[str, ...]
    hip0: float
    knee0: float
    knee_sign: float
    frequency: float
    duty_factor: float
    hip_amplitude: float
    knee_lift: float
    ramp_time: float

    @property
    def settle_time(self) -> float:
        """Time after which the gait is steady (the ramp is done), s."""
        return self.ramp_time

    def reference(self, t: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        t = np.asarray(t, dtype=float)[:, None]
        n_legs = len(self.joint_names) // 2
        f, beta = self.frequency, self.duty_factor
        u = np.mod(f * t + trot_phase_offsets(n_legs)[None, :] / (2 * np.pi), 1.0)
        a, da = _ramp(t, self.ramp_time)
        stance = u < beta
        s = np.where(stance, u / beta, (u - beta) / (1.0 - beta))
        ds = np.where(stance, f / beta, f / (1.0 - beta))  # ds/dt
        sign = np.where(stance, 1.0, -1.0)
        A, lift = self.hip_amplitude, self.knee_sign * self.knee_lift
        cs, sn = np.cos(np.pi * s), np.sin(np.pi * s)
        hip = self.hip0 + a * A * sign * cs
        dhip = A * sign * (da * cs - a * np.pi * sn * ds)
        bump = np.where(stance, 0.0, sn**2)
        dbump = np.where(stance, 0.0, np.pi * np.sin(2 * np.pi * s) * ds)
        knee = self.knee0 + lift * a * bump
        dknee = lift * (da * bump + a * dbump)
        q = np.empty((t.shape[0], 2 * n_legs))
        dq = np.empty_like(q)
        q[:, 0::2], q[:, 1::2] = hip, knee
        dq[:, 0::2], dq[:, 1::2] = dhip, dknee
        return q, dq


# ---------------------------------------------------------------------------
# Tables
# ---------------------------------------------------------------------------


@dataclass(frozen=True)
class JointTable:
    """One joint's reference samples.

    Attributes:
        time: (k,) strictly increasing times, s.
        angle: (k,) angles, rad, legsim convention.
    """

    time: np.ndarray
    angle: np.ndarray


def _columns_from_csv(path: Path) -> dict[str, tuple[np.ndarray, np.ndarray]]:
    with path.open(newline="") as f:
        rows = [r for r in csv.reader(f) if r and not r[0].lstrip().startswith("#")]
    if not rows:
        raise GaitTableError(f"{path}: empty file; expected a header row such as time,hip_1,knee_1,...")
    header = [h.strip() for h in rows[0]]
    if "time" not in header:
        raise GaitTableError(
            f"{path}: no 'time' column in the header {header}; the first row must name the columns, "
            "e.g. time,hip_1,knee_1,..."
        )
    data = np.full((len(rows) - 1, len(header)), np.nan)
    for r, row in enumerate(rows[1:], start=1):
        if len(row) != len(header):
            raise GaitTableError(f"{path}: row {r} has {len(row)} values, the header has {len(header)}")
        for c, cell in enumerate(row):
            try:
                data[r - 1, c] = float(cell)
            except ValueError:
                raise GaitTableError(
                    f"{path}: column {header[c]!r}, row {r}: {cell.strip()!r} is not a number"
                ) from None
    t = data[:, header.index("time")]
    return {h: (t, data[:, c]) for c, h in enumerate(header) if h != "time"}


def _columns_from_arrays(path: Path, arrays: dict[str, np.ndarray]) -> dict[str, tuple[np.ndarray, np.ndarray]]:
    arrays = {k: np.asarray(v) for k, v in arrays.items() if not k.startswith("__")}
    if "time" in arrays:  # wide form: one time vector and one vector per joint
        t = arrays.pop("time").astype(float).ravel()
        out = {}
        for k, v in arrays.items():
            v = v.astype(float).ravel()
            if v.size != t.size:
                raise GaitTableError(f"{path}: column {k!r} has {v.size} rows, 'time' has {t.size}")
            out[k] = (t, v)
        return out
    out = {}  # the paper's form: one (k, 2) matrix [time, angle] per joint
    for k, v in arrays.items():
        v = np.atleast_2d(v.astype(float))
        if v.ndim != 2 or v.shape[1] != 2:
            raise GaitTableError(
                f"{path}: variable {k!r} has shape {v.shape}; expected (rows, 2) = [time, angle] "
                "as in the paper, or a 'time' vector plus one vector per joint"
            )
        out[k] = (v[:, 0], v[:, 1])
    return out


def read_tables(path: str | Path) -> dict[str, tuple[np.ndarray, np.ndarray]]:
    """Read raw (time, value) columns from a CSV, ``.npz`` or ``.mat`` file, unvalidated.

    Raises:
        GaitTableError: unreadable file or unknown format.
    """
    path = Path(path)
    if not path.exists():
        raise GaitTableError(f"gait table file not found: {path}")
    suffix = path.suffix.lower()
    try:
        if suffix == ".csv":
            return _columns_from_csv(path)
        if suffix == ".npz":
            with np.load(path, allow_pickle=False) as z:
                return _columns_from_arrays(path, {k: z[k] for k in z.files})
        if suffix == ".mat":
            from scipy.io import loadmat

            return _columns_from_arrays(path, loadmat(path))
    except GaitTableError:
        raise
    except Exception as e:
        raise GaitTableError(f"{path}: cannot read the file: {e}") from None
    raise GaitTableError(f"{path}: unknown table format {suffix!r}; use .csv, .npz or .mat")


def write_table(path: str | Path, joint_names, time: np.ndarray, angles: np.ndarray, comment: str = "") -> Path:
    """Write joint references as a table :func:`read_tables` reads (CSV or ``.npz``).

    Args:
        joint_names: column names (hip_1, knee_1, ...).
        time: (k,) s. angles: (k, n_joints), rad, legsim convention.
        comment: written as ``#`` lines at the top of a CSV.
    """
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    angles = np.asarray(angles, dtype=float)
    if path.suffix.lower() == ".npz":
        np.savez(path, time=np.asarray(time, dtype=float), **{j: angles[:, k] for k, j in enumerate(joint_names)})
        return path
    if path.suffix.lower() != ".csv":
        raise GaitTableError(f"{path}: write a table as .csv or .npz")
    lines = [f"# {c}" for c in comment.splitlines()] + [",".join(("time", *joint_names))]
    lines += [",".join(repr(float(v)) for v in (t, *row)) for t, row in zip(time, angles)]
    path.write_text("\n".join(lines) + "\n")
    return path


def _validate_column(path: Path, name: str, t: np.ndarray, v: np.ndarray, units: str) -> None:
    if t.size < 1:
        raise GaitTableError(f"{path}: column {name!r} has no rows")
    for arr, what in ((t, "time"), (v, name)):
        bad = np.flatnonzero(~np.isfinite(arr))
        if bad.size:
            raise GaitTableError(
                f"{path}: column {what!r}, row {bad[0] + 1}: value {arr[bad[0]]} is not a finite number"
            )
    dt = np.diff(t)
    bad = np.flatnonzero(dt <= 0)
    if bad.size:
        r = bad[0] + 2
        raise GaitTableError(
            f"{path}: column {name!r}, row {r}: time {t[r - 1]} s is not after the previous row's "
            f"{t[r - 2]} s; time must increase strictly"
        )
    if units == "rad":
        big = np.flatnonzero(np.abs(v) > 2 * np.pi)
        if big.size:
            raise GaitTableError(
                f"{path}: column {name!r}, row {big[0] + 1}: {v[big[0]]} rad is more than a full turn; "
                'if the table is in degrees set gait.table.units = "deg"'
            )


def load_joint_tables(table_cfg, joint_names: tuple[str, ...], base: Path) -> dict[str, JointTable]:
    """Read, validate and convert the tables of ``[gait.table]`` for the given joints.

    Args:
        table_cfg: :class:`legsim.config.TableConfig`.
        joint_names: the robot's leg joints (hip_1, knee_1, ...).
        base: directory a relative ``file`` is resolved against.

    Returns:
        A :class:`JointTable` per joint name, in rad and legsim convention.

    Raises:
        GaitTableError: naming the file, the column and the row at fault.
    """
    path = Path(table_cfg.file)
    if not path.is_absolute():
        path = base / path
    raw = read_tables(path)
    n_legs = len(joint_names) // 2
    valid_legs = [f"leg_{i + 1}" for i in range(n_legs)]
    unknown = [k for k in raw if k not in joint_names]
    if unknown:
        raise GaitTableError(
            f"{path}: unknown column {unknown[0]!r}; valid columns: time, {', '.join(joint_names)}"
        )
    for k, (t, v) in raw.items():
        _validate_column(path, k, t, v, table_cfg.units)
    for dst, src in table_cfg.copy_legs.items():
        for leg in (dst, src):
            if leg not in valid_legs:
                raise GaitTableError(
                    f"gait.table.copy_legs: unknown leg {leg!r}; choose from {', '.join(valid_legs)}"
                )
        for j in ("hip", "knee"):
            s_name, d_name = f"{j}_{src.split('_')[1]}", f"{j}_{dst.split('_')[1]}"
            if s_name not in raw:
                raise GaitTableError(f"{path}: gait.table.copy_legs copies {src} but column {s_name!r} is missing")
            raw[d_name] = raw[s_name]
    missing = [j for j in joint_names if j not in raw]
    if missing:
        raise GaitTableError(
            f"{path}: missing column {missing[0]!r} (have: {', '.join(sorted(raw)) or 'none'}); "
            "add it or copy its leg with gait.table.copy_legs"
        )
    scale = math.pi / 180.0 if table_cfg.units == "deg" else 1.0
    out = {}
    for j in joint_names:
        t, v = raw[j]
        a = v * scale
        if table_cfg.convention == "paper" and j.startswith("hip"):
            a = a + math.pi / 2
        out[j] = JointTable(time=t * table_cfg.time_scale, angle=a)
        if table_cfg.repeat and t.size < 2:
            raise GaitTableError(f"{path}: column {j!r}: a repeated table needs at least 2 rows")
    return out


@dataclass(frozen=True)
class TableGait:
    """References interpolated from per-joint tables.

    Before the first sample the first value is held, after the last the last
    one; with ``repeat`` the table is one cycle of period ``t_last - t_first``,
    repeated (its first and last rows should describe the same posture).
    """

    joint_names: tuple[str, ...]
    tables: dict[str, JointTable]
    repeat: bool = False
    interpolation: str = "linear"
    settle_time = 0.0  # s: a table is taken as steady from its start

    def reference(self, t: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        t = np.asarray(t, dtype=float)
        q = np.empty((t.size, len(self.joint_names)))
        dq = np.empty_like(q)
        for k, name in enumerate(self.joint_names):
            tab = self.tables[name]
            tt = t
            if self.repeat:
                period = tab.time[-1] - tab.time[0]
                tt = tab.time[0] + np.mod(t - tab.time[0], period)
            q[:, k], dq[:, k] = _interpolate(tab, tt, self.interpolation)
        return q, dq


def _interpolate(tab: JointTable, t: np.ndarray, kind: str) -> tuple[np.ndarray, np.ndarray]:
    if tab.time.size == 1:
        return np.full(t.shape, tab.angle[0]), np.zeros(t.shape)
    inside = (t >= tab.time[0]) & (t <= tab.time[-1])
    if kind == "pchip":
        from scipy.interpolate import PchipInterpolator

        f = PchipInterpolator(tab.time, tab.angle, extrapolate=False)
        tc = np.clip(t, tab.time[0], tab.time[-1])
        return f(tc), np.where(inside, f.derivative()(tc), 0.0)
    q = np.interp(t, tab.time, tab.angle)
    slope = np.diff(tab.angle) / np.diff(tab.time)
    seg = np.clip(np.searchsorted(tab.time, t, side="right") - 1, 0, slope.size - 1)
    return q, np.where(inside, slope[seg], 0.0)


def make_gait(config, joint_names: tuple[str, ...]) -> Gait:
    """The gait described by a :class:`legsim.config.Config` for the given joints."""
    g = config.gait
    legs = config.robot.legs
    hip0, knee0 = nominal_posture(g.posture, legs)
    if g.type == "stand":
        return StandGait(joint_names, hip0, knee0)
    if g.type == "cpg":
        from legsim.cpg import CPGGait
        from legsim.kinematics import LegGeometry

        return CPGGait(joint_names, g.cpg, LegGeometry.from_config(legs), hip0, knee0, config.simulation.timestep)
    if g.type == "trot":
        return TrotGait(
            joint_names,
            hip0,
            knee0,
            knee_sign=-1.0 if legs.knee == "forward" else 1.0,
            frequency=g.trot.frequency,
            duty_factor=g.trot.duty_factor,
            hip_amplitude=g.trot.hip_amplitude,
            knee_lift=g.trot.knee_lift,
            ramp_time=g.trot.ramp_time,
        )
    tables = load_joint_tables(g.table, joint_names, Path(config.base_dir))
    return TableGait(joint_names, tables, g.table.repeat, g.table.interpolation)

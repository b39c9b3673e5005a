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
* :class:`legsim.gaits.cpg.CPGGait`: references produced online by coupled oscillators.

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
from typing import Any

import numpy as np

from legsim.errors import GaitTableError
from legsim.robots.kinematics import count_legs, joint_role

__all__ = ["JointTable", "TableGait", "read_tables", "write_table", "load_joint_tables"]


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
    twice = sorted({h for h in header if header.count(h) > 1})
    if twice:
        raise GaitTableError(
            f"{path}: column {twice[0]!r} appears {header.count(twice[0])} times in the header; "
            "each joint (and time) must have exactly one column"
        )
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
        columns: dict[str, Any] = {j: angles[:, k] for k, j in enumerate(joint_names)}
        np.savez(path, time=np.asarray(time, dtype=float), **columns)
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
    roles = list(dict.fromkeys(joint_role(j) for j in joint_names))  # hip, knee (abd first on 3-joint legs)
    n_legs = count_legs(joint_names)
    valid_legs = [f"leg_{i + 1}" for i in range(n_legs)]
    unknown = [k for k in raw if k not in joint_names]
    if unknown:
        raise GaitTableError(f"{path}: unknown column {unknown[0]!r}; valid columns: time, {', '.join(joint_names)}")
    for k, (t, v) in raw.items():
        _validate_column(path, k, t, v, table_cfg.units)
    for dst, src in table_cfg.copy_legs.items():
        for leg in (dst, src):
            if leg not in valid_legs:
                raise GaitTableError(f"gait.table.copy_legs: unknown leg {leg!r}; choose from {', '.join(valid_legs)}")
        for j in roles:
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
        if table_cfg.convention == "paper" and joint_role(j) == "hip":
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
    online = False

    def stepper(self, dt: float) -> None:
        return None

    @property
    def period(self) -> float | None:
        """The cycle's period (s) of a repeated table whose joints share one; else None."""
        if not self.repeat:
            return None
        periods = {float(tab.time[-1] - tab.time[0]) for tab in self.tables.values() if tab.time.size > 1}
        return periods.pop() if len(periods) == 1 else None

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

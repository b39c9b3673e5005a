"""Soil constants identified from measurements (``legsim soilfit``).

Each fit reads a CSV of one kind of test, fits the law legsim simulates by least squares
(:func:`scipy.optimize.least_squares`) and returns a :class:`SoilFit`: the constants under the
configuration's own field names and units (``[ground.soil]``), their standard errors (from the
Jacobian at the solution: ``sqrt(diag(s^2 (J^T J)^-1))``, ``s^2`` the residuals' variance) and the
rms residual.

* :func:`fit_plate`: Bekker's pressure-sinkage ``p = (k_c / b + k_phi) z^n`` from plate tests at two
  or more plate sizes ``b`` (columns ``width_m``, ``sinkage_m``, ``pressure_pa``; ``branch``, if
  given, keeps the first loading, code 0). Residuals are relative (``log p``), so every pressure
  counts alike. Fields ``k_c`` (N/m^(n+1)), ``k_phi`` (N/m^(n+2)), ``sinkage_exponent``.
* :func:`fit_shear`: Janosi and Hanamoto's ``tau = (c + sigma tan phi)(1 - exp(-j / K))`` from
  shear tests at two or more normal pressures (columns ``normal_pressure_pa``,
  ``shear_displacement_m``, ``shear_stress_pa``); residuals relative to each pressure's strength.
  Fields ``cohesion`` (Pa), ``friction_angle`` (deg), ``shear_modulus`` (K, m).
* :func:`fit_intrusion`: RFT's ``F = zeta A z`` for a plate of area ``A`` pressed down (columns
  ``depth_m``, ``force_n``): linear least squares through the origin. Field ``rft_zeta`` (N/m^3).
* :func:`fit_drop`: Hunt and Crossley's ``F = k d^n (1 + alpha dd/dt)`` from a drop's force and
  penetration over time (columns ``time_s``, ``penetration_m``, ``force_n``). Fitted in its
  integral form, which needs no differentiated data: from the impact,
  ``int F dt = k int d^n dt + k alpha d^(n+1) / (n + 1)``; the impact speed ``v`` is the slope at impact
  of a cubic through the first tenth of the loading, and the restitution the configuration states at it follows from
  ``alpha = 3 (1 - e) / (2 v)``. Fields ``contact_stiffness`` (N/m^n), ``contact_exponent``,
  ``restitution``, ``impact_velocity`` (m/s).

Bad data raises :class:`legsim.errors.SoilDataError` naming the file, the column and the row
(1-based data rows, the header not counted).
"""

from __future__ import annotations

import csv
import json
import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from legsim.errors import SoilDataError
from legsim.rundir import write_atomic

__all__ = ["SoilFit", "KINDS", "COLUMNS", "read_data", "fit_plate", "fit_shear", "fit_intrusion", "fit_drop", "fit"]

#: the kinds of test ``legsim soilfit`` fits, and the columns each reads (case-insensitive)
COLUMNS = {
    "plate": ("width_m", "sinkage_m", "pressure_pa"),
    "shear": ("normal_pressure_pa", "shear_displacement_m", "shear_stress_pa"),
    "intrusion": ("depth_m", "force_n"),
    "drop": ("time_s", "penetration_m", "force_n"),
}
KINDS = tuple(COLUMNS)

#: the law each kind's constants belong to (``ground.soil.law``)
LAW = {"plate": "bekker", "shear": "bekker", "intrusion": "rft", "drop": "hunt_crossley"}

#: fewest data points a fit accepts (beyond its number of constants)
MIN_POINTS = 5


@dataclass
class SoilFit:
    """One fit's result.

    Attributes:
        kind: ``plate``, ``shear``, ``intrusion`` or ``drop``.
        law: the ``ground.soil.law`` the constants belong to.
        values: field name of ``[ground.soil]`` -> fitted value, in the configuration's units.
        errors: field name -> standard error (same units), for the fitted constants.
        rms_residual: rms of the residuals the fit minimised, in ``residual_unit``.
        residual_unit: ``relative`` (a fraction of each value) or a unit.
        points: data rows used.
        plot: (x label, y label, x, measured y, fitted y, group per point) for the figure.
        notes: what the fit assumed or left out (e.g. rows not on the first loading).
    """

    kind: str
    law: str
    values: dict
    errors: dict
    rms_residual: float
    residual_unit: str
    points: int
    plot: tuple
    notes: list[str] = field(default_factory=list)

    def soil_table(self) -> dict:
        """The ``[ground.soil]`` table: ``law`` and the fitted fields."""
        return {"law": self.law, **{k: float(v) for k, v in self.values.items()}}

    def to_dict(self) -> dict:
        """What ``fit.json`` holds."""
        return {
            "kind": self.kind,
            "law": self.law,
            "values": {k: float(v) for k, v in self.values.items()},
            "standard_errors": {k: float(v) for k, v in self.errors.items()},
            "rms_residual": float(self.rms_residual),
            "residual_unit": self.residual_unit,
            "points": int(self.points),
            "notes": self.notes,
        }

    def figure(self):
        """Data against the fit (matplotlib Figure)."""
        import matplotlib

        if matplotlib.get_backend().lower() not in ("agg", "module://matplotlib_inline.backend_inline"):
            matplotlib.use("Agg", force=False)
        import matplotlib.pyplot as plt

        xlabel, ylabel, x, y, y_fit, group = self.plot
        fig, ax = plt.subplots(figsize=(6.4, 4.2))
        for k, g in enumerate(np.unique(group)):
            sel = group == g
            order = np.argsort(x[sel], kind="stable")
            label = "" if np.unique(group).size == 1 else f" ({g:.4g})"
            ax.plot(x[sel], y[sel], "o", ms=3, color=f"C{k}", label=f"data{label}")
            ax.plot(x[sel][order], y_fit[sel][order], "-", lw=1.2, color=f"C{k}", label=f"fit{label}")
        shown = ", ".join(f"{k} = {v:.4g}" for k, v in self.values.items())
        ax.set(xlabel=xlabel, ylabel=ylabel, title=f"{self.kind} fit: {shown}")
        ax.title.set_fontsize(8)
        ax.grid(alpha=0.3)
        ax.legend(fontsize=7)
        fig.tight_layout()
        return fig

    def save(self, directory: str | Path) -> list[Path]:
        """Write ``soil.toml`` (a ``[ground.soil]`` table), ``fit.json`` and ``fit.png``, each atomically."""
        import tomli_w

        out = Path(directory)
        out.mkdir(parents=True, exist_ok=True)
        paths = [out / "soil.toml", out / "fit.json", out / "fit.png"]
        head = (
            f"# legsim soilfit {self.kind}: {self.points} points, rms residual {self.rms_residual:.4g} "
            f"{self.residual_unit}\n# fitted: {', '.join(self.values)}; the law's other fields keep their "
            "defaults.\n# A configuration by itself (legsim soiltest soil.toml), or paste the table into "
            "yours.\n"
        )
        text = head + tomli_w.dumps({"ground": {"soil": self.soil_table()}})
        write_atomic(paths[0], lambda f: f.write(text))
        write_atomic(paths[1], lambda f: json.dump(self.to_dict(), f, indent=2))
        fig = self.figure()
        write_atomic(paths[2], lambda f: fig.savefig(f, format="png", dpi=110), "wb")
        import matplotlib.pyplot as plt

        plt.close(fig)
        return paths


# -- reading ----------------------------------------------------------------------------------


def read_data(path: str | Path, columns, extra=()) -> dict[str, np.ndarray]:
    """The named columns of a CSV file (header row first; names matched case-insensitively, other
    columns ignored), as float arrays; ``extra`` columns are read if present.

    Raises:
        SoilDataError: the file is missing or unreadable, a column is missing, or a cell is not a
            finite number (naming the column and the 1-based data row).
    """
    path = Path(path)
    try:
        with path.open(newline="") as f:
            rows = [r for r in csv.reader(f) if r and any(c.strip() for c in r)]
    except OSError as e:
        raise SoilDataError(f"{path}: cannot read the data file ({e.strerror or e})") from None
    except UnicodeDecodeError:
        raise SoilDataError(f"{path}: not a text CSV file") from None
    if not rows:
        raise SoilDataError(f"{path}: empty file; give a header row ({', '.join(columns)}) and data rows")
    header = [c.strip().lower() for c in rows[0]]
    missing = [c for c in columns if c not in header]
    if missing:
        raise SoilDataError(
            f"{path}: missing column(s) {', '.join(missing)}; the header has "
            f"{', '.join(rows[0]) or 'nothing'} (needed: {', '.join(columns)})"
        )
    out = {}
    for name in (*columns, *[c for c in extra if c in header]):
        k = header.index(name)
        values = []
        for r, row in enumerate(rows[1:], start=1):
            cell = row[k].strip() if k < len(row) else ""
            try:
                v = float(cell)
            except ValueError:
                raise SoilDataError(f"{path}: column {name}, row {r}: {cell!r} is not a number") from None
            if not math.isfinite(v):
                raise SoilDataError(f"{path}: column {name}, row {r}: {cell} is not a finite number")
            values.append(v)
        out[name] = np.array(values)
    return out


def _require(path, data, name, ok, what: str) -> None:
    """Raise naming the first row of column ``name`` where ``ok`` is false."""
    bad = np.flatnonzero(~ok)
    if bad.size:
        r = int(bad[0])
        raise SoilDataError(f"{path}: column {name}, row {r + 1}: {data[name][r]:.6g} {what}")


def _enough(path, n: int, need: int, what: str) -> None:
    if n < need:
        raise SoilDataError(f"{path}: {n} usable rows {what}; a fit needs at least {need}")


# -- fitting ----------------------------------------------------------------------------------


def _solve(residual, x0, lower, upper, path, what: str):
    """least_squares on ``residual``: (x, standard errors, rms residual)."""
    from scipy.optimize import least_squares

    res = least_squares(
        residual, x0, bounds=(lower, upper), x_scale="jac", xtol=1e-14, ftol=1e-14, gtol=1e-14, max_nfev=5000
    )
    if not res.success or not np.all(np.isfinite(res.x)):
        raise SoilDataError(
            f"{path}: the {what} fit does not converge ({res.message}); check the data's units "
            "and that it follows the law"
        )
    r, jac = res.fun, res.jac
    dof = max(1, r.size - res.x.size)
    s2 = float(r @ r) / dof
    try:
        cov = np.linalg.inv(jac.T @ jac) * s2
        err = np.sqrt(np.clip(np.diag(cov), 0.0, None))
    except np.linalg.LinAlgError:
        err = np.full(res.x.size, np.inf)
    return res.x, err, math.sqrt(float(r @ r) / r.size)


def fit_plate(path: str | Path) -> SoilFit:
    """Bekker's ``k_c``, ``k_phi``, ``sinkage_exponent`` from plate-sinkage tests (module docstring)."""
    data = read_data(path, COLUMNS["plate"], extra=("branch",))
    b, z, p = data["width_m"], data["sinkage_m"], data["pressure_pa"]
    _require(path, data, "width_m", b > 0, "is not a plate width > 0 m")
    _require(
        path, data, "sinkage_m", z >= 0, "is a negative sinkage; sinkage is measured downwards from the surface, m"
    )
    _require(path, data, "pressure_pa", p >= 0, "is a negative pressure")
    notes = []
    use = (z > 0) & (p > 0)
    if "branch" in data:
        use &= data["branch"] == 0
        notes.append("rows with branch != 0 (unloading, reloading) left out: Bekker's law is the first loading")
    if (~use).any():
        notes.append(f"{int((~use).sum())} rows not used (zero sinkage or pressure, or not on the first loading)")
    b, z, p = b[use], z[use], p[use]
    _enough(path, z.size, MIN_POINTS, "(sinkage and pressure > 0, first loading)")
    widths = np.unique(b)
    if widths.size < 2:
        raise SoilDataError(
            f"{path}: column width_m: every row has the plate width {widths[0] if widths.size else '?'}"
            " m; k_c and k_phi need tests on two or more plate sizes"
        )
    # a first guess: n from log p = log k + n log z on all rows, k per plate, k = k_c / b + k_phi
    n0 = float(np.polyfit(np.log(z), np.log(p), 1)[0])
    ks = np.array([np.exp(np.mean(np.log(p[b == w]) - n0 * np.log(z[b == w]))) for w in widths])
    slope, icpt = np.polyfit(1.0 / widths, ks, 1)
    x0 = np.array([max(slope, 1e-6 * abs(icpt) + 1e-9), max(icpt, 1e-6 * abs(slope) + 1e-9), max(n0, 1e-3)])

    def residual(x):
        kb = x[0] / b + x[1]
        return np.log(np.maximum(kb, 1e-300) * z ** x[2]) - np.log(p)

    x, err, rms = _solve(residual, x0, [0.0, 0.0, 1e-3], [np.inf, np.inf, 10.0], path, "plate")
    if not 1.01e-3 < x[2] < 9.99 or x[0] + x[1] <= 0:
        raise SoilDataError(
            f"{path}: the plate fit does not converge to a Bekker soil (sinkage exponent "
            f"{x[2]:.4g}, k_c {x[0]:.4g}, k_phi {x[1]:.4g}): the pressure must grow with the sinkage "
            "and fall with the plate size; check the columns' units (Pa, m)"
        )
    fitted = (x[0] / b + x[1]) * z ** x[2]
    values = {"k_c": float(x[0]), "k_phi": float(x[1]), "sinkage_exponent": float(x[2])}
    return SoilFit(
        "plate",
        "bekker",
        values,
        dict(zip(values, (float(e) for e in err))),
        rms,
        "relative (log pressure)",
        int(z.size),
        ("sinkage, m", "pressure, Pa", z, p, fitted, b),
        notes,
    )


def fit_shear(path: str | Path) -> SoilFit:
    """Janosi-Hanamoto ``cohesion``, ``friction_angle``, ``shear_modulus`` from shear tests (module docstring)."""
    data = read_data(path, COLUMNS["shear"])
    sigma, j, tau = data["normal_pressure_pa"], data["shear_displacement_m"], data["shear_stress_pa"]
    _require(path, data, "normal_pressure_pa", sigma > 0, "is not a normal pressure > 0 Pa")
    _require(path, data, "shear_displacement_m", j >= 0, "is a negative shear displacement; give its magnitude, m")
    _require(path, data, "shear_stress_pa", tau >= 0, "is a negative shear stress; give its magnitude, Pa")
    _enough(path, j.size, MIN_POINTS, "")
    levels = np.unique(sigma)
    if levels.size < 2:
        raise SoilDataError(
            f"{path}: column normal_pressure_pa: every row has {levels[0]:.6g} Pa; cohesion and "
            "friction angle need tests at two or more normal pressures"
        )
    # a first guess: each pressure's largest stress is its strength c + sigma tan phi; K where the
    # stress reaches 1 - 1/e of it
    strength = np.array([tau[sigma == s].max() for s in levels])
    tan0, c0 = np.polyfit(levels, strength, 1)
    ks = []
    for s, top in zip(levels, strength):
        sel = (sigma == s) & (tau >= (1 - math.exp(-1)) * top)
        if sel.any() and top > 0:
            ks.append(float(j[sel].min()))
    k0 = float(np.median(ks)) if ks and np.median(ks) > 0 else float(j.max()) / 5 or 1e-3
    x0 = np.array([max(c0, 0.0), math.atan(max(tan0, 0.0)), k0])
    scale = np.interp(sigma, levels, np.maximum(strength, 1e-9 * max(strength.max(), 1.0)))

    def model(x, s=sigma, jj=j):
        return (x[0] + s * math.tan(x[1])) * (1.0 - np.exp(-jj / x[2]))

    def residual(x):
        return (model(x) - tau) / scale

    x, err, rms = _solve(residual, x0, [0.0, 0.0, 1e-9], [np.inf, math.radians(89.9), np.inf], path, "shear")
    if x[1] > math.radians(89.8) or x[2] >= 1e3 * max(float(j.max()), 1e-9) or x[2] <= 1.01e-9:
        raise SoilDataError(
            f"{path}: the shear fit does not converge to a Janosi-Hanamoto soil (friction angle "
            f"{math.degrees(x[1]):.4g} deg, modulus {x[2]:.4g} m): the stress must rise with the "
            "displacement towards a strength that grows with the normal pressure"
        )
    values = {"cohesion": float(x[0]), "friction_angle": math.degrees(x[1]), "shear_modulus": float(x[2])}
    errors = {"cohesion": float(err[0]), "friction_angle": math.degrees(err[1]), "shear_modulus": float(err[2])}
    return SoilFit(
        "shear",
        "bekker",
        values,
        errors,
        rms,
        "relative (of each pressure's strength)",
        int(j.size),
        ("shear displacement, m", "shear stress, Pa", j, tau, model(x), sigma),
        [],
    )


def fit_intrusion(path: str | Path, area: float) -> SoilFit:
    """RFT's ``rft_zeta`` from a plate of ``area`` m^2 pushed down (module docstring)."""
    if not (area > 0 and math.isfinite(area)):
        raise SoilDataError(f"--area {area}: the plate's area must be > 0 m^2 (a 4 cm disc: 0.00126)")
    data = read_data(path, COLUMNS["intrusion"])
    z, f = data["depth_m"], data["force_n"]
    _require(path, data, "depth_m", z >= 0, "is a negative depth; depth is measured downwards from the surface, m")
    _enough(path, int((z > 0).sum()), MIN_POINTS, "(depth > 0)")
    zeta = float(z @ f) / (area * float(z @ z))
    if not zeta > 0:
        raise SoilDataError(
            f"{path}: column force_n: the force does not grow with depth (zeta = {zeta:.4g}); "
            "give the force resisting the plate as positive, N"
        )
    r = f - zeta * area * z
    dof = max(1, z.size - 1)
    err = math.sqrt(float(r @ r) / dof / (area**2 * float(z @ z)))
    return SoilFit(
        "intrusion",
        "rft",
        {"rft_zeta": zeta},
        {"rft_zeta": err},
        math.sqrt(float(r @ r) / r.size),
        "N",
        int(z.size),
        ("depth, m", "force, N", z, f, zeta * area * z, np.zeros(z.size)),
        [],
    )


def _cumulative(t: np.ndarray, y: np.ndarray) -> np.ndarray:
    """Trapezoidal running integral of y over t, from 0."""
    return np.concatenate([[0.0], np.cumsum(0.5 * (y[1:] + y[:-1]) * np.diff(t))])


def fit_drop(path: str | Path) -> SoilFit:
    """Hunt-Crossley ``contact_stiffness``, ``contact_exponent``, ``restitution`` (at the measured
    ``impact_velocity``) from a drop's force and penetration (module docstring)."""
    data = read_data(path, COLUMNS["drop"])
    t, d, f = data["time_s"], data["penetration_m"], data["force_n"]
    _require(
        path,
        data,
        "time_s",
        np.concatenate([[True], np.diff(t) > 0]),
        "does not follow the row before it; times must increase",
    )
    inside = np.flatnonzero(d > 0)
    _enough(path, inside.size, MIN_POINTS + 3, "in contact (penetration_m > 0)")
    start = int(inside[0])
    # the contact: from the impact to where the soil first stops pushing or the plate leaves it
    stop = start
    while stop + 1 < t.size and d[stop + 1] > 0 and f[stop + 1] > 0:
        stop += 1
    seg = slice(max(start - 1, 0), stop + 1)
    ts, ds, fs = t[seg], np.maximum(d[seg], 0.0), f[seg]
    _enough(path, ts.size, MIN_POINTS + 3, "between the impact and the rebound")
    peak = int(np.argmax(ds))
    # impact speed: the slope at the first contact sample of a cubic through the first tenth of the
    # loading
    m = max(6, peak // 10)
    v = float(np.polyval(np.polyder(np.polyfit(ts[:m] - ts[0], ds[:m], 3)), 0.0))
    if not v > 0:
        raise SoilDataError(
            f"{path}: column penetration_m: it does not grow after the impact (row {start + 1}); "
            "give the penetration as positive into the soil, m"
        )
    impulse = _cumulative(ts, fs)

    def parts(n):
        return _cumulative(ts, ds**n), ds ** (n + 1.0) / (n + 1.0)

    def residual(x):
        a, b = parts(x[1])
        return (x[0] * (a + x[2] * b) - impulse) / max(impulse[-1], 1e-300)

    # a first guess: n from the loading's force against penetration, then k and k alpha linear
    load = slice(1, peak + 1)
    n0 = float(
        np.clip(
            np.polyfit(np.log(ds[load][ds[load] > 0]), np.log(np.maximum(fs[load][ds[load] > 0], 1e-300)), 1)[0],
            0.2,
            5.0,
        )
    )
    a, b = parts(n0)
    k0, ka0 = np.linalg.lstsq(np.column_stack([a, b]), impulse, rcond=None)[0]
    x0 = np.array([max(k0, 1e-9), n0, max(ka0 / max(k0, 1e-300), 0.0)])
    x, err, rms = _solve(residual, x0, [0.0, 0.05, 0.0], [np.inf, 10.0, np.inf], path, "drop")
    if not 0.051 < x[1] < 9.99 or not x[0] > 0:
        raise SoilDataError(
            f"{path}: the drop fit does not converge to a Hunt-Crossley contact (stiffness "
            f"{x[0]:.4g}, exponent {x[1]:.4g}): the force must grow with the penetration"
        )
    k, n, alpha = (float(v) for v in x)
    e = 1.0 - 2.0 * alpha * v / 3.0
    notes = [
        f"impact speed {v:.6g} m/s from the first {m} contact samples; restitution = 1 - 2 alpha v / 3 "
        f"(alpha = {alpha:.6g} s/m)"
    ]
    if not 0.0 <= e <= 1.0:
        raise SoilDataError(
            f"{path}: the fitted damping alpha = {alpha:.4g} s/m gives a restitution {e:.4g} at "
            f"{v:.4g} m/s, outside [0, 1]; the data do not follow Hunt and Crossley's law"
        )
    e_err = 2.0 * float(err[2]) * v / 3.0
    values = {"contact_stiffness": k, "contact_exponent": n, "restitution": e, "impact_velocity": v}
    errors = {"contact_stiffness": float(err[0]), "contact_exponent": float(err[1]), "restitution": e_err}
    fitted = k * (parts(n)[0] + alpha * parts(n)[1])
    return SoilFit(
        "drop",
        "hunt_crossley",
        values,
        errors,
        rms,
        "relative (of the contact's impulse)",
        int(ts.size),
        ("time, s", "impulse of the soil force, N s", ts, impulse, fitted, np.zeros(ts.size)),
        notes,
    )


def fit(kind: str, path: str | Path, area: float | None = None) -> SoilFit:
    """The fit of ``kind`` (:data:`KINDS`) on the CSV at ``path`` (``area``, m^2, for ``intrusion``)."""
    if kind not in KINDS:
        raise SoilDataError(f"soilfit {kind!r}: choose one of {', '.join(KINDS)}")
    if kind == "intrusion":
        if area is None:
            raise SoilDataError("soilfit intrusion needs --area A, the plate's area in m^2 (a 4 cm disc: 0.00126)")
        return fit_intrusion(path, area)
    return {"plate": fit_plate, "shear": fit_shear, "drop": fit_drop}[kind](path)

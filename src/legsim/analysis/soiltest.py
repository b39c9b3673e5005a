"""Terramechanics test protocols on a soil law: plate sinkage, shear box, intrusion, drop, drawbar pull.

* :func:`plate_sinkage`: a plate (by default the robot's foot, radius ``robot.legs.foot_radius``,
  and one twice its size) pressed into the soil quasi-statically: loaded to ``max_pressure``,
  unloaded to zero and reloaded to 1.5 times it; at each pressure the sinkage where the law (the
  compiled step law the simulation runs, at rest) carries it. For the Bekker law the loading
  branch is Bekker's ``z = (p / (k_c / b + k_phi))^(1/n)``.
* :func:`shear_test`: the plate held at each of two or more normal pressures and displaced
  horizontally from its touchdown point; the shear stress (tangential force over the area)
  against the displacement. For the Bekker law it is Janosi-Hanamoto's curve; for the paper's
  law ``K_x j / A``, bounded by the Coulomb cone if ``ground.soil.friction`` is set; for RFT,
  whose drag needs motion, the plate dragged at ``drag_speed``: ``zeta alpha_x z``.
* :func:`intrusion_test`: the plate pressed straight down into fresh soil: force against depth
  (RFT's ``zeta A z``).
* :func:`drop_test`: a plate of a given mass dropped onto the soil at a given speed, integrated
  with the step law: force and penetration over time, and the restitution measured.
* :func:`drawbar_pull`: the whole robot, running its gait, pulled backwards by a horizontal load
  on its blocks growing at ``rate`` N/s from ``start`` s (its line of action at ``hitch_height``,
  the ground by default), until it gives way (it has lost ``travel`` m against its unloaded
  course): the maximum drawbar pull (the largest net traction the feet's soil forces gave
  against it, from what acted, averaged over a window) and per window the load, the speed and
  the slip ratio ``1 - v / v0`` (``v0``: its speed over the 2 s before the load). A soil whose
  tangential law has no bound (the paper's without ``friction``) never gives way: the test
  runs to ``max_time`` and says so (``gave_way`` false).

Each returns a :class:`SoilTest` with its table, summary figures, a figure and ``save``. The plate,
shear, intrusion and drop tables are the CSV formats :mod:`legsim.analysis.soilfit` reads, so a
test round-trips through ``legsim soilfit``.
"""

from __future__ import annotations

import csv
import json
import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from legsim.rundir import write_atomic

__all__ = [
    "SoilTest",
    "plate_sinkage",
    "shear_test",
    "intrusion_test",
    "drop_test",
    "drawbar_pull",
    "TESTS",
    "UNLOADED_TIME",
]

#: s: the drawbar test measures the unloaded speed over this long before the load starts
UNLOADED_TIME = 2.0


#: the protocols by name (``legsim soiltest --test``)
TESTS = ("plate", "shear", "intrusion", "drop", "drawbar")


@dataclass
class SoilTest:
    """One protocol's result.

    Attributes:
        name: ``plate``, ``shear``, ``intrusion``, ``drop`` or ``drawbar``.
        columns: the table's column names (with units).
        rows: (k, len(columns)) the table.
        summary: scalar results (units in the names).
        xlabel, ylabel: what the figure plots (the first two columns).
    """

    name: str
    columns: list[str]
    rows: np.ndarray
    summary: dict = field(default_factory=dict)

    def column(self, name: str) -> np.ndarray:
        """One column of the table."""
        return self.rows[:, self.columns.index(name)]

    def figure(self):
        """The test's curve (matplotlib Figure)."""
        import matplotlib

        if matplotlib.get_backend().lower() not in ("agg", "module://matplotlib_inline.backend_inline"):
            matplotlib.use("Agg", force=False)
        import matplotlib.pyplot as plt

        fig, ax = plt.subplots(figsize=(6.4, 4.2))
        if self.name == "plate":
            for k, b in enumerate(np.unique(self.column("width_m"))):
                sel = self.column("width_m") == b
                x, y = self.column("sinkage_m")[sel] * 1e3, self.column("pressure_pa")[sel] * 1e-3
                ax.plot(x, y, "-o", ms=2, color=f"C{k}", label=f"law, b = {b * 1e3:.0f} mm")
                if "bekker_pressure_pa" in self.columns:
                    ax.plot(
                        x,
                        self.column("bekker_pressure_pa")[sel] * 1e-3,
                        "k--",
                        lw=1,
                        label="Bekker, closed form" if k == 0 else None,
                    )
            ax.set(xlabel="sinkage, mm", ylabel="pressure, kPa", title="Plate sinkage")
        elif self.name == "shear":
            for k, p in enumerate(np.unique(self.column("normal_pressure_pa").round(3))):
                sel = self.column("normal_pressure_pa").round(3) == p
                j = self.column("shear_displacement_m")[sel] * 1e3
                ax.plot(
                    j, self.column("shear_stress_pa")[sel] * 1e-3, "-", color=f"C{k}", label=f"law at {p / 1e3:.1f} kPa"
                )
                if "janosi_stress_pa" in self.columns:
                    ax.plot(
                        j,
                        self.column("janosi_stress_pa")[sel] * 1e-3,
                        "k--",
                        lw=1,
                        label="Janosi-Hanamoto, closed form" if k == 0 else None,
                    )
            ax.set(xlabel="shear displacement, mm", ylabel="shear stress, kPa", title="Shear")
        elif self.name == "intrusion":
            ax.plot(self.column("depth_m") * 1e3, self.column("force_n"), "-o", ms=2, label="law")
            if "rft_force_n" in self.columns:
                ax.plot(
                    self.column("depth_m") * 1e3, self.column("rft_force_n"), "k--", lw=1, label="zeta A z, closed form"
                )
            ax.set(xlabel="depth, mm", ylabel="force, N", title="Plate intrusion")
        elif self.name == "drop":
            ax.plot(self.column("penetration_m") * 1e3, self.column("force_n"), "-", label="law")
            ax.set(
                xlabel="penetration, mm",
                ylabel="force, N",
                title=f"Drop at {self.summary['impact_velocity_mps']:.3g} m/s: restitution "
                f"{self.summary['restitution_measured']:.3f}",
            )
        else:
            ax.plot(self.column("load_N"), self.column("slip_ratio"), "-o", ms=3)
            ax.axvline(self.summary["max_drawbar_pull_N"], color="k", ls="--", lw=1, label="maximum drawbar pull")
            ax.set(xlabel="drawbar load, N", ylabel="slip ratio 1 - v / v0", title="Drawbar pull")
        ax.grid(alpha=0.3)
        ax.legend()
        fig.tight_layout()
        return fig

    def save(self, directory: str | Path) -> list[Path]:
        """Write ``NAME.csv`` (the table), ``NAME.json`` (the summary) and ``NAME.png``, each atomically."""
        out = Path(directory)
        out.mkdir(parents=True, exist_ok=True)
        paths = [out / f"{self.name}.csv", out / f"{self.name}.json", out / f"{self.name}.png"]

        def csv_text(f):
            w = csv.writer(f)
            w.writerow(self.columns)
            for row in self.rows:
                w.writerow([f"{v:.9g}" for v in row])

        write_atomic(paths[0], csv_text)
        write_atomic(paths[1], lambda f: json.dump({"test": self.name, **self.summary}, f, indent=2))
        fig = self.figure()
        write_atomic(paths[2], lambda f: fig.savefig(f, format="png", dpi=110), "wb")
        import matplotlib.pyplot as plt

        plt.close(fig)
        return paths


def _law(config, radius: float | None = None):
    """The soil's constants (:class:`legsim.physics.soil.SoilParams`) on a plate of ``radius`` m
    (default the robot's foot), its kernel row and the plate's area, m^2."""
    from legsim.physics.contact import soil_row
    from legsim.physics.soil import SoilParams

    radius = config.robot.legs.foot_radius if radius is None else radius
    params = SoilParams.from_config(config.ground.soil, radius)
    return params, soil_row(params, config.simulation.timestep, 1.0), math.pi * radius**2


def _law_at(
    row, height: float, slip: float, deepest: float, was: bool = True, speed: float = 0.0, sink_rate: float = 0.0
) -> tuple[float, float, float]:
    """(normal force, tangential force, deepest sinkage after) of the step law, N, N, m: the plate's
    bottom at ``height`` m (negative in the soil), ``slip`` m along x from its touchdown point, moving
    along x at ``speed`` m/s and down at ``sink_rate`` m/s."""
    from legsim.physics.soil import step_force_kernel

    out = step_force_kernel(
        np.array([slip, 0.0, height]),
        np.array([speed, 0.0, -sink_rate]),
        np.zeros(2),
        np.array([was]),
        np.array([False]),
        row,
        np.array([deepest]),
    )
    return float(out[0][2]), float(-out[0][0]), float(out[8][0])


def _at_rest(
    row, depth: float, slip: float, deepest: float, was: bool = True, speed: float = 0.0
) -> tuple[float, float, float]:
    """:func:`_law_at` of the plate ``depth`` m in the soil, not sinking."""
    return _law_at(row, -depth, slip, deepest, was, speed)


def _depth_for(row, force: float, deepest: float, top: float) -> float:
    """The depth at which the plate at rest carries ``force`` N (bisection on the law, 60 halvings)."""
    lo, hi = 0.0, top
    while _at_rest(row, hi, 0.0, deepest)[0] < force:
        hi *= 2.0
        if hi > 1e3:
            raise ValueError("the soil does not carry this pressure at any depth")
    for _ in range(60):
        mid = 0.5 * (lo + hi)
        if _at_rest(row, mid, 0.0, deepest)[0] < force:
            lo = mid
        else:
            hi = mid
    return 0.5 * (lo + hi)


def _plate_rows(config, radius: float, max_pressure: float, points: int) -> np.ndarray:
    """(3 points, 3) pressure (Pa), sinkage (m) and branch code of one plate's three branches."""
    params, row, area = _law(config, radius)
    branches = [
        np.linspace(0.0, max_pressure, points + 1)[1:],
        np.linspace(max_pressure, 0.0, points + 1)[1:],
        np.linspace(0.0, 1.5 * max_pressure, points + 1)[1:],
    ]
    rows, deepest, depth = [], 0.0, 1e-6
    for code, pressures in enumerate(branches):
        for p in pressures:
            d = _depth_for(row, max(p * area, 1e-9), deepest, max(depth, 1e-6) * 2.0)
            deepest = _at_rest(row, d, 0.0, deepest)[2] if params.law == "bekker" else 0.0
            depth = d
            rows.append([p, d, code])
    return np.array(rows)


def plate_sinkage(config, max_pressure: float = 100e3, points: int = 40, widths=None) -> SoilTest:
    """Plate-sinkage test (see the module docstring) of ``config``'s ground soil, on plates of each of
    ``widths`` (m: Bekker's b, a circular plate's radius; default the robot's foot and one twice its
    size, the two sizes :func:`legsim.analysis.soilfit.fit_plate` needs to tell k_c from k_phi).

    The table's columns are ``width_m``, ``sinkage_m``, ``pressure_pa`` and ``branch`` (the format
    ``legsim soilfit plate`` reads), with ``bekker_pressure_pa`` for the Bekker law; the summary is
    the first plate's.

    Args:
        config: :class:`legsim.config.Config`.
        max_pressure: Pa, the first loading's peak (reloading goes to 1.5 times it).
        points: samples per branch.
        widths: the plates' b, m.
    """
    from legsim.physics.soil import bekker_pressure

    foot = config.robot.legs.foot_radius
    widths = [foot, 2.0 * foot] if widths is None else [float(w) for w in widths]
    if not widths or min(widths) <= 0.0:
        raise ValueError(f"plate widths must be > 0 m, got {widths}")
    soil = config.ground.soil
    law = _law(config)[0].law
    blocks = []
    for b in widths:
        one = _plate_rows(config, b, max_pressure, points)
        table = np.column_stack([np.full(one.shape[0], b), one[:, 1], one[:, 0], one[:, 2]])
        if law == "bekker":
            closed = np.array([bekker_pressure(z, soil.k_c, soil.k_phi, soil.sinkage_exponent, b) for z in one[:, 1]])
            earlier = np.concatenate([[0.0], np.maximum.accumulate(one[:-1, 1])])
            closed[one[:, 1] < earlier * (1 - 1e-9)] = np.nan  # the closed form is the first-loading curve
            table = np.column_stack([table, closed])
        blocks.append(table)
    table = np.vstack(blocks)
    columns = ["width_m", "sinkage_m", "pressure_pa", "branch"] + (["bekker_pressure_pa"] if law == "bekker" else [])
    first = blocks[0]
    summary = {
        "law": law,
        "plate_radius_m": widths[0],
        "plate_widths_m": widths,
        "max_pressure_Pa": max_pressure,
        "sinkage_at_max_pressure_m": float(first[points - 1, 1]),
        "rut_depth_m": float(first[2 * points - 1, 1]),  # the sinkage left at zero pressure
        "branches": "0 loading, 1 unloading, 2 reloading",
    }
    if law == "bekker":
        kb = soil.k_c / widths[0] + soil.k_phi
        summary["bekker_sinkage_at_max_pressure_m"] = (max_pressure / kb) ** (1.0 / soil.sinkage_exponent)
    return SoilTest("plate", columns, table, summary)


def shear_test(
    config, normal_pressures=(25e3, 50e3), max_displacement: float = 0.1, points: int = 80, drag_speed: float = 0.05
) -> SoilTest:
    """Shear test (see the module docstring) of ``config``'s ground soil at each of ``normal_pressures``
    Pa (two or more tell the cohesion from the friction angle), displaced up to ``max_displacement`` m
    (at rest; the rft law's drag needs motion: its plate is dragged at ``drag_speed`` m/s).

    The table's columns are ``normal_pressure_pa``, ``shear_displacement_m`` and ``shear_stress_pa``
    (the format ``legsim soilfit shear`` reads), with ``janosi_stress_pa`` for the Bekker law."""
    from legsim.physics.soil import janosi_shear

    pressures = [float(p) for p in np.atleast_1d(normal_pressures)]
    if not pressures or min(pressures) <= 0.0:
        raise ValueError(f"normal pressures must be > 0 Pa, got {pressures}")
    params, row, area = _law(config)
    speed = drag_speed if params.law == "rft" else 0.0
    rows = []
    for sigma in pressures:
        depth = _depth_for(row, sigma * area, 0.0, 1e-3)
        deepest = _at_rest(row, depth, 0.0, 0.0)[2] if params.law == "bekker" else 0.0
        for j in np.linspace(0.0, max_displacement, points + 1):
            fn, ft, _ = _at_rest(row, depth, float(j), deepest, speed=speed)
            rows.append([fn / area, j, ft / area])
    table = np.array(rows)
    columns = ["normal_pressure_pa", "shear_displacement_m", "shear_stress_pa"]
    per = table[:, 2].reshape(len(pressures), -1)
    summary = {
        "law": params.law,
        "normal_pressures_Pa": pressures,
        "max_shear_stress_Pa": [float(v) for v in per.max(axis=1)],
    }
    if params.law == "rft":
        summary["drag_speed_mps"] = speed
    if params.law == "bekker":
        soil = config.ground.soil
        tan_phi = math.tan(math.radians(soil.friction_angle))
        # the stress: (c + p tan phi)(1 - exp(-j / K)) at the plate's pressure p (a unit area)
        closed = [janosi_shear(j, p, 1.0, soil.cohesion, tan_phi, soil.shear_modulus) for p, j in table[:, :2]]
        table = np.column_stack([table, np.array(closed)])
        columns.append("janosi_stress_pa")
        summary["mohr_coulomb_strength_Pa"] = [soil.cohesion + p * tan_phi for p in pressures]
    return SoilTest("shear", columns, table, summary)


def intrusion_test(config, max_pressure: float = 100e3, points: int = 40) -> SoilTest:
    """Intrusion test: the robot's foot plate pressed straight down into fresh soil, quasi-statically,
    until it carries ``max_pressure`` Pa; the force at each depth. Columns ``depth_m`` and ``force_n``
    (the format ``legsim soilfit intrusion`` reads, with ``--area`` the summary's ``area_m2``). For the
    rft law it is RFT's ``F = zeta A z`` (``rft_force_n``)."""
    params, row, area = _law(config)
    top = _depth_for(row, max_pressure * area, 0.0, 1e-3)
    depths = np.linspace(0.0, top, points + 1)[1:]
    force = np.array([_at_rest(row, float(d), 0.0, 0.0)[0] for d in depths])
    table, columns = np.column_stack([depths, force]), ["depth_m", "force_n"]
    summary = {
        "law": params.law,
        "plate_radius_m": config.robot.legs.foot_radius,
        "area_m2": area,
        "max_pressure_Pa": max_pressure,
        "depth_at_max_pressure_m": float(top),
    }
    if params.law == "rft":
        zeta = config.ground.soil.rft_zeta
        table, columns = np.column_stack([table, zeta * area * depths]), columns + ["rft_force_n"]
        summary["rft_zeta"] = zeta
    return SoilTest("intrusion", columns, table, summary)


def drop_test(
    config,
    mass: float = 2.0,
    impact_velocity: float | None = None,
    dt: float = 1e-6,
    record_interval: float = 1e-5,
    max_time: float = 1.0,
) -> SoilTest:
    """Drop test: a rigid plate of the robot's foot (its area) and ``mass`` kg meets the soil at
    ``impact_velocity`` m/s (default the hunt_crossley law's ``impact_velocity``, else 0.5) under
    gravity, integrated by semi-implicit Euler at ``dt`` s with the step law the simulation runs
    (evaluated at the state), recorded every ``record_interval`` s, until it leaves the soil (or
    ``max_time``). Columns ``time_s`` (from the impact), ``penetration_m`` and ``force_n`` (the
    format ``legsim soilfit drop`` reads); the summary has the rebound speed and the restitution
    measured, rebound over impact speed."""
    from legsim.physics.contact import soil_row

    params, _, area = _law(config)
    row = soil_row(params, dt, 0.0)  # theta 0: the law at the state itself, not at a step's end
    soil = config.ground.soil
    v_in = (
        (soil.impact_velocity if soil.law == "hunt_crossley" else 0.5) if impact_velocity is None else impact_velocity
    )
    if mass <= 0.0 or v_in <= 0.0 or dt <= 0.0 or record_interval < dt:
        raise ValueError(
            f"drop test: mass, impact velocity and dt must be > 0 and the record interval at least dt, "
            f"got {mass}, {v_in}, {dt}, {record_interval}"
        )
    g = config.simulation.gravity
    every = max(1, int(round(record_interval / dt)))
    z, v, deepest, was, fn = 0.0, -v_in, 0.0, False, 0.0
    rows, v_out, k = [[0.0, 0.0, 0.0]], None, 0
    while k * dt < max_time:
        v += dt * (fn / mass - g)  # the force of the state the step starts from
        z += dt * v
        k += 1
        fn = 0.0
        if z < 0.0:
            fn, _, deepest = _law_at(row, z, 0.0, deepest, was, sink_rate=-v)
        was = z < 0.0
        left = z >= 0.0 and v > 0.0
        if k % every == 0 or left:
            rows.append([k * dt, max(-z, 0.0), fn])
        if left:
            v_out = v
            break
    table = np.array(rows)
    summary = {
        "law": params.law,
        "mass_kg": mass,
        "area_m2": area,
        "impact_velocity_mps": v_in,
        "rebound_velocity_mps": 0.0 if v_out is None else v_out,
        "restitution_measured": 0.0 if v_out is None else v_out / v_in,
        "max_penetration_m": float(table[:, 1].max()),
        "left_the_soil": v_out is not None,
    }
    if soil.law == "hunt_crossley":
        summary["restitution_stated"] = soil.restitution
    return SoilTest("drop", ["time_s", "penetration_m", "force_n"], table, summary)


def drawbar_pull(
    config,
    rate: float = 20.0,
    start: float | None = None,
    window: float = 0.5,
    travel: float = 0.1,
    max_time: float = 60.0,
    hitch_height: float = 0.0,
) -> SoilTest:
    """Drawbar-pull test (see the module docstring): the robot of ``config`` with its gait.

    Args:
        rate: N/s, growth of the backward load (shared equally by the blocks, at their centres of mass).
        start: s, when the load starts (default: 2 s after the gait's settle time, at least 1 s).
        window: s, the table's speeds and the traction are averaged over windows this long.
        travel: m, the robot has given way once it has lost this much ground against its unloaded
            course (its position at the load's start moving on at its unloaded speed); the test
            stops there.
        max_time: s, the longest the test runs.
        hitch_height: m above the ground plane, the height of the load's line of action (each block
            gets its share at its centre of mass with the moment that puts it there): 0, a drawbar at
            ground level, lets the feet slide before the robot tips over backwards.
    """
    from legsim.physics.simulation import Simulation

    sim_cfg = config.simulation.model_copy(update={"duration": max_time, "progress": False})
    cfg = config.model_copy(update={"simulation": sim_cfg})
    sim = Simulation(cfg)
    t0 = max(1.0, sim.gait.settle_time) + UNLOADED_TIME if start is None else start
    blocks = np.asarray(sim.robot.block_bodies)
    state: dict[str, Any] = {"t": [], "x": [], "load": [], "gave_way": None, "course": None}

    def hook(d) -> bool:
        t = float(d.time)
        load = max(0.0, rate * (t - t0))
        share = load / len(blocks)
        d.xfrc_applied[blocks, 0] = -share
        # moment about each block's centre of mass of its share acting at the hitch height
        d.xfrc_applied[blocks, 4] = (d.xipos[blocks, 2] - hitch_height) * share
        x = float(d.subtree_com[0, 0])
        state["t"].append(t)
        state["x"].append(x)
        state["load"].append(load)
        if load > 0.0 and state["course"] is None:  # the unloaded course: where it was going
            ts, xs = np.array(state["t"]), np.array(state["x"])
            before = ts >= t - UNLOADED_TIME
            v0 = float(np.polyfit(ts[before], xs[before], 1)[0]) if before.sum() > 2 else 0.0
            state["course"] = (t, x, v0)
        if state["course"] is not None:
            tc, xc, v0 = state["course"]
            if x - (xc + v0 * (t - tc)) < -travel:
                state["gave_way"] = t
                return False
        return True

    result = sim.run(hook=hook)
    t, x, load = np.array(state["t"]), np.array(state["x"]), np.array(state["load"])
    v0 = state["course"][2] if state["course"] is not None else 0.0
    k = max(1, int(round(window / 0.01)))
    rows = []
    for i in range(k, t.size, k):
        v = (x[i] - x[i - k]) / (t[i] - t[i - k])
        slip = 1.0 - v / v0 if abs(v0) > 1e-6 else math.nan
        rows.append([load[i - k // 2], v, slip, t[i]])
    table = np.array(rows) if rows else np.zeros((0, 4))
    # the largest traction the ground gave: the feet's horizontal forces (what acted) against the load
    traction = result.foot_force[..., 0].sum(axis=1)  # (the ground pushes the feet forwards)
    dt = float(result.time[1] - result.time[0]) if result.time.size > 1 else 1.0
    n_avg = max(1, int(round(window / dt)))  # averaged over a window: a stride's swings and impacts out
    smooth = np.convolve(traction, np.ones(n_avg) / n_avg, mode="valid")
    centre = result.time[n_avg // 2 : n_avg // 2 + smooth.size]
    loaded = centre >= t0
    max_pull = float(smooth[loaded].max()) if loaded.any() else 0.0
    weight = sim.robot.total_mass * cfg.simulation.gravity
    summary = {
        "law": cfg.ground.soil.law,
        "rate_N_per_s": rate,
        "hitch_height_m": hitch_height,
        "start_s": t0,
        "unloaded_speed_mps": v0,
        "gave_way_at_s": state["gave_way"],
        "gave_way": state["gave_way"] is not None,
        "max_drawbar_pull_N": max_pull,
        "max_drawbar_pull_per_weight": max_pull / weight,
        "weight_N": weight,
        "status": str(result.summary["status"]),
        "fell": bool(result.summary["fell"]),
    }
    return SoilTest("drawbar", ["load_N", "speed_mps", "slip_ratio", "time_s"], table, summary)

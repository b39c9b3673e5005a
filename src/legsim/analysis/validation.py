"""``legsim validate``: the physics checked from the saved files of real runs, in one report.

Each case runs what it needs (a trot, a drop, a standing robot, a soil test), saves it to disk
(``DIR/runs/CASE/``, the files a user gets), reads it back and checks it against a reference
that does not come from the code path that produced it: MuJoCo's kinematics and inverse
dynamics of the saved states, the pure soil laws of :mod:`legsim.physics.soil` (each tested
against its equation) on the saved positions and velocities, closed forms from the literature,
SciPy's ODE solver, Pinocchio's dynamics (where installed). A :class:`Case` holds what was
checked, the reference and its source, the measured value, the tolerance and whether it
passed (``None``: skipped, e.g. Pinocchio not installed).

The checks are split from the runs (``check_*`` functions take the run directories), so that a
deliberately broken file can be checked too: a validation that cannot fail is no validation.

:func:`validate` runs the suite (``quick``: shorter runs and no sweeps, about half a minute on
a 2-core machine; the full suite a few minutes); :func:`write_report` writes
``validation.json`` and ``validation.html`` (one self-contained page, plots inline).
"""

from __future__ import annotations

import base64
import html
import io
import json
import math
import time
from dataclasses import asdict, dataclass, field
from pathlib import Path

import mujoco
import numpy as np

from legsim._version import __version__
from legsim.analysis.soilfit import COLUMNS, read_data
from legsim.config import apply_overrides, config_from_dict, config_to_toml, load_config
from legsim.result import Result
from legsim.robots.model import build_model
from legsim.rundir import write_atomic

__all__ = [
    "Case",
    "validate",
    "write_report",
    "CASES",
    "check_momentum",
    "check_equations_of_motion",
    "check_passive_energy",
    "check_energy_balance",
    "check_resolution",
    "check_soil_law",
    "check_standing_weight",
    "check_slope",
    "check_convergence",
    "check_plate",
    "check_shear",
    "check_intrusion",
    "check_restitution",
    "check_drawbar",
    "check_pinocchio",
    "markdown",
    "mechanical_energy",
    "momentum_residual",
    "law_from_files",
]

STATE = mujoco.mjtState.mjSTATE_INTEGRATION
#: a strip of Wong's clay across the paper's soil (``examples/terrain_soft_patch.toml``'s)
CLAY_STRIP = {
    "ground": {"soil": {"regions": [{"name": "clay strip", "rectangle": [0.4, -1.5, 1.0, 1.5], "preset": "clay"}]}}
}
#: the figures the numerics cases compare, and the tolerance of each: 1 % for the run's means; its
#: peaks are one touchdown's maximum, which the reference itself knows to about 0.4 % (torque) and
#: 1 % (penetration) (benchmarks/resolution_sweep.py): 3 % for the peak torque, 5 % for the peak
#: penetration, which the default step resolves to 2.5 % on the paper's 7 s trot (the claim the
#: README makes) and not to 1 %: that needs 0.125 ms
FIGURES = {
    "distance_m": 0.01,
    "mean_forward_speed_mps": 0.01,
    "energy_per_distance_Jpm": 0.01,
    "min_body_height_m": 0.01,
    "peak_joint_torque_Nm": 0.03,
    "max_penetration_m": 0.05,
}


@dataclass
class Case:
    """One validation case.

    Attributes:
        name: short identifier.
        group: conservation, soil laws, closed forms, motion, numerics or independent library.
        checks: what it checks, in words.
        reference: the reference and its source.
        measured: the measured value (in ``unit``), the worst over the case.
        tolerance: the largest value that passes.
        unit: of ``measured`` and ``tolerance``.
        passed: ``measured <= tolerance`` (None: skipped).
        detail: further figures, or why it was skipped.
        seconds: wall time of the case.
        figure: a PNG of the case, base64 (or None).
    """

    name: str
    group: str
    checks: str
    reference: str
    measured: float
    tolerance: float
    unit: str
    passed: bool | None
    detail: str = ""
    seconds: float = 0.0
    figure: str | None = field(default=None, repr=False)


def _case(name, group, checks, reference, measured, tolerance, unit, detail="", figure=None) -> Case:
    measured = float(measured)
    return Case(
        name,
        group,
        checks,
        reference,
        measured,
        float(tolerance),
        unit,
        bool(math.isfinite(measured) and measured <= tolerance),
        detail,
        0.0,
        figure,
    )


# -- runs and files -------------------------------------------------------------------------------


def _config(overrides=(), base: dict | None = None):
    """legsim's defaults (the paper's robot and trot), with ``base`` (a nested dict) and ``overrides``."""

    if base is None:
        return load_config(None, ["simulation.progress=false", *overrides])
    data = apply_overrides(base, ["simulation.progress=false", *overrides])
    return config_from_dict(data, "legsim validate")


def _run(directory: Path, overrides=(), base: dict | None = None) -> Path:
    """Simulate the defaults with ``base`` and ``overrides`` and save the run in ``directory``."""
    from legsim.physics.simulation import simulate

    result = simulate(_config(overrides, base))
    result.save(directory)
    return directory


def _load(directory: Path):
    """(Result, resolved config, robot) of a saved run, from its files."""

    result = Result.load(directory)
    cfg = load_config(Path(directory) / "config.toml")
    return result, cfg, build_model(cfg)


def _png(fig) -> str:
    import matplotlib.pyplot as plt

    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=80)
    plt.close(fig)
    return base64.b64encode(buf.getvalue()).decode("ascii")


def _axes(title: str, xlabel: str, ylabel: str):
    import matplotlib

    if matplotlib.get_backend().lower() not in ("agg", "module://matplotlib_inline.backend_inline"):
        matplotlib.use("Agg", force=False)
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(5.2, 3.0))
    ax.set(title=title, xlabel=xlabel, ylabel=ylabel)
    ax.title.set_fontsize(9)
    ax.grid(alpha=0.3)
    return fig, ax


# -- conservation ---------------------------------------------------------------------------------


def momentum_residual(result, cfg, robot) -> np.ndarray:
    """(n - 1, 3) N s: each record interval's change of the centre of mass's momentum (MuJoCo's
    kinematics of the saved states) less the impulse of the saved mean foot forces and gravity."""
    m, d = robot.model, mujoco.MjData(robot.model)
    momentum = []
    for s in result.state:
        mujoco.mj_setState(m, d, s, STATE)
        mujoco.mj_forward(m, d)
        mujoco.mj_subtreeVel(m, d)
        momentum.append(robot.total_mass * d.subtree_linvel[robot.com_body].copy())
    h = float(np.median(np.diff(result.time)))
    gravity = np.array([0.0, 0.0, robot.total_mass * cfg.simulation.gravity])
    return np.diff(momentum, axis=0) - h * (result.foot_force[:-1].sum(axis=1) - gravity)


def check_momentum(directory: Path) -> Case:
    """Impulse of the foot forces plus gravity against the change of momentum, over the whole run."""
    result, cfg, robot = _load(directory)
    res = momentum_residual(result, cfg, robot)
    total = float(np.abs(res.sum(axis=0)).max())
    carried = float(robot.total_mass * np.abs(np.diff(result.com_pos[:, 0])).max() / np.median(np.diff(result.time)))
    fig, ax = _axes("momentum residual per interval", "time, s", "N s")
    ax.plot(result.time[1:], res)
    interval = cfg.simulation.record_interval
    return _case(
        f"momentum_{interval * 1e3:g}ms",
        "conservation",
        f"m dv_com = (sum of foot forces - m g) dt over each {interval * 1e3:g} ms record interval of a "
        f"{result.time[-1]:.1f} s trot: the worst interval",
        "Newton's second law; the velocity from MuJoCo's kinematics of the saved states",
        float(np.abs(res).max()),
        3e-3,
        "N s",
        f"summed over the run {total:.2e} N s; the robot carries about {carried:.1f} N s",
        _png(fig),
    )


def check_equations_of_motion(directory: Path) -> Case:
    """M(q_k) (v_k+1 - v_k) / h + c(q_k, v_k) = J^T F_soil + tau + spine springs and dampers at the
    step's end, on every recorded step (one sample per step)."""
    result, cfg, robot = _load(directory)
    m = robot.model
    d = mujoco.MjData(m)
    h = m.opt.timestep
    if abs(cfg.simulation.record_interval - h) > 1e-12:
        raise ValueError("the equations of motion need one sample per step (record_interval = timestep)")
    jac = np.zeros((3, m.nv))
    spine = [m.joint(n).id for n in robot.spine_names]
    worst, scale = 0.0, 0.0
    for i in range(result.time.size - 1):
        mujoco.mj_setState(m, d, result.state[i + 1], STATE)
        q1, v1 = d.qpos.copy(), d.qvel.copy()
        mujoco.mj_setState(m, d, result.state[i], STATE)
        mujoco.mj_forward(m, d)
        ma = np.zeros(m.nv)
        mujoco.mj_mulM(m, d, ma, (v1 - d.qvel) / h)
        f = np.zeros(m.nv)
        for leg, site in enumerate(robot.foot_sites):
            mujoco.mj_jacSite(m, d, jac, None, site)
            f += jac.T @ result.foot_force[i, leg]
        f[robot.joint_dof] += result.joint_torque[i]
        for j in spine:  # backward Euler: the spring at the step's end, the damper at its velocity
            a, qa = m.jnt_dofadr[j], m.jnt_qposadr[j]
            f[a] += -m.jnt_stiffness[j] * q1[qa] - m.dof_damping[a] * v1[a]
        worst = max(worst, float(np.abs(ma + d.qfrc_bias - f).max()))
        scale = max(scale, float(np.abs(f).max()))
    return _case(
        "equations_of_motion",
        "conservation",
        f"every step of a {result.time[-1]:.1f} s trot: M(q) dv/h + c = J^T F_soil + tau + spine forces",
        "MuJoCo's mass matrix and bias forces at the saved states; the saved acted forces and torques",
        worst,
        1e-4,
        "N or N m",
        f"against generalised forces up to {scale:.3g}",
    )


def _energies_of(m: mujoco.MjModel, d: mujoco.MjData, state: np.ndarray) -> None:
    """``d`` at the saved integration ``state``, with its kinematics and MuJoCo's energies
    (``d.energy``: potential, gravity and joint springs; kinetic)."""
    mujoco.mj_setState(m, d, state, STATE)
    mujoco.mj_kinematics(m, d)
    mujoco.mj_comPos(m, d)
    mujoco.mj_crb(m, d)
    mujoco.mj_energyPos(m, d)
    mujoco.mj_energyVel(m, d)


def mechanical_energy(result, cfg, robot) -> np.ndarray:
    """(n,) J: kinetic + gravity + spine springs (MuJoCo's energy of the saved states) + the paper soil's
    springs (from the saved feet and anchors) + the PD springs (saved angles and references)."""
    from legsim.physics.soil import SoilParams

    p = SoilParams.from_config(cfg.ground.soil, cfg.robot.legs.foot_radius)
    m, d = robot.model, mujoco.MjData(robot.model)
    kp = robot.gains.kp
    out = []
    for i, s in enumerate(result.state):
        _energies_of(m, d, s)
        feet = d.site_xpos[robot.foot_sites]
        inside = feet[:, 2] < 0
        soil = 0.5 * p.ky * feet[:, 2] ** 2 + 0.5 * p.kx * ((feet[:, :2] - result.soil_anchor[i]) ** 2).sum(axis=1)
        pd = 0.5 * (kp * (result.joint_angle[i] - result.joint_ref[i]) ** 2).sum()
        out.append(d.energy[0] + d.energy[1] + soil[inside].sum() + pd)
    return np.array(out)


def check_passive_energy(directory: Path) -> Case:
    """A passive drop's mechanical energy never rises."""
    result, cfg, robot = _load(directory)
    e = mechanical_energy(result, cfg, robot)
    rise = float(np.diff(e).max() / abs(e[0]))
    fig, ax = _axes("passive drop: mechanical energy", "time, s", "J")
    ax.plot(result.time, e)
    return _case(
        "passive_drop_energy",
        "conservation",
        "the robot dropped from 2 cm onto the paper's damped soil, joints held by PD springs: the total "
        "mechanical energy (kinetic, gravity, spine, PD and soil springs) never rises from step to step",
        "passivity: every spring and damper is integrated by backward Euler",
        rise,
        1e-9,
        "J per J (largest step-to-step rise)",
        f"dissipated {e[0] - e[-1]:.3g} J of {e[0]:.4g} J; feet landed: {bool(result.contact.any(axis=0).all())}",
        _png(fig),
    )


def check_energy_balance(directory: Path) -> Case:
    """The trot's energy balance step by step: the change of kinetic, gravity and spine-spring energy
    (MuJoCo's, of the saved states) is the joints' work, the soil forces' work, the spine dampers' and
    what the integrator takes, which must never be positive (one sample per step)."""
    result, cfg, robot = _load(directory)
    m = robot.model
    d = mujoco.MjData(m)
    h = m.opt.timestep
    energies, velocities = [], []
    for s in result.state:
        _energies_of(m, d, s)
        energies.append(d.energy[0] + d.energy[1])
        velocities.append(d.qvel.copy())
    energy, qvel = np.array(energies), np.array(velocities)
    joints = result.joint_power.sum(axis=1)[:-1] * h  # the acted torques times the steps' angle changes
    soil = (result.foot_force_step * result.foot_step_vel).sum(axis=(1, 2))[:-1] * h  # F . v_(k+1) h
    dofs = [m.jnt_dofadr[m.joint(n).id] for n in robot.spine_names]
    spine = -sum(m.dof_damping[a] * qvel[1:, a] ** 2 for a in dofs) * h
    integrator = np.diff(energy) - joints - soil - spine
    return _case(
        "energy_balance_trot",
        "conservation",
        f"every step of a {result.time[-1]:.1f} s trot: change of kinetic + gravity + spine-spring energy = "
        "joint work + soil work + spine damping + the integrator's share, which never creates energy",
        "the work-energy theorem; energies from MuJoCo's kinematics of the saved states, works from the "
        "saved acted torques, forces and velocities",
        float(integrator.max()),
        1e-6,
        "J (the integrator's largest step)",
        f"over the run: change {energy[-1] - energy[0]:.4f} J = joints {joints.sum():.4f} + soil "
        f"{soil.sum():.4f} + spine dampers {spine.sum():.4f} + integrator {integrator.sum():.4f} J",
    )


# -- the soil laws ----------------------------------------------------------------------------


def law_from_files(
    result, soils, h: float, ruts: bool = True, frames: tuple[np.ndarray, np.ndarray] | None = None
) -> np.ndarray:
    """(n, L, 3) N: each recorded step's soil force recomputed by the pure law
    (:func:`legsim.physics.soil.step_force`) from the saved positions and applied velocities, each foot
    on the soil the file says it stood on, the touchdown anchors, the stance's deepest sinkage and (with
    ``ruts``) the footprints carried from step to step as the law defines them; ``frames``: the signals
    ``soil_frame_origin``, ``soil_frame_axes`` on terrain (positions then in each foot's frame).
    ``result`` needs ``time``, ``foot_pos``, ``foot_step_vel`` and optionally ``soil_region``."""
    from legsim.physics.soil import step_force

    n, L = result.time.size, result.foot_pos.shape[1]
    region = getattr(result, "soil_region", None)
    region = np.zeros((n, L), dtype=int) if region is None else region
    out = np.zeros((n, L, 3))
    anchor = result.foot_pos[0, :, :2].copy()
    inside = np.zeros(L, bool)
    deepest = np.zeros(L)
    prints = np.full((L, 4), np.nan)
    for i in range(n):
        left = []
        for leg in range(L):
            frame = None if frames is None else (frames[0][i, leg : leg + 1], frames[1][i, leg : leg + 1])
            sf = step_force(
                result.foot_pos[i, leg : leg + 1],
                result.foot_step_vel[i, leg : leg + 1],
                anchor[leg : leg + 1],
                inside[leg : leg + 1],
                soils[region[i, leg]],
                h,
                deepest=deepest[leg : leg + 1],
                ruts=prints,
                frame=frame,
            )
            out[i, leg] = sf.force[0]
            if ruts and inside[leg] and not sf.ends_inside[0]:
                world = (
                    result.foot_pos[i, leg]
                    if frames is None
                    else frames[0][i, leg] + frames[1][i, leg] @ result.foot_pos[i, leg]
                )
                left.append((leg, *world, max(deepest[leg], sf.deepest[0])))
            anchor[leg], inside[leg], deepest[leg] = sf.next_anchor[0], sf.ends_inside[0], sf.deepest[0]
        for leg, x, y, z, dd in left:  # (committed with the step, after every foot's law)
            prints[leg] = (x, y, z, dd)
    return out


def check_soil_law(directory: Path, name: str) -> Case:
    """Every recorded step's acted soil force against the law recomputed from the files (sliding feet:
    on the Coulomb cone, in the trial's direction)."""
    from legsim.physics.contact import ATOL, RTOL, SLIDE_TOL
    from legsim.physics.soil import SoilParams

    result, cfg, _ = _load(directory)
    soils = [SoilParams.from_config(cfg.ground.soil, cfg.robot.legs.foot_radius)]
    soils += [SoilParams.from_config(g, cfg.robot.legs.foot_radius) for g in cfg.ground.soil.regions]
    expected = law_from_files(result, soils, cfg.simulation.timestep)
    f = result.foot_force_step
    held_free = (np.abs(f).max(axis=2) == 0) & (result.foot_pos[..., 2] >= 0)
    scale = float(np.abs(expected[~held_free]).max()) if (~held_free).any() else 0.0
    # in units of the contact's tolerance on each component: ATOL + RTOL |law|
    error = (np.abs(f - expected) / (ATOL + RTOL * np.abs(expected))).max(axis=2)
    mu = cfg.ground.soil.friction if soils[0].law not in ("bekker", "rft") else None
    detail = ""
    if mu is not None:
        size, cap = np.hypot(f[..., 0], f[..., 1]), np.hypot(expected[..., 0], expected[..., 1])
        slide = result.sliding & result.soil_exact[:, None] & (cap > 1e-3)
        # sliding: the trial returned onto the cone, within SLIDE_TOL below it, never above it
        on_cone = np.zeros_like(error)
        bound = mu * np.maximum(f[..., 2], 0.0)
        below = (1 - SLIDE_TOL) * cap - size  # a sliding foot's force: on the cone, at most SLIDE_TOL below
        on_cone[slide] = np.maximum(below[slide], 0.0) / (ATOL + RTOL * cap[slide])
        above = np.maximum(size - bound, 0.0) / (ATOL + RTOL * bound)  # never above it
        normal = np.abs(f[..., 2] - expected[..., 2]) / (ATOL + RTOL * np.abs(expected[..., 2]))
        # and in the trial's direction (to 1e-4 of a unit vector)
        turn = np.zeros_like(error)
        u = f[..., :2][slide] / np.maximum(size[slide], 1e-300)[:, None]
        w = expected[..., :2][slide] / cap[slide][:, None]
        turn[slide] = np.linalg.norm(u - w, axis=1) / 1e-4
        error = np.where(slide, np.maximum(np.maximum(on_cone, normal), turn), error)
        error = np.maximum(error, above)
        detail = (
            f"{int(slide.sum())} sliding foot-steps on the cone (mu = {mu}), in the trial's direction to "
            f"{turn.max() * 1e-4:.1e}; "
        )
    error = np.where(held_free, 0.0, error)
    worst = float(error.max())
    detail += (
        f"{int(held_free.sum())} foot-steps held free above the surface at a touchdown (no force); "
        f"largest force {scale:.4g} N; inexact steps: {int((~result.soil_exact).sum())}"
    )
    law = soils[0].law if not cfg.ground.soil.regions else "+".join(sorted({s.law for s in soils}))
    limits = soils[0].t_limit != (-math.inf, math.inf) or soils[0].n_limit != (0.0, math.inf)
    return _case(
        f"law_{name}",
        "soil laws",
        f"every step of a {result.time[-1]:.1f} s trot on the {law} law"
        + (" with a Coulomb bound" if mu is not None else "")
        + (
            f" saturated at {list(soils[0].t_limit)} N (tangential), {list(soils[0].n_limit)} N (normal)"
            if limits
            else ""
        )
        + ": the force that acted is the law at the positions and velocities of the files",
        "the pure law (legsim.physics.soil.step_force, tested against its equation) on the saved "
        "signals, anchors and ruts carried along",
        worst,
        1.0,
        "of the contact's tolerance (1e-5 N + 1e-6 of the force)",
        detail,
    )


# -- closed forms and motion ------------------------------------------------------------------


def check_plate(directory: Path, preset: str) -> Case:
    """The plate test's first loading against Bekker's p = (k_c / b + k_phi) z^n with Wong's constants."""
    from legsim.soils import LAW_PRESETS

    c = LAW_PRESETS[preset]
    t = read_data(directory / "plate.csv", ("width_m", "sinkage_m", "pressure_pa", "branch"))
    first = t["branch"] == 0
    b, z, p = t["width_m"][first], t["sinkage_m"][first], t["pressure_pa"][first]
    closed = (c["k_c"] / b + c["k_phi"]) * z ** c["sinkage_exponent"]
    worst = float(np.abs(p - closed).max() / closed.max())
    fig, ax = _axes(f"plate sinkage, {preset}", "sinkage, mm", "pressure, kPa")
    for w in np.unique(b):
        sel = b == w
        ax.plot(z[sel] * 1e3, p[sel] / 1e3, "o", ms=2, label=f"legsim, b = {w * 100:.0f} cm")
        ax.plot(z[sel] * 1e3, closed[sel] / 1e3, "k-", lw=0.8)
    ax.legend(fontsize=7)
    return _case(
        f"bekker_plate_{preset}",
        "closed forms",
        f"plate sinkage of {preset} at plate sizes b = {', '.join(f'{w:g}' for w in np.unique(b))} m "
        "(legsim soiltest): the pressure at each sinkage",
        f"Bekker p = (k_c / b + k_phi) z^n with k_c = {c['k_c']:g}, k_phi = {c['k_phi']:g}, "
        f"n = {c['sinkage_exponent']:g} (Wong, Theory of Ground Vehicles, 2008, Table 2.3)",
        worst,
        1e-6,
        "of the largest pressure",
        figure=_png(fig),
    )


def check_shear(directory: Path, preset: str) -> Case:
    """The shear test against Janosi and Hanamoto's (c + sigma tan phi)(1 - exp(-j / K))."""
    from legsim.soils import LAW_PRESETS

    c = LAW_PRESETS[preset]
    t = read_data(directory / "shear.csv", COLUMNS["shear"])
    sigma, j, tau = t["normal_pressure_pa"], t["shear_displacement_m"], t["shear_stress_pa"]
    closed = (c["cohesion"] + sigma * math.tan(math.radians(c["friction_angle"]))) * (
        1 - np.exp(-j / c["shear_modulus"])
    )
    worst = float(np.abs(tau - closed).max() / closed.max())
    return _case(
        f"janosi_shear_{preset}",
        "closed forms",
        f"shear stress against displacement of {preset} at {len(np.unique(sigma.round(3)))} normal "
        "pressures (legsim soiltest)",
        f"Janosi-Hanamoto (c + sigma tan phi)(1 - exp(-j / K)), c = {c['cohesion']:g} Pa, phi = "
        f"{c['friction_angle']:g} deg, K = {c['shear_modulus']:g} m (Wong 2008)",
        worst,
        1e-6,
        "of the largest stress",
    )


def check_intrusion(directory: Path) -> Case:
    """A plate pressed down into RFT soil: F = zeta A z."""
    t = read_data(directory / "intrusion.csv", COLUMNS["intrusion"])
    meta = json.loads((directory / "intrusion.json").read_text())
    zeta, area = meta["rft_zeta"], meta["area_m2"]
    closed = zeta * area * t["depth_m"]
    worst = float(np.abs(t["force_n"] - closed).max() / closed.max())
    return _case(
        "rft_intrusion",
        "closed forms",
        "a horizontal plate pressed straight down into the rft law's medium (legsim soiltest intrusion)",
        f"resistive force theory: F = zeta A z, zeta = {zeta:g} N/m^3 (Li, Zhang and Goldman, Science 2013)",
        worst,
        1e-6,
        "of the largest force",
    )


def _hunt_crossley_ode(k, n, alpha, mass, v0, g, area_unused=None) -> float:
    """Rebound over impact speed of a mass meeting F = k d^n (1 + alpha dd/dt) (>= 0) under gravity,
    by SciPy's solve_ivp (tolerances 1e-11)."""
    from scipy.integrate import solve_ivp

    def rhs(_, y):
        d, dd = y
        f = max(0.0, k * max(d, 0.0) ** n * (1 + alpha * dd))
        return [dd, g - f / mass]

    def leaves(t, y):
        return y[0] if t > 1e-7 else 1.0

    leaves.terminal, leaves.direction = True, -1  # type: ignore[attr-defined]
    sol = solve_ivp(rhs, (0.0, 2.0), [0.0, v0], events=leaves, rtol=1e-11, atol=1e-15)
    return float(-sol.y[1, -1] / v0)


def check_restitution(directory: Path) -> Case:
    """The drop test's restitution against the Hunt-Crossley ODE's, and the stated e."""
    from legsim.physics.soil import hunt_crossley_alpha

    meta = json.loads((directory / "drop.json").read_text())
    cfg = load_config(directory / "config.toml")
    s = cfg.ground.soil
    alpha = hunt_crossley_alpha(s.restitution, s.impact_velocity)
    ode = _hunt_crossley_ode(
        s.contact_stiffness,
        s.contact_exponent,
        alpha,
        meta["mass_kg"],
        meta["impact_velocity_mps"],
        cfg.simulation.gravity,
    )
    measured = meta["restitution_measured"]
    return _case(
        "hunt_crossley_restitution",
        "closed forms",
        f"a {meta['mass_kg']:g} kg plate dropped at {meta['impact_velocity_mps']:g} m/s on the hunt_crossley "
        "law (legsim soiltest drop): rebound over impact speed",
        f"the same impact solved by SciPy's solve_ivp: e = {ode:.5f} (stated e = {s.restitution:g}: Hunt and "
        "Crossley's alpha = 3 (1 - e) / (2 v) is their small-loss approximation, and gravity acts)",
        abs(measured - ode) / ode,
        2e-3,
        "relative",
        f"measured {measured:.5f}",
    )


def check_standing_weight(directory: Path) -> Case:
    """A standing robot's feet carry its weight."""
    result, cfg, robot = _load(directory)
    late = result.time > result.time[-1] - 0.5
    load = float(result.foot_force[late][..., 2].sum(axis=1).mean())
    weight = robot.total_mass * cfg.simulation.gravity
    return _case(
        "standing_weight",
        "closed forms",
        "the robot standing on the paper's soil: the feet's normal forces over the last 0.5 s",
        f"its weight m g = {weight:.3f} N (m from the model, {robot.total_mass:.4f} kg)",
        abs(load - weight) / weight,
        1e-3,
        "relative",
        f"the feet carry {load:.3f} N",
    )


def check_drawbar(directory: Path) -> Case:
    """The standing robot pulled at ground level on a Coulomb-bounded soil gives way at mu W."""
    meta = json.loads((directory / "drawbar.json").read_text())

    mu = load_config(directory / "config.toml").ground.soil.friction
    ratio = meta["max_drawbar_pull_per_weight"]
    return _case(
        "drawbar_pull",
        "closed forms",
        "the standing robot pulled backwards at ground level by a growing load until it slides (legsim "
        "soiltest drawbar): the largest pull its feet's forces gave",
        f"Coulomb: mu W, mu = {mu}",
        abs(ratio - mu) / mu,
        0.02,
        "relative",
        f"{meta['max_drawbar_pull_N']:.2f} N = {ratio:.4f} W; gave way: {meta['gave_way']}",
    )


def check_slope(directory: Path) -> Case:
    """A standing robot on a slope with a Coulomb-bounded soil: it slides at g (sin - mu cos) when
    tan theta > mu and holds when tan theta < mu."""
    result, cfg, _ = _load(directory)
    theta = math.radians(cfg.ground.terrain.slope_deg)
    mu, g = cfg.ground.soil.friction, cfg.simulation.gravity
    t, x = result.time, result.com_pos[:, 0]
    window = (t > 1.0) & (t <= t[-1])
    accel = 2 * np.polyfit(t[window], x[window], 2)[0] / math.cos(theta)  # along the slope, + up
    if math.tan(theta) > mu:
        closed = -g * (math.sin(theta) - mu * math.cos(theta))
        return _case(
            "slope_slides",
            "motion",
            f"standing on a {math.degrees(theta):g} deg slope, mu = {mu} < tan theta: the centre of mass's "
            "acceleration along the slope from 1 s on",
            f"a block on an incline: a = g (sin theta - mu cos theta) = {-closed:.4f} m/s^2 down",
            abs(accel - closed) / abs(closed),
            0.01,
            "relative",
            f"measured {-accel:.4f} m/s^2 down; all feet sliding: {bool(result.sliding[window].all())}",
        )
    return _case(
        "slope_holds",
        "motion",
        f"standing on a {math.degrees(theta):g} deg slope, mu = {mu} > tan theta: it holds",
        "a block on an incline holds when tan theta < mu: no acceleration",
        abs(accel),
        0.02,
        "m/s^2",
        f"feet sliding in the window: {int(result.sliding[window].sum())}",
    )


# -- numerics ------------------------------------------------------------------------------------------


def check_convergence(default_dir: Path, fine_dir: Path, label: str = "trot") -> list[Case]:
    """Each headline figure at the default step against the same run at a step 8 times smaller."""

    s, ref = Result.load(default_dir).summary, Result.load(fine_dir).summary
    dt, dt_ref = (load_config(p / "config.toml").simulation.timestep for p in (default_dir, fine_dir))
    cases = []
    for key, tol in FIGURES.items():
        err = abs(s[key] - ref[key]) / abs(ref[key]) if ref[key] else 0.0
        kind = f"a peak, one touchdown's maximum: {100 * tol:g} %" if tol > 0.01 else "1 %"
        cases.append(
            _case(
                f"convergence_{label}_{key}",
                "numerics",
                f"{key} of the {label} ({s['duration_s']:.1f} s) at the default step, {dt * 1e3:g} ms",
                f"the same run at {dt_ref * 1e3:g} ms: {ref[key]:.6g} (tolerance {kind})",
                err,
                tol,
                "relative",
                f"{s[key]:.6g} at {dt * 1e3:g} ms; soil omega h {s['soil_step_resolution']:.3f}",
            )
        )
    return cases


def check_resolution(pairs: list[tuple[Path, Path]], refused_dir: Path) -> Case:
    """Every soil the resolution check accepts keeps each headline figure within its tolerance of the
    small-step run; a soil the sweep found unresolved is refused."""

    worst, where, rows = 0.0, "", []
    for default_dir, fine_dir in pairs:
        s, ref = Result.load(default_dir).summary, Result.load(fine_dir).summary
        for key, tol in FIGURES.items():
            err = abs(s[key] - ref[key]) / abs(ref[key]) if ref[key] else 0.0
            if err / tol > worst:
                worst, where = err / tol, f"{key} at omega h {s['soil_step_resolution']:.3f} ({100 * err:.2f} %)"
        rows.append(f"{s['soil_step_resolution']:.3f}")
    refused = Result.load(refused_dir).summary
    ok_refused = refused["status"] == "unresolved"
    return _case(
        "resolution_check_conservative",
        "numerics",
        f"soils the resolution check accepts (omega h = {', '.join(rows)} at the default step): each figure "
        "within its tolerance (1 % means, 3 % peak torque, 5 % peak penetration) of the run at an 8 times smaller step; and the soil "
        f"of omega h {refused['soil_step_resolution']:.3f} is refused",
        "the small-step runs; benchmarks/resolution_sweep.py",
        worst if ok_refused else math.inf,
        1.0,
        "of the tolerance (worst figure)",
        f"worst: {where}; the stiffer soil's status: {refused['status']}",
    )


# -- an independent rigid-body library --------------------------------------------------------------


def _pinocchio_model(m: mujoco.MjModel):
    """A Pinocchio model of MuJoCo's compiled tree (bodies' poses and inertias, hinge axes and anchors,
    the free joint): the same parameters, Pinocchio's own algorithms. Returns (model, dof map: for
    each Pinocchio velocity index the MuJoCo dof)."""
    import pinocchio as pin

    model = pin.Model()
    model.gravity.linear = np.asarray(m.opt.gravity)
    joint_of = {0: 0}  # MuJoCo body -> Pinocchio joint carrying it
    frame_of = {0: pin.SE3.Identity()}  # MuJoCo body frame relative to that joint's frame
    dof_map = []
    for b in range(1, m.nbody):
        parent = int(m.body_parentid[b])
        quat = m.body_quat[b]
        local = pin.SE3(pin.Quaternion(quat[0], quat[1], quat[2], quat[3]).toRotationMatrix(), m.body_pos[b].copy())
        placement = frame_of[parent] * local
        joint = joint_of[parent]
        for j in range(m.body_jntadr[b], m.body_jntadr[b] + m.body_jntnum[b]):
            kind = m.jnt_type[j]
            if kind == mujoco.mjtJoint.mjJNT_FREE:
                joint = model.addJoint(joint, pin.JointModelFreeFlyer(), placement, f"free_{j}")
                placement = pin.SE3.Identity()
                dof_map += list(range(m.jnt_dofadr[j], m.jnt_dofadr[j] + 6))
            elif kind == mujoco.mjtJoint.mjJNT_HINGE:
                anchor = pin.SE3(np.eye(3), m.jnt_pos[j].copy())
                joint = model.addJoint(
                    joint, pin.JointModelRevoluteUnaligned(m.jnt_axis[j].copy()), placement * anchor, f"hinge_{j}"
                )
                placement = anchor.inverse()
                dof_map.append(int(m.jnt_dofadr[j]))
            else:
                raise ValueError(f"joint type {kind} is not mapped to Pinocchio")
        iq = m.body_iquat[b]
        inertia = pin.Inertia(
            float(m.body_mass[b]),
            m.body_ipos[b].copy(),
            pin.Quaternion(iq[0], iq[1], iq[2], iq[3]).toRotationMatrix()
            @ np.diag(m.body_inertia[b])
            @ pin.Quaternion(iq[0], iq[1], iq[2], iq[3]).toRotationMatrix().T,
        )
        model.appendBodyToJoint(joint, inertia, placement)
        joint_of[b], frame_of[b] = joint, placement
    return model, np.array(dof_map)


def check_pinocchio(directory: Path, samples: int = 20) -> Case:
    """Inverse dynamics of the saved states: MuJoCo's M(q) a + c(q, v) (its mass matrix and bias forces)
    against Pinocchio's RNEA on a model of the same bodies, with random accelerations."""
    try:
        import pinocchio as pin
    except ImportError:
        return Case(
            "inverse_dynamics_pinocchio",
            "independent library",
            "inverse dynamics against Pinocchio",
            "Pinocchio's RNEA",
            math.nan,
            1e-6,
            "relative",
            None,
            "skipped: Pinocchio is not installed (pip install 'legsim[validate]', package pin)",
        )
    result, cfg, robot = _load(directory)
    m = robot.model
    model, dof_map = _pinocchio_model(m)
    data = model.createData()
    d = mujoco.MjData(m)
    rng = np.random.default_rng(0)
    worst, scale = 0.0, 0.0
    free = m.jnt_type[0] == mujoco.mjtJoint.mjJNT_FREE
    for i in np.linspace(0, result.time.size - 1, samples).astype(int):
        mujoco.mj_setState(m, d, result.state[i], STATE)
        qacc = rng.normal(0.0, 5.0, m.nv)
        mujoco.mj_forward(m, d)
        tau_mj = np.zeros(m.nv)  # MuJoCo's M(q) a + c(q, v): its mass matrix and bias forces
        mujoco.mj_mulM(m, d, tau_mj, qacc)
        tau_mj += d.qfrc_bias
        q = np.zeros(model.nq)
        k = 0
        for j in range(m.njnt):
            qa = m.jnt_qposadr[j]
            if m.jnt_type[j] == mujoco.mjtJoint.mjJNT_FREE:
                w, x, y, z = d.qpos[qa + 3 : qa + 7]
                q[k : k + 7] = [*d.qpos[qa : qa + 3], x, y, z, w]
                k += 7
            else:
                q[k] = d.qpos[qa]
                k += 1
        v, a = d.qvel[dof_map].copy(), qacc[dof_map].copy()
        if free:  # MuJoCo's free joint: linear velocity in the world frame; Pinocchio's: in the body's
            R = pin.Quaternion(q[6], q[3], q[4], q[5]).toRotationMatrix()
            v[:3] = R.T @ d.qvel[:3]
            a[:3] = R.T @ qacc[:3] - np.cross(v[3:6], v[:3])
        tau = pin.rnea(model, data, q, v, a).copy()
        if free:
            tau[:3] = R @ tau[:3]  # the local force back to MuJoCo's world-framed one
        worst = max(worst, float(np.abs(tau - tau_mj[dof_map]).max()))
        scale = max(scale, float(np.abs(tau_mj).max()))
    return _case(
        "inverse_dynamics_pinocchio",
        "independent library",
        f"inverse dynamics at {samples} saved states of the trot with random accelerations: MuJoCo's "
        "(legsim's model) against Pinocchio's RNEA on the same bodies and joints",
        f"Pinocchio {pin.__version__}, rnea",
        worst / scale,
        1e-9,
        "of the largest generalised force",
        f"largest {scale:.4g}",
    )


# -- the suite ------------------------------------------------------------------------------------


#: the cases and what each needs: name -> (quick too, builder); each builder runs into a directory
#: and returns its cases
def _momentum(out, quick):
    T = 1.0 if quick else 3.0
    return [
        check_momentum(
            _run(out / f"momentum_{ri * 1e3:g}ms", [f"simulation.duration={T}", f"simulation.record_interval={ri}"])
        )
        for ri in (0.0005, 0.002, 0.005)
    ]


def _eom(out, quick):
    T = 0.5 if quick else 1.0
    run = _run(out / "eom", [f"simulation.duration={T}", "simulation.record_interval=0.0005"])
    return [check_equations_of_motion(run), check_energy_balance(run)]


def _energy(out, quick):
    return [
        check_passive_energy(
            _run(
                out / "passive_drop",
                [
                    "gait.type=stand",
                    "simulation.initial_clearance=0.02",
                    "simulation.duration=0.4",
                    "simulation.record_interval=0.0005",
                ],
            )
        )
    ]


LAWS = {
    "paper": [],
    "saturated": ["ground.soil.tangential_limit=[-100, 100]", "ground.soil.normal_limit=[0, 300]"],
    "coulomb": ["ground.soil.friction=0.5"],
    "hunt_crossley": ["ground.soil.law=hunt_crossley"],
    "bekker_clay": ["ground.soil.preset=clay"],
    "rft": ["ground.soil.law=rft", "ground.soil.rft_zeta=1e7"],
    "soil_regions": None,
}


def _laws(out, quick):
    T = 0.6 if quick else 1.5
    cases = []
    for name, over in LAWS.items():
        common = [f"simulation.duration={T}", "simulation.record_interval=0.0005"]
        if over is None:  # a strip of clay on the paper's soil: each foot on the soil it stands on
            if quick:
                continue
            cases.append(
                check_soil_law(
                    _run(
                        out / f"law_{name}",
                        ["simulation.duration=2.5", "simulation.record_interval=0.0005"],
                        CLAY_STRIP,
                    ),
                    name,
                )
            )
            continue
        cases.append(check_soil_law(_run(out / f"law_{name}", [*common, *over]), name))
    return cases


def _soiltest(out, name, test, overrides, **kw):
    from legsim.analysis import soiltest as st

    cfg = load_config(None, list(overrides))
    d = out / name
    d.mkdir(parents=True, exist_ok=True)
    {
        "plate": st.plate_sinkage,
        "shear": st.shear_test,
        "intrusion": st.intrusion_test,
        "drop": st.drop_test,
        "drawbar": st.drawbar_pull,
    }[test](cfg, **kw).save(d)
    (d / "config.toml").write_text(config_to_toml(cfg))
    return d


def _closed(out, quick):
    cases = [
        check_plate(_soiltest(out, f"plate_{p}", "plate", [f"ground.soil.preset={p}"], widths=(0.05, 0.1)), p)
        for p in (("clay",) if quick else ("dry_sand", "clay", "snow"))
    ]
    cases.append(check_shear(_soiltest(out, "shear_clay", "shear", ["ground.soil.preset=clay"]), "clay"))
    cases.append(
        check_intrusion(_soiltest(out, "intrusion", "intrusion", ["ground.soil.law=rft", "ground.soil.rft_zeta=2e6"]))
    )
    cases.append(
        check_restitution(
            _soiltest(out, "plate_drop", "drop", ["ground.soil.law=hunt_crossley", "ground.soil.restitution=0.9"])
        )
    )
    cases.append(check_standing_weight(_run(out / "stand", ["gait.type=stand", "simulation.duration=2"])))
    if not quick:
        cases.append(
            check_drawbar(
                _soiltest(
                    out,
                    "drawbar",
                    "drawbar",
                    ["gait.type=stand", "ground.soil.friction=0.3", "simulation.progress=false"],
                    rate=50,
                )
            )
        )
    return cases


def _motion(out, quick):
    slope = ["gait.type=stand", "ground.terrain.type=slope", "ground.terrain.slope_deg=10", "simulation.duration=2"]
    return [check_slope(_run(out / f"slope_mu_{mu}", [*slope, f"ground.soil.friction={mu}"])) for mu in (0.12, 0.25)]


def _numerics(out, quick):
    T = 7.0  # the paper's trot, the run whose figures the README gives
    dt = _config().simulation.timestep
    coarse = _run(out / "convergence_default", [f"simulation.duration={T}"])
    fine = _run(out / "convergence_fine", [f"simulation.duration={T}", f"simulation.timestep={dt / 8}"])
    cases = check_convergence(coarse, fine)
    if not quick:
        pairs = []
        for k in (3e5, 6e5, 9e5):
            soil = [f"ground.soil.normal_stiffness={k}", f"ground.soil.tangential_stiffness={k}"]
            pairs.append(
                (
                    _run(out / f"resolution_{k:g}", soil),
                    _run(out / f"resolution_{k:g}_fine", [*soil, f"simulation.timestep={dt / 8}"]),
                )
            )
        refused = _run(
            out / "resolution_refused",
            ["ground.soil.normal_stiffness=1.23e6", "ground.soil.tangential_stiffness=1.23e6"],
        )
        cases.append(check_resolution(pairs, refused))
    return cases


def _independent(out, quick):
    return [check_pinocchio(_run(out / "pinocchio", ["simulation.duration=1"]))]


CASES = {
    "conservation": (_momentum, _eom, _energy),
    "soil laws": (_laws,),
    "closed forms": (_closed,),
    "motion": (_motion,),
    "numerics": (_numerics,),
    "independent library": (_independent,),
}


def validate(out: str | Path, quick: bool = False, progress=None) -> list[Case]:
    """Run the suite; each run's files go to ``out/runs``. ``progress(case)`` is called after each case."""
    runs = Path(out) / "runs"
    runs.mkdir(parents=True, exist_ok=True)
    cases = []
    for builders in CASES.values():
        for build in builders:
            t0 = time.perf_counter()
            got = build(runs, quick)
            for c in got:
                c.seconds = (time.perf_counter() - t0) / len(got)
                cases.append(c)
                if progress is not None:
                    progress(c)
    return cases


def markdown(cases: list[Case]) -> str:
    """The cases as a Markdown table (``validation.md``; the README's table)."""
    lines = ["| group | case | measured | tolerance | unit | verdict |", "|---|---|---|---|---|---|"]
    for c in cases:
        verdict = {True: "pass", False: "**FAIL**", None: "skipped"}[c.passed]
        lines.append(f"| {c.group} | `{c.name}` | {c.measured:.4g} | {c.tolerance:.3g} | {c.unit} | {verdict} |")
    return "\n".join(lines) + "\n"


def write_report(cases: list[Case], out: str | Path, quick: bool = False) -> tuple[Path, Path]:
    """Write ``validation.json``, ``validation.html`` and ``validation.md`` (the table) into ``out``,
    atomically; returns the first two."""

    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    passed = all(c.passed is not False for c in cases)
    head = {
        "legsim": __version__,
        "mujoco": mujoco.__version__,
        "quick": quick,
        "passed": passed,
        "cases": len(cases),
        "failed": [c.name for c in cases if c.passed is False],
        "skipped": [c.name for c in cases if c.passed is None],
    }
    data = {**head, "results": [{k: v for k, v in asdict(c).items() if k != "figure"} for c in cases]}
    json_path, html_path = out / "validation.json", out / "validation.html"
    write_atomic(json_path, lambda f: json.dump(data, f, indent=2, allow_nan=True))
    write_atomic(html_path, lambda f: f.write(_html(cases, head)))
    write_atomic(out / "validation.md", lambda f: f.write(markdown(cases)))
    return json_path, html_path


def _html(cases: list[Case], head: dict) -> str:
    e = html.escape
    rows = []
    for c in cases:
        verdict = {True: "pass", False: "FAIL", None: "skipped"}[c.passed]
        rows.append(
            f"<tr class='{verdict.lower()}'><td>{e(c.group)}</td><td><b>{e(c.name)}</b><br>{e(c.checks)}</td>"
            f"<td>{e(c.reference)}</td><td>{c.measured:.4g}</td><td>{c.tolerance:.3g}</td><td>{e(c.unit)}</td>"
            f"<td>{verdict}</td><td>{e(c.detail)}</td></tr>"
        )
    figures = "".join(
        f"<figure><img src='data:image/png;base64,{c.figure}' alt='{e(c.name)}'><figcaption>"
        f"{e(c.name)}</figcaption></figure>"
        for c in cases
        if c.figure
    )
    summary = "every case passed" if head["passed"] else f"FAILED: {', '.join(head['failed'])}"
    return f"""<!doctype html><html><head><meta charset="utf-8"><title>legsim validation</title>
<style>body{{font-family:sans-serif;margin:2em;max-width:1400px}}table{{border-collapse:collapse;font-size:13px}}
td,th{{border:1px solid #ccc;padding:4px;vertical-align:top}}tr.pass td:nth-child(7){{color:#070}}
tr.fail td{{background:#fdd}}tr.skipped td:nth-child(7){{color:#888}}figure{{display:inline-block;margin:6px}}
img{{max-width:420px}}</style></head><body>
<h1>legsim validation</h1>
<p>legsim {e(head["legsim"])}, MuJoCo {e(head["mujoco"])}{", quick suite" if head["quick"] else ""}: {len(cases)}
cases, {e(summary)}{"; skipped: " + e(", ".join(head["skipped"])) if head["skipped"] else ""}.
Each case is computed from the saved files of a real run (the runs are beside this page, in runs/).</p>
<table><tr><th>group</th><th>case</th><th>reference and source</th><th>measured</th><th>tolerance</th><th>unit</th>
<th>verdict</th><th>detail</th></tr>
{"".join(rows)}</table>
<h2>Figures</h2>{figures}
</body></html>"""

"""Plots of a run, from its :class:`~legsim.result.Result` only (no model, no re-simulation).

Each function takes a Result and returns a ``matplotlib.figure.Figure`` with a title,
axis units and a legend. :func:`plot_all` draws them all and optionally writes them.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

__all__ = ["FIGURES", "OPTIONAL", "plot_all", "save_figures"]


def _figure(rows: int, title: str, height: float = 2.2):
    from matplotlib.figure import Figure

    fig = Figure(figsize=(9, 0.6 + height * rows), layout="constrained")
    axes = fig.subplots(rows, 1, sharex=True, squeeze=False)[:, 0]
    fig.suptitle(title)
    axes[-1].set_xlabel("time [s]")
    return fig, axes


def _legs(result) -> int:
    return result.foot_pos.shape[1]


def _hips_and_knees(result, title: str, values, unit_label: str, reference=None):
    """A panel per joint role (hips, knees, and abductions on three-joint legs), one line per
    joint (dashed: ``reference``)."""
    from legsim.robots.kinematics import joint_role

    roles = [r for r in ("hip", "knee", "abd") if any(joint_role(n) == r for n in result.joint_names)]
    fig, axes = _figure(len(roles), title)
    for k, name in enumerate(result.joint_names):
        ax = axes[roles.index(joint_role(name))]
        line = ax.plot(result.time, values[:, k], label=name)[0]
        if reference is not None:
            ax.plot(result.time, reference[:, k], "--", color=line.get_color(), lw=0.9)
    for ax, kind in zip(axes, [{"abd": "abduction"}.get(r, r) for r in roles]):
        ax.set_ylabel(f"{kind} {unit_label}")
        ax.legend(ncol=4, fontsize="small", loc="upper right")
    return fig


def tracking(result):
    """Reference vs actual angle of every leg joint."""
    return _hips_and_knees(
        result,
        "Joint tracking: reference (dashed) and actual angle",
        result.joint_angle,
        "angle [rad]",
        reference=result.joint_ref,
    )


def torques(result):
    """Joint torques."""
    return _hips_and_knees(result, "Joint torques", result.joint_torque, "torque [N m]")


def contact_forces(result):
    """Normal and tangential ground reaction per foot."""
    fig, axes = _figure(2, "Ground reaction per foot")
    f = result.foot_force
    for leg in range(_legs(result)):
        axes[0].plot(result.time, f[:, leg, 2], label=f"foot {leg + 1}")
        axes[1].plot(result.time, np.hypot(f[:, leg, 0], f[:, leg, 1]), label=f"foot {leg + 1}")
    axes[0].set_ylabel("normal force [N]")
    axes[1].set_ylabel("tangential force |F_t| [N]")
    for ax in axes:
        ax.legend(ncol=4, fontsize="small", loc="upper right")
    return fig


def penetration(result):
    """Soil deformation (foot depth below the ground) per foot."""
    fig, axes = _figure(1, "Soil deformation under each foot")
    for leg in range(_legs(result)):
        axes[0].plot(result.time, 1e3 * result.foot_penetration[:, leg], label=f"foot {leg + 1}")
    axes[0].set_ylabel("penetration [mm]")
    axes[0].legend(ncol=4, fontsize="small", loc="upper right")
    return fig


def trajectory(result):
    """Centre-of-mass path seen from above, and trunk height over time."""
    from matplotlib.figure import Figure

    fig = Figure(figsize=(9, 6), layout="constrained")
    top, side = fig.subplots(2, 1)
    fig.suptitle("Centre of mass")
    top.plot(result.com_pos[:, 0], result.com_pos[:, 1], label="centre of mass")
    top.plot(result.com_pos[0, 0], result.com_pos[0, 1], "o", label="start")
    top.set_xlabel("x (forward) [m]")
    top.set_ylabel("y (left) [m]")
    top.set_aspect("equal", adjustable="datalim")
    top.legend(fontsize="small")
    side.plot(result.time, result.com_pos[:, 2], label="centre of mass height")
    side.plot(result.time, result.trunk_height, label="trunk height (block centres)")
    side.set_xlabel("time [s]")
    side.set_ylabel("height [m]")
    side.legend(fontsize="small")
    return fig


def attitude(result):
    """Roll and pitch of block 1."""
    from legsim.analysis.metrics import roll_pitch

    roll, pitch = roll_pitch(result.base_quat)
    fig, axes = _figure(1, "Trunk attitude (block 1)")
    axes[0].plot(result.time, roll, label="roll (about x)")
    axes[0].plot(result.time, pitch, label="pitch (about y, + = nose down)")
    axes[0].set_ylabel("angle [rad]")
    axes[0].legend(fontsize="small")
    return fig


def spine(result):
    """Inter-block hinge angles."""
    fig, axes = _figure(1, "Spine (inter-block) joint angles")
    if not result.spine_names:
        axes[0].text(0.5, 0.5, "rigid body: no spine joints", ha="center", transform=axes[0].transAxes)
    for k, name in enumerate(result.spine_names):
        axes[0].plot(result.time, result.spine_angle[:, k], label=name)
    axes[0].set_ylabel("angle [rad]")
    if result.spine_names:
        axes[0].legend(ncol=3, fontsize="small")
    return fig


def feedback(result):
    """The feedback terms (``control.feedback``): the posture feedback's measurements (hip heights
    above their mean, trunk height error) and extensions; the contact reflexes' reach and lift;
    the contact-timed phases' shift of each leg; the soil adaptation's speed factor; the
    balance's offset of the centre of mass ahead of the support and the feet's shift; the terrain
    lookahead's lift and shift of each foot; the heading's error (deg) and the strides' steer."""
    sig = result.signals
    posture, reflex, timing = "posture_extension" in sig, "reflex_reach" in sig, "timing_shift" in sig
    adapt, balance, look = "adapt_speed" in sig, "balance_shift" in sig, "lookahead_lift" in sig
    heading = "heading_steer" in sig
    fig, axes = _figure(3 * posture + 2 * reflex + timing + adapt + balance + 2 * look + heading or 1, "Feedback")
    if not (posture or reflex or timing or adapt or balance or look or heading):
        axes[0].text(
            0.5,
            0.5,
            "no feedback term on (control.feedback.*.enabled = false)",
            ha="center",
            transform=axes[0].transAxes,
        )
        return fig
    t, n = result.time, _legs(result)
    if posture:
        for leg in range(n):
            axes[0].plot(t, 1e3 * sig["posture_tilt"][:, leg], label=f"leg {leg + 1}")
            axes[2].plot(t, 1e3 * sig["posture_extension"][:, leg], label=f"leg {leg + 1}")
        axes[1].plot(t, 1e3 * sig["posture_height_error"], color="k")
        axes[0].set_ylabel("hip above\nmean [mm]")
        axes[1].set_ylabel("height error\n[mm]")
        axes[2].set_ylabel("posture\nextension [mm]")
        axes[0].legend(ncol=4, fontsize="small")
    if reflex:
        first = 3 if posture else 0
        for leg in range(n):
            axes[first].plot(t, 1e3 * sig["reflex_reach"][:, leg], label=f"leg {leg + 1}")
            axes[first + 1].plot(t, 1e3 * sig["reflex_lift"][:, leg], label=f"leg {leg + 1}")
        axes[first].set_ylabel("reflex reach\n[mm]")
        axes[first + 1].set_ylabel("stumble lift\n[mm]")
        axes[first].legend(ncol=4, fontsize="small")
    if timing:
        last = 3 * posture + 2 * reflex
        for leg in range(n):
            axes[last].plot(t, sig["timing_shift"][:, leg], label=f"leg {leg + 1}")
        axes[last].set_ylabel("phase shift\n[cycles]")
        axes[last].legend(ncol=4, fontsize="small")
    if adapt:
        axes[3 * posture + 2 * reflex + timing].plot(t, sig["adapt_speed"], color="k")
        axes[3 * posture + 2 * reflex + timing].set_ylabel("gait speed\nfactor")
    if balance:
        row = 3 * posture + 2 * reflex + timing + adapt
        axes[row].plot(t, 1e3 * sig["balance_offset"], label="centre of mass ahead of the feet")
        axes[row].plot(t, 1e3 * sig["balance_shift"], label="feet moved forward")
        axes[row].set_ylabel("balance\n[mm]")
        axes[row].legend(fontsize="small")
    if look:
        row = 3 * posture + 2 * reflex + timing + adapt + balance
        for leg in range(n):
            axes[row].plot(t, 1e3 * sig["lookahead_lift"][:, leg], label=f"leg {leg + 1}")
            axes[row + 1].plot(t, 1e3 * sig["lookahead_shift"][:, leg], label=f"leg {leg + 1}")
        axes[row].set_ylabel("lookahead\nlift [mm]")
        axes[row + 1].set_ylabel("lookahead\nshift [mm]")
        axes[row].legend(ncol=4, fontsize="small")
    if heading:
        axes[-1].plot(t, np.degrees(sig["heading_error"]), color="k", label="heading error [deg]")
        axes[-1].plot(t, 100 * sig["heading_steer"], color="C3", label="steer [%]")
        axes[-1].set_ylabel("heading")
        axes[-1].legend(fontsize="small")
    return fig


def _spans(t: np.ndarray, flags: np.ndarray, dt: float) -> list[tuple[float, float]]:
    """(start, length) of each run of True in ``flags`` sampled at ``t``."""
    edges = np.flatnonzero(np.diff(np.concatenate([[0], flags.astype(int), [0]])))
    return [(t[a], (t[b - 1] - t[a]) + dt) for a, b in zip(edges[::2], edges[1::2])]


def commanded_stance(result) -> np.ndarray | None:
    """(n, L) the commanded stance of each leg: the reference foot (the forward kinematics of
    ``joint_ref``) moving rearwards relative to its hip; with the contact reflexes on, the phase
    they acted on (``reflex_stance``: the hip's reference moving back); None without references."""
    from legsim.robots.kinematics import LegGeometry, forward

    sig, names = result.signals, list(result.joint_names)
    if "reflex_stance" in sig:
        return sig["reflex_stance"]
    if "joint_ref" not in sig or result.time.size < 3:
        return None
    cfg = result.config()
    ref = sig["joint_ref"]
    if cfg.robot.source == "builtin":
        geom = LegGeometry.from_config(cfg.robot.legs)
        hips = ref[:, [names.index(f"hip_{leg + 1}") for leg in range(_legs(result))]]
        knees = ref[:, [names.index(f"knee_{leg + 1}") for leg in range(_legs(result))]]
        x, _ = forward(geom, hips, knees)
    else:
        x = _reference_foot_x(cfg, ref)
    return np.gradient(x, result.time, axis=0) < 0


def _reference_foot_x(cfg, ref: np.ndarray) -> np.ndarray:
    """(n, L) each foot's x ahead of its hip in the trunk's frame at the reference angles, from
    MuJoCo's kinematics of the robot (any leg, e.g. an imported one)."""
    import mujoco

    from legsim.robots.model import build_model

    robot = build_model(cfg)
    m = robot.model
    d = mujoco.MjData(m)
    hips = [m.joint(f"hip_{leg + 1}").id for leg in range(robot.n_legs)]
    x = np.empty((ref.shape[0], robot.n_legs))
    for i, q in enumerate(ref):  # the trunk at the model's zero pose
        d.qpos[robot.joint_qpos] = q
        mujoco.mj_kinematics(m, d)
        R = d.xmat[robot.block_bodies[0]].reshape(3, 3)
        x[i] = (d.site_xpos[robot.foot_sites] - d.xanchor[hips]) @ R[:, 0]
    return x


def gait_diagram(result):
    """Stance bars per leg over time (the footfall pattern), under a thin bar of the commanded stance."""
    n = _legs(result)
    fig, axes = _figure(1, "Gait diagram: stance (foot in the soil); black: commanded stance", height=0.45 * n + 1)
    ax = axes[0]
    t = result.time
    dt = np.diff(t).mean() if t.size > 1 else 0.0
    commanded = commanded_stance(result)
    for leg in range(n):
        ax.broken_barh(_spans(t, result.contact[:, leg], dt), (leg + 0.6, 0.8), color=f"C{leg}", label=f"leg {leg + 1}")
        if commanded is not None:
            ax.broken_barh(
                _spans(t, commanded[:, leg], dt),
                (leg + 0.45, 0.12),
                color="k",
                alpha=0.7,
                label="commanded stance (reference foot moving back)" if leg == 0 else None,
            )
    ax.set_yticks(np.arange(1, n + 1), [f"leg {i}" for i in range(1, n + 1)])
    ax.set_ylim(n + 0.5, 0.35)
    ax.set_ylabel("leg")
    ax.legend(fontsize="small", loc="upper left", bbox_to_anchor=(1.0, 1.0))
    return fig


#: figure name -> function
FIGURES = {
    "tracking": tracking,
    "torques": torques,
    "contact_forces": contact_forces,
    "penetration": penetration,
    "trajectory": trajectory,
    "attitude": attitude,
    "spine": spine,
    "gait_diagram": gait_diagram,
    "feedback": feedback,
}
#: figures drawn by default only where the run has one of their signals
OPTIONAL = {
    "feedback": (
        "posture_extension",
        "reflex_reach",
        "timing_shift",
        "adapt_speed",
        "balance_shift",
        "lookahead_lift",
        "heading_steer",
    )
}


def plot_all(result, names: list[str] | None = None) -> dict:
    """Draw figures of a run.

    Args:
        result: a :class:`~legsim.result.Result`.
        names: which figures (keys of :data:`FIGURES`); by default all that the run has the
            signals of (:data:`OPTIONAL`).

    Returns:
        name -> ``matplotlib.figure.Figure``.
    """
    from legsim.errors import ConfigError

    if names is None:
        names = [n for n in FIGURES if n not in OPTIONAL or any(k in result.signals for k in OPTIONAL[n])]
    unknown = [n for n in names if n not in FIGURES]
    if unknown:
        raise ConfigError(f"unknown figure {unknown[0]!r}; choose from: {', '.join(FIGURES)}")
    return {n: FIGURES[n](result) for n in names}


def save_figures(figures: dict, directory: str | Path, fmt: str = "png") -> list[Path]:
    """Write figures as ``directory/<name>.<fmt>`` (png, svg or pdf); returns the paths."""
    from legsim.errors import ConfigError

    if fmt not in ("png", "svg", "pdf"):
        raise ConfigError(f"unknown figure format {fmt!r}; choose from: png, svg, pdf")
    out = Path(directory)
    out.mkdir(parents=True, exist_ok=True)
    paths = []
    for name, fig in figures.items():
        path = out / f"{name}.{fmt}"
        fig.savefig(path, dpi=110)
        paths.append(path)
    return paths

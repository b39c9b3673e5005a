"""Results: one object per run with named time series, a summary and the resolved config.

On disk a result is a directory with three files:

* ``result.npz``: the time series (see :data:`SIGNALS` for names, shapes, units)
  plus ``joint_names``, ``spine_names`` and the raw MuJoCo ``state`` rows;
* ``summary.json``: scalar figures of the run (see :func:`summarize`);
* ``config.toml``: the resolved configuration, every field included.
"""

from __future__ import annotations

import enum
import json
import math
import zipfile
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, NamedTuple

import numpy as np

from legsim import extensions
from legsim.errors import OutputError
from legsim.rundir import atomic_path

__all__ = [
    "Result",
    "Status",
    "Summary",
    "SUMMARY",
    "FALL_SUMMARY",
    "CPG_SUMMARY",
    "PEAK_WINDOW",
    "SIGNALS",
    "POSTURE_SIGNALS",
    "REFLEX_SIGNALS",
    "TIMING_SIGNALS",
    "ADAPTATION_SIGNALS",
    "BALANCE_SIGNALS",
    "LOOKAHEAD_SIGNALS",
    "HEADING_SIGNALS",
    "Signal",
    "RECORDED",
    "json_ready",
    "format_value",
]


class Signal(NamedTuple):
    """One recorded signal: its ``shape`` (n = samples, J = leg joints, S = spine hinges, L = legs),
    ``unit``, ``meaning``, numpy ``dtype``, and where it comes from: ``"engine"`` (recorded by the
    run core as it steps, :class:`legsim.physics.engine.Recording`) or ``"states"`` (computed after
    the run from the recorded states)."""

    shape: str
    unit: str
    meaning: str
    dtype: str = "float64"
    source: str = "engine"

    @property
    def dims(self) -> tuple[str | int, ...]:
        """The shape's dimensions: ``"n"``, ``"J"``, ``"S"``, ``"L"`` or a number."""
        inner = self.shape.strip("()").replace(" ", "")
        return tuple(int(x) if x.isdigit() else x for x in inner.split(",") if x)


#: every signal of a run, once: the recorder (:func:`legsim.physics.engine.recording`), the
#: saved ``result.npz``, :class:`Result`, the docs' table (docs/signals.md, checked against it)
#: and the Gymnasium observation's names are derived from it
SIGNALS: dict[str, Signal] = {
    "time": Signal("(n,)", "s", "sample times"),
    "base_pos": Signal("(n, 3)", "m", "position of block 1 (the free-joint body)"),
    "base_quat": Signal("(n, 4)", "-", "orientation of block 1, quaternion w, x, y, z"),
    "com_pos": Signal("(n, 3)", "m", "centre of mass of the whole robot"),
    "trunk_height": Signal("(n,)", "m", "mean height of the block centres above the terrain under each"),
    "joint_angle": Signal("(n, J)", "rad", "leg joint angles, legsim convention"),
    "joint_velocity": Signal("(n, J)", "rad/s", "leg joint rates"),
    "joint_ref": Signal("(n, J)", "rad", "reference angles"),
    "joint_torque": Signal(
        "(n, J)", "N m", "torque that acted: mean over the sample's record interval (after saturation)"
    ),
    "joint_torque_peak": Signal(
        "(n, J)",
        "N m",
        "largest absolute mean torque of the 2 ms blocks (from t = 0) that ended in "
        "the interval: a peak that depends neither on record_interval nor on the step",
    ),
    "joint_power": Signal(
        "(n, J)",
        "W",
        "mean mechanical power over the interval: acted torque times the step's angle "
        "change, summed, over the interval",
    ),
    "spine_angle": Signal("(n, S)", "rad", "inter-block hinge angles"),
    "foot_pos": Signal("(n, L, 3)", "m", "foot points, world frame"),
    "hip_pos": Signal("(n, L, 3)", "m", "hip joint centres, world frame"),
    "foot_vel": Signal("(n, L, 3)", "m/s", "foot point velocities, world frame"),
    "foot_force": Signal(
        "(n, L, 3)",
        "N",
        "ground reaction on each foot, world frame: mean over the sample's record "
        "interval (its impulse divided by the interval)",
    ),
    "foot_force_step": Signal("(n, L, 3)", "N", "the force that acted over the sample's first physics step"),
    "foot_step_vel": Signal(
        "(n, L, 3)",
        "m/s",
        "velocity that force was applied with: J(q_k) v_(k+1), the end-of-step "
        "foot velocity (the start-of-step one under euler)",
    ),
    "soil_anchor": Signal("(n, L, 2)", "m", "touchdown point (x, y) the tangential spring used over that step"),
    "soil_damping": Signal(
        "(n, L, 3)", "N s/m", "damping coefficients of that step: B_x, B_x, B_y d^m (d at the sample)"
    ),
    "foot_penetration": Signal(
        "(n, L)", "m", "depth of the foot in the ground along its soil frame's normal (>= 0)", source="states"
    ),
    "foot_penetration_peak": Signal(
        "(n, L)",
        "m",
        "the deepest foot_penetration at the start of any physics step of the "
        "sample's interval (every step, not only the samples; 0 without soil)",
    ),
    "contact": Signal(
        "(n, L)", "bool", "foot in the soil over the sample's first step (in at its start or end)", dtype="bool"
    ),
    "soil_exact": Signal(
        "(n,)",
        "bool",
        "that step's forces equal the law at foot_step_vel (False: a foot held free or a "
        "row kept at its bound, see contact_inexact_steps)",
        dtype="bool",
    ),
    "sliding": Signal(
        "(n, L)", "bool", "the Coulomb bound was active over that step (ground.soil.friction)", dtype="bool"
    ),
    "slip": Signal("(n, L)", "m", "cumulative slip of each foot on the friction cone (anchor drag) up to the sample"),
    "soil_frame_origin": Signal(
        "(n, L, 3)",
        "m",
        "terrain only: origin of each foot's soil frame (on the surface under "
        "the foot when it was last free), world frame",
        source="states",
    ),
    "soil_frame_axes": Signal(
        "(n, L, 3, 3)",
        "-",
        "terrain only: the frame's axes as columns (x, y, normal) in world "
        "axes; foot_force_step, foot_step_vel, soil_anchor, soil_damping are "
        "in this frame",
        source="states",
    ),
    "soil_region": Signal(
        "(n, L)",
        "-",
        "with soil regions only: the soil each foot stood on (0 the ground's, k the k-th region)",
        dtype="int64",
    ),
    "posture_tilt": Signal(
        "(n, L)",
        "m",
        "posture feedback only: each hip's world height above the hips' mean at the "
        "sample's first step (the trunk's tilt, measured)",
    ),
    "posture_tilt_rate": Signal("(n, L)", "m/s", "posture feedback only: its rate (first-order filtered difference)"),
    "posture_tilt_integral": Signal("(n, L)", "m s", "posture feedback only: its integral (clamped: no wind-up)"),
    "posture_height_error": Signal("(n,)", "m", "posture feedback only: reference trunk height minus trunk_height"),
    "posture_height_rate": Signal("(n,)", "m/s", "posture feedback only: trunk_height's rate (filtered difference)"),
    "posture_height_integral": Signal("(n,)", "m s", "posture feedback only: the height error's integral (clamped)"),
    "posture_extension": Signal(
        "(n, L)",
        "m",
        "posture feedback only: each leg's extension that acted (+ = longer); "
        "joint_ref holds the offsets that reach it",
    ),
    "posture_lean": Signal(
        "(n, L)",
        "m",
        "posture feedback only: how far each foot is moved back to keep its leg "
        "along gravity (control.feedback.posture.lean_gain; + = back)",
    ),
    "reflex_stance": Signal(
        "(n, L)",
        "bool",
        "contact reflexes only: the gait's planned phase is stance (the hip's reference moving back, or still)",
        dtype="bool",
    ),
    "reflex_reach": Signal(
        "(n, L)",
        "m",
        "contact reflexes only: how far each foot reaches below its planned path (a "
        "late touchdown; < 0: held above it after an early touchdown)",
    ),
    "reflex_lift": Signal(
        "(n, L)",
        "m",
        "contact reflexes only: each foot's stumble lift; the reflex extension is reflex_reach - reflex_lift",
    ),
    "reflex_retraction": Signal(
        "(n, L)",
        "m",
        "contact reflexes only: how far each foot is drawn back after a "
        "stumble (in the leg's plane, along the trunk's -x)",
    ),
    "reflex_event": Signal(
        "(n, L)",
        "-",
        "contact reflexes only: the phase's last event: 0 none, 1 late touchdown "
        "(reaching), 2 early touchdown, 3 stumble",
        dtype="int64",
    ),
    "timing_shift": Signal(
        "(n, L)",
        "cycles",
        "contact-timed phases only: each leg's phase shift from the gait's (+ = ahead); joint_ref "
        "holds the gait's references at it",
    ),
    "timing_phase": Signal(
        "(n, L)",
        "cycles",
        "contact-timed phases only: each leg's progress since its touchdown phase (stance below its duty)",
    ),
    "timing_event": Signal(
        "(n, L)",
        "-",
        "contact-timed phases only: the event that began the leg's phase, or a hold in its stance: "
        "0 none, 1 the swing began at an unloading, 2 the stance held while loaded, 3 the stance began "
        "at an early touchdown",
        dtype="int64",
    ),
    "adapt_sinkage": Signal(
        "(n,)",
        "m",
        "soil adaptation only: the feet's mean sinkage in the soil, filtered (the feet in the soil at each step's start)",
    ),
    "adapt_slip": Signal("(n,)", "m/s", "soil adaptation only: the feet's mean slip speed in the soil, filtered"),
    "balance_offset": Signal(
        "(n,)",
        "m",
        "balance only: the centre of mass ahead of the feet in the soil (their centroid), along the "
        "trunk's horizontal heading",
    ),
    "balance_shift": Signal("(n,)", "m", "balance only: how far every foot is moved forward (+) to come under it"),
    "lookahead_rise": Signal(
        "(n, L)",
        "m",
        "terrain lookahead only: in swing, the terrain's highest point ahead of each foot above its "
        "height under the foot at lift-off (0 in stance)",
    ),
    "lookahead_lift": Signal("(n, L)", "m", "terrain lookahead only: each foot's lift (its leg shorter by it)"),
    "lookahead_shift": Signal(
        "(n, L)", "m", "terrain lookahead only: each foot's shift forward past a riser right ahead of it"
    ),
    "heading_error": Signal(
        "(n,)", "rad", "heading only: the target heading less the trunk's (block 1's x axis on the horizontal plane)"
    ),
    "heading_rate": Signal("(n,)", "rad/s", "heading only: the trunk's heading's rate, filtered (+ = turning left)"),
    "heading_steer": Signal(
        "(n,)", "-", "heading only: the strides' change (+: the left ones shorter, the right ones longer by it)"
    ),
    "heading_stride": Signal(
        "(n, L)", "m", "heading only: each planned foot's x along its hip's x axis less its stride's centre"
    ),
    "heading_shift": Signal("(n, L)", "m", "heading only: how far each foot is moved back to steer"),
    "adapt_speed": Signal(
        "(n,)", "-", "soil adaptation only: the gait's speed factor (the timed clock runs at f times it)"
    ),
}

#: signals recorded only when the posture feedback is on
POSTURE_SIGNALS = tuple(k for k in SIGNALS if k.startswith("posture_"))
#: signals recorded only when the contact reflexes are on
REFLEX_SIGNALS = tuple(k for k in SIGNALS if k.startswith("reflex_"))
#: signals recorded only when the contact-timed phases are on
TIMING_SIGNALS = tuple(k for k in SIGNALS if k.startswith("timing_"))
#: signals recorded only when the soil adaptation is on
ADAPTATION_SIGNALS = tuple(k for k in SIGNALS if k.startswith("adapt_"))
#: signals recorded only when the balance is on
BALANCE_SIGNALS = tuple(k for k in SIGNALS if k.startswith("balance_"))
#: signals recorded only when the terrain lookahead is on
LOOKAHEAD_SIGNALS = tuple(k for k in SIGNALS if k.startswith("lookahead_"))

#: signals recorded only when the heading term is on
HEADING_SIGNALS = tuple(k for k in SIGNALS if k.startswith("heading_"))

#: the signals the run core records as it steps, in order
RECORDED = tuple(k for k, v in SIGNALS.items() if v.source == "engine")


@dataclass
class Result:
    """A simulation run: time series, summary and the configuration that produced it.

    Attributes:
        signals: name -> array, see :data:`SIGNALS`.
        joint_names: leg joint names, columns of the (n, J) signals.
        spine_names: spine hinge names, columns of ``spine_angle``.
        summary: scalar figures (JSON-ready), see :func:`summarize`.
        config_toml: the resolved configuration as TOML text.
        state: (n, nstate) MuJoCo integration states of the samples (for replay).
        error: the :class:`legsim.errors.SimulationDiverged` if the run diverged.
    """

    signals: dict[str, np.ndarray]
    joint_names: list[str]
    spine_names: list[str]
    summary: Summary
    config_toml: str
    state: np.ndarray | None = None
    error: Exception | None = field(default=None, repr=False)

    def __getattr__(self, name: str):
        signals = self.__dict__.get("signals", {})
        if name in signals:
            return signals[name]
        raise AttributeError(f"Result has no attribute or signal {name!r}; signals: {', '.join(signals)}")

    def config(self):
        """The resolved :class:`legsim.config.Config` that produced this run (parsed from ``config_toml``)."""
        import tomllib

        from legsim.config import config_from_dict

        return config_from_dict(tomllib.loads(self.config_toml), "the run's config.toml")

    @property
    def status(self) -> str:
        """How the run ended (:class:`Status`)."""
        return Status(self.summary["status"])

    def save(self, directory: str | Path) -> Path:
        """Write ``result.npz``, ``summary.json`` and ``config.toml`` into ``directory``."""
        out = Path(directory)
        out.mkdir(parents=True, exist_ok=True)
        arrays: dict[str, Any] = dict(self.signals)
        arrays["joint_names"] = np.array(self.joint_names, dtype=str)
        arrays["spine_names"] = np.array(self.spine_names, dtype=str)
        if self.state is not None:
            # only the state columns that are ever non-zero (applied forces, mocap, ... are
            # zero in most runs): state_columns says where they go, state_size how wide a row is
            used = np.nonzero(np.any(self.state != 0.0, axis=0))[0]
            arrays["state"] = np.ascontiguousarray(self.state[:, used])
            arrays["state_columns"] = used
            arrays["state_size"] = np.array(self.state.shape[1])
        # each file written to a temporary name and renamed: a partial file never looks valid
        with atomic_path(out / "result.npz") as tmp:
            with open(tmp, "wb") as f:
                np.savez(f, **arrays)  # uncompressed: no zlib pass on writing
        with atomic_path(out / "summary.json") as tmp:
            tmp.write_text(json.dumps(json_ready(self.summary), indent=2) + "\n")
        with atomic_path(out / "config.toml") as tmp:
            tmp.write_text(self.config_toml)
        return out

    def plot(self, names: list[str] | None = None, save_dir: str | Path | None = None, fmt: str = "png") -> dict:
        """Figures of the run (see :mod:`legsim.seeing.plots`): name -> matplotlib Figure.

        Args:
            names: which figures, default all: tracking, torques, contact_forces,
                penetration, trajectory, attitude, spine, gait_diagram.
            save_dir: if given, also write ``<name>.<fmt>`` files there.
            fmt: png, svg or pdf.
        """
        figures = extensions.figures(self, names)  # (legsim.seeing.plots's, set by the package)
        if save_dir is not None:
            extensions.save_figures(figures, save_dir, fmt)
        return figures

    @classmethod
    def load(cls, directory: str | Path) -> Result:
        """Read a result written by :meth:`save`."""
        d = Path(directory)
        try:
            with np.load(d / "result.npz", allow_pickle=False) as z:
                arrays = {k: z[k] for k in z.files}
            joint_names = [str(s) for s in arrays.pop("joint_names")]
            spine_names = [str(s) for s in arrays.pop("spine_names")]
            summary = Summary(json.loads((d / "summary.json").read_text()))
            config_toml = (d / "config.toml").read_text()
        except FileNotFoundError as e:
            raise OutputError(
                f"{d}: {Path(e.filename).name} is missing; this is not a complete legsim run "
                f"(rerun `legsim run CONFIG --out {d}`)"
            ) from None
        except (OSError, ValueError, KeyError, EOFError, zipfile.BadZipFile) as e:
            raise OutputError(
                f"{d}: the result files are damaged ({type(e).__name__}: {e}); rerun `legsim run CONFIG --out {d}`"
            ) from None
        state = arrays.pop("state", None)
        columns, size = arrays.pop("state_columns", None), arrays.pop("state_size", None)
        if state is not None and columns is not None:
            full = np.zeros((state.shape[0], int(size)))
            full[:, columns] = state
            state = full
        result = cls(arrays, joint_names, spine_names, summary, config_toml, state)
        problem = result.inconsistency()
        if problem:
            raise OutputError(
                f"{d}: the result files do not agree ({problem}); they were not written together by "
                f"one legsim run: rerun `legsim run CONFIG --out {d}`"
            )
        return result

    def inconsistency(self) -> str | None:
        """What makes this result's files disagree, or None: every signal's shape against the sample
        times, the joint and leg counts and :data:`SIGNALS`; the states' rows; the configuration's legs;
        finite values in a run that completed (ok or fell)."""
        sig = self.signals
        if "time" not in sig or sig["time"].ndim != 1:
            return "no 1-D time signal"
        n = sig["time"].shape[0]
        legs = sig["foot_pos"].shape[1] if "foot_pos" in sig and sig["foot_pos"].ndim == 3 else None
        sizes = {"n": n, "J": len(self.joint_names), "S": len(self.spine_names), "L": legs}
        for name, a in sig.items():
            spec = SIGNALS.get(name)
            if spec is None:
                continue
            want = [sizes.get(x) if isinstance(x, str) else x for x in spec.dims]  # (None: not known)
            if a.ndim != len(want) or any(w is not None and a.shape[i] != w for i, w in enumerate(want)):
                shown = tuple("?" if w is None else w for w in want)
                return f"{name} has shape {a.shape}, expected {shown} for {n} samples"
        if self.state is not None and self.state.shape[0] != n:
            return f"{self.state.shape[0]} recorded states for {n} sample times"
        try:
            cfg = self.config()
        except Exception as e:  # (a damaged config.toml)
            return f"config.toml does not load: {e}"
        if legs is not None and cfg.robot.legs.n_legs != legs:
            return f"the signals have {legs} legs, config.toml's robot {cfg.robot.legs.n_legs}"
        if len(self.joint_names) != cfg.robot.legs.n_legs * cfg.robot.legs.dof:
            return (
                f"{len(self.joint_names)} joints, config.toml's robot {cfg.robot.legs.n_legs} legs of "
                f"{cfg.robot.legs.dof} joints"
            )
        if str(self.summary.get("status")) in ("ok", "fell"):
            for name, a in sig.items():
                if a.dtype.kind == "f" and not np.isfinite(a).all():
                    return f"{name} has non-finite values in a run whose status is {self.summary.get('status')}"
        return None


def format_value(v) -> str:
    """A summary value for display: 4 significant digits, lists comma-separated, None as "-"."""
    if v is None:
        return "-"
    if isinstance(v, float):
        return f"{v:.4g}"
    if isinstance(v, (list, tuple)):
        return ", ".join(format_value(x) for x in v)
    return str(v)


def json_ready(value):
    """A copy of ``value`` that ``json.dumps`` accepts: NumPy scalars and arrays to Python, NaN and inf to None."""
    if isinstance(value, dict):
        return {k: json_ready(v) for k, v in value.items()}
    if isinstance(value, (list, tuple, np.ndarray)):
        return [json_ready(v) for v in value]
    if isinstance(value, (np.floating, float)):
        v = float(value)
        return v if math.isfinite(v) else None
    if isinstance(value, np.integer):
        return int(value)
    if isinstance(value, np.bool_):
        return bool(value)
    return value


class Status(str, enum.Enum):
    """How a run ended (``summary["status"]``; a ``str``, so it compares to and serialises as its value).

    ``OK``: ran its duration; ``FELL``: a fall criterion was crossed (the run went on for
    ``fall.stop_after``); ``DIVERGED``: an instability (MuJoCo's bad-state warnings,
    velocities beyond 1e3, energy created by the step), exit code 3; ``UNRESOLVED``: the
    step cannot resolve the soil, the contact missed the law or MuJoCo's step solve did
    not converge, exit code 5; ``ERROR``: an online gait could not go on (or, in a study,
    a run failed); ``INVALID``: a study point whose configuration was refused.
    """

    OK = "ok"
    FELL = "fell"
    DIVERGED = "diverged"
    UNRESOLVED = "unresolved"
    ERROR = "error"
    INVALID = "invalid"

    def __str__(self) -> str:
        return self.value

    @property
    def completed(self) -> bool:
        """The run is a result to use (walked its duration or fell, as physics says)."""
        return self in (Status.OK, Status.FELL)


#: s: peak torques are those of the torque averaged over blocks this long from t = 0 (a
#: peak that depends neither on record_interval nor on the step); the run's
#: peak_joint_torque_Nm and the inverse-dynamics table use it alike
PEAK_WINDOW = 0.002

#: name -> (unit, meaning) of the run's own figures in every summary (the metrics of
#: :data:`legsim.analysis.metrics.METRICS` and the gait statistics come beside them)
SUMMARY: dict[str, tuple[str, str]] = {
    "distance_m": ("m", "forward (x) displacement of the centre of mass"),
    "mean_forward_speed_mps": ("m/s", "distance_m / duration_s"),
    "lateral_drift_m": ("m", "sideways (y) displacement of the centre of mass"),
    "min_body_height_m": ("m", "lowest mean block-centre height"),
    "max_penetration_m": ("m", "deepest foot in the soil"),
    "peak_joint_torque_Nm": ("N m", "largest |torque| of the 2 ms blocks, all joints"),
    "duration_s": ("s", "simulated time"),
    "name": ("-", "the configuration's name"),
    "status": ("-", "how the run ended (Status: ok, fell, diverged, unresolved, error)"),
    "error": ("-", "the message of a run that did not end ok or fell, else null"),
    "fell": ("-", "a fall criterion was crossed"),
    "fell_at_s": ("s", "when (interpolated between samples), else null"),
    "fall_direction": ("-", "the way the trunk tipped as it fell: forward, backward, left, right or down, else null"),
    "diverged_at_s": ("s", "when the run diverged, else null"),
    "total_mass_kg": ("kg", "the robot's mass"),
    "n_legs": ("-", "legs"),
    "timestep_s": ("s", "the physics step"),
    "steps": ("-", "physics steps taken"),
    "settle_time_s": ("s", "when the gait is steady (gait statistics and metrics start there)"),
    "metrics_window_s": ("s", "[start, end] of the window the gait statistics and locomotion metrics cover"),
    "metrics_until_fall": ("-", "the run fell: that window ends at the fall"),
    "contact_resteps": ("-", "the contact's re-steps and trial steps"),
    "contact_inexact_steps": ("-", "steps whose force is not exactly the law (held-free feet, rows at a bound)"),
    "contact_unresolved_impulse_Ns": ("N s", "how far the force missed the law on rows kept at a bound"),
    "contact_unresolved_steps": ("-", "steps with no force inside the bounds"),
    "energy_created_J": ("J", "the most the mechanical energy rose above the joints' work"),
    "integrator_steps": (
        "-",
        "steps each MuJoCo integrator took: under auto, implicitfast (no MuJoCo constraint "
        "at the step's start) and discrete; else the one chosen",
    ),
    "soil_step_resolution": ("-", "omega h: the soil's natural frequency times the step"),
    "mujoco_warnings": ("-", "MuJoCo's warning counters that fired: name -> count"),
    "wall_time_s": ("s", "stepping and recording"),
    "real_time_factor": ("-", "duration_s / wall_time_s"),
    "legsim_version": ("-", "legsim's version"),
    "mujoco_version": ("-", "MuJoCo's version"),
}

#: the commanded pattern beside the measured one (only in the summary of a CPG run)
CPG_SUMMARY: dict[str, tuple[str, str]] = {
    "commanded_duty_factor": ("-", "the duty factor commanded (at the end of the schedule)"),
    "commanded_phase_lag": ("cycles", "the phase lags commanded, per leg"),
    "duty_factor_error": ("-", "largest |measured - commanded| duty factor over the legs (inf: a leg without strides)"),
    "phase_lag_error": (
        "cycles",
        "largest distance on the cycle between measured and commanded phase lag over the "
        "legs (inf: a leg without strides)",
    ),
    "schedule_parts": (
        "-",
        "per part of gait.cpg.schedule (the first from t = 0): pattern, the window measured "
        "(start_s, end_s: 2 s after its switch, or the ramp's end, to the next), the measured "
        "duty_factor, phase_lag, stride_frequency_hz, mean_speed_mps, and the commanded ones "
        "with their errors",
    ),
}

#: the walk's figures up to a fall (only in the summary of a run that fell)
FALL_SUMMARY: dict[str, tuple[str, str]] = {
    "distance_to_fall_m": ("m", "forward displacement of the centre of mass at the fall"),
    "mean_speed_to_fall_mps": ("m/s", "that over the time to the fall"),
    "energy_per_distance_to_fall_Jpm": ("J/m", "E_av up to the fall"),
    "min_body_height_to_fall_m": ("m", "lowest trunk height up to the fall"),
    "peak_joint_torque_to_fall_Nm": ("N m", "peak torque up to the fall"),
}


class Summary(dict):
    """A run's scalar figures: a ``dict`` (as ``summary.json`` holds it) whose fields are
    also attributes (``summary.distance_m``), with :attr:`status` a :class:`Status`.
    The fields are those of :data:`SUMMARY`, :data:`FALL_SUMMARY` and the metrics."""

    def __getattr__(self, name: str):
        try:
            value = self[name]
        except KeyError:
            raise AttributeError(f"the summary has no field {name!r}") from None
        return Status(value) if name == "status" else value

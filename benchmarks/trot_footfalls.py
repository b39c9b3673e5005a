"""The built-in trot's measured footfalls against the commanded ones: figures for the README.

    python benchmarks/trot_footfalls.py

Runs the paper example (``examples/paper_quadruped.toml``: the trot at duty factor 0.65, diagonal
pairs half a cycle apart) with ``gait.trot.stance`` arc (as shipped) and flat, each with the
shipped ``knee_lift`` (0.2 rad) and 0.4 rad (the arc trot also at 0.45 rad, the lift nearest the
targets in a scan of 0.3-0.5 rad, and at 0.45 rad with ``touchdown_lead`` 0.1), the arc trot with both feedback terms at their
defaults, and the flat trot at 0.4 rad with the contact-timed phases at their defaults, and prints per variant ``VARIANT_duty_factor`` (per leg), ``VARIANT_phase_lag`` (cycles
after leg 1), ``VARIANT_duty_error`` (the largest |measured - 0.65|), ``VARIANT_lag_error`` (the
largest distance, in cycles, from the commanded lags 0, 0.5, 0.5, 0) and ``VARIANT_distance_m``;
and ``VARIANT_stance_rise_mm``, how far leg 1's planned foot rises in its stance after the
ramp (forward kinematics of the recorded references), beside ``VARIANT_max_penetration_mm``.
Last, a scan of the arc trot over ``knee_lift`` 0.4, 0.45, 0.5 rad and ``touchdown_lead`` 0.05,
0.1, 0.15: ``scan_LIFT_LEAD_duty_error`` and ``scan_LIFT_LEAD_lag_error``, and ``scan_met``, how
many of the nine meet both targets (within 0.08). And how each trot's figures converge in the
time step (why the paper example keeps its trot): for the shipped arc trot, the arc at 0.45 rad
and the arc at 0.45 rad with a lead of 0.1, at 0.5 (the default), 0.25 and 0.125 ms against
0.0625 ms, ``conv_VARIANT_DT_FIELD_error`` (relative, for the distance, E_av, the peak torque and
the peak penetration), ``VARIANT_touchdown_speed_mps``, the fastest downward foot speed at a
touchdown after the ramp at the default step (recorded every step), just before it, and
``VARIANT_touchdowns_per_cycle`` per leg (after 20 ms or more in the air: two per cycle are a
strike before the stance, then the landing).

    python benchmarks/trot_footfalls.py --step-scan

instead scans the arc trot over ``knee_lift`` 0.25, 0.3, 0.35, 0.4, 0.45 rad by ``touchdown_lead``
0, 0.05, 0.1, 0.15 for one that meets the footfall targets *and* is converged at the paper
example's 0.5 ms (the tolerances of ``legsim validate``'s convergence cases: 1 % on the distance
and E_av, 3 % on the peak torque, 5 % on the peak penetration, each against 0.0625 ms): per
variant ``step_LIFT_LEAD_duty_error``, ``_lag_error``, ``_touchdown_speed_mps``, ``_worst`` (the
figure furthest off its tolerance, as its error over its tolerance) and ``_converged``; then
``step_met`` (variants meeting both footfall targets), ``step_converged`` (converged) and
``step_both``. (The footfalls are measured at the example's record interval, as above; the
touchdown's speed from a run recorded at every step.)
"""

from __future__ import annotations

import os
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "src"))

import numpy as np  # noqa: E402

import legsim  # noqa: E402
from legsim.analysis.validation import FIGURES as VALIDATE_TOLERANCE  # noqa: E402  (relative, per figure)
from legsim.robots.kinematics import LegGeometry, forward  # noqa: E402

COMMANDED_LAGS = np.array([0.0, 0.5, 0.5, 0.0])
TARGET = 0.08
VARIANTS = {
    "arc": [],
    "arc_lift_0.4": ["gait.trot.knee_lift=0.4"],
    "arc_lift_0.45": ["gait.trot.knee_lift=0.45"],
    "arc_lift_0.45_lead_0.1": ["gait.trot.knee_lift=0.45", "gait.trot.touchdown_lead=0.1"],
    "flat": ["gait.trot.stance='flat'"],
    "flat_lift_0.4": ["gait.trot.stance='flat'", "gait.trot.knee_lift=0.4"],
    "arc_feedback": ["control.feedback.posture.enabled=true", "control.feedback.reflex.enabled=true"],
    "flat_lift_0.4_timing": [
        "gait.trot.stance='flat'",
        "gait.trot.knee_lift=0.4",
        "control.feedback.timing.enabled=true",
    ],
}


def run(over: list[str]):
    """(result, config, duty error, lag error) of the paper example with ``over``."""
    cfg = legsim.load_config(ROOT / "examples" / "paper_quadruped.toml", ["simulation.progress=false", *over])
    r = legsim.simulate(cfg)
    duty = np.asarray(r.summary["duty_factor"], float)
    off = np.abs(np.asarray(r.summary["phase_lag"], float) - COMMANDED_LAGS) % 1.0
    return r, cfg, np.abs(duty - cfg.gait.trot.duty_factor).max(), np.minimum(off, 1.0 - off).max()


def step_scan() -> None:
    """Print the ``step_*`` lines (see the module docstring)."""
    print("load: {:.2f} {:.2f} {:.2f} (1, 5, 15 min) before the run".format(*os.getloadavg()))
    met = converged = both = 0
    for lift in (0.25, 0.3, 0.35, 0.4, 0.45):
        for lead in (0.0, 0.05, 0.1, 0.15):
            over = [f"gait.trot.knee_lift={lift}", f"gait.trot.touchdown_lead={lead}"]
            r, cfg, duty_error, lag_error = run(over)  # (the footfalls at the example's record interval)
            fine = run([*over, "simulation.record_interval=0.0005"])[0]  # (every step: the touchdown's speed)
            reference = run([*over, f"simulation.timestep={REFERENCE_STEP}"])[0].summary
            ratio = {f: abs(r.summary[f] / reference[f] - 1) / VALIDATE_TOLERANCE[f] for f in FIGURES}
            worst = max(ratio, key=ratio.get)
            ok_feet, ok_step = duty_error <= TARGET and lag_error <= TARGET, ratio[worst] <= 1.0
            name = f"step_{lift}_{lead}"
            print(f"{name}_duty_error={duty_error:.3f}")
            print(f"{name}_lag_error={lag_error:.3f}")
            print(f"{name}_touchdown_speed_mps={touchdown_speed(fine, cfg.gait.trot.ramp_time + 1.0):.3f}")
            print(f"{name}_worst={worst}:{ratio[worst]:.2f}")
            print(f"{name}_converged={ok_step}")
            met, converged, both = met + ok_feet, converged + ok_step, both + (ok_feet and ok_step)
    print(f"step_met={met}")
    print(f"step_converged={converged}")
    print(f"step_both={both}")


def main() -> None:
    if "--step-scan" in sys.argv[1:]:
        step_scan()
        return
    print("load: {:.2f} {:.2f} {:.2f} (1, 5, 15 min) before the run".format(*os.getloadavg()))
    for name, over in VARIANTS.items():
        r, cfg, duty_error, lag_error = run(over)
        s = r.summary
        duty = np.asarray(s["duty_factor"], float)
        lag = np.asarray(s["phase_lag"], float)
        print(f"{name}_status={s['status']}")
        print(f"{name}_distance_m={s['distance_m']:.3f}")
        print(f"{name}_duty_factor={','.join(f'{x:.2f}' for x in duty)}")
        print(f"{name}_phase_lag={','.join(f'{x:.2f}' for x in lag)}")
        print(f"{name}_duty_error={duty_error:.3f}")
        print(f"{name}_lag_error={lag_error:.3f}")
        q = r.signals["joint_ref"]
        depth = -forward(LegGeometry.from_config(cfg.robot.legs), q[:, 0], q[:, 1])[1]
        steady = r.time > cfg.gait.trot.ramp_time + 1.0
        stance = (np.gradient(q[:, 0], r.time) <= 0) & steady
        print(f"{name}_stance_rise_mm={1e3 * (depth[stance].max() - depth[stance].min()):.2f}")
        print(f"{name}_max_penetration_mm={1e3 * s['max_penetration_m']:.2f}")
    met = 0
    for lift in (0.4, 0.45, 0.5):
        for lead in (0.05, 0.1, 0.15):
            _, _, duty_error, lag_error = run([f"gait.trot.knee_lift={lift}", f"gait.trot.touchdown_lead={lead}"])
            print(f"scan_{lift}_{lead}_duty_error={duty_error:.3f}")
            print(f"scan_{lift}_{lead}_lag_error={lag_error:.3f}")
            met += duty_error <= TARGET and lag_error <= TARGET
    print(f"scan_met={met}")
    for name in CONVERGENCE:
        convergence(name, VARIANTS[name])


#: the trots whose convergence in the time step is printed, and the figures compared
CONVERGENCE = ("arc", "arc_lift_0.45", "arc_lift_0.45_lead_0.1")
FIGURES = ("distance_m", "energy_per_distance_Jpm", "peak_joint_torque_Nm", "max_penetration_m")
REFERENCE_STEP = 0.0000625  # s


def convergence(name: str, over: list[str]) -> None:
    """Print the trot's figures' relative errors at 0.5, 0.25 and 0.125 ms against 0.0625 ms, and
    its fastest touchdown at the default step."""
    reference = run([*over, f"simulation.timestep={REFERENCE_STEP}"])[0].summary
    for dt in (0.0005, 0.00025, 0.000125):
        r = run([*over, f"simulation.timestep={dt}"])[0]
        for f in FIGURES:
            print(f"conv_{name}_{1e3 * dt:g}ms_{f}_error={r.summary[f] / reference[f] - 1:+.4f}")
    r, cfg, _, _ = run([*over, "simulation.record_interval=0.0005"])
    after = cfg.gait.trot.ramp_time + 1.0
    print(f"{name}_touchdown_speed_mps={touchdown_speed(r, after):.3f}")
    cycles = (r.time[-1] - after) * cfg.gait.trot.frequency
    print(f"{name}_touchdowns_per_cycle={','.join(f'{n / cycles:.2f}' for n in touchdowns(r, after))}")


def touchdowns(r, after: float, air: float = 0.02) -> list[int]:
    """Per leg, how many times its foot touched down after time ``after`` (s) having been out of
    the soil for at least ``air`` (s): one per cycle is a clean swing, two a strike before it."""
    contact = r.signals["contact"].astype(bool)
    gap = max(1, round(air / (r.time[1] - r.time[0])))
    out = []
    for leg in range(contact.shape[1]):
        c = contact[:, leg]
        down = np.flatnonzero(c[1:] & ~c[:-1]) + 1
        out.append(sum(r.time[i] > after and not c[max(0, i - gap) : i].any() for i in down))
    return out


def touchdown_speed(r, after: float) -> float:
    """The fastest downward foot speed (m/s) just before a touchdown (the sample before a foot's
    first one in contact) after time ``after`` (s)."""
    contact = r.signals["contact"].astype(bool)
    down = contact[1:] & ~contact[:-1] & (r.time[1:] > after)[:, None]
    return float(-r.signals["foot_vel"][:-1, :, 2][down].min())


if __name__ == "__main__":
    main()

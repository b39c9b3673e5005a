#!/bin/sh
# The walk preset again, for robustness: the posture, reflex, lookahead and trot fields tuned
# together, every trial on flat ground (examples/walk_flat.toml, the base), 15 deg up and down,
# the steps flight starting 0.40 and 0.43 m ahead and at half the step (0.25 ms), 4 cm RMS
# rough ground of seeds 0 and 1, and the hexapod of examples/walk_hexapod.toml, and the steps,
# the rough ground and the hexapod again with 1 % heavier blocks: changes the walk must not
# depend on. The heading term is on and its gains are among the fields, with
# the reflexes' relax rate and the posture's lean, which turn the walks (README "Heading").
#
#   sh examples/walk_presets_robust.sh [TRIALS] [OUT] [legsim optimize options ...]
#
# Objective: the worst of the twelve distances, each over its example's target (1.5 m, the
# slopes 1.0 m); constraints: no run falls, every run ends "ok", and on the rough ground the
# centre of mass drifts sideways by at most 1.0 m (the field is 3 m wide). Deterministic for a
# seed with one worker. Run with the defaults (240 trials, seed 1): 2 trials feasible, the best
# trial 86 with a worst distance of 0.384 times its target: no preset in these ranges holds every
# case (README "Heading"). The heading's centre filter is set to the 1 s it ran with (the walk
# examples' is 0.851 since).
set -e
N=${1:-240}
OUT=${2:-out/presets/walk_robust}
[ $# -ge 2 ] && shift 2 || shift $#  # the rest (e.g. --set ...) goes to legsim optimize
HERE=$(dirname "$0")
STEPS="ground.terrain.type=steps;ground.terrain.step_height=0.06;ground.terrain.step_width=0.3;ground.terrain.n_steps=3;ground.terrain.landing=0.6"
ROUGH="ground.terrain.type=rough;ground.terrain.amplitude=0.04;ground.terrain.wavelength=0.3"
HEX="$ROUGH;robot.body.layout=chain;robot.legs.n_legs=6;gait.type=cpg;gait.cpg.pattern=ripple"
HEAVY="robot.body.density=1010"
legsim optimize "$HERE/walk_flat.toml" --set control.feedback.heading.enabled=true \
  --set control.feedback.heading.centre_filter=1.0 \
  --scenario "slope=ground.terrain.type=slope;ground.terrain.slope_deg=15" \
  --scenario "downhill=ground.terrain.type=slope;ground.terrain.slope_deg=-15" \
  --scenario "steps=$STEPS;ground.terrain.steps_start=0.4" \
  --scenario "stepsb=$STEPS;ground.terrain.steps_start=0.43" \
  --scenario "stepsh=$STEPS;ground.terrain.steps_start=0.4;simulation.timestep=0.00025" \
  --scenario "stepsw=$STEPS;ground.terrain.steps_start=0.4;$HEAVY" \
  --scenario "rough=$ROUGH" \
  --scenario "roughb=$ROUGH;ground.terrain.seed=1" \
  --scenario "roughw=$ROUGH;$HEAVY" \
  --scenario "hex=$HEX" \
  --scenario "hexw=$HEX;$HEAVY" \
  --param control.feedback.posture.tilt_gain=1.0:3.5 --param control.feedback.posture.height_gain=0.1:1.0 \
  --param control.feedback.posture.max_extension=0.05:0.09 --param control.feedback.posture.lean_gain=0.0:1.0 \
  --param control.feedback.reflex.reach_rate=0.15:0.5 --param control.feedback.reflex.stumble_lift=0.0:0.04 \
  --param control.feedback.reflex.stumble_back=0.0:0.04 --param control.feedback.reflex.relax_rate=0.05:1.0 \
  --param control.feedback.lookahead.distance=0.08:0.25 --param control.feedback.lookahead.clearance=0.0:0.04 \
  --param control.feedback.lookahead.max_lift=0.06:0.12 \
  --param control.feedback.heading.gain=0.5:4.0 --param control.feedback.heading.rate_gain=0.0:1.0 \
  --param control.feedback.heading.max_steer=0.1:0.5 \
  --param gait.trot.frequency=1.8:2.5 --param gait.trot.duty_factor=0.65:0.85 \
  --param gait.trot.hip_amplitude=0.1:0.2 --param gait.trot.knee_lift=0.3:0.6 --param gait.posture.hip=0.5:0.75 \
  --objective "maximize min(distance_m / 1.5, slope_distance_m, downhill_distance_m, steps_distance_m / 1.5, stepsb_distance_m / 1.5, stepsh_distance_m / 1.5, stepsw_distance_m / 1.5, rough_distance_m / 1.5, roughb_distance_m / 1.5, roughw_distance_m / 1.5, hex_distance_m / 1.5, hexw_distance_m / 1.5)" \
  --constraint "fell == false" --constraint "slope_fell == false" --constraint "downhill_fell == false" \
  --constraint "steps_fell == false" --constraint "stepsb_fell == false" --constraint "stepsh_fell == false" \
  --constraint "stepsw_fell == false" --constraint "rough_fell == false" --constraint "roughb_fell == false" \
  --constraint "roughw_fell == false" --constraint "hex_fell == false" --constraint "hexw_fell == false" \
  --constraint "status == ok" --constraint "slope_status == ok" --constraint "downhill_status == ok" \
  --constraint "steps_status == ok" --constraint "stepsb_status == ok" --constraint "stepsh_status == ok" \
  --constraint "stepsw_status == ok" --constraint "rough_status == ok" --constraint "roughb_status == ok" \
  --constraint "roughw_status == ok" --constraint "hex_status == ok" --constraint "hexw_status == ok" \
  --constraint "abs(rough_lateral_drift_m) <= 1.0" --constraint "abs(roughb_lateral_drift_m) <= 1.0" \
  --constraint "abs(roughw_lateral_drift_m) <= 1.0" \
  --trials "$N" --workers 1 --seed 1 --out "$OUT" "$@"

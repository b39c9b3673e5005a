#!/bin/sh
# The heading term's fields (control.feedback.heading, legsim.physics.heading) tuned on top of the
# walk preset as shipped (its posture, reflex, lookahead and trot values stay, but for the
# posture's lean, which turns the strides' steering around on flat ground: README "Heading"):
# every trial runs flat ground (examples/walk_flat.toml, the base, with the term on), 15 deg up
# and down, the steps flight starting 0.40, 0.43 and 0.46 m ahead, 4 cm RMS rough ground of
# seeds 0 and 1, and the hexapod of examples/walk_hexapod.toml, and the steps, the rough ground
# and the hexapod again with 1 % heavier blocks (a change the walk must not depend on), 10 s each.
#
#   sh examples/walk_presets_heading.sh [TRIALS] [OUT] [legsim optimize options ...]
#
# Objective: the worst of the twelve distances, each over its example's target (1.5 m, the slopes
# 1.0 m); constraints: no run falls, every run ends "ok", and on flat and rough ground and for
# the hexapod the centre of mass ends at most 0.5 m to either side. Deterministic for a seed
# with one worker. Run with the defaults (150 trials, seed 1): 2 trials feasible, the best trial
# 76 (its worst distance 1.068 times its target); its values, to three digits, are the walk
# examples' heading and lean (examples/studies/walk_heading_best.toml). README "Heading" gives
# the figures.
set -e
N=${1:-150}
OUT=${2:-out/presets/walk_heading}
[ $# -ge 2 ] && shift 2 || shift $#  # the rest (e.g. --set ...) goes to legsim optimize
HERE=$(dirname "$0")
STEPS="ground.terrain.type=steps;ground.terrain.step_height=0.06;ground.terrain.step_width=0.3;ground.terrain.n_steps=3;ground.terrain.landing=0.6"
ROUGH="ground.terrain.type=rough;ground.terrain.amplitude=0.04;ground.terrain.wavelength=0.3"
HEX="$ROUGH;robot.body.layout=chain;robot.legs.n_legs=6;gait.type=cpg;gait.cpg.pattern=ripple"
HEAVY="robot.body.density=1010"
legsim optimize "$HERE/walk_flat.toml" --set control.feedback.heading.enabled=true \
  --scenario "slope=ground.terrain.type=slope;ground.terrain.slope_deg=15" \
  --scenario "downhill=ground.terrain.type=slope;ground.terrain.slope_deg=-15" \
  --scenario "steps=$STEPS;ground.terrain.steps_start=0.4" \
  --scenario "stepsb=$STEPS;ground.terrain.steps_start=0.43" \
  --scenario "stepsc=$STEPS;ground.terrain.steps_start=0.46" \
  --scenario "rough=$ROUGH" \
  --scenario "roughb=$ROUGH;ground.terrain.seed=1" \
  --scenario "hex=$HEX" \
  --scenario "stepsw=$STEPS;ground.terrain.steps_start=0.4;$HEAVY" \
  --scenario "roughw=$ROUGH;$HEAVY" \
  --scenario "hexw=$HEX;$HEAVY" \
  --param control.feedback.heading.gain=0.2:4.0 --param control.feedback.heading.rate_gain=0.0:1.0 \
  --param control.feedback.heading.max_steer=0.05:0.5 --param control.feedback.heading.centre_filter=0.3:3.0 \
  --param control.feedback.posture.lean_gain=0.0:1.0 \
  --objective "maximize min(distance_m / 1.5, slope_distance_m, downhill_distance_m, steps_distance_m / 1.5, stepsb_distance_m / 1.5, stepsc_distance_m / 1.5, rough_distance_m / 1.5, roughb_distance_m / 1.5, hex_distance_m / 1.5, stepsw_distance_m / 1.5, roughw_distance_m / 1.5, hexw_distance_m / 1.5)" \
  --constraint "fell == false" --constraint "slope_fell == false" --constraint "downhill_fell == false" \
  --constraint "steps_fell == false" --constraint "stepsb_fell == false" --constraint "stepsc_fell == false" \
  --constraint "rough_fell == false" --constraint "roughb_fell == false" --constraint "hex_fell == false" \
  --constraint "stepsw_fell == false" --constraint "roughw_fell == false" --constraint "hexw_fell == false" \
  --constraint "status == ok" --constraint "slope_status == ok" --constraint "downhill_status == ok" \
  --constraint "steps_status == ok" --constraint "stepsb_status == ok" --constraint "stepsc_status == ok" \
  --constraint "rough_status == ok" --constraint "roughb_status == ok" --constraint "hex_status == ok" \
  --constraint "stepsw_status == ok" --constraint "roughw_status == ok" --constraint "hexw_status == ok" \
  --constraint "abs(lateral_drift_m) <= 0.5" --constraint "abs(rough_lateral_drift_m) <= 0.5" \
  --constraint "abs(roughb_lateral_drift_m) <= 0.5" --constraint "abs(hex_lateral_drift_m) <= 0.5" \
  --constraint "abs(roughw_lateral_drift_m) <= 0.5" --constraint "abs(hexw_lateral_drift_m) <= 0.5" \
  --trials "$N" --workers 1 --seed 1 --out "$OUT" "$@"

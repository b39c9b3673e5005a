#!/bin/sh
# The walk preset's study (examples/walk_presets.sh) made to see through the steps' knife edge:
# the steps at three riser offsets (the flight starting 0.40, 0.43 and 0.46 m ahead) are three
# scenarios, so that no trial passes on where one footfall happens to meet a riser; wider ranges
# of the swing's knee lift (to 0.8 rad) and the stumble reflex's lift and draw-back (to 6 cm).
# Every trial on flat ground (examples/walk_flat.toml, the base), 15 deg up and down, the three
# flights of 6 cm risers and 4 cm RMS rough ground, 10 s each.
#
#   sh examples/walk_presets_risers.sh [TRIALS] [OUT] [legsim optimize options ...]
#
# Objective: the worst of the seven distances; constraints: no run falls, every run ends "ok".
# Deterministic for a seed with one worker. Run with the defaults (200 trials, seed 1): 89
# trials feasible, the best trial 132 (its worst distance 0.704 m); README "Feedback" says what
# that means for the steps.
# The terrain lookahead came later and its base now has it on: --set keeps it off, as when
# this study was run.
set -e
N=${1:-200}
OUT=${2:-out/presets/walk_risers}
[ $# -ge 2 ] && shift 2 || shift $#  # the rest (e.g. --set ...) goes to legsim optimize
HERE=$(dirname "$0")
legsim optimize "$HERE/walk_flat.toml" --set control.feedback.lookahead.enabled=false \
  --scenario "slope=ground.terrain.type=slope;ground.terrain.slope_deg=15" \
  --scenario "downhill=ground.terrain.type=slope;ground.terrain.slope_deg=-15" \
  --scenario "stepsa=ground.terrain.type=steps;ground.terrain.step_height=0.06;ground.terrain.steps_start=0.4" \
  --scenario "stepsb=ground.terrain.type=steps;ground.terrain.step_height=0.06;ground.terrain.steps_start=0.43" \
  --scenario "stepsc=ground.terrain.type=steps;ground.terrain.step_height=0.06;ground.terrain.steps_start=0.46" \
  --scenario "rough=ground.terrain.type=rough;ground.terrain.amplitude=0.04;ground.terrain.wavelength=0.3" \
  --param control.feedback.posture.tilt_gain=0.3:3.0 --param control.feedback.posture.height_gain=0.1:2.0 \
  --param control.feedback.posture.max_extension=0.03:0.09 --param control.feedback.posture.lean_gain=0.0:1.0 \
  --param control.feedback.reflex.reach_rate=0.1:0.6 --param control.feedback.reflex.stumble_lift=0.0:0.06 \
  --param control.feedback.reflex.stumble_back=0.0:0.06 \
  --param gait.trot.frequency=1.2:2.5 --param gait.trot.duty_factor=0.55:0.8 \
  --param gait.trot.hip_amplitude=0.06:0.2 --param gait.trot.knee_lift=0.15:0.8 --param gait.posture.hip=0.3:0.7 \
  --objective "maximize min(distance_m, slope_distance_m, downhill_distance_m, stepsa_distance_m, stepsb_distance_m, stepsc_distance_m, rough_distance_m)" \
  --constraint "fell == false" --constraint "slope_fell == false" --constraint "downhill_fell == false" \
  --constraint "stepsa_fell == false" --constraint "stepsb_fell == false" --constraint "stepsc_fell == false" \
  --constraint "rough_fell == false" \
  --constraint "status == ok" --constraint "slope_status == ok" --constraint "downhill_status == ok" \
  --constraint "stepsa_status == ok" --constraint "stepsb_status == ok" --constraint "stepsc_status == ok" \
  --constraint "rough_status == ok" \
  --trials "$N" --workers 1 --seed 1 --out "$OUT" "$@"

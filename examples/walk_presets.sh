#!/bin/sh
# The study for issue 24's controller preset: legsim optimize over the feedback gains and the
# trot's fields, every trial on flat ground (examples/walk_flat.toml, the base) and on the
# terrain of the walk examples (15 deg up and down, 6 cm steps, 4 cm RMS rough ground), 10 s
# each.
#
#   sh examples/walk_presets.sh [TRIALS] [OUT] [legsim optimize options ...]
#
# Objective: the worst of the five distances; constraints: no run falls, every run ends "ok".
# The soft soils (walk_soft_patch, walk_sand, walk_clay) are not scenarios: a soil region and
# a preset beside the paper's law fields cannot be set with --set. `legsim optimize` is
# deterministic for a seed with one worker, so the same command finds the same trial.
# Run with the defaults (60 trials, seed 1): 25 trials feasible, the best trial 58 (its worst
# distance 0.678 m); its values, to three digits, are the walk examples' preset.
# The terrain lookahead came later and its base now has it on: --set keeps it off, as when
# this study was run.
set -e
N=${1:-60}
OUT=${2:-out/presets/walk}
[ $# -ge 2 ] && shift 2 || shift $#  # the rest (e.g. --set ...) goes to legsim optimize
HERE=$(dirname "$0")
legsim optimize "$HERE/walk_flat.toml" --set control.feedback.lookahead.enabled=false \
  --scenario "slope=ground.terrain.type=slope;ground.terrain.slope_deg=15" \
  --scenario "downhill=ground.terrain.type=slope;ground.terrain.slope_deg=-15" \
  --scenario "steps=ground.terrain.type=steps;ground.terrain.step_height=0.06;ground.terrain.steps_start=0.4" \
  --scenario "rough=ground.terrain.type=rough;ground.terrain.amplitude=0.04;ground.terrain.wavelength=0.3" \
  --param control.feedback.posture.tilt_gain=0.3:3.0 --param control.feedback.posture.height_gain=0.1:2.0 \
  --param control.feedback.posture.max_extension=0.03:0.09 --param control.feedback.posture.lean_gain=0.0:1.0 \
  --param control.feedback.reflex.reach_rate=0.1:0.6 --param control.feedback.reflex.stumble_lift=0.0:0.05 \
  --param control.feedback.reflex.stumble_back=0.0:0.05 \
  --param gait.trot.frequency=1.2:2.5 --param gait.trot.duty_factor=0.55:0.8 \
  --param gait.trot.hip_amplitude=0.06:0.2 --param gait.trot.knee_lift=0.15:0.4 --param gait.posture.hip=0.3:0.7 \
  --objective "maximize min(distance_m, slope_distance_m, downhill_distance_m, steps_distance_m, rough_distance_m)" \
  --constraint "fell == false" --constraint "slope_fell == false" --constraint "downhill_fell == false" \
  --constraint "steps_fell == false" --constraint "rough_fell == false" \
  --constraint "status == ok" --constraint "slope_status == ok" --constraint "downhill_status == ok" \
  --constraint "steps_status == ok" --constraint "rough_status == ok" \
  --trials "$N" --workers 1 --seed 1 --out "$OUT" "$@"

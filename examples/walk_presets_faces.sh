#!/bin/sh
# A second study for issue 24's controller preset, with the contact reflexes' face rule and
# growing lift (control.feedback.reflex.face_angle_deg, stumble_rate) among its parameters:
# legsim optimize over the feedback gains and the trot's fields, every trial on flat ground
# (examples/walk_flat.toml, the base), 15 deg up and down, 6 cm steps, 4 cm RMS rough ground and
# dry sand (10 cm feet, 0.25 ms step), 10 s each.
#
#   sh examples/walk_presets_faces.sh [TRIALS] [OUT] [legsim optimize options ...]
#
# Objective: the worst of the six distances, each over its walk example's target (1.5 m flat,
# steps and rough; 1.0 m the slopes and sand); constraints: no run falls, every run ends "ok".
# Deterministic for a seed with one worker. Run with the defaults (150 trials, seed 1): 24 trials
# feasible, the best trial 4 (1.316: every distance at least 1.3 times its target), written as
# examples/studies/walk_faces_best.toml. It is not the walk examples' preset: on the steps it walks only at
# its exact values (README "Feedback", benchmarks/walk_robustness.py).
# The terrain lookahead came later and its base now has it on: --set keeps it off, as when
# this study was run.
set -e
N=${1:-150}
OUT=${2:-out/presets/walk_faces}
[ $# -ge 2 ] && shift 2 || shift $#  # the rest (e.g. --set ...) goes to legsim optimize
HERE=$(dirname "$0")
legsim optimize "$HERE/walk_flat.toml" --set control.feedback.lookahead.enabled=false \
  --scenario "slope=ground.terrain.type=slope;ground.terrain.slope_deg=15" \
  --scenario "downhill=ground.terrain.type=slope;ground.terrain.slope_deg=-15" \
  --scenario "steps=ground.terrain.type=steps;ground.terrain.step_height=0.06;ground.terrain.steps_start=0.4" \
  --scenario "rough=ground.terrain.type=rough;ground.terrain.amplitude=0.04;ground.terrain.wavelength=0.3" \
  --scenario "sand=ground.soil.preset=dry_sand;robot.legs.foot_radius=0.1;simulation.timestep=0.00025" \
  --param control.feedback.posture.tilt_gain=0.3:3.0 --param control.feedback.posture.height_gain=0.1:2.0 \
  --param control.feedback.posture.max_extension=0.03:0.09 --param control.feedback.posture.lean_gain=0.0:1.0 \
  --param control.feedback.reflex.reach_rate=0.1:0.6 --param control.feedback.reflex.stumble_lift=0.0:0.05 \
  --param control.feedback.reflex.stumble_back=0.0:0.05 --param control.feedback.reflex.stumble_rate=0.0:1.0 \
  --param control.feedback.reflex.face_angle_deg=45:90 \
  --param gait.trot.frequency=1.2:2.5 --param gait.trot.duty_factor=0.55:0.8 \
  --param gait.trot.hip_amplitude=0.06:0.2 --param gait.trot.knee_lift=0.15:1.3 --param gait.posture.hip=0.5:0.9 \
  --objective "maximize min(distance_m / 1.5, slope_distance_m, downhill_distance_m, steps_distance_m / 1.5, rough_distance_m / 1.5, sand_distance_m)" \
  --constraint "fell == false" --constraint "slope_fell == false" --constraint "downhill_fell == false" \
  --constraint "steps_fell == false" --constraint "rough_fell == false" --constraint "sand_fell == false" \
  --constraint "status == ok" --constraint "slope_status == ok" --constraint "downhill_status == ok" \
  --constraint "steps_status == ok" --constraint "rough_status == ok" --constraint "sand_status == ok" \
  --trials "$N" --workers 1 --seed 1 --out "$OUT" "$@"

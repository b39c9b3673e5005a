#!/bin/sh
# The trot's fields on dry sand alone (examples/walk_sand.toml, the base: the walk preset as
# shipped, 10 cm feet, 0.25 ms step), for a sand walk that holds when its values move. The
# shipped preset walks the sand 1.049 m but, its fields perturbed by 1 %, a median of 0.53 m
# (benchmarks/walk_robustness.py): tuned on one case. Every trial runs the example and five
# variants, each a small change the walk must not depend on: 1 % heavier blocks, 1 % larger
# feet, a 0.2 ms step, the posture's tilt gain 1 % up and the reflexes' reach rate 1 % down.
#
#   sh examples/walk_presets_sand.sh [TRIALS] [OUT] [legsim optimize options ...]
#
# Objective: the worst of the six distances (the target is 1.0 m); constraints: no run falls,
# every run ends "ok". Deterministic for a seed with one worker. Run with the defaults (100
# trials, seed 1): 94 trials feasible, the best trial 54 (its worst distance 2.666 m); its values,
# to three digits, are examples/walk_sand.toml's trot (examples/studies/walk_sand_best.toml).
set -e
N=${1:-100}
OUT=${2:-out/presets/walk_sand}
[ $# -ge 2 ] && shift 2 || shift $#  # the rest (e.g. --set ...) goes to legsim optimize
HERE=$(dirname "$0")
legsim optimize "$HERE/walk_sand.toml" \
  --scenario "heavy=robot.body.density=1010" \
  --scenario "feet=robot.legs.foot_radius=0.101" \
  --scenario "step=simulation.timestep=0.0002" \
  --scenario "tilt=control.feedback.posture.tilt_gain=2.3432" \
  --scenario "reach=control.feedback.reflex.reach_rate=0.29007" \
  --param gait.trot.frequency=1.0:2.5 --param gait.trot.duty_factor=0.6:0.9 \
  --param gait.trot.hip_amplitude=0.08:0.22 --param gait.trot.knee_lift=0.2:0.8 \
  --objective "maximize min(distance_m, heavy_distance_m, feet_distance_m, step_distance_m, tilt_distance_m, reach_distance_m)" \
  --constraint "fell == false" --constraint "heavy_fell == false" --constraint "feet_fell == false" \
  --constraint "step_fell == false" --constraint "tilt_fell == false" --constraint "reach_fell == false" \
  --constraint "status == ok" --constraint "heavy_status == ok" --constraint "feet_status == ok" \
  --constraint "step_status == ok" --constraint "tilt_status == ok" --constraint "reach_status == ok" \
  --trials "$N" --workers 1 --seed 1 --out "$OUT" "$@"

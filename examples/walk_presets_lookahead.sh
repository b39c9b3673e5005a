#!/bin/sh
# The terrain lookahead's fields (control.feedback.lookahead, legsim.physics.lookahead) tuned on
# top of the walk preset as shipped (examples/walk_presets.sh's trial 58: its posture, reflex
# and trot values stay): every trial runs the steps example (examples/walk_steps.toml, the base)
# and the same flight starting 0.43 and 0.46 m ahead (so that no trial passes on where one
# footfall happens to meet a riser), 15 deg up and down, and 4 cm RMS rough ground of seeds 0
# and 1, 10 s each. Flat ground is left out: there the lookahead changes nothing (bit for bit),
# so flat, the clay strip, sand and clay keep their figures.
#
#   sh examples/walk_presets_lookahead.sh [TRIALS] [OUT] [legsim optimize options ...]
#
# Objective: the worst of the seven distances, each over its example's target (1.5 m for the
# steps and rough ground, 1.0 m for the slopes); constraints: no run falls, every run ends "ok".
# Deterministic for a seed with one worker (rerun from the committed files: every trial the
# same). Run with the defaults (150 trials, seed 1): 31 trials feasible, the best trial 144 (its
# worst distance 1.310 times its target); its values, to three digits, are the walk examples'
# lookahead. README "Feedback" gives the figures.
set -e
N=${1:-150}
OUT=${2:-out/presets/walk_lookahead}
[ $# -ge 2 ] && shift 2 || shift $#  # the rest (e.g. --set ...) goes to legsim optimize
HERE=$(dirname "$0")
ROUGH="ground.terrain.type=rough;ground.terrain.amplitude=0.04;ground.terrain.wavelength=0.3"
legsim optimize "$HERE/walk_steps.toml" --set control.feedback.lookahead.enabled=true \
  --scenario "stepsb=ground.terrain.steps_start=0.43" \
  --scenario "stepsc=ground.terrain.steps_start=0.46" \
  --scenario "slope=ground.terrain.type=slope;ground.terrain.slope_deg=15" \
  --scenario "downhill=ground.terrain.type=slope;ground.terrain.slope_deg=-15" \
  --scenario "rough=$ROUGH" \
  --scenario "roughb=$ROUGH;ground.terrain.seed=1" \
  --param control.feedback.lookahead.distance=0.05:0.3 --param control.feedback.lookahead.clearance=0.0:0.05 \
  --param control.feedback.lookahead.edge_margin=0.0:0.08 --param control.feedback.lookahead.rate=0.5:4.0 \
  --param control.feedback.lookahead.relax_rate=0.05:0.5 --param control.feedback.lookahead.max_lift=0.04:0.12 \
  --objective "maximize min(distance_m / 1.5, stepsb_distance_m / 1.5, stepsc_distance_m / 1.5, slope_distance_m, downhill_distance_m, rough_distance_m / 1.5, roughb_distance_m / 1.5)" \
  --constraint "fell == false" --constraint "stepsb_fell == false" --constraint "stepsc_fell == false" \
  --constraint "slope_fell == false" --constraint "downhill_fell == false" \
  --constraint "rough_fell == false" --constraint "roughb_fell == false" \
  --constraint "status == ok" --constraint "stepsb_status == ok" --constraint "stepsc_status == ok" \
  --constraint "slope_status == ok" --constraint "downhill_status == ok" \
  --constraint "rough_status == ok" --constraint "roughb_status == ok" \
  --trials "$N" --workers 1 --seed 1 --out "$OUT" "$@"

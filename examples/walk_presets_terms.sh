#!/bin/sh
# The walk preset's study (examples/walk_presets.sh) with the contact-timed phases and the
# balance on and their fields among the parameters: legsim optimize over the feedback gains, the
# timing's and balance's fields and the trot's, every trial on flat ground
# (examples/walk_flat.toml, the base) and on the terrain of the walk examples (15 deg up and
# down, 6 cm steps, 4 cm RMS rough ground), 10 s each.
#
#   sh examples/walk_presets_terms.sh [TRIALS] [OUT] [legsim optimize options ...]
#
# Objective: the worst of the five distances; constraints: no run falls, every run ends "ok".
# Deterministic for a seed with one worker. Run with the defaults (300 trials, seed 1): 127
# trials feasible, the best trial 205 (its worst distance 1.221 m), written out in
# examples/studies/walk_terms_best.toml; README "Feedback" gives its figures and how they hold.
# The terrain lookahead came later and its base now has it on: --set keeps it off, as when
# this study was run.
set -e
N=${1:-300}
OUT=${2:-out/presets/walk_terms}
[ $# -ge 2 ] && shift 2 || shift $#  # the rest (e.g. --set ...) goes to legsim optimize
HERE=$(dirname "$0")
legsim optimize "$HERE/walk_flat.toml" --set control.feedback.lookahead.enabled=false \
  --set control.feedback.timing.enabled=true --set control.feedback.balance.enabled=true \
  --scenario "slope=ground.terrain.type=slope;ground.terrain.slope_deg=15" \
  --scenario "downhill=ground.terrain.type=slope;ground.terrain.slope_deg=-15" \
  --scenario "steps=ground.terrain.type=steps;ground.terrain.step_height=0.06;ground.terrain.steps_start=0.4" \
  --scenario "rough=ground.terrain.type=rough;ground.terrain.amplitude=0.04;ground.terrain.wavelength=0.3" \
  --param control.feedback.timing.unload_force=2.0:60.0 --param control.feedback.timing.unload_window=0.0:0.3 \
  --param control.feedback.timing.max_hold=0.0:0.2 --param control.feedback.timing.touchdown_window=0.2:1.0 \
  --param control.feedback.timing.sync_rate=0.5:10.0 \
  --param control.feedback.balance.gain=0.0:2.0 --param control.feedback.balance.integral_gain=0.0:3.0 \
  --param control.feedback.balance.max_shift=0.01:0.08 \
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

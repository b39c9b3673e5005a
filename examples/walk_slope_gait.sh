#!/bin/sh
# The slope's own trot (its gait.trot fields and the posture's hip angle) tuned under the walk
# preset as shipped (examples/walk_slope.toml: the feedback's values stay as they are): every
# trial runs the example's 15 degree slope and a 20 degree one, the example with 1 % heavier and
# 1 % lighter blocks, and with the preset's posture and reflex gains 1 % lower and 1 % higher
# (changes the walk must not depend on), 10 s each. Steeper slopes (25 and 30 degrees) are not in
# the study: benchmarks/walk_limits.py tries them on what it finds.
#
#   sh examples/walk_slope_gait.sh [TRIALS] [OUT] [legsim optimize options ...]
#
# Objective: the worst of the six distances over the target (1.0 m); constraints: no run
# falls, every run ends "ok", and the centre of mass ends at most 0.5 m to either side.
# Deterministic for a seed with one worker. README "Feedback" gives the figures.
set -e
N=${1:-240}
OUT=${2:-out/presets/walk_slope_gait}
[ $# -ge 2 ] && shift 2 || shift $#  # the rest (e.g. --set ...) goes to legsim optimize
HERE=$(dirname "$0")
LOW="control.feedback.posture.tilt_gain=2.2968;control.feedback.posture.height_gain=0.3762;control.feedback.reflex.reach_rate=0.29007"
HIGH="control.feedback.posture.tilt_gain=2.3432;control.feedback.posture.height_gain=0.3838;control.feedback.reflex.reach_rate=0.29593"
legsim optimize "$HERE/walk_slope.toml" \
  --scenario "steep=ground.terrain.slope_deg=20" \
  --scenario "heavy=robot.body.density=1010" \
  --scenario "light=robot.body.density=990" \
  --scenario "low=$LOW" \
  --scenario "high=$HIGH" \
  --param gait.trot.frequency=1.0:3.0 --param gait.trot.duty_factor=0.6:0.9 \
  --param gait.trot.hip_amplitude=0.08:0.22 --param gait.trot.knee_lift=0.2:0.8 \
  --param gait.posture.hip=0.4:0.9 \
  --objective "maximize min(distance_m, steep_distance_m, heavy_distance_m, light_distance_m, low_distance_m, high_distance_m) / 1.0" \
  --constraint "fell == false" --constraint "steep_fell == false" --constraint "heavy_fell == false" \
  --constraint "light_fell == false" --constraint "low_fell == false" --constraint "high_fell == false" \
  --constraint "status == ok" --constraint "steep_status == ok" --constraint "heavy_status == ok" \
  --constraint "light_status == ok" --constraint "low_status == ok" --constraint "high_status == ok" \
  --constraint "abs(lateral_drift_m) <= 0.5" --constraint "abs(steep_lateral_drift_m) <= 0.5" \
  --constraint "abs(heavy_lateral_drift_m) <= 0.5" --constraint "abs(light_lateral_drift_m) <= 0.5" \
  --constraint "abs(low_lateral_drift_m) <= 0.5" --constraint "abs(high_lateral_drift_m) <= 0.5" \
  --trials "$N" --workers 1 --seed 1 --out "$OUT" "$@"

#!/bin/sh
# The balance term's fields (control.feedback.balance, legsim.physics.balance) tuned with the term
# on top of the walk preset as shipped (its posture, reflex, lookahead, heading and trot values
# stay): every trial runs 15 deg up (examples/walk_slope.toml, the base) and 20 deg up, flat
# ground, 15 deg down, the steps of walk_steps.toml, the rough ground of walk_rough.toml (its own
# trot) and of seed 1, and the slope and the rough ground with the preset's posture and reflex
# gains 1 % lower and 1 % higher and with 1 % heavier blocks (changes the walk must not depend
# on), 10 s each.
#
#   sh examples/walk_presets_balance.sh [TRIALS] [OUT] [legsim optimize options ...]
#
# Objective: the worst of the fourteen distances, each over its example's target (1.5 m, the
# slopes 1.0 m); constraints: no run falls and every run ends "ok". Deterministic for a seed with
# one worker. README "Feedback" gives the figures. It was run on the files at commit cecee20,
# where walk_slope.toml was on the preset's trot: it now has its own, so a rerun here (from
# walk_slope.toml) runs the slopes on that trot, not the study's (git checkout cecee20 for those).
set -e
N=${1:-80}
OUT=${2:-out/presets/walk_balance}
[ $# -ge 2 ] && shift 2 || shift $#  # the rest (e.g. --set ...) goes to legsim optimize
HERE=$(dirname "$0")
STEPS="ground.terrain.type=steps;ground.terrain.step_height=0.06;ground.terrain.steps_start=0.4;ground.terrain.face_friction=0.5"
ROUGH="ground.terrain.type=rough;ground.terrain.amplitude=0.04;ground.terrain.wavelength=0.3;gait.trot.frequency=2.87;gait.trot.duty_factor=0.834;gait.trot.hip_amplitude=0.162;gait.trot.knee_lift=0.307;gait.posture.hip=0.886"
LOW="control.feedback.posture.tilt_gain=2.2968;control.feedback.posture.height_gain=0.3762;control.feedback.reflex.reach_rate=0.29007"
HIGH="control.feedback.posture.tilt_gain=2.3432;control.feedback.posture.height_gain=0.3838;control.feedback.reflex.reach_rate=0.29593"
HEAVY="robot.body.density=1010"
legsim optimize "$HERE/walk_slope.toml" --set control.feedback.balance.enabled=true \
  --scenario "up20=ground.terrain.slope_deg=20" \
  --scenario "flat=ground.terrain.type=flat" \
  --scenario "down=ground.terrain.slope_deg=-15" \
  --scenario "steps=$STEPS" \
  --scenario "rough=$ROUGH" \
  --scenario "roughb=$ROUGH;ground.terrain.seed=1" \
  --scenario "low=$LOW" --scenario "high=$HIGH" --scenario "heavy=$HEAVY" \
  --scenario "roughlow=$ROUGH;$LOW" --scenario "roughhigh=$ROUGH;$HIGH" --scenario "roughheavy=$ROUGH;$HEAVY" \
  --scenario "stepsheavy=$STEPS;$HEAVY" \
  --param control.feedback.balance.gain=0.0:2.0 --param control.feedback.balance.integral_gain=0.0:3.0 \
  --param control.feedback.balance.max_shift=0.01:0.1 --param control.feedback.balance.filter=0.0:0.3 \
  --objective "maximize min(distance_m, up20_distance_m, flat_distance_m / 1.5, down_distance_m, steps_distance_m / 1.5, rough_distance_m / 1.5, roughb_distance_m / 1.5, low_distance_m, high_distance_m, heavy_distance_m, roughlow_distance_m / 1.5, roughhigh_distance_m / 1.5, roughheavy_distance_m / 1.5, stepsheavy_distance_m / 1.5)" \
  --constraint "fell == false" --constraint "up20_fell == false" --constraint "flat_fell == false" \
  --constraint "down_fell == false" --constraint "steps_fell == false" --constraint "rough_fell == false" \
  --constraint "roughb_fell == false" --constraint "low_fell == false" --constraint "high_fell == false" \
  --constraint "heavy_fell == false" --constraint "roughlow_fell == false" --constraint "roughhigh_fell == false" \
  --constraint "roughheavy_fell == false" --constraint "stepsheavy_fell == false" \
  --constraint "status == ok" --constraint "up20_status == ok" --constraint "flat_status == ok" \
  --constraint "down_status == ok" --constraint "steps_status == ok" --constraint "rough_status == ok" \
  --constraint "roughb_status == ok" --constraint "low_status == ok" --constraint "high_status == ok" \
  --constraint "heavy_status == ok" --constraint "roughlow_status == ok" --constraint "roughhigh_status == ok" \
  --constraint "roughheavy_status == ok" --constraint "stepsheavy_status == ok" \
  --trials "$N" --workers 1 --seed 1 --out "$OUT" "$@"

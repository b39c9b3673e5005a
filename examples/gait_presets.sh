#!/bin/sh
# The study that found the CPG presets of legsim/gait_presets.py (issue 14): for one pattern,
# legsim optimize over the CPG's frequency, duty factor, foot path, trunk pitch (front_rise) and
# coupling; every trial runs 10 s on the paper's soil and again with a Coulomb bound (mu = 0.5).
#
#   sh examples/gait_presets.sh PATTERN [TRIALS] [OUT] [legsim optimize options ...]
#
# Objective: the shorter of the two distances (capped at 1.5 m), minus 10 per unit by which the
# worse of the two runs' duty-factor and phase-lag errors exceed 0.07 (the targets are 0.08);
# constraints: neither run falls, both end "ok". The preset is the best trial (its number is in
# legsim/gait_presets.py beside the values); `legsim optimize` is deterministic for a seed with
# one worker, so the same command finds the same trial. Seed 1 and the ranges below for walk, trot,
# bound and gallop; pace, which needs a faster stride with more overlap, seed 2 with
# frequency 2.5:5, duty factor 0.6:0.9, step length 0.02:0.06 and clearance 0.02:0.06.
set -e
P=${1:?usage: gait_presets.sh PATTERN [TRIALS] [OUT]}
N=${2:-150}
OUT=${3:-out/presets/$P}
[ $# -ge 3 ] && shift 3 || shift $#  # the rest (e.g. --set ...) goes to legsim optimize
SEED=1 FREQ=1.0:3.5 DUTY=0.4:0.8 STEP=0.02:0.1 CLEAR=0.03:0.1
if [ "$P" = pace ]; then SEED=2 FREQ=2.5:5.0 DUTY=0.6:0.9 STEP=0.02:0.06 CLEAR=0.02:0.06; fi
HERE=$(dirname "$0")
legsim optimize "$HERE/paper_quadruped.toml" --set gait.type="cpg" --set gait.cpg.pattern="$P" \
  --set simulation.duration=10 --scenario "coulomb=ground.soil.friction=0.5" \
  --param gait.cpg.frequency=$FREQ --param gait.cpg.duty_factor=$DUTY --param gait.cpg.step_length=$STEP \
  --param gait.cpg.clearance=$CLEAR --param gait.cpg.body_height=0.26:0.33 --param gait.cpg.front_rise=-0.04:0.04 \
  --param gait.cpg.coupling=0.5:4.0 --param gait.cpg.foot_offset=-0.03:0.03 \
  --objective "maximize min(distance_m, coulomb_distance_m, 1.5) - 10 * max(duty_factor_error - 0.07, coulomb_duty_factor_error - 0.07, 0) - 10 * max(phase_lag_error - 0.07, coulomb_phase_lag_error - 0.07, 0)" \
  --constraint "fell == false" --constraint "coulomb_fell == false" \
  --constraint "status == ok" --constraint "coulomb_status == ok" \
  --trials "$N" --workers 1 --seed "$SEED" --out "$OUT" "$@"

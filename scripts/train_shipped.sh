#!/usr/bin/env bash
# Trains the shipped set into weights/<airframe>/ (or $OUT): the region model, then the four locators (and
# with MEMBER2=1 a second locator ensemble member), all on the scenarios' whole physics family.
# A locator window rarely repeats a flight: 1,280 flights per motor for 4,800 windows each. Each
# step rewrites its models and its part of the model card; SKIP_REGION=1 keeps $OUT's region
# model. One thread per matrix product: at these model sizes candle's split over both cores is
# slower.
set -euo pipefail
cd "$(dirname "$0")/.."
# AIRFRAME: the airframe file the set is for; TRAIN_BIN: a built rotorfdi-train to run instead
# of `cargo run` (so that a long run does not pick up edits made meanwhile); EXTRA: more
# rotorfdi-train flags for every step (e.g. "--partial-failure-share 0.5").
AIRFRAME=${AIRFRAME:-sim/airframes/hexadecarotor.toml}
OUT=${OUT:-weights/$(basename "$AIRFRAME" .toml)}
export RAYON_NUM_THREADS=${RAYON_NUM_THREADS:-1}
FEATURES=${FEATURES:-roll,pitch,yaw,roll_rate,pitch_rate,yaw_rate,roll_setpoint_rate,pitch_setpoint_rate,yaw_setpoint_rate,roll_innovation,pitch_innovation,yaw_innovation,roll_setpoint,pitch_setpoint}
TRAIN="${TRAIN_BIN:-cargo run --release -q -p rotorfdi-train --} --airframe $AIRFRAME --scenarios sim/scenarios --out $OUT --hidden-region 32 --hidden-locator 64"
step() { echo "== $* ($(date -u +%H:%M:%S))"; }

if [ "${SKIP_REGION:-0}" = 1 ]; then step "region kept ($OUT/region.safetensors)"; else
step region
$TRAIN --seed 8 --flights 480 --region-windows 15000 6000 --only region ${EXTRA:-} \
    --region-features $FEATURES --yaw-steps-per-minute 0.5 3 --yaw-step-deg 10 180 \
    --region-early-windows 0.3 0.4 --region-min-post-fault-steps 3
fi
step locators
$TRAIN --seed 1 --flights 1280 --locator-windows 4800 --locator-no-fault-windows 4800 \
    --locator-min-post-fault-steps 5 --locator-early-windows 0.3 0.5 --only locators ${EXTRA:-} \
    --locator-features $FEATURES
[ "${MEMBER2:-0}" = 1 ] || { step done; exit 0; }
step "locator ensemble member 2 (no-fault windows mined by the new region model)"
$TRAIN --seed 3 --flights 1280 --locator-windows 4800 --locator-no-fault-windows 4800 \
    --locator-min-post-fault-steps 5 --locator-early-windows 0.3 0.5 --only locators ${EXTRA:-} \
    --locator-features $FEATURES --member 2 --locator-hard-negative-model "$OUT/region.safetensors"
step done

#!/usr/bin/env bash
# Trains the with-commands set into weights/<airframe>/commands/ (or $OUT): a region model and the
# locators that read the fourteen attitude columns plus every rotor's motor-command spread and
# its change (`command_N`, `command_change_N`, see crates/residual/src/commands.rs), the three
# torque mismatches and the three torque innovations (crates/residual/src/torque.rs), on the
# scenarios' whole physics family with the published commands' thrust curve and PWM
# quantisation randomized, then (MINE=1, the default) the region model once more on hard negatives
# mined by its first version. Smaller than train_shipped.sh: the commands make the task easier
# and the set was trained within one session (flights and windows at about 60 %).
set -euo pipefail
cd "$(dirname "$0")/.."
# AIRFRAME: the airframe file the set is for (its rotor count sets the command columns);
# TRAIN_BIN: a built rotorfdi-train to run instead of `cargo run` (so that a long run does not
# pick up edits made meanwhile). SKIP_REGION=1 / SKIP_LOCATORS=1 leave that part out (two runs
# into two folders use both cores; a model card has one writer at a time). EXTRA: more
# rotorfdi-train flags for every call (e.g. EXTRA="--reallocated-share 0.25").
AIRFRAME=${AIRFRAME:-sim/airframes/hexadecarotor.toml}
OUT=${OUT:-weights/$(basename "$AIRFRAME" .toml)/commands}
ROTORS=${ROTORS:-$(grep -c '^\[\[rotor\]\]' "$AIRFRAME")}
mkdir -p "$OUT"
export RAYON_NUM_THREADS=${RAYON_NUM_THREADS:-1}
ATTITUDE=roll,pitch,yaw,roll_rate,pitch_rate,yaw_rate,roll_setpoint_rate,pitch_setpoint_rate,yaw_setpoint_rate,roll_innovation,pitch_innovation,yaw_innovation,roll_setpoint,pitch_setpoint
COMMANDS=$(for i in $(seq 1 "$ROTORS"); do printf ",command_%d" "$i"; done)$(for i in $(seq 1 "$ROTORS"); do printf ",command_change_%d" "$i"; done)
TORQUE=,torque_mismatch_roll,torque_mismatch_pitch,torque_mismatch_yaw,torque_innovation_roll,torque_innovation_pitch,torque_innovation_yaw
FEATURES=${FEATURES:-$ATTITUDE$COMMANDS$TORQUE}
TRAIN="${TRAIN_BIN:-cargo run --release -q -p rotorfdi-train --} --airframe $AIRFRAME --scenarios sim/scenarios --out $OUT --hidden-region 32 --hidden-locator 64"
step() { echo "== $* ($(date -u +%H:%M:%S))"; }

if [ "${SKIP_REGION:-0}" = 1 ]; then step "region kept ($OUT/region.safetensors)"; else
step region
$TRAIN --seed 18 --flights 320 --region-windows 10000 4000 --only region ${EXTRA:-} \
    --region-features "$FEATURES" --yaw-steps-per-minute 0.5 3 --yaw-step-deg 10 180 \
    --region-early-windows 0.3 0.4 --region-min-post-fault-steps 3
fi
if [ "${SKIP_LOCATORS:-0}" = 1 ]; then step "locators kept"; else
step locators
$TRAIN --seed 11 --flights 800 --locator-windows 3000 --locator-no-fault-windows 3000 \
    --locator-min-post-fault-steps 5 --locator-early-windows 0.3 0.5 --only locators ${EXTRA:-} \
    --locator-features "$FEATURES"
fi
# The shipped sets' region models were then retrained on the fault-free windows the first one
# scored highest (half to a quarter of the false flags, docs/commands.md, docs/airframes.md).
if [ "${SKIP_REGION:-0}" != 1 ] && [ "${MINE:-1}" = 1 ]; then
step "region on hard negatives mined by the first region model"
miner=$(mktemp -d)/miner.safetensors
cp "$OUT/region.safetensors" "$miner"
$TRAIN --seed 9 --flights 320 --region-windows 10000 4000 --only region ${EXTRA:-} \
    --region-features "$FEATURES" --yaw-steps-per-minute 0.5 3 --yaw-step-deg 10 180 \
    --region-early-windows 0.3 0.4 --region-min-post-fault-steps 3 --hard-negative-model "$miner"
fi
step done

#!/usr/bin/env bash
# The with-commands set's leave-one-out rows: for each MEMBER, a with-commands set trained
# without it (rotorfdi-train --hold-out-physics MEMBER, the attitude columns plus every rotor's
# command spread and change and the six torque columns, as scripts/train_commands.sh; FEATURES=
# for another list, the rows of 2026-12-22 had no torque columns) at leave_one_out.sh's reduced scale
# (region 160 flights, locators 320, hidden 32), beside the shipped attitude set, then scored
# on MEMBER alone with the shipped thresholds: `rotorfdi eval` prints both rows, and the
# with-commands row is the held-out one. MEMBER `all` trains on the whole family at the same
# scale and is scored on each of ALL_TARGETS (default: ardupilot), the row to compare with.
# ~25 min per set on this 2-core machine. LOO_DIR, EVAL_SEED, EVAL_FLIGHTS and EVAL_HOURS may
# be set; AIRFRAME=sim/airframes/NAME.toml for another airframe's sets (beside weights/NAME/;
# its rotor count sets the command columns).
#
#   scripts/leave_one_out_commands.sh all ardupilot    (the whole family, then one held out)
set -euo pipefail
cd "$(dirname "$0")/.."
AIRFRAME=${AIRFRAME:-sim/airframes/hexadecarotor.toml}
NAME=$(basename "$AIRFRAME" .toml)
ROOT=${LOO_DIR:-target/loo-commands}
EVAL_SEED=${EVAL_SEED:-1}
EVAL_FLIGHTS=${EVAL_FLIGHTS:-512}
EVAL_HOURS=${EVAL_HOURS:-10}
ROTORS=${ROTORS:-$(grep -c '^\[\[rotor\]\]' "$AIRFRAME")}
export RAYON_NUM_THREADS=${RAYON_NUM_THREADS:-1}
ATTITUDE=roll,pitch,yaw,roll_rate,pitch_rate,yaw_rate,roll_setpoint_rate,pitch_setpoint_rate,yaw_setpoint_rate,roll_innovation,pitch_innovation,yaw_innovation,roll_setpoint,pitch_setpoint
COMMANDS=$(for i in $(seq 1 "$ROTORS"); do printf ",command_%d" "$i"; done)$(for i in $(seq 1 "$ROTORS"); do printf ",command_change_%d" "$i"; done)
TORQUE=,torque_mismatch_roll,torque_mismatch_pitch,torque_mismatch_yaw,torque_innovation_roll,torque_innovation_pitch,torque_innovation_yaw
FEATURES=${FEATURES:-$ATTITUDE$COMMANDS$TORQUE}
[ $# -gt 0 ] || { echo "usage: $0 MEMBER ..." >&2; exit 2; }
cargo build --release -q -p rotorfdi -p rotorfdi-train
for member in "$@"; do
    out="$ROOT/$member"
    mkdir -p "$out/commands"
    cp "weights/$NAME/"*.safetensors "weights/$NAME/detector.json" "weights/$NAME/model-card.json" "$out/"
    cp "weights/$NAME/commands/detector.json" "$out/commands/"
    hold=()
    [ "$member" = all ] || hold=(--hold-out-physics "$member")
    common=(--airframe "$AIRFRAME" --scenarios sim/scenarios
        --out "$out/commands" --hidden-region 32 --hidden-locator 32 --threads 1 "${hold[@]}")
    if [ ! -f "$out/commands/trained" ]; then
        echo "== $member: training ($(date -u +%H:%M:%S))"
        ./target/release/rotorfdi-train "${common[@]}" --seed 18 --flights 160 \
            --region-windows 10000 4000 --only region --region-features "$FEATURES" \
            --yaw-steps-per-minute 0.5 3 --yaw-step-deg 10 180 \
            --region-early-windows 0.3 0.4 --region-min-post-fault-steps 3 \
            > "$out/train-region.log" 2>&1
        ./target/release/rotorfdi-train "${common[@]}" --seed 11 --flights 320 \
            --locator-windows 3200 --locator-no-fault-windows 3200 \
            --locator-min-post-fault-steps 5 --locator-early-windows 0.3 0.5 --only locators \
            --locator-features "$FEATURES" > "$out/train-locators.log" 2>&1
        touch "$out/commands/trained"
    fi
    targets=("$member")
    # shellcheck disable=SC2206
    [ "$member" = all ] && targets=(${ALL_TARGETS:-ardupilot})
    for target in "${targets[@]}"; do
        echo "== $member scored on $target ($(date -u +%H:%M:%S))"
        ./target/release/rotorfdi eval --airframe "$AIRFRAME" --weights "$out" --physics "$target" --seed "$EVAL_SEED" \
            --failure-flights "$EVAL_FLIGHTS" --fault-free-hours "$EVAL_HOURS" --window-flights 0 \
            > "$out/eval-$target.md" 2> "$out/eval-$target.log"
    done
done
echo "== done ($(date -u +%H:%M:%S))"

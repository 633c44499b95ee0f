#!/usr/bin/env bash
# The leave-one-out table: for each member of the physics family, a set trained without it
# (rotorfdi-train --hold-out-physics MEMBER) scored on it alone (rotorfdi eval --physics
# MEMBER), beside a set trained on the whole family at the same scale and scored on the same
# flights. Reduced scale (half the shipped region flights, a quarter of the locators', hidden
# 32 locators, one locator per region): the table compares what the physics teaches at equal
# capacity; ~35 min per set on one core. FEATURES, LOO_DIR, EVAL_SEED, EVAL_FLIGHTS,
# EVAL_HOURS and ALL_TARGETS (the members the whole-family set is scored on) may be set.
#
#   scripts/leave_one_out.sh [MEMBER ...]      (default: every member, then "all")
#   scripts/loo_table.py target/loo            (the Markdown table from the eval reports)
set -euo pipefail
cd "$(dirname "$0")/.."
ROOT=${LOO_DIR:-target/loo}
EVAL_SEED=${EVAL_SEED:-1}
EVAL_FLIGHTS=${EVAL_FLIGHTS:-512}
EVAL_HOURS=${EVAL_HOURS:-10}
export RAYON_NUM_THREADS=${RAYON_NUM_THREADS:-1}
MEMBERS=${*:-"all coast propeller_loss brake spin_down no_spin_inertia ardupilot px4 strong_aero full_wake_recovery"}
FEATURES=${FEATURES:-roll,pitch,yaw,roll_rate,pitch_rate,yaw_rate,roll_setpoint_rate,pitch_setpoint_rate,yaw_setpoint_rate,roll_innovation,pitch_innovation,yaw_innovation,roll_setpoint,pitch_setpoint}
cargo build --release -q -p rotorfdi -p rotorfdi-train
for member in $MEMBERS; do
    out="$ROOT/$member"
    mkdir -p "$out"
    # One set of thresholds for every row (DETECTOR=file to use others; tuned on the whole-
    # family set on evaluation seed 2, reported here on seed 1).
    if [ -n "${DETECTOR:-}" ]; then
        cp "$DETECTOR" "$out/detector.json"
    else
        cat > "$out/detector.json" <<'JSON'
{"region_every": 1, "region_confidence": 0.995, "region_consecutive": 2, "locator_confidence": 0.7, "locator_consecutive": 5, "locator_max_wait_steps": 50, "region_stream_spacing": 26, "locator_lead_votes": 1, "locator_undecided": "release"}
JSON
    fi
    hold=()
    [ "$member" = all ] || hold=(--hold-out-physics "$member")
    common=(--airframe sim/airframes/hexadecarotor.toml --scenarios sim/scenarios --out "$out"
        --hidden-region 32 --hidden-locator 32 --threads 1 "${hold[@]}")
    if [ ! -f "$out/locator-r4.safetensors" ]; then
        echo "== $member: training ($(date -u +%H:%M:%S))"
        ./target/release/rotorfdi-train "${common[@]}" --seed 8 --flights 160 \
            --region-windows 10000 4000 --only region --region-features "$FEATURES" \
            --yaw-steps-per-minute 0.5 3 --yaw-step-deg 10 180 \
            --region-early-windows 0.3 0.4 --region-min-post-fault-steps 3 > "$out/train-region.log" 2>&1
        ./target/release/rotorfdi-train "${common[@]}" --seed 1 --flights 320 \
            --locator-windows 3200 --locator-no-fault-windows 3200 \
            --locator-min-post-fault-steps 5 --locator-early-windows 0.3 0.5 --only locators \
            --locator-features "$FEATURES" > "$out/train-locators.log" 2>&1
    fi
    [ "${EVAL:-1}" = 0 ] && continue
    targets=("$member")
    # shellcheck disable=SC2206
    [ "$member" = all ] && targets=(${ALL_TARGETS:-coast propeller_loss brake spin_down no_spin_inertia ardupilot px4 strong_aero full_wake_recovery})
    for target in "${targets[@]}"; do
        echo "== $member scored on $target ($(date -u +%H:%M:%S))"
        ./target/release/rotorfdi eval --weights "$out" --physics "$target" --seed "$EVAL_SEED" \
            --failure-flights "$EVAL_FLIGHTS" --fault-free-hours "$EVAL_HOURS" --window-flights 0 --json \
            > "$out/eval-$target.json" 2> "$out/eval-$target.log"
    done
    echo "== $member scored on the whole family ($(date -u +%H:%M:%S))"
    ./target/release/rotorfdi eval --weights "$out" --seed "$EVAL_SEED" \
        --failure-flights "$EVAL_FLIGHTS" --fault-free-hours "$EVAL_HOURS" --window-flights 0 --json \
        > "$out/eval-family.json" 2> "$out/eval-family.log"
done
echo "== done ($(date -u +%H:%M:%S))"

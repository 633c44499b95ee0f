#!/usr/bin/env bash
# Scores a grid of detector thresholds on one evaluation seed (default 1, the tuning seed;
# the report is on seed 0), one Markdown row each: the thresholds go into detector.json only
# after this, and are reported on another seed.
#
#   scripts/tune_thresholds.sh WEIGHTS [SEED]
#
# SET=commands tunes the with-commands set (WEIGHTS/commands/) with the commands streamed;
# the default tunes the attitude-only set on attitude alone. AIRFRAME=file for a set of
# another airframe; REGION_GRID / LOCATOR_GRID="confidence consecutive,..." for other grids
# (LOCATOR_GRID="0.9 2", one pair, for a set without locators: a quad). SECOND=N adds N
# closed-loop second-failure flights and two columns: second motors right (of the flights
# whose first decision was right) and false second flags (early ones included).
set -euo pipefail
cd "$(dirname "$0")/.."
WEIGHTS=${1:?weights folder}
SEED=${2:-1}
FLIGHTS=${FLIGHTS:-512}
HOURS=${HOURS:-10}
AIRFRAME=${AIRFRAME:-sim/airframes/hexadecarotor.toml}
IFS=',' read -r -a REGION_GRID <<< "${REGION_GRID:-0.995 2,0.999 2,0.999 3}"
IFS=',' read -r -a LOCATOR_GRID <<< "${LOCATOR_GRID:-0.9 2,0.8 3,0.7 5,0.6 8}"
if [ "${SET:-attitude}" = commands ]; then SETFLAGS="--commands-detector-config"; else SETFLAGS="--attitude-only --detector-config"; fi
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
base='"region_every": 1, "region_stream_spacing": 26, "locator_max_wait_steps": 50, "locator_lead_votes": 1, "locator_undecided": "release"'
# The set's own torque-balance table (docs/torque-balance.md) stays on for every row;
# TORQUE_BALANCE='{...}' replaces it, TORQUE_BALANCE=null switches it off.
if [ "${SET:-attitude}" = commands ]; then own="$WEIGHTS/commands/detector.json"; else own="$WEIGHTS/detector.json"; fi
balance=${TORQUE_BALANCE:-$(python3 -c 'import json, sys; print(json.dumps(json.load(open(sys.argv[1])).get("torque_balance")))' "$own")}
base="$base, \"torque_balance\": $balance"
SECONDFLAGS=""; HEAD=""; RULE=""
if [ "${SECOND:-0}" -gt 0 ]; then
    SECONDFLAGS="--second-failure-flights $SECOND"; HEAD=" second motor right | false second flags |"; RULE="---|---|"
fi
echo "| region | locator | accuracy | correct / wrong / missed / early | p50 / p95 | false flags |$HEAD"
echo "|---|---|---|---|---|---|$RULE"
for region in "${REGION_GRID[@]}"; do
    set -- $region; rc=$1; rn=$2
    for locator in "${LOCATOR_GRID[@]}"; do
        set -- $locator; lc=$1; ln=$2
        echo "{$base, \"region_confidence\": $rc, \"region_consecutive\": $rn, \"locator_confidence\": $lc, \"locator_consecutive\": $ln}" > "$work/d.json"
        ./target/release/rotorfdi eval --airframe "$AIRFRAME" --weights "$WEIGHTS" $SETFLAGS "$work/d.json" --seed "$SEED" \
            --failure-flights "$FLIGHTS" --fault-free-hours "$HOURS" --window-flights 0 $SECONDFLAGS --json 2>/dev/null > "$work/r.json"
        python3 - "$work/r.json" "$rc × $rn" "$lc × $ln" <<'PY'
import json, sys
s = json.load(open(sys.argv[1]))["cascade"]
lat = s.get("latency") or {}
lat = f'{lat["p50_s"]:.3f} / {lat["p95_s"]:.3f} s' if lat else "–"
row = f'| {sys.argv[2]} | {sys.argv[3]} | {100*s["motor_accuracy"]:.2f} % | {s["correct"]} / {s["wrong_motor"]} / {s["missed"]} / {s["early_false_alarms"]} | {lat} | {s["false_flags"]} in {s["fault_free_hours"]:.1f} h |'
seconds = json.load(open(sys.argv[1])).get("second_failures") or []
if seconds:
    right = [r for r in seconds if r["first_outcome"]["kind"] == "correct"]
    with_second = [r for r in right if r["second"]]
    found = sum(r["second_outcome"]["kind"] == "correct" for r in with_second)
    false = sum(r["second_outcome"]["kind"] == "false_alarm" for r in right)
    hours = sum(r["rearmed_s"] for r in right if not r["second"]) / 3600
    row += f' {found} / {len(with_second)} ({100 * found / max(len(with_second), 1):.1f} %) | {false} in {hours:.2f} h |'
print(row)
PY
    done
done

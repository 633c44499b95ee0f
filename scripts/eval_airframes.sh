#!/usr/bin/env bash
# One Markdown row per shipped airframe set (weights/<name>/, scored on sim/airframes/<name>.toml):
# the README's airframe table. Seed 0 (training never draws it); thresholds were tuned on seed 1.
#
#   scripts/eval_airframes.sh [NAME ...]        # default: every folder in weights/
#
# SET=commands scores each set's with-commands models (weights/<name>/commands/) with the
# commands streamed, on the same flights; WEIGHTS_ROOT=dir reads <dir>/<name> instead.
set -euo pipefail
cd "$(dirname "$0")/.."
FLIGHTS=${FLIGHTS:-512}
HOURS=${HOURS:-10}
SEED=${SEED:-0}
ROOT=${WEIGHTS_ROOT:-weights}
names=("$@")
[ ${#names[@]} -gt 0 ] || names=($(ls "$ROOT"))
if [ "${SET:-attitude}" = commands ]; then INPUTS=(); LABEL=" + commands"; else INPUTS=(--attitude-only); LABEL=""; fi
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
echo "| airframe | rotors | right motor | wrong (coaxial partner) / missed / early | latency p50 / p95 | false flags |"
echo "|---|---|---|---|---|---|"
for name in "${names[@]}"; do
    ./target/release/rotorfdi eval --airframe "sim/airframes/$name.toml" --weights "$ROOT/$name" \
        "${INPUTS[@]}" --seed "$SEED" --failure-flights "$FLIGHTS" --fault-free-hours "$HOURS" \
        --window-flights 0 --json 2>/dev/null > "$work/r.json"
    python3 - "$work/r.json" "$name$LABEL" "sim/airframes/$name.toml" <<'PY'
import json, sys, tomllib
report = json.load(open(sys.argv[1]))
rotors = tomllib.load(open(sys.argv[3], "rb"))["rotor"]
# Coaxial partners: rotors at one place in x, y (the simulator's own rule).
def partner(a, b):
    (ax, ay, _), (bx, by, _) = rotors[a - 1]["position_m"], rotors[b - 1]["position_m"]
    return a != b and abs(ax - bx) < 0.01 and abs(ay - by) < 0.01
s = report["cascade"]
partners = sum(1 for f in report["flights"]
               if f.get("fault") and f["cascade"]["kind"] == "wrong_motor"
               and partner(f["fault"]["motor"], f["cascade"]["motor"]))
lat = s.get("latency") or {}
lat = f'{lat["p50_s"]:.3f} / {lat["p95_s"]:.3f} s' if lat else "–"
print(f'| {sys.argv[2]} | {len(rotors)} | {100*s["motor_accuracy"]:.1f} % | {s["wrong_motor"]} ({partners}) / {s["missed"]} / {s["early_false_alarms"]} | {lat} | {s["false_flags"]} in {s["fault_free_hours"]:.0f} h |')
PY
done

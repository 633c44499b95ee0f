#!/usr/bin/env bash
# What each structural change of the physics costs a set of weights: every member of the
# family added alone to the nominal simulator (the one before the family), on the eight
# scenarios of that simulator, and the nominal physics on the three newer scenarios.
#
#   scripts/structure_table.sh WEIGHTS [OUT_DIR]     (JSON reports, then the Markdown table)
set -euo pipefail
cd "$(dirname "$0")/.."
WEIGHTS=${1:?weights folder}
OUT=${2:-target/structure/$(basename "$WEIGHTS")}
SEED=${EVAL_SEED:-2}
mkdir -p "$OUT"
OLD=(attitude_steps climb_descent figure_eight hover_high hover_low hover_yaw orbit waypoints)
NEW=(stick_slams offboard_attitude takeoff_landing)
old=(); for s in "${OLD[@]}"; do old+=("sim/scenarios/$s.toml"); done
new=(); for s in "${NEW[@]}"; do new+=("sim/scenarios/$s.toml"); done
run() {
    local name=$1; shift
    ./target/release/rotorfdi eval --weights "$WEIGHTS" --seed "$SEED" --failure-flights 256 \
        --fault-free-hours 4 --window-flights 0 --json "$@" > "$OUT/$name.json" 2> "$OUT/$name.log"
}
run nominal --scenarios "${old[@]}" --physics nominal
for member in spin_down coast propeller_loss brake no_spin_inertia ardupilot strong_aero full_wake_recovery; do
    run "nominal+$member" --scenarios "${old[@]}" --physics nominal --physics "$member"
done
run new_scenarios --scenarios "${new[@]}" --physics nominal
run family --scenarios sim/scenarios
python3 - "$OUT" <<'PY'
import json, sys
from pathlib import Path
sys.path.insert(0, "scripts")
from loo_table import partners
out = Path(sys.argv[1])
print("| physics | motor accuracy | wrong (coaxial partner) / missed | latency p50 / p95 | false flags |")
print("|---|---|---|---|---|")
for path in sorted(out.glob("*.json"), key=lambda p: (p.stem != "nominal", p.stem == "family", p.stem)):
    r = json.loads(path.read_text())
    s = r["cascade"]
    partner = partners(r["flights"])
    lat = s.get("latency") or {}
    lat = f'{lat["p50_s"]:.3f} / {lat["p95_s"]:.3f} s' if lat else "–"
    false = s["false_flags"] + s["early_false_alarms"]
    print(f'| {path.stem} | {100*s["motor_accuracy"]:.1f} % | {s["wrong_motor"]} ({partner}) / {s["missed"]} | {lat} | {false} in {s["fault_free_hours"]:.0f} h |')
PY

#!/usr/bin/env python3
"""The leave-one-out table from scripts/leave_one_out.sh's eval reports.

    scripts/loo_table.py [target/loo]

For each physics member: the set trained on the whole family ("all") and the set trained
without that member ("held out"), both scored on flights of that member alone (the same
flights: same eval seed and member), as motor accuracy, wrong (coaxial partner), missed,
latency p50 / p95 and false flags in the fault-free hours.
"""
import json
import sys
from pathlib import Path

MEMBERS = ["spin_down", "coast", "propeller_loss", "brake", "no_spin_inertia",
           "ardupilot", "px4", "strong_aero", "full_wake_recovery"]


def partners(flights):
    """Wrong motors that were the failed rotor's coaxial partner (16-rotor reference: k, k+8)."""
    n = 0
    for f in flights:
        c = f["cascade"]
        if c["kind"] == "wrong_motor" and f["fault"] and c["motor"]:
            a, b = f["fault"]["motor"], c["motor"]
            n += abs(a - b) == 8
    return n


def cell(path):
    if not path.exists():
        return "–"
    report = json.loads(path.read_text())
    s = report["cascade"]
    lat = s.get("latency") or {}
    p50 = f'{lat["p50_s"]:.2f}' if lat else "–"
    p95 = f'{lat["p95_s"]:.2f}' if lat else "–"
    false = s["false_flags"] + s["early_false_alarms"]
    return (f'{100 * s["motor_accuracy"]:.1f} %, {s["wrong_motor"]} ({partners(report["flights"])})'
            f' / {s["missed"]}, {p50} / {p95} s, {false} in {s["fault_free_hours"]:.0f} h')


def main():
    root = Path(sys.argv[1] if len(sys.argv) > 1 else "target/loo")
    print("| member | trained on the whole family | trained without it (held out) |")
    print("|---|---|---|")
    for m in MEMBERS:
        cells = cell(root / "all" / f"eval-{m}.json"), cell(root / m / f"eval-{m}.json")
        if cells != ("–", "–"):  # members not run (yet) are left out, not printed empty
            print(f"| {m} | {cells[0]} | {cells[1]} |")
    print(f"| whole family | {cell(root / 'all' / 'eval-family.json')} | |")
    print("\n(motor accuracy, wrong motors (of which the coaxial partner) / missed, latency"
          " p50 / p95, false flags on fault-free flights and before failures)")


if __name__ == "__main__":
    main()

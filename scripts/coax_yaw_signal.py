#!/usr/bin/env python3
"""How much yaw is there to tell a failed rotor from its coaxial partner?

The two rotors of an arm make the same roll/pitch moment; only their spin differs, so a
locator tells them apart by the sign of the yaw disturbance alone. This script measures that
signal on simulated failures, as the detector sees it: it flies `rotorfdi sim` failures of
both rotors of several arms, replays each log with `rotorfdi replay --mcap-out`, and reads
the yaw-rate residual (setpoint - measured) the models are fed.

For each flight and each horizon dt it takes the mean yaw-rate residual over the dt after
the failure, as a z-score against the same-length means of the 4 s before it, signed so that
positive is the direction the failed rotor's spin predicts. It prints the median and the share
of flights whose sign is right: the accuracy of the simplest rule that tells a coaxial pair
apart, per scenario. For scale, the last column is the same z-score (unsigned, the larger of
roll and pitch) of the roll/pitch-rate residuals over the first 0.1 s, the signal that tells
the arm.

Needs the release binary (`cargo build --release`) and the `mcap` Python package. From the
repository root:

    python3 scripts/coax_yaw_signal.py --out-dir /tmp/coax
"""

import argparse
import collections
import json
import math
import os
import statistics
import subprocess

from mcap.reader import make_reader

HORIZONS_S = (0.1, 0.2, 0.3, 0.5, 1.0)
FAULT_AT_S = 12.0


def spin_sign(motor, arms):
    """+1 when the motor spins CCW seen from above (sim/airframes/hexadecarotor.toml: top
    rotors on odd arms CCW, even arms CW, each bottom rotor opposite its top one)."""
    arm = (motor - 1) % arms + 1
    top = motor <= arms
    return 1 if (arm % 2 == 1) == top else -1


def fly_and_replay(binary, scenario, seed, motor, out_dir):
    stem = os.path.join(out_dir, f"{scenario}-{seed}-{motor}")
    subprocess.run(
        [binary, "sim", "--scenario", f"sim/scenarios/{scenario}.toml", "--seed", str(seed),
         "--fault", f"{motor}@{FAULT_AT_S}", "--out", stem + ".mcap"],
        check=True, capture_output=True)
    replay = subprocess.run(
        [binary, "replay", stem + ".mcap", "--json", "--mcap-out", stem + ".out.mcap"],
        check=True, capture_output=True, text=True)
    summary = next(json.loads(line) for line in replay.stdout.splitlines()
                   if '"summary"' in line)
    rows = []
    with open(stem + ".out.mcap", "rb") as f:
        for _, _, message in make_reader(f).iter_messages(topics=["/rotorfdi/replay/residual"]):
            d = json.loads(message.data)
            rows.append((d["timestamp_us"] * 1e-6, d["yaw_rate"], d["roll_rate"],
                         d["pitch_rate"]))
    # The sim's fault time counts from the start of its log.
    return rows, summary["log_start_s"] + FAULT_AT_S


def signed_z(rows, fault_s, horizon_s, sign, column=1):
    steps = max(1, int(round(horizon_s * 50)))
    before = [r[column] for r in rows if fault_s - 4.0 < r[0] < fault_s]
    after = [r[column] for r in rows if fault_s < r[0] <= fault_s + horizon_s + 1e-6]
    means = [sum(before[i:i + steps]) / steps for i in range(len(before) - steps)]
    mu = sum(means) / len(means)
    sd = math.sqrt(sum((m - mu) ** 2 for m in means) / len(means))
    return sign * (sum(after) / len(after) - mu) / sd


def main():
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--binary", default="target/release/rotorfdi")
    parser.add_argument("--out-dir", required=True)
    parser.add_argument("--seeds", type=int, default=6, help="flights per motor and scenario")
    parser.add_argument("--scenarios", nargs="+", default=[
        "hover_low", "hover_yaw", "orbit", "waypoints", "figure_eight", "attitude_steps"])
    parser.add_argument("--motors", nargs="+", type=int, default=[1, 9, 2, 10, 3, 11, 4, 12],
                        help="pairs of coaxial partners (k and k + 8)")
    parser.add_argument("--arms", type=int, default=8)
    args = parser.parse_args()
    os.makedirs(args.out_dir, exist_ok=True)
    by_scenario = collections.defaultdict(list)
    for scenario in args.scenarios:
        for seed in range(1, args.seeds + 1):
            for motor in args.motors:
                rows, fault_s = fly_and_replay(args.binary, scenario, 1000 * seed + motor,
                                               motor, args.out_dir)
                sign = spin_sign(motor, args.arms)
                arm = max(abs(signed_z(rows, fault_s, 0.1, 1, c)) for c in (2, 3))
                by_scenario[scenario].append(
                    [signed_z(rows, fault_s, h, sign) for h in HORIZONS_S] + [arm])
    everything = [z for flights in by_scenario.values() for z in flights]
    print("| scenario | flights | " + " | ".join(f"yaw {h} s" for h in HORIZONS_S)
          + " | roll/pitch 0.1 s |")
    print("|---|---|" + "---|" * (len(HORIZONS_S) + 1))
    for name, flights in [*sorted(by_scenario.items()), ("all", everything)]:
        cells = []
        for k in range(len(HORIZONS_S)):
            z = [f[k] for f in flights]
            right = sum(1 for v in z if v > 0) / len(z)
            cells.append(f"{statistics.median(z):+.1f} σ, {100 * right:.0f} %")
        cells.append(f"{statistics.median(f[-1] for f in flights):.1f} σ")
        print(f"| {name} | {len(flights)} | " + " | ".join(cells) + " |")


if __name__ == "__main__":
    main()

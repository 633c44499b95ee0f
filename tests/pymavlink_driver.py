#!/usr/bin/env python3
"""An independent MAVLink peer for the daemon test: pymavlink plays a PX4 vehicle.

It streams ATTITUDE and ATTITUDE_TARGET at 50 Hz (level attitude, setpoint tilted by the given
residuals), answers SET_MESSAGE_INTERVAL like PX4, and collects what the daemon sends back.
First `--healthy-s` seconds of the healthy residual, then the fault residual until
`--statustexts` STATUSTEXTs arrived (plus a short tail) or `--fault-s` runs out. With
`--outputs N` it also streams SERVO_OUTPUT_RAW for N motors (all at 1500 us; from the fault on
`--fault-motor` at `--fault-command`, a weak rotor the controller asks more of). With
`--drop-on-mask` it plays a fault manager that acts on `FDI_MASK`: once the mask flags the
fault motor, that motor is commanded zero (reallocated away). Prints one JSON object with
what it saw.
"""
import argparse
import json
import math
import os
import sys
import time

# Speak MAVLink 2, as PX4 does (must be set before mavutil is imported).
os.environ.setdefault("MAVLINK20", "1")

from pymavlink import mavutil
from pymavlink.dialects.v20 import common as mavlink2


def euler_to_quaternion(roll, pitch, yaw):
    """ZYX Euler angles to [w, x, y, z]."""
    cr, sr = math.cos(roll / 2), math.sin(roll / 2)
    cp, sp = math.cos(pitch / 2), math.sin(pitch / 2)
    cy, sy = math.cos(yaw / 2), math.sin(yaw / 2)
    return [
        cr * cp * cy + sr * sp * sy,
        sr * cp * cy - cr * sp * sy,
        cr * sp * cy + sr * cp * sy,
        cr * cp * sy - sr * sp * cy,
    ]


def main():
    parser = argparse.ArgumentParser()
    parser.add_argument("--connect", required=True)
    parser.add_argument("--healthy-roll", type=float, required=True)
    parser.add_argument("--fault-roll", type=float, required=True)
    parser.add_argument("--fault-pitch", type=float, required=True)
    parser.add_argument("--healthy-s", type=float, default=1.5)
    parser.add_argument("--fault-s", type=float, default=4.0)
    parser.add_argument("--statustexts", type=int, default=1)
    parser.add_argument("--outputs", type=int, default=0)
    parser.add_argument("--fault-motor", type=int, default=0)
    parser.add_argument("--fault-command", type=float, default=0.5)
    parser.add_argument("--drop-on-mask", action="store_true")
    args = parser.parse_args()

    mav = mavutil.mavlink_connection(
        args.connect, source_system=1, source_component=1, dialect="common"
    )
    mav.mav.robust_parsing = True
    yaw = 0.3
    period = 0.02
    boot_ms = 30_000
    seen = {
        "statustext": [],
        "fdi_mask": [],
        "fdi_left": [],
        "interval_requests": [],
        "heartbeats": 0,
        "sent_steps": 0,
        "fault_step": None,
        "dropped_step": None,
    }
    start = time.monotonic()
    next_heartbeat = start
    decided_at = None
    step = 0
    while True:
        now = time.monotonic()
        elapsed = now - start
        if elapsed > args.healthy_s + args.fault_s:
            break
        if decided_at is not None and now - decided_at > 0.3:
            break
        if now >= next_heartbeat:
            mav.mav.heartbeat_send(
                mavlink2.MAV_TYPE_OCTOROTOR,
                mavlink2.MAV_AUTOPILOT_PX4,
                mavlink2.MAV_MODE_FLAG_SAFETY_ARMED,
                0,
                mavlink2.MAV_STATE_ACTIVE,
            )
            next_heartbeat += 1.0
        faulty = elapsed >= args.healthy_s
        if faulty and seen["fault_step"] is None:
            seen["fault_step"] = step
        roll = args.fault_roll if faulty else args.healthy_roll
        pitch = args.fault_pitch if faulty else 0.0
        mav.mav.attitude_send(boot_ms, 0.0, 0.0, yaw, 0.0, 0.0, 0.0)
        mav.mav.attitude_target_send(
            boot_ms, 0, euler_to_quaternion(roll, pitch, yaw), 0.0, 0.0, 0.0, 0.5
        )
        if args.outputs:
            commands = [0.5] * args.outputs
            if faulty and args.fault_motor:
                dropped = seen["dropped_step"] is not None
                commands[args.fault_motor - 1] = 0.0 if dropped else args.fault_command
            pwm = [int(round(1000 + 1000 * c)) for c in commands] + [0] * (16 - args.outputs)
            mav.mav.servo_output_raw_send(boot_ms * 1000, 0, *pwm)
        seen["sent_steps"] += 1
        boot_ms += int(period * 1000)
        step += 1
        # Read everything that arrived, until the next 20 ms slot.
        deadline = start + step * period
        while True:
            msg = mav.recv_match(blocking=False)
            if msg is None:
                if time.monotonic() >= deadline:
                    break
                time.sleep(0.001)
                continue
            kind = msg.get_type()
            if kind == "HEARTBEAT":
                seen["heartbeats"] += 1
            elif kind == "STATUSTEXT":
                seen["statustext"].append({"severity": msg.severity, "text": msg.text})
                if decided_at is None and len(seen["statustext"]) >= args.statustexts:
                    decided_at = time.monotonic()
            elif kind == "NAMED_VALUE_FLOAT" and msg.name.startswith("FDI_LEFT"):
                seen["fdi_left"].append({"name": msg.name, "value": msg.value})
            elif kind == "NAMED_VALUE_INT" and msg.name == "FDI_MASK":
                seen["fdi_mask"].append({"time_boot_ms": msg.time_boot_ms, "value": msg.value})
                flagged = args.fault_motor and msg.value & (1 << (args.fault_motor - 1))
                if args.drop_on_mask and flagged and seen["dropped_step"] is None:
                    seen["dropped_step"] = step
            elif (
                kind == "COMMAND_LONG"
                and msg.command == mavlink2.MAV_CMD_SET_MESSAGE_INTERVAL
            ):
                seen["interval_requests"].append(
                    {"message_id": msg.param1, "interval_us": msg.param2,
                     "target_system": msg.target_system}
                )
                mav.mav.command_ack_send(msg.command, mavlink2.MAV_RESULT_ACCEPTED)
    print(json.dumps(seen))
    return 0


if __name__ == "__main__":
    sys.exit(main())

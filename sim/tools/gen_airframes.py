#!/usr/bin/env python3
"""Writes the shipped airframe files in sim/airframes/ from their geometric description.

The TOML files are the source of truth that the code reads; this script only exists so the
numbers in them can be checked against the geometry that produced them. Rerun with
`python3 sim/tools/gen_airframes.py` from the repository root (standard library only).
"""
import math
import pathlib

OUT = pathlib.Path(__file__).resolve().parent.parent / "airframes"
G = 9.80665


def rotor(az_deg, arm, z, spin, max_thrust, omega_max, tau, c):
    a = math.radians(az_deg)
    return dict(
        x=arm * math.cos(a), y=arm * math.sin(a), z=z, spin=spin,
        kt=max_thrust / omega_max**2, c=c, wmax=omega_max, tau=tau,
        # Propeller + bell of a ~10 inch, 8 N rotor: about 3e-5 kg m^2 about the spin axis.
        jr=3.0e-5 * max_thrust / 8.0,
    )


def write(name, description, mass, inertia, drag, rotors, notes):
    lines = [f"# {description}", *[f"# {n}" for n in notes], "",
             f'name = "{name}"', f"mass_kg = {mass}",
             f"inertia_kg_m2 = [{inertia[0]}, {inertia[1]}, {inertia[2]}]",
             f"# Linear body drag, N per m/s of air-relative velocity along body x, y, z.",
             f"drag_n_per_m_s = [{drag[0]}, {drag[1]}, {drag[2]}]", ""]
    for i, r in enumerate(rotors, start=1):
        lines += [f"[[rotor]] # motor {i}",
                  f"position_m = [{r['x']:.6f}, {r['y']:.6f}, {r['z']:.3f}]",
                  f'spin = "{r["spin"]}"',
                  f"thrust_coefficient = {r['kt']:.6e}",
                  f"yaw_moment_ratio_m = {r['c']}",
                  f"max_speed_rad_s = {r['wmax']}",
                  f"time_constant_s = {r['tau']}",
                  f"spin_inertia_kg_m2 = {r['jr']:.1e}", ""]
    (OUT / f"{name}.toml").write_text("\n".join(lines))


def planar(name, description, azimuths, spins, arm, mass, inertia, max_thrust, notes):
    rotors = [rotor(az, arm, 0.0, s, max_thrust, 1100.0, 0.04, 0.015) for az, s in zip(azimuths, spins)]
    write(name, description, mass, inertia, [0.3, 0.3, 0.5], rotors, notes)


def coaxial(name, description, arms, arm, mass, inertia, notes):
    top, bottom = [], []
    for k in range(1, arms + 1):
        az = (180.0 / arms) + (360.0 / arms) * (k - 1)
        top_spin = "ccw" if k % 2 == 1 else "cw"
        bottom_spin = "cw" if top_spin == "ccw" else "ccw"
        top.append(rotor(az, arm, -0.05, top_spin, 8.0, 1100.0, 0.04, 0.015))
        bottom.append(rotor(az, arm, 0.05, bottom_spin, 8.0 * 0.85, 1100.0, 0.04, 0.015))
    write(name, description, mass, inertia, [0.4, 0.4, 0.6], top + bottom, notes)


OUT.mkdir(parents=True, exist_ok=True)
coaxial(
    "hexadecarotor",
    "Reference airframe: the paper's 16-rotor coaxial octocopter.",
    8, 0.45, 5.0, [0.18, 0.18, 0.32],
    ["8 arms k = 1..8 at azimuth 22.5 + 45 (k - 1) degrees from +x towards +y (clockwise seen from above).",
     "Motor k is the top rotor of arm k (z = -0.05 m), motor k + 8 the bottom rotor (z = +0.05 m).",
     "Top rotors on odd arms spin CCW seen from above, on even arms CW; each bottom rotor spins opposite.",
     "8 N maximum thrust per top rotor at 1100 rad/s; bottom rotors 0.85 of that (coaxial loss).",
     "Regions (derived from B, see the sim crate docs): R1 = {1,2,9,10} front-right, R2 = {3,4,11,12}",
     "rear-right, R3 = {5,6,13,14} rear-left, R4 = {7,8,15,16} front-left."])
coaxial(
    "dodecarotor",
    "12-rotor coaxial hexacopter (6 arms, top and bottom rotor on each).",
    6, 0.40, 3.8, [0.12, 0.12, 0.22],
    ["6 arms at azimuth 30 + 60 (k - 1) degrees; motor k top of arm k, motor k + 6 bottom.",
     "Arms 2 and 5 lie on the body y axis, so their rotor pairs form on-axis groups."])
planar("quadx", "Quadrotor in X configuration (PX4 Quadrotor X numbering).",
       [45.0, 225.0, 315.0, 135.0], ["ccw", "ccw", "cw", "cw"], 0.25, 1.5, [0.03, 0.03, 0.05], 8.0,
       ["Motor 1 front-right, 2 rear-left, 3 front-left, 4 rear-right (PX4 order)."])
planar("hexax", "Hexarotor in X configuration.",
       [30.0, 90.0, 150.0, 210.0, 270.0, 330.0], ["ccw", "cw", "ccw", "cw", "ccw", "cw"], 0.35, 2.5,
       [0.06, 0.06, 0.11], 8.0,
       ["Rotors at 90 and 270 degrees lie on the body y axis (zero pitch moment): on-axis groups."])
planar("octax", "Octorotor in X configuration.",
       [22.5 + 45.0 * k for k in range(8)], ["ccw", "cw"] * 4, 0.40, 3.5, [0.10, 0.10, 0.18], 8.0,
       ["Rotors at 22.5 + 45 k degrees, alternating spin."])

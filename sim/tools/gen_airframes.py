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


def ardupilot(name, description, table, arm, mass, inertia, drag, notes, top=None):
    """A frame in ArduPilot's numbering: `table` is AP_MotorsMatrix's (angle, spin) per motor,
    angle in degrees from the nose towards the right (+y). With `top` (the motors of the upper
    layer), the others sit 0.1 m below them and make 0.85 of the thrust (coaxial loss)."""
    rotors = []
    for motor, (az, spin) in enumerate(table, start=1):
        if top is None:
            rotors.append(rotor(az, arm, 0.0, spin, 8.0, 1100.0, 0.04, 0.015))
        elif motor in top:
            rotors.append(rotor(az, arm, -0.05, spin, 8.0, 1100.0, 0.04, 0.015))
        else:
            rotors.append(rotor(az, arm, 0.05, spin, 8.0 * 0.85, 1100.0, 0.04, 0.015))
    write(name, description, mass, inertia, drag, rotors, notes)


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
     "rear-right, R3 = {5,6,13,14} rear-left, R4 = {7,8,15,16} front-left.",
     "Numbering: the paper's (no autopilot ships a 16-rotor table; PX4 takes it as CA_ROTOR0..15).",
     *['Outputs: motor k on autopilot output k, PWM 1000-2000 us (the default; a different wiring', "goes in an [outputs] table, channels = [...] one per motor, see the sim crate's `outputs`)."]])
ardupilot(
    "octaquad",
    "Coaxial X8 octa-quad: four arms at +-45 / +-135 degrees, a top and a bottom rotor on each.",
    [(45, "ccw"), (-45, "cw"), (-135, "ccw"), (135, "cw"),
     (-45, "ccw"), (45, "cw"), (135, "ccw"), (-135, "cw")],
    0.40, 3.0, [0.10, 0.10, 0.18], [0.4, 0.4, 0.6],
    ["ArduPilot FRAME_CLASS 4 (OCTAQUAD), FRAME_TYPE 1 (X). Motors 1-4 are the top layer (a quad X,",
     "z = -0.05 m), 5-8 the bottom one (z = +0.05 m, 0.85 of the thrust), as ArduPilot's octa-quad",
     "diagram draws them (AP_MotorsMatrix gives angles and spins only). Coaxial pairs: 1/6 front-right,",
     "2/5 front-left, 3/8 rear-left, 4/7 rear-right; each pair spins opposite.",
     *["Numbering: ArduPilot's AP_MotorsMatrix table for this FRAME_CLASS / FRAME_TYPE (motor k is", "ArduPilot's MOT_k, driven by the output whose SERVOn_FUNCTION is Motor k); PX4's legacy mixer", 'of the same frame numbers it alike. A PX4 log with CA_ROTORn_* parameters is checked against', 'the positions themselves (`rotorfdi airframe import`).'], *['Outputs: motor k on autopilot output k, PWM 1000-2000 us (the default; a different wiring', "goes in an [outputs] table, channels = [...] one per motor, see the sim crate's `outputs`)."]],
    top={1, 2, 3, 4})
ardupilot(
    "dodecarotor",
    "12-rotor coaxial hexacopter (6 arms, top and bottom rotor on each).",
    [(30, "ccw"), (30, "cw"), (90, "cw"), (90, "ccw"), (150, "ccw"), (150, "cw"),
     (-150, "cw"), (-150, "ccw"), (-90, "ccw"), (-90, "cw"), (-30, "cw"), (-30, "ccw")],
    0.40, 3.8, [0.12, 0.12, 0.22], [0.4, 0.4, 0.6],
    ["ArduPilot FRAME_CLASS 12 (DODECAHEXA), FRAME_TYPE 1 (X): odd motors top (z = -0.05 m), even",
     "motors bottom (z = +0.05 m, 0.85 of the thrust), pairs 1/2 at 30 degrees, 3/4 at 90, ... 11/12 at -30.",
     "The arms at +-90 degrees lie on the body y axis, so their rotor pairs form on-axis groups.",
     *["Numbering: ArduPilot's AP_MotorsMatrix table for this FRAME_CLASS / FRAME_TYPE (motor k is", "ArduPilot's MOT_k, driven by the output whose SERVOn_FUNCTION is Motor k); PX4's legacy mixer", 'of the same frame numbers it alike. A PX4 log with CA_ROTORn_* parameters is checked against', 'the positions themselves (`rotorfdi airframe import`).'], *['Outputs: motor k on autopilot output k, PWM 1000-2000 us (the default; a different wiring', "goes in an [outputs] table, channels = [...] one per motor, see the sim crate's `outputs`)."]],
    top={1, 3, 5, 7, 9, 11})
ardupilot(
    "quadx", "Quadrotor in X configuration.",
    [(45, "ccw"), (-135, "ccw"), (-45, "cw"), (135, "cw")],
    0.25, 1.5, [0.03, 0.03, 0.05], [0.3, 0.3, 0.5],
    ["Motor 1 front-right, 2 rear-left, 3 front-left, 4 rear-right: ArduPilot FRAME_CLASS 1, FRAME_TYPE 1",
     "and PX4's Quadrotor X, the same order.", *["Numbering: ArduPilot's AP_MotorsMatrix table for this FRAME_CLASS / FRAME_TYPE (motor k is", "ArduPilot's MOT_k, driven by the output whose SERVOn_FUNCTION is Motor k); PX4's legacy mixer", 'of the same frame numbers it alike. A PX4 log with CA_ROTORn_* parameters is checked against', 'the positions themselves (`rotorfdi airframe import`).'], *['Outputs: motor k on autopilot output k, PWM 1000-2000 us (the default; a different wiring', "goes in an [outputs] table, channels = [...] one per motor, see the sim crate's `outputs`)."]])
ardupilot(
    "hexax", "Hexarotor in X configuration.",
    [(90, "cw"), (-90, "ccw"), (-30, "cw"), (150, "ccw"), (30, "ccw"), (-150, "cw")],
    0.35, 2.5, [0.06, 0.06, 0.11], [0.3, 0.3, 0.5],
    ["ArduPilot FRAME_CLASS 2 (HEXA), FRAME_TYPE 1 (X): motor 1 right, 2 left, 3 front-left, 4 rear-right,",
     "5 front-right, 6 rear-left. Motors 1 and 2 lie on the body y axis (zero pitch moment): on-axis groups.",
     *["Numbering: ArduPilot's AP_MotorsMatrix table for this FRAME_CLASS / FRAME_TYPE (motor k is", "ArduPilot's MOT_k, driven by the output whose SERVOn_FUNCTION is Motor k); PX4's legacy mixer", 'of the same frame numbers it alike. A PX4 log with CA_ROTORn_* parameters is checked against', 'the positions themselves (`rotorfdi airframe import`).'], *['Outputs: motor k on autopilot output k, PWM 1000-2000 us (the default; a different wiring', "goes in an [outputs] table, channels = [...] one per motor, see the sim crate's `outputs`)."]])
ardupilot(
    "octax", "Octorotor in X configuration.",
    [(22.5, "cw"), (-157.5, "cw"), (67.5, "ccw"), (157.5, "ccw"),
     (-22.5, "ccw"), (-112.5, "ccw"), (-67.5, "cw"), (112.5, "cw")],
    0.40, 3.5, [0.10, 0.10, 0.18], [0.3, 0.3, 0.5],
    ["ArduPilot FRAME_CLASS 3 (OCTA), FRAME_TYPE 1 (X): rotors at 22.5 + 45 k degrees.",
     *["Numbering: ArduPilot's AP_MotorsMatrix table for this FRAME_CLASS / FRAME_TYPE (motor k is", "ArduPilot's MOT_k, driven by the output whose SERVOn_FUNCTION is Motor k); PX4's legacy mixer", 'of the same frame numbers it alike. A PX4 log with CA_ROTORn_* parameters is checked against', 'the positions themselves (`rotorfdi airframe import`).'], *['Outputs: motor k on autopilot output k, PWM 1000-2000 us (the default; a different wiring', "goes in an [outputs] table, channels = [...] one per motor, see the sim crate's `outputs`)."]])

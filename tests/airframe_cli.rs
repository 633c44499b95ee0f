//! `rotorfdi airframe import` and `check` as a user runs them: a PX4 parameter file in, the
//! exact geometry out; an ArduPilot frame against the shipped files; real logs against the
//! airframe they were flown with.

use crate::replay_support::{real_data, root, rotorfdi, text};

use std::path::Path;

use rotorfdi_sim::Airframe;
use rotorfdi_sim::import::px4::{self, Px4Value};

/// The shipped `name` as PX4 would state it: a QGroundControl parameter file of its
/// control-allocation parameters (`CA_ROTOR_COUNT`, each rotor's position, KM, CT).
fn px4_params_of(name: &str) -> String {
    let airframe = Airframe::from_file(&root().join(format!("sim/airframes/{name}.toml"))).unwrap();
    let mut text = String::from(
        "# Onboard parameters for Vehicle 1\n#\n# Vehicle-Id Component-Id Name Value Type\n",
    );
    for (name, value) in px4::parameters(&airframe) {
        // QGroundControl's type column: 6 is INT32, 9 REAL32.
        let line = match value {
            Px4Value::Int(v) => format!("1\t1\t{name}\t{v}\t6\n"),
            Px4Value::Float(v) => format!("1\t1\t{name}\t{v}\t9\n"),
        };
        text.push_str(&line);
    }
    text
}

#[test]
fn px4_parameters_import_to_the_exact_geometry_and_check_against_the_airframes() {
    let dir = tempfile::tempdir().unwrap();
    let params = dir.path().join("x8.params");
    std::fs::write(&params, px4_params_of("octaquad")).unwrap();
    let out_file = dir.path().join("x8.toml");
    let p = params.to_str().unwrap();
    let out = rotorfdi(&["airframe", "import", p, "--out", out_file.to_str().unwrap()]);
    let stderr = text(&out.stderr);
    assert_eq!(out.status.code(), Some(0), "{stderr}");
    assert!(
        stderr.contains("8 rotors from PX4 CA_ROTOR_COUNT = 8"),
        "{stderr}"
    );
    assert!(
        stderr.contains("assumed: rotor speed at full command"),
        "{stderr}"
    );
    let imported = Airframe::from_file(&out_file).unwrap();
    let shipped = Airframe::from_file(&root().join("sim/airframes/octaquad.toml")).unwrap();
    assert_eq!(imported.name, "x8");
    for (i, (a, b)) in imported.rotor.iter().zip(&shipped.rotor).enumerate() {
        assert_eq!(a.position_m, b.position_m, "motor {}", i + 1);
        assert_eq!(a.spin, b.spin, "motor {}", i + 1);
        // Six significant digits survive the f32 parameter (the file itself holds seven).
        assert!((a.max_thrust_n() - b.max_thrust_n()).abs() < 1e-5 * b.max_thrust_n());
    }

    let check = |airframe: &str| {
        rotorfdi(&[
            "airframe",
            "check",
            p,
            "--airframe",
            &format!("sim/airframes/{airframe}.toml"),
        ])
    };
    let out = check("octaquad");
    assert_eq!(out.status.code(), Some(0), "{}", text(&out.stderr));
    assert!(text(&out.stdout).contains("match: PX4 CA_ROTOR_COUNT = 8"));
    // The flat octo has 8 rotors too, but other angles and numbering.
    let out = check("octax");
    assert_eq!(out.status.code(), Some(2));
    assert!(
        text(&out.stdout).contains("mismatch: motor 1 spins CCW on the vehicle, CW in"),
        "{}",
        text(&out.stdout)
    );
    let out = check("hexadecarotor");
    assert!(
        text(&out.stdout).contains("the vehicle has 8 rotors"),
        "{}",
        text(&out.stdout)
    );
}

#[test]
fn an_ardupilot_frame_imports_with_its_assumptions_and_a_bad_file_names_its_line() {
    let dir = tempfile::tempdir().unwrap();
    let params = dir.path().join("hexa.param");
    std::fs::write(
        &params,
        "FRAME_CLASS,2\nFRAME_TYPE,1\nMOT_THST_HOVER,0.35\n",
    )
    .unwrap();
    let out = rotorfdi(&[
        "airframe",
        "import",
        params.to_str().unwrap(),
        "--arm-length",
        "0.35",
    ]);
    let (stdout, stderr) = (text(&out.stdout), text(&out.stderr));
    assert_eq!(out.status.code(), Some(0), "{stderr}");
    assert!(stdout.starts_with(
        "# Imported by `rotorfdi airframe import` from ArduPilot FRAME_CLASS 2 (HEXA)"
    ));
    assert!(stdout.contains("# - arm length 0.35 m"), "{stdout}");
    let imported = Airframe::from_toml(&stdout).unwrap();
    let shipped = Airframe::from_file(&root().join("sim/airframes/hexax.toml")).unwrap();
    for (a, b) in imported.rotor.iter().zip(&shipped.rotor) {
        assert_eq!(a.spin, b.spin);
        assert!((0..3).all(|k| (a.position_m[k] - b.position_m[k]).abs() <= 0.001));
    }

    std::fs::write(&params, "FRAME_CLASS,2\nFRAME_TYPE=1\n").unwrap();
    let out = rotorfdi(&["airframe", "import", params.to_str().unwrap()]);
    assert_eq!(out.status.code(), Some(2));
    assert!(
        text(&out.stderr).contains("line 2"),
        "{}",
        text(&out.stderr)
    );
    std::fs::write(&params, "FRAME_CLASS,5\nFRAME_TYPE,0\n").unwrap();
    let out = rotorfdi(&["airframe", "import", params.to_str().unwrap()]);
    assert!(
        text(&out.stderr).contains("no angle table"),
        "{}",
        text(&out.stderr)
    );
}

#[test]
fn real_logs_check_against_the_airframe_they_were_flown_with() {
    let Some(dir) = real_data() else { return };
    let file = |rel: &str| dir.join(rel).to_str().unwrap().to_owned();
    let check = |files: &[String], airframe: &str| {
        let mut args = vec![
            "airframe".to_string(),
            "check".into(),
            "--airframe".into(),
            airframe.into(),
        ];
        args.extend(files.iter().cloned());
        let args: Vec<&str> = args.iter().map(String::as_str).collect();
        rotorfdi(&args)
    };
    // The RflyMAD PX4 quad (MAV_TYPE 2) and the ArduPilot quad X DataFlash logs (FRAME_CLASS 1,
    // FRAME_TYPE 1, read although their 10 Hz attitude cannot be replayed).
    // And PX4 SITL's quad (CA_ROTOR* geometry: rotors at ±58° and ±129°, not a square X).
    let quads = [
        file("rflymad_lerlis/TestCase_1_2000000000.ulg"),
        file("rrc_fault_tolerant_control/good_prop_hover_1.BIN"),
        file("pyulog/sample_px4_events.ulg"),
    ];
    let out = check(&quads, "sim/airframes/quadx.toml");
    let stdout = text(&out.stdout);
    assert_eq!(out.status.code(), Some(0), "{stdout}{}", text(&out.stderr));
    assert!(
        stdout.contains("match: MAV_TYPE = 2 (quadrotor)"),
        "{stdout}"
    );
    assert!(
        stdout.contains("match: ArduPilot FRAME_CLASS 1 (QUAD), FRAME_TYPE 1 (X)"),
        "{stdout}"
    );
    let out = check(&quads, "sim/airframes/hexadecarotor.toml");
    assert_eq!(out.status.code(), Some(2));
    assert_eq!(text(&out.stdout).matches("mismatch").count(), 3);
    assert!(Path::new(&quads[0]).exists());
}

//! `import`: airframes from PX4 and ArduPilot parameters, and the check against weights.

use rotorfdi_sim::import::{
    Assumed, Claim, ImportError, Parameters, Verdict, ardupilot, check, claim, import, to_toml,
};
use rotorfdi_sim::{Airframe, Spin};

use crate::common::airframe;

fn params(pairs: &[(&str, f64)]) -> Parameters {
    pairs.iter().map(|&(k, v)| (k.to_string(), v)).collect()
}

fn frame(class: i64, frame_type: i64) -> Parameters {
    params(&[
        ("FRAME_CLASS", class as f64),
        ("FRAME_TYPE", frame_type as f64),
    ])
}

fn arm_of(a: &Airframe) -> f64 {
    a.rotor[0].position_m[0].hypot(a.rotor[0].position_m[1])
}

#[test]
fn the_octaquad_x_table_gives_the_hand_computed_geometry() {
    // ArduPilot OCTAQUAD X on a 0.35 m arm: 0.35·cos 45° = 0.247 m (to the mm). Motors 1-4 are
    // the top layer (z = −0.05 m), 5-8 the bottom one.
    let imported = import(&frame(4, 1), "x8", &Assumed::default()).unwrap();
    let a = &imported.airframe;
    let d = 0.247;
    let expected: [([f64; 3], Spin); 8] = [
        ([d, d, -0.05], Spin::Ccw),
        ([d, -d, -0.05], Spin::Cw),
        ([-d, -d, -0.05], Spin::Ccw),
        ([-d, d, -0.05], Spin::Cw),
        ([d, -d, 0.05], Spin::Ccw),
        ([d, d, 0.05], Spin::Cw),
        ([-d, d, 0.05], Spin::Ccw),
        ([-d, -d, 0.05], Spin::Cw),
    ];
    assert_eq!(a.rotor_count(), 8);
    for (i, (position, spin)) in expected.iter().enumerate() {
        assert_eq!(a.rotor[i].position_m, *position, "motor {}", i + 1);
        assert_eq!(a.rotor[i].spin, *spin, "motor {}", i + 1);
    }
    // The bottom rotors make 0.85 of the top ones' thrust; the source and the guesses are said.
    let ratio = a.rotor[4].max_thrust_n() / a.rotor[0].max_thrust_n();
    assert!((ratio - 0.85).abs() < 1e-12);
    assert!(imported.source.contains("OCTAQUAD") && imported.source.contains("FRAME_TYPE 1 (X)"));
    assert!(
        imported
            .assumptions
            .iter()
            .any(|l| l.contains("arm length 0.35 m"))
    );
    assert!(
        imported
            .assumptions
            .iter()
            .any(|l| l.contains("lower-numbered motor on top"))
    );
}

#[test]
fn every_shipped_ardupilot_frame_imports_to_its_file_motor_for_motor() {
    // The shipped files and the Rust tables are written independently (the generator script
    // and `import::ardupilot`); they must agree on numbering, spin and position to 1 mm.
    for (name, class, frame_type) in [
        ("quadx", 1, 1),
        ("hexax", 2, 1),
        ("octax", 3, 1),
        ("octaquad", 4, 1),
        ("dodecarotor", 12, 1),
    ] {
        let shipped = airframe(name);
        let assumed = Assumed {
            arm_length_m: arm_of(&shipped),
            ..Assumed::default()
        };
        let imported = import(&frame(class, frame_type), name, &assumed)
            .unwrap()
            .airframe;
        assert_eq!(imported.rotor_count(), shipped.rotor_count(), "{name}");
        for (i, (a, b)) in imported.rotor.iter().zip(&shipped.rotor).enumerate() {
            assert_eq!(a.spin, b.spin, "{name} motor {}", i + 1);
            for axis in 0..3 {
                let gap = (a.position_m[axis] - b.position_m[axis]).abs();
                assert!(gap <= 0.0011, "{name} motor {} axis {axis}: {gap} m", i + 1);
            }
        }
        assert!(
            matches!(
                check(&shipped, &claim(&frame(class, frame_type), None)),
                Verdict::Match { .. }
            ),
            "{name}"
        );
    }
}

#[test]
fn px4_control_allocation_parameters_give_the_exact_positions_and_spins() {
    let mut p = params(&[("CA_ROTOR_COUNT", 4.0), ("MPC_THR_HOVER", 0.4)]);
    // PX4's generic quadrotor X: 0.15 m forward/back, 0.25 m sideways, CT 6.5 N, KM ±0.05.
    let rotors = [
        (0.15, 0.25, 0.05),
        (-0.15, -0.25, 0.05),
        (0.15, -0.25, -0.05),
        (-0.15, 0.25, -0.05),
    ];
    for (n, (x, y, km)) in rotors.iter().enumerate() {
        for (field, value) in [
            ("PX", *x),
            ("PY", *y),
            ("PZ", 0.0),
            ("KM", *km),
            ("CT", 6.5),
        ] {
            p.insert(format!("CA_ROTOR{n}_{field}"), value);
        }
    }
    let imported = import(&p, "px4quad", &Assumed::default()).unwrap();
    let a = &imported.airframe;
    assert_eq!(a.rotor[1].position_m, [-0.15, -0.25, 0.0]);
    assert_eq!(a.rotor[0].spin, Spin::Ccw);
    assert_eq!(a.rotor[2].spin, Spin::Cw);
    assert!((a.rotor[3].max_thrust_n() - 6.5).abs() < 1e-9);
    assert!((a.rotor[3].yaw_moment_ratio_m - 0.05).abs() < 1e-12);
    // Hovering at 40 % of 4 × 6.5 N: 10.4 N, 1.06 kg.
    assert_eq!(a.mass_kg, 1.06);
    assert!(imported.source.starts_with("PX4 CA_ROTOR_COUNT = 4"));
    // The same parameters check as a match against themselves and as 4 ≠ 16 against the reference.
    assert!(matches!(check(a, &claim(&p, None)), Verdict::Match { .. }));
    let Verdict::Mismatch { reason } = check(&airframe("hexadecarotor"), &claim(&p, None)) else {
        panic!("a quad is not the 16-rotor reference");
    };
    assert!(
        reason.contains("4 rotors") && reason.contains("hexadecarotor"),
        "{reason}"
    );

    // A tilted rotor and a missing position are refused by name.
    let mut tilted = p.clone();
    tilted.insert("CA_ROTOR2_AX".into(), 0.3);
    assert!(matches!(import(&tilted, "t", &Assumed::default()),
        Err(ImportError::Unsupported { name, .. }) if name == "CA_ROTOR2_AX"));
    let mut missing = p.clone();
    missing.remove("CA_ROTOR3_PY");
    assert_eq!(
        import(&missing, "m", &Assumed::default()),
        Err(ImportError::Missing("CA_ROTOR3_PY".into()))
    );
    // Without the geometry the count still checks.
    assert_eq!(
        claim(&missing, None),
        Claim::RotorCount {
            counts: vec![4],
            source: "PX4 CA_ROTOR_COUNT = 4".into()
        }
    );
}

#[test]
fn a_different_numbering_of_the_same_frame_is_a_mismatch() {
    // ArduPilot's octa X numbers its rotors differently from the octa-quad and from the octa
    // CW_X: same count, wrong motor names. And an X8 wired with motors 1 and 2 swapped.
    let octaquad = airframe("octaquad");
    let Verdict::Mismatch { reason } = check(&octaquad, &claim(&frame(3, 1), None)) else {
        panic!("octa X is not the octa-quad");
    };
    assert!(reason.contains("motor 1"), "{reason}");
    assert!(matches!(
        check(&airframe("octax"), &claim(&frame(3, 14), None)),
        Verdict::Mismatch { .. }
    ));
    let mut swapped = frame(4, 1);
    for (output, function) in [
        (1, 34.0),
        (2, 33.0),
        (3, 35.0),
        (4, 36.0),
        (5, 37.0),
        (6, 38.0),
        (7, 39.0),
        (8, 40.0),
    ] {
        swapped.insert(format!("SERVO{output}_FUNCTION"), function);
    }
    let Verdict::Mismatch { reason } = check(&octaquad, &claim(&swapped, None)) else {
        panic!("outputs 1 and 2 swapped must not match the default wiring");
    };
    assert!(
        reason.contains("output 2") && reason.contains("[outputs]"),
        "{reason}"
    );
    // The standard wiring matches.
    for output in 1..=8 {
        swapped.insert(format!("SERVO{output}_FUNCTION"), 32.0 + f64::from(output));
    }
    assert!(matches!(
        check(&octaquad, &claim(&swapped, None)),
        Verdict::Match { .. }
    ));
}

#[test]
fn vehicle_types_allow_their_rotor_counts_and_silence_is_unknown() {
    let reference = airframe("hexadecarotor");
    let quad_type = params(&[("MAV_TYPE", 2.0)]);
    assert!(matches!(
        check(&reference, &claim(&quad_type, None)),
        Verdict::Mismatch { .. }
    ));
    assert!(matches!(
        check(&airframe("quadx"), &claim(&quad_type, None)),
        Verdict::Match { .. }
    ));
    // An octorotor heartbeat may be a coaxial octo of 16; a fixed wing never is.
    assert!(matches!(
        check(&reference, &claim(&Parameters::new(), Some(14))),
        Verdict::Match { .. }
    ));
    let Verdict::Mismatch { reason } = check(&reference, &claim(&Parameters::new(), Some(1)))
    else {
        panic!("a plane");
    };
    assert!(reason.contains("not a multirotor"), "{reason}");
    assert_eq!(
        check(&reference, &claim(&Parameters::new(), None)),
        Verdict::Unknown
    );
    // ArduPilot with the frame not configured yet says nothing; a helicopter is not a multirotor.
    assert_eq!(claim(&frame(0, 1), None), Claim::Silent);
    assert!(matches!(
        claim(&frame(6, 0), None),
        Claim::NotMultirotor { .. }
    ));
    // Y6 has no angle table: refused for import, but its count still checks.
    assert!(import(&frame(5, 0), "y6", &Assumed::default()).is_err());
    assert!(
        matches!(claim(&frame(5, 0), None), Claim::RotorCount { ref counts, .. } if counts == &[6])
    );
    assert_eq!(ardupilot::rotor_count(4), Some(8));
}

#[test]
fn an_imported_airframe_is_a_file_that_loads_back_and_names_its_guesses() {
    let imported = import(&frame(12, 1), "coaxhexa", &Assumed::default()).unwrap();
    let text = to_toml(&imported);
    assert!(
        text.starts_with("# Imported by `rotorfdi airframe import` from ArduPilot FRAME_CLASS 12")
    );
    assert!(text.contains("# - arm length 0.35 m"));
    let loaded = Airframe::from_toml(&text).unwrap();
    assert_eq!(loaded, imported.airframe);
    assert_eq!(
        import(&params(&[("SYSID_THISMAV", 1.0)]), "x", &Assumed::default()),
        Err(ImportError::NoGeometry(1))
    );
}

#[test]
fn the_commands_thrust_curve_comes_from_mot_thst_expo_or_thr_mdl_fac() {
    let mut ardupilot = frame(3, 1);
    ardupilot.insert("MOT_THST_EXPO".into(), 0.65);
    let imported = import(&ardupilot, "octax", &Assumed::default()).unwrap();
    assert_eq!(imported.airframe.outputs.thrust_expo, 0.65);
    assert!(
        !imported
            .assumptions
            .iter()
            .any(|a| a.contains("thrust curve"))
    );
    // Silent parameters: commands taken as thrust, and the file says so.
    let silent = import(&frame(3, 1), "octax", &Assumed::default()).unwrap();
    assert_eq!(silent.airframe.outputs.thrust_expo, 0.0);
    assert!(to_toml(&silent).contains("# - thrust curve 0 (MOT_THST_EXPO not set)"));
    let loaded = Airframe::from_toml(&to_toml(&imported)).unwrap();
    assert_eq!(loaded.outputs.thrust_expo, 0.65);
}

#[test]
fn the_pwm_range_comes_from_mot_pwm_or_pwm_main_and_unset_values_keep_the_default() {
    use rotorfdi_sim::import::pwm_range;
    assert_eq!(
        pwm_range(&params(&[
            ("PWM_MAIN_MIN", 1075.0),
            ("PWM_MAIN_MAX", 1950.0)
        ])),
        Some((1075.0, 1950.0))
    );
    assert_eq!(
        pwm_range(&params(&[("MOT_PWM_MIN", 1100.0), ("MOT_PWM_MAX", 1900.0)])),
        Some((1100.0, 1900.0))
    );
    // ArduPilot's 0 ("the throttle channel's range") and PX4's -1 are no range.
    assert_eq!(
        pwm_range(&params(&[("MOT_PWM_MIN", 0.0), ("MOT_PWM_MAX", 0.0)])),
        None
    );
    assert_eq!(
        pwm_range(&params(&[("PWM_MAIN_MIN", -1.0), ("PWM_MAIN_MAX", 1950.0)])),
        None
    );
}

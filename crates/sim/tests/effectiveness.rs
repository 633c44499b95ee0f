//! The effectiveness matrix and the derived regional partition against hand-computed values.

use crate::common;

use common::airframe;
use rotorfdi_sim::Effectiveness;

fn assert_column(b: &Effectiveness, motor: usize, expected: [f64; 4]) {
    let col = b.column(motor - 1);
    for (axis, (&got, &want)) in col.iter().zip(&expected).enumerate() {
        assert!(
            (got - want).abs() < 1e-5 * (1.0 + want.abs()),
            "motor {motor} axis {axis}: got {got}, want {want}"
        );
    }
}

#[test]
fn quad_x_matrix_matches_hand_computation() {
    // Arm 0.25 m at 45°: |x| = |y| = 0.25·cos 45° = 0.1767767 m; T_max = 8 N; c = 0.015 m.
    // Column = [T, −y·T, x·T, s·c·T] = [8, ∓M, ±M, ±0.12].
    const M: f64 = 0.1767767 * 8.0; // moment arm × thrust, N·m
    let b = Effectiveness::from_airframe(&airframe("quadx"));
    assert_eq!(b.rotor_count(), 4);
    assert_column(&b, 1, [8.0, -M, M, 0.12]); // front-right, CCW
    assert_column(&b, 2, [8.0, M, -M, 0.12]); // rear-left, CCW
    assert_column(&b, 3, [8.0, M, M, -0.12]); // front-left, CW
    assert_column(&b, 4, [8.0, -M, -M, -0.12]); // rear-right, CW
}

#[test]
fn hexadecarotor_matrix_matches_hand_computation() {
    let b = Effectiveness::from_airframe(&airframe("hexadecarotor"));
    assert_eq!(b.rotor_count(), 16);
    // Motor 1: arm 1 at 22.5°, x = 0.45 cos 22.5° = 0.4157458, y = 0.45 sin 22.5° = 0.1722075.
    assert_column(&b, 1, [8.0, -1.3776600, 3.3259664, 0.12]);
    // Motor 2: arm 2 at 67.5°, top, CW.
    assert_column(&b, 2, [8.0, -3.3259664, 1.3776600, -0.12]);
    // Motor 9: bottom of arm 1, 0.85·8 = 6.8 N, CW (opposite to motor 1).
    assert_column(&b, 9, [6.8, -1.1710110, 2.8270714, -0.102]);
    // Motor 8: arm 8 at 337.5°, top, CW (even arm).
    assert_column(&b, 8, [8.0, 1.3776600, 3.3259664, -0.12]);
    // Every other column from the geometry in the issue, written out independently here.
    for k in 1..=8usize {
        let az = (22.5 + 45.0 * (k as f64 - 1.0)).to_radians();
        let (x, y) = (0.45 * az.cos(), 0.45 * az.sin());
        let top_sign = if k % 2 == 1 { 1.0 } else { -1.0 };
        for (motor, thrust, sign) in [(k, 8.0, top_sign), (k + 8, 6.8, -top_sign)] {
            assert_column(
                &b,
                motor,
                [thrust, -y * thrust, x * thrust, sign * 0.015 * thrust],
            );
        }
    }
}

#[test]
fn faulted_matrix_zeroes_failed_columns_only() {
    let b = Effectiveness::from_airframe(&airframe("hexadecarotor"));
    let mut failed = vec![false; 16];
    failed[7] = true;
    let bf = b.faulted(&failed);
    for i in 0..16 {
        let expected = if i == 7 {
            nalgebra::Vector4::zeros()
        } else {
            b.column(i)
        };
        assert_eq!(bf.column(i), expected, "column {i}");
    }
}

/// (number, name, motors, residual signs) of a region.
type RegionSummary = (usize, &'static str, Vec<usize>, (i8, i8));

#[test]
fn reference_partition_is_the_papers() {
    let p = Effectiveness::from_airframe(&airframe("hexadecarotor")).partition();
    let got: Vec<RegionSummary> = p
        .regions
        .iter()
        .map(|r| (r.number, r.name, r.motors.clone(), r.residual_signs()))
        .collect();
    assert_eq!(
        got,
        vec![
            (1, "front-right", vec![1, 2, 9, 10], (-1, 1)),
            (2, "rear-right", vec![3, 4, 11, 12], (-1, -1)),
            (3, "rear-left", vec![5, 6, 13, 14], (1, -1)),
            (4, "front-left", vec![7, 8, 15, 16], (1, 1)),
        ]
    );
    assert_eq!(p.region_of(8).map(|r| r.number), Some(4));
    assert_eq!(p.region_of(17), None);
}

#[test]
fn other_airframes_match_table_1_counts() {
    // The paper's Table 1: rotors per quadrant region for hexa / octa / dodeca / hexadeca.
    for (name, per_quadrant, on_axis_groups) in [
        ("quadx", 1, 0),
        ("hexax", 1, 2),
        ("octax", 2, 0),
        ("octaquad", 2, 0),
        ("dodecarotor", 2, 2),
        ("hexadecarotor", 4, 0),
    ] {
        let a = airframe(name);
        let p = Effectiveness::from_airframe(&a).partition();
        assert_eq!(p.quadrant_counts(), [per_quadrant; 4], "{name}");
        assert_eq!(p.regions.len(), 4 + on_axis_groups, "{name}");
        let mut all: Vec<usize> = p.regions.iter().flat_map(|r| r.motors.clone()).collect();
        all.sort_unstable();
        assert_eq!(
            all,
            (1..=a.rotor_count()).collect::<Vec<_>>(),
            "{name}: every rotor in exactly one region"
        );
    }
}

#[test]
fn on_axis_rotors_form_their_own_groups() {
    let p = Effectiveness::from_airframe(&airframe("hexax")).partition();
    let right = p
        .regions
        .iter()
        .find(|r| r.name == "right")
        .expect("a right-axis group");
    assert_eq!(right.motors, vec![1]); // the rotor at 90° (ArduPilot's hexa X motor 1)
    let left = p
        .regions
        .iter()
        .find(|r| r.name == "left")
        .expect("a left-axis group");
    assert_eq!(left.motors, vec![2]); // the rotor at 270°
}

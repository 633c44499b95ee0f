//! Shared helpers for the simulator's integration tests.
#![allow(dead_code)]

use std::path::{Path, PathBuf};

use nalgebra::{Quaternion, UnitQuaternion};
use rotorfdi_sim::flight::{AttitudeSample, Flight, SetpointSample};
use rotorfdi_sim::{Airframe, Randomization, Scenario};

pub fn sim_dir() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../../sim")
}

pub fn airframe(name: &str) -> Airframe {
    Airframe::from_file(&sim_dir().join(format!("airframes/{name}.toml")))
        .expect("shipped airframe loads")
}

/// A windless, noise-free hover of `duration_s` at 10 m.
pub fn clean_hover(duration_s: f64) -> Scenario {
    let mut s = Scenario::from_toml(&format!(
        "name = \"hover\"\nduration_s = {duration_s}\naltitude_m = 10.0\n[trajectory]\nkind = \"hold\"\n"
    ))
    .expect("inline scenario parses");
    s.randomization = Randomization::none();
    s
}

/// ZYX Euler angles (roll, pitch, yaw) of a [w, x, y, z] quaternion.
pub fn euler(q: [f64; 4]) -> [f64; 3] {
    let (r, p, y) =
        UnitQuaternion::new_normalize(Quaternion::new(q[0], q[1], q[2], q[3])).euler_angles();
    [r, p, y]
}

pub fn wrap(a: f64) -> f64 {
    let a = a.rem_euclid(std::f64::consts::TAU);
    if a > std::f64::consts::PI {
        a - std::f64::consts::TAU
    } else {
        a
    }
}

/// Attitude residual (setpoint − measured, radians) for each attitude sample against the
/// newest setpoint computed at most one position-loop period (10 ms) before it, with its
/// flight time. (Setpoints are stamped when the position loop computed them, attitudes when
/// the estimator did, so the two rarely share a timestamp.)
pub fn residuals(flight: &Flight) -> Vec<(f64, [f64; 3])> {
    const HOLD_US: u64 = 10_000;
    let setpoints: &[SetpointSample] = &flight.setpoint;
    flight
        .attitude
        .iter()
        .filter_map(|a: &AttitudeSample| {
            let newer = setpoints.partition_point(|s| s.timestamp_us <= a.timestamp_us);
            let s = setpoints.get(newer.checked_sub(1)?)?;
            if a.timestamp_us - s.timestamp_us > HOLD_US {
                return None;
            }
            let (m, d) = (euler(a.q), euler(s.q_d));
            let t = (a.timestamp_us - flight.truth.boot_offset_us) as f64 * 1e-6;
            Some((t, [wrap(d[0] - m[0]), wrap(d[1] - m[1]), wrap(d[2] - m[2])]))
        })
        .collect()
}

/// Finite-difference Euler rates (rad/s, differences wrapped) of the published attitude
/// setpoint between consecutive samples, each with the flight time of the earlier one.
pub fn setpoint_euler_rates(flight: &Flight) -> Vec<(f64, [f64; 3])> {
    flight
        .setpoint
        .windows(2)
        .map(|w| {
            let (a, b) = (euler(w[0].q_d), euler(w[1].q_d));
            let dt = (w[1].timestamp_us - w[0].timestamp_us) as f64 * 1e-6;
            let t = (w[0].timestamp_us - flight.truth.boot_offset_us) as f64 * 1e-6;
            (t, [0, 1, 2].map(|i| wrap(b[i] - a[i]) / dt))
        })
        .collect()
}

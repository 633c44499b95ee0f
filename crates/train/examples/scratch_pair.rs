//! Throwaway: three quick tests of which evidence names a failed rotor, on the physics
//! family's flights (330 failures, 30 per scenario), by how much of the first 0.06-1 s is used:
//! the failed rotor's command against its coaxial partner's; the sign of the yaw torque
//! mismatch (gyro against commanded); the direction of the roll/pitch torque mismatch.
//! `cargo run --release -p rotorfdi-train --example scratch_pair -- 330`
use rotorfdi_sim::*;
use std::path::Path;
fn main() {
    let af = Airframe::from_file(Path::new("sim/airframes/hexadecarotor.toml")).unwrap();
    let pairs = rotorfdi_sim::physics::coaxial_pairs(&af);
    let partner = |m: usize| {
        1 + pairs
            .iter()
            .find_map(|&(a, b)| {
                if a + 1 == m {
                    Some(b)
                } else if b + 1 == m {
                    Some(a)
                } else {
                    None
                }
            })
            .unwrap()
    };
    let mut names: Vec<_> = std::fs::read_dir("sim/scenarios")
        .unwrap()
        .map(|e| e.unwrap().path())
        .collect();
    names.sort();
    let scs: Vec<Scenario> = names
        .iter()
        .map(|p| Scenario::from_file(p).unwrap())
        .collect();
    let dts = [0.06, 0.1, 0.2, 0.3, 0.5, 1.0];
    let n: u64 = std::env::args()
        .nth(1)
        .map(|s| s.parse().unwrap())
        .unwrap_or(220);
    let mut right = vec![[0usize; 6]; scs.len()];
    let mut total = vec![0usize; scs.len()];
    let mut right2 = vec![[0usize; 6]; scs.len()];
    let mut right3 = vec![[0usize; 6]; scs.len()];
    for seed in 0..n {
        let si = seed as usize % scs.len();
        let motor = 1 + (seed as usize / scs.len()) % 16;
        let mut sim =
            Simulation::new(&af, &scs[si], vec![], 7000 + seed, SimOptions::default()).unwrap();
        let tf = 8.0 + (seed % 9) as f64;
        let fault = sim.inject_drawn_stop(motor, tf).unwrap();
        let f = sim.run();
        let t0 = f.truth.timestamp_us(fault.time_s) as f64 * 1e-6;
        let p = partner(motor);
        let diff = |c: &Vec<f64>| {
            let mean = c.iter().sum::<f64>() / c.len() as f64;
            (c[motor - 1] - c[p - 1]) / mean.max(1e-3)
        };
        let (mut pre, mut npre) = (0.0f64, 0.0f64);
        let mut post = [0.0; 6];
        let mut npost = [0.0f64; 6];
        for m in &f.motors {
            let t = m.timestamp_us as f64 * 1e-6 - t0;
            if (-1.0..0.0).contains(&t) {
                pre += diff(&m.commands);
                npre += 1.0;
            }
            for (k, dt) in dts.iter().enumerate() {
                if t >= 0.0 && t < *dt {
                    post[k] += diff(&m.commands);
                    npost[k] += 1.0;
                }
            }
        }
        // yaw torque mismatch: J_z * dr/dt - tau_cmd, averaged over a window
        let jz = af.inertia_kg_m2[2];
        let tau = |c: &Vec<f64>| -> f64 {
            af.rotor
                .iter()
                .zip(c)
                .map(|(r, ci)| r.spin.yaw_sign() * r.yaw_moment_ratio_m * r.max_thrust_n() * ci)
                .sum()
        };
        let rate_at = |t: f64| -> f64 {
            let us = (t * 1e6) as u64;
            let k = f.attitude.partition_point(|a| a.timestamp_us <= us);
            f.attitude[k.saturating_sub(1)].rates[2]
        };
        let mism = |a: f64, b: f64| -> f64 {
            let (mut sum, mut n) = (0.0f64, 0.0f64);
            for m in &f.motors {
                let t = m.timestamp_us as f64 * 1e-6 - t0;
                if t >= a && t < b {
                    sum += tau(&m.commands);
                    n += 1.0;
                }
            }
            jz * (rate_at(t0 + b) - rate_at(t0 + a)) / (b - a) - sum / n.max(1.0)
        };
        let pre_m = mism(-1.0, 0.0);
        // roll/pitch mismatch direction vs the failed rotor's azimuth
        let tau_rp = |c: &Vec<f64>| -> [f64; 2] {
            let mut t = [0.0; 2];
            for (r, ci) in af.rotor.iter().zip(c) {
                let th = r.max_thrust_n() * ci;
                t[0] += -r.position_m[1] * th; // roll torque from thrust along -z at y
                t[1] += r.position_m[0] * th;
            }
            t
        };
        let rp_at = |t: f64| -> [f64; 2] {
            let us = (t * 1e6) as u64;
            let k = f.attitude.partition_point(|a| a.timestamp_us <= us);
            let r = f.attitude[k.saturating_sub(1)].rates;
            [r[0], r[1]]
        };
        let mism_rp = |a: f64, b: f64| -> [f64; 2] {
            let (mut sum, mut n) = ([0.0f64; 2], 0.0f64);
            for m in &f.motors {
                let t = m.timestamp_us as f64 * 1e-6 - t0;
                if t >= a && t < b {
                    let v = tau_rp(&m.commands);
                    sum[0] += v[0];
                    sum[1] += v[1];
                    n += 1.0;
                }
            }
            let (ra, rb) = (rp_at(t0 + a), rp_at(t0 + b));
            [
                af.inertia_kg_m2[0] * (rb[0] - ra[0]) / (b - a) - sum[0] / n.max(1.0),
                af.inertia_kg_m2[1] * (rb[1] - ra[1]) / (b - a) - sum[1] / n.max(1.0),
            ]
        };
        let prp = mism_rp(-1.0, 0.0);
        let pos = af.rotor[motor - 1].position_m;
        // lost thrust at (x, y): torque change = -(roll: -y*T, pitch: x*T)
        let want_dir = [pos[1], -pos[0]];
        for (k, dt) in dts.iter().enumerate() {
            let m = mism_rp(0.0, *dt);
            let d = [m[0] - prp[0], m[1] - prp[1]];
            let cosang = (d[0] * want_dir[0] + d[1] * want_dir[1])
                / (d[0].hypot(d[1]) * want_dir[0].hypot(want_dir[1])).max(1e-12);
            if cosang > (67.5f64).to_radians().cos() {
                right3[si][k] += 1;
            }
        }
        let want = -af.rotor[motor - 1].spin.yaw_sign();
        for (k, dt) in dts.iter().enumerate() {
            if (mism(0.0, *dt) - pre_m) * want > 0.0 {
                right2[si][k] += 1;
            }
        }
        total[si] += 1;
        for k in 0..6 {
            if npost[k] > 0.0 && post[k] / npost[k] - pre / npre.max(1.0) > 0.0 {
                right[si][k] += 1;
            }
        }
    }
    for (si, sc) in scs.iter().enumerate() {
        println!(
            "{:18} {:?} {:?} rp {:?} of {}",
            sc.name, right[si], right2[si], right3[si], total[si]
        );
    }
}

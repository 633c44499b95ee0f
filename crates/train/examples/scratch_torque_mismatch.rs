//! Throwaway analysis: does the mismatch between the torque the commands ask for and the
//! rotation the vehicle makes name the failed rotor (and its side of a coaxial pair) with
//! either controller? Not product code.
//!
//! cargo run --release -p rotorfdi-train --example scratch_torque_mismatch -- SCENARIO MEMBER [FLIGHTS]
use rotorfdi_sim::*;
use std::path::Path;

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("../..");
    let af = Airframe::from_file(&root.join("sim/airframes/hexadecarotor.toml")).unwrap();
    let b = Effectiveness::from_airframe(&af);
    let n = af.rotor_count();
    let sc0 = Scenario::from_file(Path::new(&args[1])).unwrap();
    let member = args.get(2).cloned().unwrap_or_else(|| "all".into());
    let flights: u64 = args.get(3).map(|s| s.parse().unwrap()).unwrap_or(48);
    let partner = |m: usize| -> usize {
        let p = af.rotor[m].position_m;
        (0..n)
            .filter(|&j| j != m)
            .min_by(|&a, &c| {
                let d = |j: usize| {
                    let q = af.rotor[j].position_m;
                    (q[0] - p[0]).powi(2) + (q[1] - p[1]).powi(2)
                };
                d(a).total_cmp(&d(c))
            })
            .unwrap()
    };
    for window_s in [0.1, 0.2, 0.4] {
        let (mut pair_right, mut all_right, mut yaw_sign_right, mut total) = (0, 0, 0, 0);
        for seed in 0..flights {
            let motor = (seed as usize * 5) % n; // 0-based
            let mut sc = sc0.clone();
            if member != "all" {
                PhysicsMember::parse(&member).unwrap().restrict(
                    &mut sc.randomization.physics,
                    &mut sc.randomization.spin_inertia_scale,
                );
            }
            let mut sim =
                Simulation::new(&af, &sc, vec![], 5000 + seed, SimOptions::default()).unwrap();
            let fault_s = 12.0;
            sim.inject_drawn_stop(motor + 1, fault_s).unwrap();
            let f = sim.run();
            let t0 = f.truth.timestamp_us(fault_s) as f64 * 1e-6;
            // Filters and the per-axis fit alpha = K tau + c (RLS, 20 s memory, frozen at onset).
            let mut prev: Option<(f64, [f64; 3])> = None;
            let mut alpha_f = [0.0; 3];
            let mut tau_f = [0.0; 3];
            let mut p = [[[1e3, 0.0], [0.0, 1e3]]; 3];
            let mut theta = [[0.0, 0.0]; 3];
            let mut post = [0.0; 3];
            let mut npost = 0.0;
            for (a, m) in f.attitude.iter().zip(&f.motors) {
                let t = a.timestamp_us as f64 * 1e-6;
                let Some((tp, wp)) = prev else {
                    prev = Some((t, a.rates));
                    continue;
                };
                let dt = (t - tp).max(1e-4);
                prev = Some((t, a.rates));
                let k = 1.0 - (-dt / 0.08).exp();
                for axis in 0..3 {
                    let alpha = (a.rates[axis] - wp[axis]) / dt;
                    let tau: f64 = (0..n).map(|i| b.column(i)[axis + 1] * m.commands[i]).sum();
                    alpha_f[axis] += k * (alpha - alpha_f[axis]);
                    tau_f[axis] += k * (tau - tau_f[axis]);
                }
                let rel = t - t0;
                if rel < 0.0 {
                    let lambda = (-dt / 20.0f64).exp();
                    for axis in 0..3 {
                        let x = [tau_f[axis], 1.0];
                        let pp = p[axis];
                        let px = [
                            pp[0][0] * x[0] + pp[0][1] * x[1],
                            pp[1][0] * x[0] + pp[1][1] * x[1],
                        ];
                        let denom = lambda + x[0] * px[0] + x[1] * px[1];
                        let gain = [px[0] / denom, px[1] / denom];
                        let err = alpha_f[axis] - (theta[axis][0] * x[0] + theta[axis][1] * x[1]);
                        theta[axis][0] += gain[0] * err;
                        theta[axis][1] += gain[1] * err;
                        for r in 0..2 {
                            for c in 0..2 {
                                p[axis][r][c] = (pp[r][c] - gain[r] * px[c]) / lambda;
                            }
                        }
                    }
                } else if rel < window_s {
                    for axis in 0..3 {
                        post[axis] +=
                            alpha_f[axis] - (theta[axis][0] * tau_f[axis] + theta[axis][1]);
                    }
                    npost += 1.0;
                }
            }
            if npost == 0.0 {
                continue;
            }
            let mism: Vec<f64> = post.iter().map(|x| x / npost).collect();
            // Score of rotor i: how much of its (fitted) torque column is missing.
            let score = |i: usize| -> f64 {
                let col: Vec<f64> = (0..3).map(|a| theta[a][0] * b.column(i)[a + 1]).collect();
                let dot: f64 = col.iter().zip(&mism).map(|(c, m)| c * m).sum();
                let norm: f64 = col.iter().map(|c| c * c).sum();
                -dot / norm
            };
            let pm = partner(motor);
            total += 1;
            if score(motor) > score(pm) {
                pair_right += 1;
            }
            let best = (0..n)
                .max_by(|&x, &y| score(x).total_cmp(&score(y)))
                .unwrap();
            if best == motor {
                all_right += 1;
            }
            let expected_yaw = -theta[2][0] * b.column(motor)[3];
            if expected_yaw * mism[2] > 0.0 {
                yaw_sign_right += 1;
            }
        }
        println!(
            "{member} {} window {window_s} s: pair {pair_right}/{total}, all 16 {all_right}/{total}, yaw sign {yaw_sign_right}/{total}",
            sc0.name
        );
    }
}

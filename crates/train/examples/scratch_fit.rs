//! Throwaway: which commanded-acceleration model explains the gyro's angular acceleration on
//! healthy stick slams (least-squares gain and residual RMS by delay and lag).
use rotorfdi_sim::*;
use std::path::Path;
fn main() {
    let af = Airframe::from_file(Path::new("sim/airframes/hexadecarotor.toml")).unwrap();
    let inputs = TorqueInputs::of(&af);
    let name = std::env::args().nth(1).unwrap_or("stick_slams".into());
    let sc = Scenario::from_file(Path::new(&format!("sim/scenarios/{name}.toml"))).unwrap();
    for seed in 0..4u64 {
        let f = Simulation::new(&af, &sc, vec![], 500 + seed, SimOptions::default())
            .unwrap()
            .run();
        let e = f.truth.world.sensors.command_thrust_expo;
        // samples with both: attitude and motors share timestamps
        let mut rows = Vec::new();
        let mut mi = 0;
        for a in &f.attitude {
            while mi < f.motors.len() && f.motors[mi].timestamp_us < a.timestamp_us {
                mi += 1;
            }
            if mi < f.motors.len() && f.motors[mi].timestamp_us == a.timestamp_us {
                let c = &f.motors[mi].commands;
                let mut acc = [0.0f64; 3];
                for (ai, &ci) in inputs.accel.iter().zip(c) {
                    let u = (1.0 - e) * ci + e * ci * ci;
                    for k in 0..3 {
                        acc[k] += ai[k] * u;
                    }
                }
                rows.push((a.timestamp_us as f64 * 1e-6, a.rates, acc));
            }
        }
        let mut line = format!("{name} seed {seed} e {e:.2} n {}:", rows.len());
        for tau in [0.0, 0.04, 0.08] {
            for d in [0i64, 1, 2] {
                let mut lag = rows[0].2;
                let mut lagged = Vec::new();
                for r in &rows {
                    let al = if tau > 0.0 {
                        1.0 - (-0.02f64 / tau).exp()
                    } else {
                        1.0
                    };
                    for k in 0..3 {
                        lag[k] += al * (r.2[k] - lag[k]);
                    }
                    lagged.push(lag);
                }
                // fit axis 0 and 1: wdot_k = g * lagged[k-d] + b over steps 100.. (skip start)
                let mut res = String::new();
                for axis in 0..2 {
                    let (mut sxx, mut sx, mut sy, mut sxy, mut syy, mut n) =
                        (0.0, 0.0, 0.0, 0.0, 0.0, 0.0);
                    for k in 100..rows.len() {
                        let dt = rows[k].0 - rows[k - 1].0;
                        if dt <= 0.0 || dt > 0.05 {
                            continue;
                        }
                        let y = (rows[k].1[axis] - rows[k - 1].1[axis]) / dt;
                        let x = lagged[(k as i64 - d) as usize][axis];
                        sxx += x * x;
                        sx += x;
                        sy += y;
                        sxy += x * y;
                        syy += y * y;
                        n += 1.0;
                    }
                    let g = (n * sxy - sx * sy) / (n * sxx - sx * sx);
                    let b = (sy - g * sx) / n;
                    let rss = syy - 2.0 * g * sxy - 2.0 * b * sy
                        + g * g * sxx
                        + 2.0 * g * b * sx
                        + n * b * b;
                    let raw = {
                        let mut r = 0.0;
                        for k in 100..rows.len() {
                            let dt = rows[k].0 - rows[k - 1].0;
                            if dt <= 0.0 || dt > 0.05 {
                                continue;
                            }
                            let y = (rows[k].1[axis] - rows[k - 1].1[axis]) / dt;
                            let x = lagged[(k as i64 - d) as usize][axis];
                            r += (y - x) * (y - x);
                        }
                        (r / n).sqrt()
                    };
                    res += &format!(" g{:.2} rms{:.2}/{:.2}", g, (rss / n).sqrt(), raw);
                }
                line += &format!(" | τ{tau} d{d}{res}");
            }
        }
        println!("{line}");
    }
}

use rotorfdi_residual::*;
use rotorfdi_sim::*;
fn main() {
    let args: Vec<String> = std::env::args().collect();
    let af = Airframe::from_file(std::path::Path::new(
        "../../sim/airframes/hexadecarotor.toml",
    ))
    .unwrap();
    let member = args.get(2).cloned();
    let sc0 = Scenario::from_file(std::path::Path::new(&args[1])).unwrap();
    let feats = [(2, "yaw"), (5, "yaw_rate"), (11, "yaw_innov")];
    for dt in [0.2, 0.5, 1.0] {
        let mut right = [0usize; 3];
        let mut total = 0;
        for seed in 0..60u64 {
            let motor = if seed % 2 == 0 {
                1 + (seed as usize / 2) % 8
            } else {
                9 + (seed as usize / 2) % 8
            };
            let mut sc = sc0.clone();
            if let Some(m) = &member {
                PhysicsMember::parse(m).unwrap().restrict(
                    &mut sc.randomization.physics,
                    &mut sc.randomization.spin_inertia_scale,
                );
            }
            let mut sim =
                Simulation::new(&af, &sc, vec![], 1000 + seed, SimOptions::default()).unwrap();
            sim.inject_drawn_stop(motor, 12.0).unwrap();
            let f = sim.run();
            let spin = if af.rotor[motor - 1].spin == Spin::Ccw {
                1.0
            } else {
                -1.0
            };
            let m: Vec<MeasuredSample> = f
                .attitude
                .iter()
                .map(|a| MeasuredSample {
                    time_s: a.timestamp_us as f64 * 1e-6,
                    attitude: Attitude::Quaternion(a.q),
                    body_rates: Some(a.rates),
                })
                .collect();
            let sp: Vec<SetpointSample> = f
                .setpoint
                .iter()
                .map(|s| SetpointSample {
                    time_s: s.timestamp_us as f64 * 1e-6,
                    attitude: Attitude::Quaternion(s.q_d),
                    thrust: Some(s.collective_thrust()),
                })
                .collect();
            let t0 = f.truth.boot_offset_us as f64 * 1e-6 + 12.0;
            let mut pre = [0.0; 3];
            let mut npre = 0.0;
            let mut post = [0.0; 3];
            let mut npost = 0.0;
            for ev in residuals_of(&m, &sp, PipelineConfig::default()).unwrap() {
                if let PipelineEvent::Step(s) = ev {
                    let t = s.time_s - t0;
                    for (k, (i, _)) in feats.iter().enumerate() {
                        if t > -1.0 && t < 0.0 {
                            pre[k] += s.features[*i] as f64;
                        }
                        if t >= 0.0 && t < dt {
                            post[k] += s.features[*i] as f64;
                        }
                    }
                    if t > -1.0 && t < 0.0 {
                        npre += 1.0
                    }
                    if t >= 0.0 && t < dt {
                        npost += 1.0
                    }
                }
            }
            total += 1;
            for k in 0..3 {
                let d = post[k] / npost - pre[k] / npre;
                if d * spin > 0.0 {
                    right[k] += 1;
                }
            }
        }
        println!(
            "dt {dt}: {} of {total}: yaw {} yaw_rate {} yaw_innov {}",
            args[1].rsplit('/').next().unwrap(),
            right[0],
            right[1],
            right[2]
        );
    }
}

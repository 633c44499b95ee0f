//! Throwaway: torque-mismatch (or, with INNOV=1, torque-innovation) separation, healthy p99 against a failure's first 0.3 s peak, by scenario (ORACLE=1: the flight's true thrust curve). `cargo run --release -p rotorfdi-train --example scratch_delay`
use rotorfdi_residual::{Feature, PipelineConfig};
use rotorfdi_sim::*;
use std::path::Path;
fn col(k: usize) -> usize {
    if std::env::var("INNOV").is_ok() {
        Feature::TorqueInnovation(k as u8).column()
    } else {
        Feature::TorqueMismatch(k as u8).column()
    }
}
fn rp(c: &[f32; rotorfdi_residual::COLUMN_COUNT]) -> f32 {
    c[col(0)].hypot(c[col(1)])
}
fn main() {
    let af = Airframe::from_file(Path::new("sim/airframes/hexadecarotor.toml")).unwrap();
    let inputs = TorqueInputs::of(&af);
    let oracle = std::env::var("ORACLE").is_ok();
    let tmf = |f: &Flight| {
        let e = if oracle {
            f.truth.world.sensors.command_thrust_expo
        } else {
            inputs.thrust_expo
        };
        Some(
            rotorfdi_residual::TorqueModel::new(&inputs.accel, e, inputs.motor_time_constant_s)
                .unwrap(),
        )
    };
    for name in [
        "hover_low",
        "attitude_steps",
        "stick_slams",
        "offboard_attitude",
        "figure_eight",
    ] {
        let Ok(sc) = Scenario::from_file(Path::new(&format!("sim/scenarios/{name}.toml"))) else {
            continue;
        };
        let mut healthy = Vec::new();
        let mut yawh = Vec::new();
        for seed in 0..8u64 {
            let f = Simulation::new(&af, &sc, vec![], 500 + seed, SimOptions::default())
                .unwrap()
                .run();
            for s in
                rotorfdi_train::flight_segments(&f, PipelineConfig::default(), tmf(&f)).unwrap()
            {
                healthy.extend(s.steps.iter().skip(100).map(rp));
                yawh.extend(s.steps.iter().skip(100).map(|c| c[col(2)].abs()));
            }
        }
        healthy.sort_by(|a, b| a.partial_cmp(b).unwrap());
        yawh.sort_by(|a, b| a.partial_cmp(b).unwrap());
        let mut peaks = Vec::new();
        let mut ypeaks = Vec::new();
        for seed in 0..16u64 {
            let mut sim =
                Simulation::new(&af, &sc, vec![], 900 + seed, SimOptions::default()).unwrap();
            let tf = 8.0 + (seed % 7) as f64;
            let fault = sim.inject_drawn_stop(1 + seed as usize, tf).unwrap();
            let f = sim.run();
            let t0 = f.truth.timestamp_us(fault.time_s) as f64 * 1e-6;
            let mut pk = 0.0f32;
            let mut yp = 0.0f32;
            for s in
                rotorfdi_train::flight_segments(&f, PipelineConfig::default(), tmf(&f)).unwrap()
            {
                for (t, c) in s.times_s.iter().zip(&s.steps) {
                    if *t >= t0 && *t < t0 + 0.3 {
                        pk = pk.max(rp(c));
                        yp = yp.max(c[col(2)].abs());
                    }
                }
            }
            peaks.push(pk);
            ypeaks.push(yp);
        }
        peaks.sort_by(|a, b| a.partial_cmp(b).unwrap());
        ypeaks.sort_by(|a, b| a.partial_cmp(b).unwrap());
        let q = |v: &Vec<f32>, p: usize| v[(v.len() * p / 1000).min(v.len() - 1)];
        println!(
            "{name:18} rp healthy p99 {:.2} p999 {:.2} | fail peak p10 {:.2} p50 {:.2} || yaw healthy p99 {:.2} p999 {:.2} | fail p10 {:.2} p50 {:.2}",
            q(&healthy, 990),
            q(&healthy, 999),
            q(&peaks, 100),
            q(&peaks, 500),
            q(&yawh, 990),
            q(&yawh, 999),
            q(&ypeaks, 100),
            q(&ypeaks, 500)
        );
    }
}

//! Throwaway: how large the roll/pitch torque mismatch gets on fault-free flights, by scenario
//! (six flights each, the 99th percentile and the largest of |(roll, pitch)| per flight).
//! `cargo run --release -p rotorfdi-train --example scratch_slam`
use rotorfdi_residual::{Feature, PipelineConfig};
use rotorfdi_sim::*;
use std::path::Path;
fn main() {
    let af = Airframe::from_file(Path::new("sim/airframes/hexadecarotor.toml")).unwrap();
    for name in [
        "hover_low",
        "attitude_steps",
        "stick_slams",
        "offboard_attitude",
    ] {
        let sc = Scenario::from_file(Path::new(&format!("sim/scenarios/{name}.toml"))).unwrap();
        let mut p99 = Vec::new();
        for seed in 0..6u64 {
            let sim = Simulation::new(&af, &sc, vec![], 500 + seed, SimOptions::default()).unwrap();
            let f = sim.run();
            let segs = rotorfdi_train::flight_segments(
                &f,
                PipelineConfig::default(),
                rotorfdi_train::torque_model_of(&af),
            )
            .unwrap();
            let mut v: Vec<f32> = segs
                .iter()
                .flat_map(|s| {
                    s.steps.iter().skip(100).map(|c| {
                        let r = c[Feature::TorqueMismatch(0).column()];
                        let p = c[Feature::TorqueMismatch(1).column()];
                        r.hypot(p)
                    })
                })
                .collect();
            v.sort_by(|a, b| a.partial_cmp(b).unwrap());
            if !v.is_empty() {
                p99.push((v[v.len() * 99 / 100], v[v.len() - 1]));
            }
        }
        println!(
            "{name:18} fault-free |roll,pitch mismatch| p99 / max per flight: {:?}",
            p99.iter()
                .map(|(a, b)| format!("{a:.2}/{b:.2}"))
                .collect::<Vec<_>>()
        );
    }
}

//! Simulator speed: simulated seconds per wall-clock second at 1 kHz physics.
//!
//! One iteration flies 10 simulated seconds (10,000 physics steps) of the reference airframe
//! in the randomized orbit scenario, wind, noise and all. Criterion's throughput is reported in
//! physics steps per second; divide by 1,000 for the real-time factor.

use std::path::Path;

use criterion::{Criterion, Throughput, criterion_group, criterion_main};
use rotorfdi_sim::{Airframe, Fault, Scenario, SimOptions, Simulation};

fn sim_speed(c: &mut Criterion) {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let airframe =
        Airframe::from_file(&root.join("sim/airframes/hexadecarotor.toml")).expect("airframe");
    let scenario = Scenario::from_file(&root.join("sim/scenarios/orbit.toml")).expect("scenario");
    let simulated_s = 10.0;
    let steps = (simulated_s * SimOptions::default().physics_rate_hz) as u64;
    let mut group = c.benchmark_group("sim");
    group.throughput(Throughput::Elements(steps));
    group.bench_function("orbit_10s_1kHz_16_rotors", |b| {
        b.iter(|| {
            let mut sim = Simulation::new(
                &airframe,
                &scenario,
                vec![Fault::stop(8, 5.0)],
                1,
                SimOptions::default(),
            )
            .expect("sim");
            for _ in 0..steps {
                sim.step();
                sim.drain().for_each(drop);
            }
            sim.body().position
        })
    });
    group.finish();
}

criterion_group!(benches, sim_speed);
criterion_main!(benches);

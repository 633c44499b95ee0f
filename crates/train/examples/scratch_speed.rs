use rotorfdi_sim::*;
fn main() {
    let af = Airframe::from_file(std::path::Path::new(
        "../../sim/airframes/hexadecarotor.toml",
    ))
    .unwrap();
    let sc0 = Scenario::from_file(std::path::Path::new("../../sim/scenarios/orbit.toml")).unwrap();
    for member in ["nominal", "px4", "ardupilot", "nominal", "px4", "ardupilot"] {
        let mut sc = sc0.clone();
        PhysicsMember::parse(member).unwrap().restrict(
            &mut sc.randomization.physics,
            &mut sc.randomization.spin_inertia_scale,
        );
        let t = std::time::Instant::now();
        let mut simulated = 0.0;
        for seed in 0..20u64 {
            let f = Simulation::new(&af, &sc, vec![], seed, SimOptions::default())
                .unwrap()
                .run();
            simulated += f.truth.plan.duration_s;
        }
        let e = t.elapsed().as_secs_f64();
        println!(
            "{member}: {:.2} ms per simulated 10 s ({:.0}x)",
            e / simulated * 10.0 * 1e3,
            simulated / e
        );
    }
}

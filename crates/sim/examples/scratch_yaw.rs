use nalgebra::{Quaternion, UnitQuaternion};
use rotorfdi_sim::*;
fn eul(q: [f64; 4]) -> [f64; 3] {
    let (r, p, y) =
        UnitQuaternion::new_normalize(Quaternion::new(q[0], q[1], q[2], q[3])).euler_angles();
    [r, p, y]
}
fn main() {
    let af = Airframe::from_file(std::path::Path::new(
        "../../sim/airframes/hexadecarotor.toml",
    ))
    .unwrap();
    let mut sc =
        Scenario::from_file(std::path::Path::new("../../sim/scenarios/hover_low.toml")).unwrap();
    sc.randomization = Randomization::none();
    for kind in ["spin_down", "coast", "propeller_loss", "brake"] {
        for j in [1.0, 0.0] {
            for ctrl in ["px4", "ardupilot"] {
                let mut line = format!("{kind:15} J{j} {ctrl:9}");
                for motor in [1usize, 9] {
                    let mut s = sc.clone();
                    s.randomization.physics = PhysicsFamily::nominal();
                    s.randomization.spin_inertia_scale = Range::Fixed(j);
                    PhysicsMember::parse(ctrl).unwrap().restrict(
                        &mut s.randomization.physics,
                        &mut s.randomization.spin_inertia_scale,
                    );
                    let mut sim =
                        Simulation::new(&af, &s, vec![], 1, SimOptions::default()).unwrap();
                    let k = match kind {
                        "coast" => FaultKind::Coast,
                        "propeller_loss" => FaultKind::PropellerLoss,
                        "brake" => FaultKind::Brake {
                            time_constant_s: 0.015,
                        },
                        _ => FaultKind::Stop,
                    };
                    sim.inject_fault(Fault {
                        motor,
                        time_s: 10.0,
                        kind: k,
                    })
                    .unwrap();
                    let f = sim.run();
                    let t0 = f.truth.boot_offset_us + 10_000_000;
                    let base = f
                        .attitude
                        .iter()
                        .rev()
                        .find(|a| a.timestamp_us <= t0)
                        .unwrap();
                    let y0 = eul(base.q)[2];
                    for dt in [0.1, 0.2, 0.5, 1.0, 2.0] {
                        let a = f
                            .attitude
                            .iter()
                            .find(|a| a.timestamp_us >= t0 + (dt * 1e6) as u64)
                            .unwrap();
                        line += &format!(
                            " m{motor}@{dt}: r{:+.1} y{:+.2}",
                            a.rates[2].to_degrees(),
                            (eul(a.q)[2] - y0).to_degrees()
                        );
                    }
                }
                println!("{line}");
            }
        }
    }
}

//! Throwaway: what the monitor does after the rearm on second-failure flights.
use rotorfdi::MonitorEvent;
use rotorfdi::detector::load_monitor;
use rotorfdi::feed::{merge, push, sim_command_samples, sim_samples};
use rotorfdi_sim::{Airframe, Scenario, SimOptions, Simulation};
use std::path::Path;

fn main() {
    let args: Vec<String> = std::env::args().collect();
    // seed scenario first_motor first_s second_motor second_s
    let seed: u64 = args[1].parse().unwrap();
    let scenario =
        Scenario::from_file(Path::new(&format!("sim/scenarios/{}.toml", args[2]))).unwrap();
    let (m1, t1): (usize, f64) = (args[3].parse().unwrap(), args[4].parse().unwrap());
    let (m2, t2): (usize, f64) = (args[5].parse().unwrap(), args[6].parse().unwrap());
    let airframe = Airframe::from_file(Path::new("sim/airframes/hexadecarotor.toml")).unwrap();
    let proto = load_monitor(Path::new("weights/hexadecarotor"), &airframe).unwrap();
    let options = SimOptions {
        oracle_reallocation_delay_s: Some(0.3),
        ..SimOptions::default()
    };
    let mut sim = Simulation::new(&airframe, &scenario, vec![], seed, options).unwrap();
    let f1 = sim.inject_drawn_stop(m1, t1).unwrap();
    let f2 = sim.inject_drawn_stop(m2, t2).unwrap();
    println!("{f1:?}\n{f2:?}");
    let expo = sim.truth().world.sensors.command_thrust_expo;
    let flight = sim.run();
    let t0 = flight.truth.timestamp_us(0.0) as f64 * 1e-6;
    let samples = merge(sim_samples(&flight), sim_command_samples(&flight));
    let mut monitor = proto.clone();
    monitor.reset();
    monitor.set_thrust_expo(expo);
    monitor.set_step_events(true);
    let mut rearm: Option<f64> = None;
    let mut rearmed = false;
    for s in &samples {
        let mut evs = vec![];
        push(&mut monitor, s, |e| evs.push(e));
        for e in evs {
            match e {
                MonitorEvent::Step(step) => {
                    let t = step.time_s - t0;
                    if rearmed
                        && t > t2 - 0.5
                        && t < t2 + 3.0
                        && ((t * 50.0).round() as i64) % 5 == 0
                    {
                        let p = monitor.detector().region_probabilities();
                        let lp = monitor.detector().locator_probabilities();
                        println!(
                            "{t:.2} {:?} region {:?} loc {:?}",
                            monitor.inputs(),
                            p.iter()
                                .map(|x| (x * 1000.0).round() / 1000.0)
                                .collect::<Vec<_>>(),
                            lp.iter()
                                .map(|x| (x * 100.0).round() / 100.0)
                                .collect::<Vec<_>>()
                        );
                    }
                    if let Some(r) = rearm {
                        if !rearmed && step.time_s >= r {
                            monitor.rearm();
                            rearmed = true;
                            println!("rearm at {:.2}", t);
                        }
                    }
                }
                MonitorEvent::FaultDetected(ref d) => {
                    println!("{:.2} {:?}", d.decision_time_s - t0, e);
                    rearm.get_or_insert(d.decision_time_s + 2.0);
                }
                other => println!("{other:?}"),
            }
        }
    }
}

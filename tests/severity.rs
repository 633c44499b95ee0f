//! The severity estimate: how much thrust a flagged rotor has left, read from the motor
//! commands against the airframe's `B` (`rotorfdi::detector::SeverityEstimator`), checked on
//! closed-loop simulated flights whose truth is known.

use rotorfdi::detector::SeverityEstimator;
use rotorfdi::feed::{Sample, sim_samples_with_commands};
use rotorfdi_residual::{PipelineConfig, PipelineEvent, ResidualPipeline, ResidualStep};
use rotorfdi_sim::{Airframe, Fault, Randomization, Scenario, SimOptions, Simulation};

/// A shipped airframe file (shared with the torque-balance tests).
pub(crate) fn airframe(name: &str) -> Airframe {
    let path =
        std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join(format!("sim/airframes/{name}.toml"));
    Airframe::from_file(&path).expect("shipped airframe")
}

/// The last decision and the last severity estimate `monitor` makes on `flight` (shared with
/// the torque-balance tests).
pub(crate) fn decision_and_severity(
    monitor: &mut rotorfdi::Monitor,
    flight: &rotorfdi_sim::Flight,
) -> (
    Option<rotorfdi::detector::FaultDecision>,
    Option<rotorfdi::detector::SeverityEstimate>,
) {
    let (mut decision, mut severity) = (None, None);
    rotorfdi::feed::drive(
        monitor,
        &sim_samples_with_commands(flight),
        |event| match event {
            rotorfdi::MonitorEvent::FaultDetected(d) => decision = Some(d),
            rotorfdi::MonitorEvent::SeverityEstimated(s) => severity = Some(s),
            _ => {}
        },
    );
    (decision, severity)
}

/// A windless, noise-free hover whose autopilot publishes commands on the thrust curve `expo`.
fn hover(duration_s: f64, expo: f64) -> Scenario {
    let mut s = Scenario::from_toml(&format!(
        "name = \"hover\"\nduration_s = {duration_s}\naltitude_m = 10.0\n[trajectory]\nkind = \"hold\"\n"
    ))
    .expect("inline scenario parses");
    s.randomization = Randomization::none();
    s.randomization.command_thrust_expo = rotorfdi_sim::Range::Fixed(expo);
    s
}

/// The residual steps (with commands) of a flight of `airframe` with `faults` on `scenario`,
/// and the flight's thrust curve (shared with the torque-balance tests).
pub(crate) fn steps_of(
    airframe: &Airframe,
    faults: &[&str],
    scenario: &Scenario,
    seed: u64,
) -> (Vec<ResidualStep>, f64) {
    let faults = faults
        .iter()
        .map(|f| Fault::parse(f).expect("fault parses"))
        .collect();
    let sim = Simulation::new(airframe, scenario, faults, seed, SimOptions::default())
        .expect("valid flight");
    let expo = sim.truth().world.sensors.command_thrust_expo;
    let flight = sim.run();
    let mut pipeline = ResidualPipeline::new(PipelineConfig::default()).expect("pipeline");
    let mut steps = Vec::new();
    for sample in sim_samples_with_commands(&flight) {
        match &sample {
            Sample::Measured(m) => pipeline.push_measured(m),
            Sample::Setpoint(s) => pipeline.push_setpoint(s),
            Sample::Commands(c) => pipeline.push_commands(c),
        }
        while let Some(event) = pipeline.poll() {
            if let PipelineEvent::Step(step) = event {
                steps.push(step);
            }
        }
    }
    (steps, expo)
}

/// The estimate for `motor` from the steps up to `at_s`, the fault's evidence at `evidence_s`.
fn estimate_at(
    airframe: &Airframe,
    steps: &[ResidualStep],
    expo: f64,
    motor: usize,
    evidence_s: f64,
    at_s: f64,
) -> Option<f32> {
    let mut estimator = SeverityEstimator::new(airframe, 50.0, expo);
    let t0 = steps[0].time_s;
    for step in steps.iter().filter(|s| s.time_s - t0 <= at_s) {
        estimator.observe(step);
    }
    estimator.estimate(motor, t0 + evidence_s)
}

#[test]
fn a_rotor_left_with_40_percent_is_estimated_within_10_points_on_every_airframe() {
    for (name, curve) in [
        ("quadx", 0.0),
        ("hexax", 0.65),
        ("octax", 1.0),
        ("octaquad", 0.3),
        ("hexadecarotor", 0.65),
    ] {
        let frame = airframe(name);
        let (steps, expo) = steps_of(&frame, &["2@6:0.4"], &hover(10.0, curve), 3);
        assert_eq!(expo, curve);
        let estimate = estimate_at(&frame, &steps, expo, 2, 6.05, 6.6).expect("commands flowed");
        assert!(
            (estimate - 0.4).abs() <= 0.10,
            "{name}: 40 % left estimated as {:.0} %",
            100.0 * estimate
        );
        let healthy = estimate_at(&frame, &steps, expo, 2, 4.0, 5.5).expect("commands flowed");
        assert!(
            healthy >= 0.9,
            "{name}: a healthy rotor 2 estimated {healthy}"
        );
    }
}

#[test]
fn a_stopped_rotor_is_estimated_near_zero_left() {
    let frame = airframe("octax");
    let (steps, expo) = steps_of(&frame, &["5@6"], &hover(10.0, 0.65), 3);
    let estimate = estimate_at(&frame, &steps, expo, 5, 6.05, 6.5).expect("commands flowed");
    assert!(
        estimate <= 0.15,
        "a stop estimated at {:.0} % left",
        100.0 * estimate
    );
}

#[test]
fn no_commands_or_no_healthy_baseline_gives_no_estimate() {
    let frame = airframe("octax");
    let (steps, expo) = steps_of(&frame, &["2@6:0.4"], &hover(10.0, 0.65), 3);
    let bare: Vec<ResidualStep> = steps
        .iter()
        .map(|s| ResidualStep::new(s.time_s, s.features))
        .collect();
    assert_eq!(estimate_at(&frame, &bare, expo, 2, 6.05, 6.6), None);
    // Evidence right at the start: nothing before it to take the healthy torque from.
    assert_eq!(estimate_at(&frame, &steps, expo, 2, 0.2, 6.6), None);
    // A motor the airframe does not have.
    assert_eq!(estimate_at(&frame, &steps, expo, 9, 6.05, 6.6), None);
}

#[test]
fn the_shipped_octos_decision_is_followed_half_a_second_later_by_its_severity() {
    // An octo-X: a quad left with 30 % of one rotor is not controllable (yaw saturates and it
    // comes down), so there is no steady state to read.
    let Some(mut monitor) = crate::replay_support::shipped_monitor_of("octax") else {
        return;
    };
    let frame = airframe("octax");
    for (fault, truth) in [("3@8:0.3", 0.3), ("3@8", 0.0)] {
        let sim = Simulation::new(
            &frame,
            &hover(14.0, 0.65),
            vec![Fault::parse(fault).expect("fault parses")],
            4,
            SimOptions::default(),
        )
        .expect("valid flight");
        let flight = sim.run();
        monitor.reset();
        monitor.set_thrust_expo(0.65);
        let (decision, severity) = decision_and_severity(&mut monitor, &flight);
        let decision = decision.expect("the octo flags its failure");
        assert_eq!(decision.motor, 3, "{fault}");
        let severity = severity.expect("commands flowed, so the severity follows");
        assert_eq!(severity.motor, 3);
        assert_eq!(severity.decision_time_s, decision.decision_time_s);
        let after = severity.time_s - decision.decision_time_s;
        assert!(
            (0.5..0.55).contains(&after),
            "{fault}: estimate {after:.3} s after"
        );
        assert!(
            (f64::from(severity.remaining) - truth).abs() <= 0.15,
            "{fault}: {} (truth {truth})",
            severity.describe()
        );
        assert_eq!(
            severity.is_degraded(),
            truth > 0.0,
            "{}",
            severity.describe()
        );
    }
}

#[test]
fn a_simulated_degraded_rotor_replays_from_the_cli_with_its_severity_in_the_summary_and_the_mcap() {
    use crate::replay_support::{root, rotorfdi, text};
    if !root().join("weights/octax/region.safetensors").is_file() {
        println!("skipping: no octax weights");
        return;
    }
    let dir = crate::daemon_support::temp_dir("severity-cli");
    // A ULog: it carries the flight's thrust curve as PX4's THR_MDL_FAC, as a real log does.
    let (log, annotated) = (dir.path().join("f.ulg"), dir.path().join("a.mcap"));
    let path = |p: &std::path::Path| p.to_str().unwrap().to_owned();
    let airframe = path(&root().join("sim/airframes/octax.toml"));
    let scenario = path(&root().join("sim/scenarios/hover_low.toml"));
    let sim = rotorfdi(&[
        "sim",
        "--airframe",
        &airframe,
        "--scenario",
        &scenario,
        "--fault",
        "3@12:0.35",
        "--seed",
        "5",
        "--out",
        &path(&log),
    ]);
    assert!(sim.status.success(), "{}", text(&sim.stderr));
    let replay = rotorfdi(&[
        "replay",
        "--airframe",
        &airframe,
        "--json",
        "--mcap-out",
        &path(&annotated),
        &path(&log),
    ]);
    assert!(replay.status.success(), "{}", text(&replay.stderr));
    let stdout = text(&replay.stdout);
    let summary: serde_json::Value = serde_json::from_str(stdout.lines().last().unwrap()).unwrap();
    let fault = &summary["faults"][0];
    assert_eq!(fault["motor"], 3, "{stdout}");
    let left = fault["remaining_estimate"]
        .as_f64()
        .expect("a severity estimate");
    assert!((left - 0.35).abs() <= 0.15, "{left}");
    // The annotated MCAP carries the event, in the daemon's JSON shape.
    let bytes = std::fs::read(&annotated).unwrap();
    let events: Vec<serde_json::Value> = mcap::MessageStream::new(&bytes)
        .unwrap()
        .map(|m| m.unwrap())
        .filter(|m| m.channel.topic == rotorfdi::replay::EVENTS_TOPIC)
        .map(|m| serde_json::from_slice(&m.data).unwrap())
        .collect();
    let severity: Vec<&serde_json::Value> = events
        .iter()
        .filter(|e| e["event"] == "severity_estimated")
        .collect();
    assert_eq!(severity.len(), 1, "{events:?}");
    assert_eq!(severity[0]["motor"], 3);
    assert_eq!(severity[0]["degraded"], true);
    assert!(
        severity[0]["text"]
            .as_str()
            .unwrap()
            .starts_with("motor 3 degraded, ")
    );
}

/// A vehicle that drops the flagged rotor from its allocation commands it zero: from then on
/// the estimator keeps the steps before, says so, and estimates from them, whatever comes
/// after; without the watch those steps would be overwritten by a rotor asked for nothing.
#[test]
fn a_rotor_commanded_zero_after_its_decision_is_estimated_from_the_steps_before() {
    let frame = airframe("octax");
    let (steps, expo) = steps_of(&frame, &["5@6"], &hover(10.0, 0.65), 3);
    let t0 = steps[0].time_s;
    let (decided_s, evidence_s) = (t0 + 6.5, t0 + 6.05);
    let mut estimator = SeverityEstimator::new(&frame, 50.0, expo);
    let mut before = None;
    // A few tenths of a second on (the monitor estimates at the first such step; the healthy
    // baseline, 4 to 2.5 s before the evidence, stays in the history that long).
    for step in steps.iter().filter(|s| s.time_s <= decided_s + 0.3) {
        let mut step = *step;
        if step.time_s > decided_s {
            // The autopilot reallocated: rotor 5 commanded zero.
            step.commands.spread[4] = -1.0;
        }
        if step.time_s > decided_s && before.is_none() {
            before = estimator.estimate(5, evidence_s);
        }
        estimator.observe(&step);
        if (step.time_s - decided_s).abs() < 1e-9 {
            estimator.watch(5);
            assert!(!estimator.reallocated(), "still commanded at the decision");
        }
    }
    assert!(estimator.reallocated(), "commanded zero: reallocated");
    let before = before.expect("commands flowed");
    let after = estimator
        .estimate(5, evidence_s)
        .expect("the steps before are kept");
    assert_eq!(after, before);
    assert!(
        after <= 0.15,
        "a stop estimated at {:.0} % left",
        100.0 * after
    );
    // Unwatched, the recent steps follow the commands again: a rotor asked for nothing has
    // no own thrust to fit.
    estimator.unwatch();
    for step in steps.iter().filter(|s| s.time_s > decided_s + 0.3).take(12) {
        let mut step = *step;
        step.commands.spread[4] = -1.0;
        estimator.observe(&step);
    }
    assert_eq!(estimator.estimate(5, evidence_s), None);
}

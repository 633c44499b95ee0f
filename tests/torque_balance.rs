//! The torque-balance check (`rotorfdi::detector::TorqueBalanceCheck`): a rotor the cascade did
//! not flag is found from the torque the commands keep asking beyond what turns the body, on
//! simulated flights whose truth is known, and through the monitor when the cascade is silent.

use rotorfdi::detector::{DecisionBasis, FaultFlags, TorqueBalanceCheck, TorqueBalanceConfig};
use rotorfdi::feed::sim_samples_with_commands;
use rotorfdi_residual::ResidualStep;
use rotorfdi_sim::{Airframe, Fault, Randomization, Scenario, SimOptions, Simulation};

use crate::severity::{airframe, steps_of};

/// A hover of `duration_s`; `randomized` keeps the scenario's randomization (wind, noise, a
/// centre of gravity off the rotors' centre, motors that differ), otherwise none.
fn hover(duration_s: f64, randomized: bool) -> Scenario {
    let mut s = Scenario::from_toml(&format!(
        "name = \"hover\"\nduration_s = {duration_s}\naltitude_m = 10.0\n[trajectory]\nkind = \"hold\"\n"
    ))
    .expect("inline scenario parses");
    if !randomized {
        s.randomization = Randomization::none();
    }
    s
}

/// A 20 s windless, noise-free hover of the shipped airframe `name` with `fault` (seed 4), and
/// its thrust curve.
fn windless_flight(name: &str, fault: &str) -> (rotorfdi_sim::Flight, f64) {
    let sim = Simulation::new(
        &airframe(name),
        &hover(20.0, false),
        vec![Fault::parse(fault).expect("fault parses")],
        4,
        SimOptions::default(),
    )
    .expect("valid flight");
    let expo = sim.truth().world.sensors.command_thrust_expo;
    (sim.run(), expo)
}

/// The check's first decision on `steps` with `config` and `flagged` set (rearmed from the
/// start, as a vehicle that lost those rotors, if `rearmed`), and the step it came on; times
/// from the first step.
fn run_check(
    airframe: &Airframe,
    steps: &[ResidualStep],
    expo: f64,
    config: TorqueBalanceConfig,
    flagged: &[usize],
    rearmed: bool,
) -> Option<(rotorfdi::detector::BalanceDecision, f64)> {
    let mut check = TorqueBalanceCheck::new(airframe, config, expo);
    let mut flags = FaultFlags::healthy(airframe.rotor_count()).unwrap();
    for &motor in flagged {
        flags.set_failed(motor).unwrap();
    }
    if rearmed {
        check.rearm();
    }
    let t0 = steps[0].time_s;
    steps.iter().find_map(|step| {
        check.observe(step, &flags).map(|d| {
            let decision = rotorfdi::detector::BalanceDecision {
                first_evidence_time_s: d.first_evidence_time_s - t0,
                ..d
            };
            (decision, step.time_s - t0)
        })
    })
}

/// The check's first decision on `steps` with the default thresholds and `flagged` set:
/// (motor, first evidence from the first step, lost share).
fn first_decision(
    airframe: &Airframe,
    steps: &[ResidualStep],
    expo: f64,
    flagged: &[usize],
) -> Option<(usize, f64, f64)> {
    run_check(
        airframe,
        steps,
        expo,
        TorqueBalanceConfig::default(),
        flagged,
        false,
    )
    .map(|(d, _)| (d.motor, d.first_evidence_time_s, d.lost_share))
}

#[test]
fn a_stopped_rotor_is_found_from_the_balance_on_every_redundant_airframe_and_both_of_a_pair() {
    // Both rotors of one coaxial arm: their roll and pitch columns are one, only the yaw
    // deviation's sign tells them apart.
    for (name, motor) in [
        ("hexadecarotor", 5),
        ("hexadecarotor", 13),
        ("octaquad", 1),
        ("octaquad", 5),
        ("dodecarotor", 2),
        ("octax", 3),
        ("hexax", 4),
    ] {
        let frame = airframe(name);
        let (steps, expo) = steps_of(&frame, &[&format!("{motor}@12")], &hover(20.0, true), 5);
        let (found, evidence_s, lost) =
            first_decision(&frame, &steps, expo, &[]).expect("the stop is found");
        assert_eq!(found, motor, "{name}");
        assert!(
            (12.0..13.5).contains(&evidence_s),
            "{name} motor {motor}: first suspected at {evidence_s:.2} s"
        );
        assert!(
            (0.6..=1.6).contains(&lost),
            "{name} motor {motor}: lost share {lost:.2}"
        );
    }
}

#[test]
fn healthy_randomized_hovers_and_a_flagged_rotor_are_never_decided() {
    let frame = airframe("hexadecarotor");
    for seed in 0..4 {
        let (steps, expo) = steps_of(&frame, &[], &hover(60.0, true), seed);
        assert_eq!(
            first_decision(&frame, &steps, expo, &[]),
            None,
            "healthy seed {seed}"
        );
    }
    // A rotor already flagged (and still commanded: a vehicle that did not reallocate) is not
    // decided again, and nothing else is in its place.
    let (steps, expo) = steps_of(&frame, &["5@12"], &hover(20.0, true), 5);
    assert_eq!(first_decision(&frame, &steps, expo, &[5]), None);
}

#[test]
fn steps_without_commands_start_the_check_over() {
    let frame = airframe("octax");
    let (steps, expo) = steps_of(&frame, &["3@12"], &hover(20.0, true), 2);
    assert_eq!(
        first_decision(&frame, &steps, expo, &[]).map(|d| d.0),
        Some(3)
    );
    // The commands stop a second after the failure and come back: the baseline is learned
    // again from the steps after the gap (which already hold the failure), so nothing is found.
    let gapped: Vec<ResidualStep> = steps
        .iter()
        .map(|s| {
            let t = s.time_s - steps[0].time_s;
            if (12.5..13.0).contains(&t) {
                ResidualStep::new(s.time_s, s.features)
            } else {
                *s
            }
        })
        .collect();
    assert_eq!(first_decision(&frame, &gapped, expo, &[]), None);
}

#[test]
fn with_the_cascade_silent_the_monitor_decides_from_the_balance_and_estimates_its_severity() {
    use rotorfdi::MonitorEvent;
    let Some(mut monitor) = crate::replay_support::shipped_monitor_of("octaquad") else {
        return;
    };
    // Thresholds the models can never meet: only the balance can decide.
    let mut config = *monitor
        .commands_detector()
        .expect("a commands set")
        .config();
    config.region_confidence = 1.0;
    config.region_consecutive = 500;
    config.torque_balance = Some(TorqueBalanceConfig::default());
    monitor.set_commands_detector_config(config).unwrap();
    let (flight, expo) = windless_flight("octaquad", "6@12");
    monitor.set_thrust_expo(expo);
    let (decision, severity) = crate::severity::decision_and_severity(&mut monitor, &flight);
    let decision = decision.expect("the balance decides");
    assert_eq!(decision.motor, 6);
    assert_eq!(decision.basis, DecisionBasis::TorqueBalance);
    assert!(decision.mask.is_failed(6));
    assert!(decision.decision_time_s >= decision.first_evidence_time_s + 1.0);
    let severity = severity.expect("commands flowed, so the severity follows");
    assert_eq!(severity.motor, 6);
    assert!(severity.remaining <= 0.2, "{}", severity.describe());
    // Without the check in the thresholds, the same flight flags nothing.
    config.torque_balance = None;
    monitor.set_commands_detector_config(config).unwrap();
    let mut any = false;
    rotorfdi::feed::drive(&mut monitor, &sim_samples_with_commands(&flight), |event| {
        any |= matches!(event, MonitorEvent::FaultDetected(_))
    });
    assert!(!any);
}

#[test]
fn a_cascade_decision_the_balance_does_not_bear_out_is_held_and_taken_back() {
    use rotorfdi::MonitorEvent;
    let Some(mut monitor) = crate::replay_support::shipped_monitor_of("octaquad") else {
        return;
    };
    let (flight, expo) = windless_flight("octaquad", "6@12");
    let shipped = *monitor
        .commands_detector()
        .expect("a commands set")
        .config();
    let mut run =
        |confirm_lost_share: f64| {
            let gate = TorqueBalanceConfig {
                confirm_lost_share,
                ..TorqueBalanceConfig::default()
            };
            monitor
                .set_commands_detector_config(rotorfdi::DetectorConfig {
                    torque_balance: Some(gate),
                    ..shipped
                })
                .unwrap();
            monitor.set_thrust_expo(expo);
            let retracted_before = monitor.counters().detector.retracted;
            let (mut decisions, mut released) = (Vec::new(), 0);
            rotorfdi::feed::drive(&mut monitor, &sim_samples_with_commands(&flight), |event| {
                match event {
                    MonitorEvent::FaultDetected(d) => decisions.push(d),
                    MonitorEvent::RegionReleased { .. } => released += 1,
                    _ => {}
                }
            });
            let retracted = monitor.counters().detector.retracted - retracted_before;
            (decisions, released, retracted)
        };
    // A gate no loss can pass: the cascade's decision is held, taken back, and the stop is
    // decided by the balance itself once the cascade lets go.
    let (decisions, released, retracted) = run(5.0);
    assert_eq!(decisions.len(), 1, "{decisions:?}");
    assert_eq!(decisions[0].motor, 6);
    assert_eq!(decisions[0].basis, DecisionBasis::TorqueBalance);
    assert!(released >= 1 && retracted >= 1, "{released} {retracted}");
    // A gate a stop passes: the cascade's own decision stands, within a second.
    let (decisions, released, retracted) = run(0.3);
    assert_eq!(decisions.iter().map(|d| d.motor).collect::<Vec<_>>(), [6]);
    assert_ne!(decisions[0].basis, DecisionBasis::TorqueBalance);
    assert_eq!((released, retracted), (0, 0));
    assert!(decisions[0].decision_time_s - decisions[0].first_evidence_time_s < 1.0);
}

#[test]
fn the_gate_bears_out_the_stopped_rotor_and_not_its_coaxial_partner_or_its_neighbour() {
    let frame = airframe("hexadecarotor");
    let (steps, expo) = steps_of(&frame, &["5@12"], &hover(20.0, true), 5);
    let gate = |confirm_yaw: bool| TorqueBalanceConfig {
        confirm_lost_share: 0.45,
        confirm_max_angle_deg: 30.0,
        confirm_yaw,
        ..TorqueBalanceConfig::default()
    };
    let flags = FaultFlags::healthy(16).unwrap();
    // Half a second after the stop, where the cascade decides.
    let at = steps[0].time_s + 12.5;
    let verdicts = |config: TorqueBalanceConfig| {
        let mut check = TorqueBalanceCheck::new(&frame, config, expo);
        for step in steps.iter().filter(|s| s.time_s <= at) {
            check.observe(step, &flags);
        }
        // Motor 5, its partner 13 (same arm, other spin), and 6 on the next arm.
        [5, 13, 6].map(|motor| check.bears_out(motor))
    };
    assert_eq!(verdicts(gate(true)), [Some(true), Some(false), Some(false)]);
    assert_eq!(verdicts(gate(false)), [Some(true), Some(true), Some(false)]);
    // Before the stop nothing is borne out, and during the warm-up nothing is said.
    let mut check = TorqueBalanceCheck::new(&frame, gate(true), expo);
    for step in steps.iter().filter(|s| s.time_s <= steps[0].time_s + 11.0) {
        check.observe(step, &flags);
    }
    assert_eq!(check.bears_out(5), Some(false));
    check.reset();
    assert_eq!(check.bears_out(5), None);
}

#[test]
fn a_set_without_commands_models_carries_the_balance_in_its_own_thresholds() {
    use rotorfdi::MonitorEvent;
    // The octo-X ships attitude models only; the balance reads the commands, not the models.
    let Some(mut monitor) = crate::replay_support::shipped_monitor_of("octax") else {
        return;
    };
    assert!(monitor.commands_detector().is_none());
    let silent = rotorfdi::DetectorConfig {
        region_confidence: 1.0,
        region_consecutive: 500,
        torque_balance: Some(TorqueBalanceConfig::default()),
        ..*monitor.detector().config()
    };
    monitor.set_detector_config(silent).unwrap();
    let (flight, expo) = windless_flight("octax", "4@12");
    monitor.set_thrust_expo(expo);
    let mut decisions = Vec::new();
    rotorfdi::feed::drive(&mut monitor, &sim_samples_with_commands(&flight), |event| {
        if let MonitorEvent::FaultDetected(d) = event {
            decisions.push((d.motor, d.basis));
        }
    });
    assert_eq!(decisions, [(4, DecisionBasis::TorqueBalance)]);
    // From the attitude alone (no commands in the stream) the balance has nothing to read.
    let mut any = false;
    rotorfdi::feed::drive(
        &mut monitor,
        &rotorfdi::feed::sim_samples(&flight),
        |event| any |= matches!(event, MonitorEvent::FaultDetected(_)),
    );
    assert!(!any);
}

#[test]
fn a_weak_rotor_the_models_miss_is_flagged_by_the_balance_through_the_replay_cli() {
    use crate::replay_support::{root, rotorfdi, text};
    if !root().join("weights/octax/region.safetensors").is_file() {
        println!("skipping: no octax weights");
        return;
    }
    let dir = crate::daemon_support::temp_dir("balance-cli");
    let log = dir.path().join("f.ulg");
    let path = |p: &std::path::Path| p.to_str().unwrap().to_owned();
    let airframe = path(&root().join("sim/airframes/octax.toml"));
    let scenario = path(&root().join("sim/scenarios/hover_low.toml"));
    // 55 % left: the shipped octo-X models do not vote on this one; its torque deficit stays.
    let sim = rotorfdi(&[
        "sim",
        "--airframe",
        &airframe,
        "--scenario",
        &scenario,
        "--fault",
        "3@12:0.55",
        "--seed",
        "3",
        "--out",
        &path(&log),
    ]);
    assert!(sim.status.success(), "{}", text(&sim.stderr));
    let replay = rotorfdi(&["replay", "--airframe", &airframe, "--json", &path(&log)]);
    assert!(replay.status.success(), "{}", text(&replay.stderr));
    let stdout = text(&replay.stdout);
    let events: Vec<serde_json::Value> = stdout
        .lines()
        .map(|l| serde_json::from_str(l).unwrap())
        .collect();
    let decisions: Vec<&serde_json::Value> = events
        .iter()
        .filter(|e| e["event"] == "fault_detected")
        .collect();
    assert_eq!(decisions.len(), 1, "{stdout}");
    assert_eq!(decisions[0]["motor"], 3);
    assert_eq!(decisions[0]["basis"], "TorqueBalance");
    let summary = events.last().unwrap();
    let left = summary["faults"][0]["remaining_estimate"]
        .as_f64()
        .expect("the balance's own estimate");
    assert!((left - 0.55).abs() <= 0.15, "{left}");
}

/// The second-failure eval's wrong motors came 16 of 19 within 5 s of the rearm: the rearm
/// started the balance over, and its gate said nothing until a new baseline was learned.
#[test]
fn regression_a_rearm_keeps_the_balance_armed_so_a_second_failure_right_after_it_is_gated() {
    use rotorfdi::MonitorEvent;
    let Some(mut monitor) = crate::replay_support::shipped_monitor_of("octaquad") else {
        return;
    };
    let (flight, expo) = windless_flight("octaquad", "6@12");
    monitor.set_thrust_expo(expo);
    let mut decided = false;
    rotorfdi::feed::drive(&mut monitor, &sim_samples_with_commands(&flight), |event| {
        decided |= matches!(event, MonitorEvent::FaultDetected(_))
    });
    assert!(decided);
    let armed = |m: &rotorfdi::Monitor| m.torque_balance().expect("shipped").bears_out(2);
    assert!(armed(&monitor).is_some(), "armed before the rearm");
    monitor.rearm();
    assert!(armed(&monitor).is_some(), "still armed after it");
    monitor.reset();
    assert_eq!(armed(&monitor), None, "a reset starts it over");
}

/// The check's first decision on `steps` with `config`: (motor, first evidence, decision time,
/// both from the first step).
fn decision_with(
    frame: &Airframe,
    steps: &[ResidualStep],
    expo: f64,
    config: TorqueBalanceConfig,
) -> Option<(usize, f64, f64)> {
    decision_flagged(frame, steps, expo, config, &[])
}

/// As [`decision_with`], on a check rearmed from the start with the rotors of `flagged`
/// flagged (a vehicle that lost them and was rearmed).
fn decision_flagged(
    frame: &Airframe,
    steps: &[ResidualStep],
    expo: f64,
    config: TorqueBalanceConfig,
    flagged: &[usize],
) -> Option<(usize, f64, f64)> {
    run_check(frame, steps, expo, config, flagged, !flagged.is_empty())
        .map(|(d, decided_s)| (d.motor, d.first_evidence_time_s, decided_s))
}

#[test]
fn a_rotor_left_with_65_percent_is_decided_by_a_weak_suspect_once_it_has_lasted_and_not_after_a_rearm()
 {
    let frame = airframe("hexadecarotor");
    let weak = TorqueBalanceConfig {
        weak_lost_share: 0.25,
        weak_persist_s: 2.0,
        ..TorqueBalanceConfig::default()
    };
    // 35 % lost: short of the lost share a suspect needs, so without weak suspects nothing.
    let (steps, expo) = steps_of(&frame, &["5@12:0.65"], &hover(30.0, true), 5);
    assert_eq!(
        decision_with(&frame, &steps, expo, TorqueBalanceConfig::default()),
        None
    );
    let (motor, evidence_s, decided_s) =
        decision_with(&frame, &steps, expo, weak).expect("the weak suspect is decided");
    assert_eq!(motor, 5);
    assert!(evidence_s >= 12.0, "first suspected at {evidence_s:.2} s");
    assert!(
        decided_s - evidence_s >= 2.0,
        "decided {:.2} s after its first evidence",
        decided_s - evidence_s
    );
    // Not after a rearm: a vehicle that lost a rotor flies off its baseline's shares.
    assert_eq!(decision_flagged(&frame, &steps, expo, weak, &[12]), None);
    // A stop is still decided after the ordinary second, not the weak suspects' two.
    let (steps, expo) = steps_of(&frame, &["5@12"], &hover(20.0, true), 5);
    let (motor, evidence_s, decided_s) = decision_with(&frame, &steps, expo, weak).unwrap();
    assert_eq!(motor, 5);
    assert!(
        decided_s - evidence_s < 1.5,
        "{evidence_s:.2} → {decided_s:.2} s"
    );
    // And healthy randomized hovers stay undecided.
    for seed in 0..4 {
        let (steps, expo) = steps_of(&frame, &[], &hover(60.0, true), seed);
        assert_eq!(
            decision_with(&frame, &steps, expo, weak),
            None,
            "seed {seed}"
        );
    }
}

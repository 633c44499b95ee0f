//! Regression guard on the shipped weights: a small fixed-seed evaluation, end to end through
//! the same `evaluate` the `rotorfdi eval` command runs (simulated flights, the streaming
//! cascade on the vehicle clock). The levels sit a little below what the shipped models reach
//! on this set (see the numbers in the assertion messages and `weights/model-card.json`), so
//! retraining that makes the detector worse, or a pipeline change that shifts the features it
//! was trained on, fails here.

use crate::replay_support;

use replay_support::{reference_airframe, shipped_monitor};
use rotorfdi::baseline::BaselineConfig;
use rotorfdi::eval::{EvalPlan, OutcomeKind, evaluate, summarize};
use rotorfdi_sim::{Airframe, Scenario};

/// Far from the report's seed (0) and the threshold-tuning seed (1).
const REGRESSION_SEED: u64 = 77;

fn scenarios() -> Vec<Scenario> {
    let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("sim/scenarios");
    let mut files: Vec<_> = std::fs::read_dir(&dir)
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|x| x == "toml"))
        .collect();
    files.sort();
    files
        .iter()
        .map(|p| Scenario::from_file(p).unwrap())
        .collect()
}

/// The regression set: two failures per motor, spread over the scenarios, and a quarter hour
/// fault-free, on [`REGRESSION_SEED`].
fn small_evaluation(
    airframe: &Airframe,
    monitor: &rotorfdi::Monitor,
) -> (EvalPlan, Vec<rotorfdi::eval::FlightResult>) {
    let plan = EvalPlan {
        failure_flights: 2 * airframe.rotor_count(),
        fault_free_hours: 0.25,
        seed: REGRESSION_SEED,
        ..EvalPlan::default()
    };
    let results = evaluate(
        &plan,
        airframe,
        &scenarios(),
        monitor,
        BaselineConfig::default(),
        &|_, _| {},
    )
    .unwrap();
    (plan, results)
}

#[test]
fn shipped_weights_locate_failures_and_stay_quiet_on_fault_free_flights() {
    let weights = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("weights/hexadecarotor");
    let airframe = Airframe::from_file(&reference_airframe()).unwrap();
    let monitor = shipped_monitor(&weights);
    let (plan, results) = small_evaluation(&airframe, &monitor);
    // The shipped weights carry a with-commands set, so `cascade` streamed the motor commands
    // and `attitude_only` is the same flights without them.
    let with_commands = summarize(&results, |r| r.cascade);
    let cascade = summarize(&results, |r| {
        r.attitude_only
            .expect("the shipped weights have a with-commands set")
    });
    let baseline = summarize(&results, |r| r.baseline);
    println!(
        "with commands: {with_commands:#?}\nattitude only: {cascade:#?}\nbaseline: {baseline:#?}"
    );
    assert!(
        with_commands.motor_accuracy >= MIN_MOTOR_ACCURACY_WITH_COMMANDS,
        "with commands: motor accuracy {:.3} < {MIN_MOTOR_ACCURACY_WITH_COMMANDS}",
        with_commands.motor_accuracy
    );
    let flagged_early = |pick: fn(&rotorfdi::eval::FlightResult) -> rotorfdi::eval::Outcome| {
        results
            .iter()
            .filter(|r| pick(r).kind == OutcomeKind::FalseAlarm)
            .count()
    };
    assert!(
        flagged_early(|r| r.cascade) <= MAX_FALSE_ALARMS_WITH_COMMANDS,
        "with commands: false alarms {with_commands:?}"
    );
    let p50 = with_commands.latency.expect("latencies").p50_s;
    assert!(
        p50 <= MAX_P50_LATENCY_WITH_COMMANDS_S,
        "with commands: p50 latency {p50:.3} s"
    );

    assert_eq!(cascade.failure_flights, plan.failure_flights);
    assert!(
        cascade.motor_accuracy >= MIN_MOTOR_ACCURACY,
        "motor accuracy {:.3} < {MIN_MOTOR_ACCURACY}",
        cascade.motor_accuracy
    );
    assert!(
        cascade.motor_accuracy > baseline.motor_accuracy + 0.2,
        "cascade {:.3} barely beats the non-learned baseline {:.3}",
        cascade.motor_accuracy,
        baseline.motor_accuracy
    );
    let false_alarms: Vec<_> = results
        .iter()
        .filter(|r| r.cascade.kind == OutcomeKind::FalseAlarm)
        .map(|r| (r.scenario.as_str(), r.seed, r.decision_time_s))
        .collect();
    assert!(
        false_alarms.len() <= MAX_FALSE_ALARMS,
        "{} false alarms (the shipped weights: 1 on this set): {false_alarms:?}",
        false_alarms.len()
    );
    let latency = cascade.latency.expect("correct detections have latencies");
    assert!(
        latency.p50_s <= MAX_P50_LATENCY_S,
        "p50 latency {:.3} s",
        latency.p50_s
    );
}

// Levels set from the shipped models on this set, the whole physics family's eleven scenarios
// (first 24 of 32 located, 3 wrong, 5 missed, 1 false alarm on 24 fault-free flights in 0.26 h,
// p50 0.239 s; the attitude region model retrained on hard negatives since: 27 located, 3
// wrong, 2 missed, no false alarm, p50 0.275 s), with room for one more wrong flight and some
// latency. The weights trained before
// the family (26 of 32, but 4 flags before the failure and 4 on fault-free flights) fail the
// false-alarm level.
/// The shipped weights: 0.844 (first 0.75).
const MIN_MOTOR_ACCURACY: f64 = 0.71;
/// Flags before a failure or on a fault-free flight. The shipped weights: 1.
const MAX_FALSE_ALARMS: usize = 2;
/// The shipped weights: 0.275 s.
const MAX_P50_LATENCY_S: f64 = 0.3;
// The with-commands set on the same flights: 30 of 32 located, none wrong, 2 missed, no false
// alarm, p50 0.343 s. (The set before the torque-innovation locators: 29 located, 1 wrong,
// p50 under 0.3 s with two locator votes where this one waits for eight, chosen on the tuning
// seed for accuracy; the set before the torque-mismatch columns located 31, but 94.1 % of the
// report's 512 flights against 95.7 %. One small set's flight more or less is noise, so the
// level keeps room for one more.)
/// The shipped with-commands set: 0.9375.
const MIN_MOTOR_ACCURACY_WITH_COMMANDS: f64 = 0.9;
/// The shipped with-commands set: 0.
const MAX_FALSE_ALARMS_WITH_COMMANDS: usize = 1;
/// The shipped with-commands set: 0.343 s.
const MAX_P50_LATENCY_WITH_COMMANDS_S: f64 = 0.4;

#[test]
fn an_evaluation_on_one_physics_member_flies_only_it_and_names_each_flights_physics() {
    use rotorfdi_sim::{ControllerKind, FaultKind, PhysicsMember};
    let weights = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("weights/hexadecarotor");
    let airframe = Airframe::from_file(&reference_airframe()).unwrap();
    let mut scenarios = scenarios();
    for s in &mut scenarios {
        let r = &mut s.randomization;
        for member in [PhysicsMember::Coast, PhysicsMember::Ardupilot] {
            member.restrict(&mut r.physics, &mut r.spin_inertia_scale);
        }
    }
    let plan = EvalPlan {
        failure_flights: airframe.rotor_count(),
        fault_free_hours: 0.0,
        seed: REGRESSION_SEED,
        ..EvalPlan::default()
    };
    let results = evaluate(
        &plan,
        &airframe,
        &scenarios,
        &shipped_monitor(&weights),
        BaselineConfig::default(),
        &|_, _| {},
    )
    .unwrap();
    assert_eq!(results.len(), plan.failure_flights);
    for r in &results {
        assert_eq!(r.fault.map(|f| f.kind), Some(FaultKind::Coast), "{r:?}");
        assert_eq!(r.controller, ControllerKind::ArduPilot);
    }
}

/// Every other airframe's shipped set (`weights/<name>/`): it loads for `sim/airframes/<name>`,
/// its card names that airframe, and on a small fixed-seed evaluation it locates at the level
/// it was shipped at (levels from the sets as shipped, 2026-12-22, one flight of room).
#[test]
fn every_airframes_shipped_set_loads_for_its_airframe_and_locates() {
    let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR"));
    // (set, least right-motor share, most false alarms) on 2 failures per motor + 0.25 h. As
    // shipped: quadx 8/8 and 0, hexax 12/12 and 1, octaquad 16/16 and 0, octax 16/16 and 0,
    // dodecarotor 23/24 and 0; each level is one flight below.
    let levels: &[(&str, f64, usize)] = &[
        ("quadx", 0.87, 1),
        ("hexax", 0.91, 2),
        ("octaquad", 0.93, 1),
        ("octax", 0.93, 1),
        ("dodecarotor", 0.91, 1),
    ];
    for &(name, min_accuracy, max_false_alarms) in levels {
        let weights = root.join("weights").join(name);
        if !weights.join(rotorfdi::detector::REGION_FILE).is_file() {
            println!("skipping {name}: no set");
            continue;
        }
        let airframe =
            Airframe::from_file(&root.join(format!("sim/airframes/{name}.toml"))).unwrap();
        let card: serde_json::Value = serde_json::from_str(
            &std::fs::read_to_string(weights.join("model-card.json")).unwrap(),
        )
        .unwrap();
        assert_eq!(card["airframe"], name, "{name}: the card's airframe");
        let monitor = rotorfdi::detector::load_monitor(&weights, &airframe).unwrap();
        assert_eq!(monitor.airframe().map(|a| a.name.as_str()), Some(name));
        let (_, results) = small_evaluation(&airframe, &monitor);
        let cascade = summarize(&results, |r| r.cascade);
        let false_alarms = results
            .iter()
            .filter(|r| r.cascade.kind == OutcomeKind::FalseAlarm)
            .count();
        println!("{name}: {cascade:?}, {false_alarms} false alarms");
        assert!(
            cascade.motor_accuracy >= min_accuracy,
            "{name}: {cascade:?}"
        );
        assert!(
            false_alarms <= max_false_alarms,
            "{name}: {false_alarms} false alarms"
        );
    }
}

/// The shipped octo-X monitor and its airframe; `None` (the reason printed) without its set.
fn shipped_octax() -> Option<(rotorfdi::Monitor, Airframe)> {
    let monitor = crate::replay_support::shipped_monitor_of("octax")?;
    let path = crate::detector_support::airframe_path("octax");
    Some((monitor, Airframe::from_file(&path).unwrap()))
}

/// The severity estimate's regression guard (issue 25): the octo-X set on two stops and three
/// partial failures per motor (0–80 % left, steps, ramps, cut propellers) from the regression
/// seed. The estimate follows every right decision; as shipped 15 of 16 stops and 17 of 17
/// right partial decisions were within ±15 points (16 of 16 since the `J ω̇` term); the levels
/// sit one or two flights below.
#[test]
fn severity_estimates_of_the_octo_x_stay_within_15_points() {
    let Some((monitor, airframe)) = shipped_octax() else {
        return;
    };
    let plan = EvalPlan {
        failure_flights: 2 * airframe.rotor_count(),
        fault_free_hours: 0.0,
        partial_failure_flights: 3 * airframe.rotor_count(),
        seed: REGRESSION_SEED,
        ..EvalPlan::default()
    };
    let results = evaluate(
        &plan,
        &airframe,
        &scenarios(),
        &monitor,
        BaselineConfig::default(),
        &|_, _| {},
    )
    .unwrap();
    let (partials, stops): (Vec<_>, Vec<_>) =
        results.into_iter().partition(rotorfdi::eval::is_partial);
    for (name, set, least) in [
        ("stops", &stops, 0.87),
        ("partial failures", &partials, 0.88),
    ] {
        let s = rotorfdi::eval::severity_accuracy(set).expect("right decisions");
        println!("{name}: {s:?}");
        assert_eq!(s.unestimated, 0, "{name}: {s:?}");
        assert!(s.within_15_points >= least, "{name}: {s:?}");
    }
}

/// Regression: second failures were judged on a vehicle whose fault manager reallocated on the
/// truth 0.3 s after *every* stop, the second one included, so the vehicle had hidden the
/// second failure before the monitor could see it (51 % found on the 16-rotor, seed 3). The loop
/// is closed now: the vehicle reallocates on the monitor's own decisions.
#[test]
fn second_failures_are_flown_on_the_vehicle_the_monitors_own_decisions_reallocated() {
    use rotorfdi::eval::evaluate_second;
    let weights = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("weights/hexadecarotor");
    let airframe = Airframe::from_file(&reference_airframe()).unwrap();
    let monitor = shipped_monitor(&weights);
    let results = evaluate_second(16, REGRESSION_SEED, &airframe, &scenarios(), &monitor).unwrap();
    let first_right: Vec<_> = results
        .iter()
        .filter(|r| r.first_outcome.kind == OutcomeKind::Correct)
        .collect();
    let second_right = first_right
        .iter()
        .filter(|r| r.second.is_some() && r.second_outcome.kind == OutcomeKind::Correct)
        .count();
    let with_second = first_right.iter().filter(|r| r.second.is_some()).count();
    let quiet = first_right
        .iter()
        .filter(|r| r.second.is_none())
        .all(|r| r.second_outcome.kind == OutcomeKind::Quiet);
    eprintln!(
        "first right {} of 16, second right {second_right} of {with_second}",
        first_right.len()
    );
    assert!(
        first_right.len() >= 14,
        "{} first decisions right",
        first_right.len()
    );
    assert!(
        second_right * 4 >= with_second * 3,
        "{second_right} of {with_second} second failures found"
    );
    assert!(quiet, "a false second flag on a reallocated vehicle");
    // The second decision is qualified too, on the vehicle reallocated twice.
    let qualified = first_right
        .iter()
        .filter(|r| r.second.is_some() && r.second_outcome.kind == OutcomeKind::Correct)
        .filter(|r| r.second_severity.is_some())
        .count();
    assert_eq!(
        qualified, second_right,
        "right second decisions without a severity estimate"
    );
}

/// Regression: a vehicle that acts on the flag at once (its fault manager drops the rotor from
/// the allocation on `FDI_MASK`) never got a severity estimate: it was made half a second
/// after the decision from the torque the commands asked of the flagged rotor, which by then
/// was commanded zero. It is made from the steps before the reallocation now, with the torque
/// that accelerated the body taken off. Octo-X, the regression seed, one stop per motor twice
/// and three partial failures per motor, every one reallocated at the decision.
#[test]
fn a_vehicle_that_reallocates_on_the_decision_still_gets_its_severity_estimate() {
    use rotorfdi::eval::{evaluate_reallocated_partial, evaluate_second};
    let Some((monitor, airframe)) = shipped_octax() else {
        return;
    };
    let n = airframe.rotor_count();
    let stops = evaluate_second(2 * n, REGRESSION_SEED, &airframe, &scenarios(), &monitor).unwrap();
    let partials = evaluate_reallocated_partial(
        3 * n,
        REGRESSION_SEED,
        &airframe,
        &scenarios(),
        &monitor,
        &rotorfdi_sim::PartialFailureFamily::default(),
    )
    .unwrap();
    for (name, set, least) in [("stops", &stops, 0.8), ("partial failures", &partials, 0.8)] {
        let right: Vec<_> = set
            .iter()
            .filter(|r| r.first_outcome.kind == OutcomeKind::Correct)
            .collect();
        let estimated: Vec<(f64, f64)> = right
            .iter()
            .filter_map(|r| Some((f64::from(r.first_severity?.0), r.first_truth_remaining?)))
            .collect();
        let within = estimated
            .iter()
            .filter(|(estimate, truth)| (estimate - truth).abs() <= 0.15)
            .count();
        println!(
            "{name}: {} right, {} estimated, {within} within 15 points",
            right.len(),
            estimated.len()
        );
        assert!(!right.is_empty(), "{name}: no right decision");
        assert_eq!(
            estimated.len(),
            right.len(),
            "{name}: decisions without an estimate"
        );
        assert!(
            within as f64 >= least * right.len() as f64,
            "{name}: {within} of {} within 15 points",
            right.len()
        );
    }
}

/// `rotorfdi eval` end to end on the closed-loop sections: second failures and partial
/// failures on a vehicle that reallocates on the decision, each flight with the first
/// decision's severity estimate and the truth it is judged against, in the JSON and the
/// Markdown report.
#[test]
fn eval_from_the_cli_scores_severity_on_a_reallocating_vehicle() {
    use crate::replay_support::{rotorfdi, text};
    if crate::replay_support::shipped_monitor_of("octax").is_none() {
        return;
    }
    let common = [
        "eval",
        "--airframe",
        "sim/airframes/octax.toml",
        "--attitude-only",
        "--seed",
        "77",
        "--failure-flights",
        "0",
        "--fault-free-hours",
        "0",
        "--window-flights",
        "0",
        "--second-failure-flights",
        "2",
        "--reallocated-partial-flights",
        "4",
    ];
    let json = rotorfdi(&[&common[..], &["--json"]].concat());
    assert!(json.status.success(), "{}", text(&json.stderr));
    let report: serde_json::Value = serde_json::from_slice(&json.stdout).unwrap();
    let partials = report["reallocated_partial_failures"].as_array().unwrap();
    assert_eq!(partials.len(), 4);
    assert_eq!(report["second_failures"].as_array().unwrap().len(), 2);
    let estimated = partials
        .iter()
        .filter(|r| r["first_outcome"]["kind"] == "correct")
        .inspect(|r| {
            let truth = r["first_truth_remaining"]
                .as_f64()
                .expect("judged on its truth");
            assert!((0.0..=1.0).contains(&truth), "{r}");
        })
        .count();
    assert!(estimated > 0, "no right decision among {partials:?}");
    let markdown = rotorfdi(&common);
    assert!(markdown.status.success(), "{}", text(&markdown.stderr));
    let out = text(&markdown.stdout);
    assert!(
        out.contains("Partial failures on a vehicle that reallocates on the decision (4 flights)"),
        "{out}"
    );
    assert!(
        out.contains("Severity of the right first decisions"),
        "{out}"
    );
}

//! Markdown rendering of an evaluation.

use std::fmt::Write;

use rotorfdi_sim::FaultKind;

use super::{DetectorSummary, FlightResult, Latency, OutcomeKind, stage_latencies, summarize};

fn row(out: &mut String, name: &str, s: &DetectorSummary) {
    let latency = s.latency.map_or("–".to_string(), |l| {
        format!("{:.3} / {:.3} / {:.3}", l.p50_s, l.p95_s, l.max_s)
    });
    let _ = writeln!(
        out,
        "| {name} | {} | {} | {} | {} | {} | {} | {:.2} % | {latency} | {} | {:.2} | {} | {:.2} |",
        s.failure_flights,
        s.correct,
        s.wrong_motor,
        s.unlocated,
        s.missed,
        s.early_false_alarms,
        100.0 * s.motor_accuracy,
        s.fault_free_flights,
        s.fault_free_hours,
        s.false_flags,
        s.false_flags_per_hour
    );
}

/// The name of a stop's mode in the tables.
pub fn stop_mode_name(kind: &FaultKind) -> &'static str {
    match kind {
        FaultKind::Stop => "spin-down",
        FaultKind::Coast => "coast",
        FaultKind::PropellerLoss => "propeller loss",
        FaultKind::Brake { .. } => "brake",
        FaultKind::LossOfEffectiveness { .. } => "loss of effectiveness",
        FaultKind::Intermittent { .. } => "intermittent",
    }
}

/// The cascade's figures on the flights of each group `key` puts them in (failure flights by
/// stop mode, all flights by controller), with how many wrong motors were the failed rotor's
/// coaxial partner.
pub(super) fn breakdown(
    out: &mut String,
    title: &str,
    results: &[FlightResult],
    coaxial: &[(usize, usize)],
    key: impl Fn(&FlightResult) -> Option<String>,
) {
    let mut keys: Vec<String> = results.iter().filter_map(&key).collect();
    keys.sort();
    keys.dedup();
    if keys.len() < 2 && title.contains("controller") {
        return;
    }
    let _ = writeln!(
        out,
        "\n### By {title} (cascade)\n\n| {title} | failure flights | motor accuracy | wrong (coaxial partner) | missed | latency p50 / p95 (s) | fault-free h | false flags |\n|---|---|---|---|---|---|---|---|"
    );
    for k in keys {
        let mine: Vec<FlightResult> = results
            .iter()
            .filter(|r| key(r).as_deref() == Some(k.as_str()))
            .cloned()
            .collect();
        let s = summarize(&mine, |r| r.cascade);
        let partner = mine
            .iter()
            .filter(|r| r.cascade.kind == OutcomeKind::WrongMotor)
            .filter(|r| {
                r.fault.zip(r.cascade.motor).is_some_and(|(f, m)| {
                    coaxial
                        .iter()
                        .any(|&(a, b)| (a, b) == (f.motor, m) || (b, a) == (f.motor, m))
                })
            })
            .count();
        let latency = s
            .latency
            .map_or("–".into(), |l| format!("{:.3} / {:.3}", l.p50_s, l.p95_s));
        let _ = writeln!(
            out,
            "| {k} | {} | {:.2} % | {} ({partner}) | {} | {latency} | {:.1} | {} |",
            s.failure_flights,
            100.0 * s.motor_accuracy,
            s.wrong_motor,
            s.missed,
            s.fault_free_hours,
            s.false_flags
        );
    }
}

/// The rows of the end-to-end table, every detector on the same flights: the cascade (with
/// the motor commands when it has a with-commands set, and then on attitude alone too), our
/// sign baseline, and the autopilots' own checks.
pub fn detector_rows(results: &[FlightResult]) -> Vec<(&'static str, DetectorSummary)> {
    let with_commands = results.iter().any(|r| r.attitude_only.is_some());
    let mut rows = vec![(
        if with_commands {
            "LSTM cascade, attitude + motor commands"
        } else {
            "LSTM cascade"
        },
        summarize(results, |r| r.cascade),
    )];
    if with_commands {
        rows.push((
            "LSTM cascade, attitude only",
            summarize(results, |r| r.attitude_only.unwrap_or(r.cascade)),
        ));
    }
    rows.push((
        "baseline (sign thresholds + B alignment)",
        summarize(results, |r| r.baseline),
    ));
    rows.push((
        "ArduPilot check_for_failed_motor (commands)",
        summarize(results, |r| r.ardupilot_check),
    ));
    rows.push((
        "PX4 attitude failure trigger (FD_FAIL_R/P)",
        summarize(results, |r| r.px4_check),
    ));
    rows
}

/// The end-to-end section: every detector of [`detector_rows`] side by side, the cascade by
/// stop mode and by controller, then per-motor accuracy. `coaxial` lists the airframe's
/// coaxial pairs (1-based).
pub fn markdown(
    results: &[FlightResult],
    rotor_count: usize,
    coaxial: &[(usize, usize)],
) -> String {
    let mut out = String::new();
    let _ = writeln!(out, "### End to end (streaming, vehicle clock)\n");
    let _ = writeln!(
        out,
        "| detector | failure flights | correct motor | wrong motor | flagged, no motor | missed | flagged before failure | motor accuracy | latency p50 / p95 / max (s) | fault-free flights | hours | false flags | per hour |"
    );
    let _ = writeln!(out, "|---|---|---|---|---|---|---|---|---|---|---|---|---|");
    for (name, summary) in detector_rows(results) {
        row(&mut out, name, &summary);
    }
    let _ = writeln!(
        out,
        "\nLatency of a check that names no motor is to its first flag after the failure."
    );
    if let Some(stages) = stage_latencies(results) {
        let show = |l: Latency| format!("{:.3} / {:.3} / {:.3} s", l.p50_s, l.p95_s, l.max_s);
        let _ = writeln!(
            out,
            "\nCascade latency by stage (correct flights, from the failure, p50 / p95 / max): \
             first confident region vote {}; region confirmed {}; motor decided {}.",
            show(stages.first_evidence),
            show(stages.region_confirmed),
            show(stages.decided)
        );
    }
    breakdown(&mut out, "stop mode", results, coaxial, |r| {
        r.fault.map(|f| stop_mode_name(&f.kind).to_string())
    });
    breakdown(&mut out, "controller", results, coaxial, |r| {
        Some(format!("{:?}", r.controller))
    });
    let _ = writeln!(out, "\n### Per motor (cascade)\n");
    let _ = writeln!(
        out,
        "| motor | flights | correct | accuracy | wrong → flagged as |"
    );
    let _ = writeln!(out, "|---|---|---|---|---|");
    for motor in 1..=rotor_count {
        let mine: Vec<_> = results
            .iter()
            .filter(|r| r.fault.is_some_and(|f| f.motor == motor))
            .collect();
        let correct = mine
            .iter()
            .filter(|r| r.cascade.kind == super::OutcomeKind::Correct)
            .count();
        let confusions: Vec<String> = mine
            .iter()
            .filter(|r| r.cascade.kind != super::OutcomeKind::Correct)
            .map(|r| r.cascade.motor.map_or("none".into(), |m| m.to_string()))
            .collect();
        let accuracy = if mine.is_empty() {
            0.0
        } else {
            100.0 * correct as f64 / mine.len() as f64
        };
        let _ = writeln!(
            out,
            "| {motor} | {} | {correct} | {accuracy:.1} % | {} |",
            mine.len(),
            confusions.join(", ")
        );
    }
    out
}

//! Markdown rendering of an evaluation.

use std::fmt::Write;

use super::{DetectorSummary, FlightResult, Latency, stage_latencies};

fn row(out: &mut String, name: &str, s: &DetectorSummary) {
    let latency = s.latency.map_or("–".to_string(), |l| {
        format!("{:.3} / {:.3} / {:.3}", l.p50_s, l.p95_s, l.max_s)
    });
    let _ = writeln!(
        out,
        "| {name} | {} | {} | {} | {} | {} | {:.2} % | {latency} | {} | {:.2} | {} | {:.2} |",
        s.failure_flights,
        s.correct,
        s.wrong_motor,
        s.missed,
        s.early_false_alarms,
        100.0 * s.motor_accuracy,
        s.fault_free_flights,
        s.fault_free_hours,
        s.false_flags,
        s.false_flags_per_hour
    );
}

/// The end-to-end section: cascade and baseline side by side, then per-motor accuracy.
pub fn markdown(
    results: &[FlightResult],
    cascade: &DetectorSummary,
    baseline: &DetectorSummary,
    rotor_count: usize,
) -> String {
    let mut out = String::new();
    let _ = writeln!(out, "### End to end (streaming, vehicle clock)\n");
    let _ = writeln!(
        out,
        "| detector | failure flights | correct motor | wrong motor | missed | flagged before failure | motor accuracy | latency p50 / p95 / max (s) | fault-free flights | hours | false flags | per hour |"
    );
    let _ = writeln!(out, "|---|---|---|---|---|---|---|---|---|---|---|---|");
    row(&mut out, "LSTM cascade", cascade);
    row(
        &mut out,
        "baseline (sign thresholds + B alignment)",
        baseline,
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

//! Helpers shared by the integration tests.
#![allow(dead_code)]

use rotorfdi_residual::{
    Attitude, MeasuredSample, PipelineEvent, ResetReason, ResidualPipeline, ResidualStep,
    SetpointSample,
};

pub fn euler(roll: f64, pitch: f64, yaw: f64) -> Attitude {
    Attitude::Euler { roll, pitch, yaw }
}

pub fn measured(time_s: f64, attitude: Attitude, body_rates: Option<[f64; 3]>) -> MeasuredSample {
    MeasuredSample {
        time_s,
        attitude,
        body_rates,
    }
}

pub fn setpoint(time_s: f64, attitude: Attitude) -> SetpointSample {
    SetpointSample {
        time_s,
        attitude,
        thrust: None,
    }
}

/// Deterministic timing jitter in `[-amplitude, amplitude]`.
pub fn jitter(i: usize, amplitude: f64) -> f64 {
    amplitude * (i as f64 * 1.7).sin()
}

/// Sample times `start + i / rate_hz (+ jitter)` while below `end`.
pub fn times(start: f64, end: f64, rate_hz: f64, jitter_s: f64) -> Vec<f64> {
    (0..)
        .map(|i| (i, start + i as f64 / rate_hz))
        .take_while(|&(_, t)| t < end)
        .map(|(i, t)| if i == 0 { t } else { t + jitter(i, jitter_s) })
        .collect()
}

pub fn steps(events: &[PipelineEvent]) -> Vec<ResidualStep> {
    events
        .iter()
        .filter_map(|e| match e {
            PipelineEvent::Step(step) => Some(*step),
            PipelineEvent::SegmentReset { .. } => None,
        })
        .collect()
}

pub fn resets(events: &[PipelineEvent]) -> Vec<(f64, ResetReason)> {
    events
        .iter()
        .filter_map(|e| match e {
            PipelineEvent::SegmentReset { time_s, reason } => Some((*time_s, *reason)),
            PipelineEvent::Step(_) => None,
        })
        .collect()
}

/// Steps split into segments at every reset.
pub fn segments(events: &[PipelineEvent]) -> Vec<Vec<ResidualStep>> {
    let mut out = vec![Vec::new()];
    for event in events {
        match event {
            PipelineEvent::Step(step) => out.last_mut().unwrap().push(*step),
            PipelineEvent::SegmentReset { .. } => out.push(Vec::new()),
        }
    }
    out
}

/// One sample in the order it reaches the pipeline.
#[derive(Debug, Clone, Copy)]
pub enum Arrival {
    Measured(MeasuredSample),
    Setpoint(SetpointSample),
}

impl Arrival {
    pub fn time_s(&self) -> f64 {
        match self {
            Arrival::Measured(m) => m.time_s,
            Arrival::Setpoint(s) => s.time_s,
        }
    }
}

/// Interleave by time (stable; measured first on ties).
pub fn by_time(measured: &[MeasuredSample], setpoints: &[SetpointSample]) -> Vec<Arrival> {
    let mut all: Vec<Arrival> = measured
        .iter()
        .map(|m| Arrival::Measured(*m))
        .chain(setpoints.iter().map(|s| Arrival::Setpoint(*s)))
        .collect();
    all.sort_by(|a, b| a.time_s().total_cmp(&b.time_s()));
    all
}

/// Push every arrival, polling after each, and return all events.
pub fn drive(pipeline: &mut ResidualPipeline, arrivals: &[Arrival]) -> Vec<PipelineEvent> {
    let mut events = Vec::new();
    for arrival in arrivals {
        match arrival {
            Arrival::Measured(m) => pipeline.push_measured(m),
            Arrival::Setpoint(s) => pipeline.push_setpoint(s),
        }
        while let Some(event) = pipeline.poll() {
            events.push(event);
        }
    }
    events
}

/// Grid index of a step time at `rate_hz`, asserting it is on the grid.
pub fn grid_index(time_s: f64, rate_hz: f64) -> i64 {
    let k = (time_s * rate_hz).round();
    assert_eq!(k / rate_hz, time_s, "{time_s} is not a grid time");
    k as i64
}

/// Assert the steps are consecutive grid points.
pub fn assert_contiguous(steps: &[ResidualStep], rate_hz: f64) {
    for pair in steps.windows(2) {
        assert_eq!(
            grid_index(pair[1].time_s, rate_hz),
            grid_index(pair[0].time_s, rate_hz) + 1,
            "steps at {} and {} are not consecutive",
            pair[0].time_s,
            pair[1].time_s
        );
    }
}

/// Apply `change` to the `nth` measured sample (0-based) among `arrivals`.
pub fn corrupt_measured(
    arrivals: &mut [Arrival],
    nth: usize,
    change: impl Fn(&mut MeasuredSample),
) {
    let sample = arrivals
        .iter_mut()
        .filter_map(|a| match a {
            Arrival::Measured(m) => Some(m),
            Arrival::Setpoint(_) => None,
        })
        .nth(nth)
        .unwrap();
    change(sample);
}

/// Apply `change` to the `nth` setpoint sample (0-based) among `arrivals`.
pub fn corrupt_setpoint(
    arrivals: &mut [Arrival],
    nth: usize,
    change: impl Fn(&mut SetpointSample),
) {
    let sample = arrivals
        .iter_mut()
        .filter_map(|a| match a {
            Arrival::Setpoint(s) => Some(s),
            Arrival::Measured(_) => None,
        })
        .nth(nth)
        .unwrap();
    change(sample);
}

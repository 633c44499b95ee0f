//! Driving a monitor through a recorded sample stream and keeping what every step showed.

use std::time::Instant;

use rotorfdi_residual::FEATURE_COUNT;
use serde::{Deserialize, Serialize};

use super::events::ReplayEvent;
use crate::detector::{DetectorStatus, FaultDecision, MonitorCounters};
use crate::feed::Sample;
use crate::{Monitor, MonitorEvent};

/// One model run at one step: where its probabilities are kept and what it said.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct ModelOutput {
    /// Row of this run in the trace's probability table.
    row: usize,
    /// Number of classes (the row's length).
    classes: usize,
    /// Index of the top class in the model's class order.
    pub top_class: usize,
    /// What the top class stands for: for the region model the region number, 0 for "no
    /// fault"; for a locator the 1-based motor.
    pub top_target: usize,
    /// Probability of the top class.
    pub probability: f32,
}

/// A locator run: which region's locator, and its output.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct LocatorOutput {
    /// The region whose locator ran.
    pub region: usize,
    /// Its output; `top_target` is the motor.
    pub output: ModelOutput,
}

/// What the detector showed right after one residual step.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct StepRecord {
    /// Grid time, vehicle clock, seconds.
    pub time_s: f64,
    /// The residual features, in [`rotorfdi_residual::Feature::ALL`] order (rad, rad/s).
    pub features: [f32; FEATURE_COUNT],
    /// The region model's output, if it ran on this step.
    pub region: Option<ModelOutput>,
    /// A locator's output, if one ran on this step.
    pub locator: Option<LocatorOutput>,
    /// Detector status after the step.
    pub status: DetectorStatus,
    /// The region being located, or the decided one once latched.
    pub confirmed_region: Option<usize>,
    /// Fault flags after the step (bit i-1 = motor i).
    pub mask: u64,
}

/// Every step of a replay, with the models' probabilities in two flat tables (one row per
/// model run) so that recording a step never allocates beyond the tables' amortised growth.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Trace {
    /// One record per residual step, in time order.
    pub steps: Vec<StepRecord>,
    region_rows: Vec<f32>,
    locator_rows: Vec<f32>,
    locator_width: usize,
}

impl Trace {
    /// The region model's probabilities of a run, in its class order.
    pub fn region_probabilities(&self, output: &ModelOutput) -> &[f32] {
        let start = output.row * output.classes;
        self.region_rows
            .get(start..start + output.classes)
            .unwrap_or(&[])
    }

    /// A locator's probabilities of a run, in its class order.
    pub fn locator_probabilities(&self, locator: &LocatorOutput) -> &[f32] {
        let start = locator.output.row * self.locator_width;
        self.locator_rows
            .get(start..start + locator.output.classes)
            .unwrap_or(&[])
    }
}

/// Running totals of one replay (the monitor's counters, minus what it had before).
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct ReplayCounters {
    /// Samples pushed.
    pub samples: u64,
    /// Residual steps produced.
    pub steps: u64,
    /// Segments ended (gaps, clock jumps, bad samples).
    pub segment_resets: u64,
    /// Gaps longer than the pipeline tolerates.
    pub gaps: u64,
    /// Timestamps that went back (reboots).
    pub clock_jumps: u64,
    /// Samples the pipeline rejected as invalid.
    pub invalid: u64,
    /// Samples dropped as repeated timestamps.
    pub duplicates: u64,
    /// Samples dropped as reordered.
    pub out_of_order: u64,
    /// Setpoints dropped because their thrust said the vehicle was not flying.
    pub not_flying: u64,
    /// Region-model runs.
    pub region_runs: u64,
    /// Locator runs.
    pub locator_runs: u64,
}

impl ReplayCounters {
    fn between(before: &MonitorCounters, after: &MonitorCounters, samples: usize) -> Self {
        let (p0, p1) = (&before.pipeline, &after.pipeline);
        let (d0, d1) = (&before.detector, &after.detector);
        ReplayCounters {
            samples: samples as u64,
            steps: p1.steps - p0.steps,
            segment_resets: p1.resets - p0.resets,
            gaps: p1.gaps - p0.gaps,
            clock_jumps: p1.clock_jumps - p0.clock_jumps,
            invalid: p1.invalid - p0.invalid,
            duplicates: p1.duplicates - p0.duplicates,
            out_of_order: p1.out_of_order - p0.out_of_order,
            not_flying: p1.not_flying - p0.not_flying,
            region_runs: d1.region_runs - d0.region_runs,
            locator_runs: d1.locator_runs - d0.locator_runs,
        }
    }
}

/// The outcome of pushing one flight's samples through a monitor.
#[derive(Debug, Clone, PartialEq)]
pub struct Replay {
    /// Detector events in the order they happened.
    pub events: Vec<ReplayEvent>,
    /// Every fault decision, in full.
    pub decisions: Vec<FaultDecision>,
    /// Every residual step and what the models said.
    pub trace: Trace,
    /// Totals.
    pub counters: ReplayCounters,
    /// Region-model class labels, in its output order.
    pub region_labels: Vec<String>,
    /// Rotors of the airframe the detector was built for.
    pub rotor_count: usize,
    /// Regions of its partition.
    pub region_count: usize,
    /// Residual grid rate, Hz.
    pub rate_hz: f64,
    /// Longest gap in a stream the pipeline bridges, seconds.
    pub max_gap_s: f64,
    /// `locator_targets[n]`: the motor of each class of region `n`'s locator (index 0 unused).
    locator_targets: Vec<Vec<usize>>,
    /// Wall-clock seconds the replay loop took (not the conversion or the file read).
    pub wall_s: f64,
}

impl Replay {
    /// The motor of each class of region `region`'s locator, in its class order.
    pub fn locator_motors(&self, region: usize) -> &[usize] {
        self.locator_targets.get(region).map_or(&[], Vec::as_slice)
    }
}

/// Class `c` of a model stands for this number: region or motor, 0 for "no fault".
fn target_numbers(targets: &[Option<u32>]) -> Vec<usize> {
    targets
        .iter()
        .map(|t| t.map_or(0, |n| n as usize))
        .collect()
}

/// Index and value of the largest probability (first on ties; NaN never wins).
fn top(probabilities: &[f32]) -> (usize, f32) {
    probabilities
        .iter()
        .enumerate()
        .fold((0, f32::NEG_INFINITY), |(bi, bv), (i, &v)| {
            if v > bv { (i, v) } else { (bi, bv) }
        })
}

/// Replays `samples` through a fresh copy of `prototype` (cloned and reset, so the prototype
/// can serve many files), as fast as the CPU allows, on the samples' own clock.
///
/// The loop is the feed's push-then-poll-until-empty contract ([`crate::feed::push`]), written
/// out here because each step's record reads the detector between two polls, when its
/// accessors show the state right after that step.
pub fn replay(prototype: &Monitor, samples: &[Sample]) -> Replay {
    let mut monitor = prototype.clone();
    monitor.reset();
    monitor.set_step_events(true);
    let detector = monitor.detector();
    let region_meta = detector.region_model().meta();
    let region_targets = target_numbers(&region_meta.class_targets);
    let region_labels = region_meta.labels.clone();
    let partition = detector.partition();
    let rotor_count = partition.rotor_count;
    let region_count = partition.regions.len();
    // locator_targets[i]: motors of the classes of the locator of region number i (index 0 unused).
    let max_region = partition
        .regions
        .iter()
        .map(|r| r.number)
        .max()
        .unwrap_or(0);
    let mut locator_targets = vec![Vec::new(); max_region + 1];
    for region in &partition.regions {
        if let Some(model) = detector.locator_model(region.number) {
            locator_targets[region.number] = target_numbers(&model.meta().class_targets);
        }
    }
    let locator_width = locator_targets.iter().map(Vec::len).max().unwrap_or(0);

    let span_s = match (samples.first(), samples.last()) {
        (Some(a), Some(b)) => (b.time_s() - a.time_s()).max(0.0),
        _ => 0.0,
    };
    let rate_hz = monitor.pipeline_config().rate_hz;
    let max_gap_s = monitor.pipeline_config().max_gap_s;
    let expected_steps = (span_s * rate_hz).ceil() as usize + 1;
    let mut trace = Trace {
        steps: Vec::with_capacity(expected_steps.min(1 << 24)),
        region_rows: Vec::with_capacity((expected_steps * region_targets.len()).min(1 << 26)),
        locator_rows: Vec::new(),
        locator_width,
    };
    let mut events = Vec::new();
    let mut decisions = Vec::new();
    let before = monitor.counters();
    let started = Instant::now();
    for sample in samples {
        match sample {
            Sample::Measured(m) => monitor.push_measured(m),
            Sample::Setpoint(s) => monitor.push_setpoint(s),
            Sample::Commands(c) => monitor.push_commands(c),
        }
        while let Some(event) = monitor.poll() {
            match &event {
                MonitorEvent::Step(step) => {
                    let d = monitor.detector();
                    let region =
                        (d.region_probabilities_time_s() == Some(step.time_s)).then(|| {
                            let probabilities = d.region_probabilities();
                            let (class, probability) = top(probabilities);
                            let row = trace.region_rows.len() / region_targets.len().max(1);
                            trace.region_rows.extend_from_slice(probabilities);
                            // A model whose output length differs from its labels cannot be built,
                            // but pad rather than misalign the table if it ever happened.
                            trace
                                .region_rows
                                .resize((row + 1) * region_targets.len(), f32::NAN);
                            ModelOutput {
                                row,
                                classes: region_targets.len(),
                                top_class: class,
                                top_target: region_targets.get(class).copied().unwrap_or(0),
                                probability,
                            }
                        });
                    let locator = d
                        .confirmed_region()
                        .filter(|_| d.locator_probabilities_time_s() == Some(step.time_s))
                        .map(|number| {
                            let targets =
                                locator_targets.get(number).map_or(&[][..], Vec::as_slice);
                            let probabilities = d.locator_probabilities();
                            let classes = probabilities.len().min(locator_width);
                            let (class, probability) = top(probabilities);
                            let row = trace.locator_rows.len() / locator_width.max(1);
                            trace
                                .locator_rows
                                .extend_from_slice(&probabilities[..classes]);
                            trace
                                .locator_rows
                                .resize((row + 1) * locator_width, f32::NAN);
                            LocatorOutput {
                                region: number,
                                output: ModelOutput {
                                    row,
                                    classes,
                                    top_class: class,
                                    top_target: targets.get(class).copied().unwrap_or(0),
                                    probability,
                                },
                            }
                        });
                    trace.steps.push(StepRecord {
                        time_s: step.time_s,
                        features: step.features,
                        region,
                        locator,
                        status: d.status(),
                        confirmed_region: d.confirmed_region(),
                        mask: d.flags().mask_bits(),
                    });
                }
                MonitorEvent::FaultDetected(decision) => decisions.push(decision.clone()),
                _ => {}
            }
            events.extend(ReplayEvent::from_monitor(&event));
        }
    }
    let wall_s = started.elapsed().as_secs_f64();
    Replay {
        events,
        decisions,
        trace,
        counters: ReplayCounters::between(&before, &monitor.counters(), samples.len()),
        region_labels,
        rotor_count,
        region_count,
        rate_hz,
        max_gap_s,
        locator_targets,
        wall_s,
    }
}

//! Residual pipeline and detector in one: the single entry point of every front end.

use std::collections::VecDeque;

use rotorfdi_residual::{
    Counters, MeasuredSample, PipelineConfig, PipelineEvent, ResetReason, ResidualPipeline,
    ResidualStep, SetpointSample,
};
use serde::{Deserialize, Serialize};

use super::build::rates_match;
use super::cascade::Detector;
use super::error::DetectorError;
use super::events::{
    DetectorCounters, DetectorEvent, DetectorStatus, FaultDecision, MAX_EVENTS_PER_UPDATE,
};
use super::flags::FaultFlags;

/// What [`Monitor::poll`] hands out. Every time is on the samples' own clock.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub enum MonitorEvent {
    /// The residual segment ended (gap, clock jump, bad sample); the windows refill from the
    /// next samples.
    SegmentReset {
        /// When the pipeline ended the segment.
        time_s: f64,
        /// Why.
        reason: ResetReason,
    },
    /// A residual step, only when enabled with [`Monitor::set_step_events`]. It comes before
    /// the events that step caused, and when it is returned the detector's accessors
    /// ([`Detector::region_probabilities`], ...) show the state right after that step.
    Step(ResidualStep),
    /// Every window is full; classification starts with this step.
    Ready {
        /// Time of the step that filled the last window.
        time_s: f64,
    },
    /// A region was confirmed; its locator runs from this step.
    RegionConfirmed {
        /// The region number.
        region: usize,
        /// Time of the first vote of the confirming run.
        first_evidence_time_s: f64,
        /// Time of the confirming vote.
        time_s: f64,
    },
    /// A confirmed region was let go without a flag: its locator named no motor in time
    /// ([`super::LocatorUndecided::Release`]).
    RegionReleased {
        /// The region number.
        region: usize,
        /// Time of the locator run that gave up.
        time_s: f64,
    },
    /// A fault was decided; the detector is latched.
    FaultDetected(FaultDecision),
}

impl From<DetectorEvent> for MonitorEvent {
    fn from(event: DetectorEvent) -> Self {
        match event {
            DetectorEvent::Ready { time_s } => MonitorEvent::Ready { time_s },
            DetectorEvent::RegionConfirmed {
                region,
                first_evidence_time_s,
                time_s,
            } => MonitorEvent::RegionConfirmed {
                region,
                first_evidence_time_s,
                time_s,
            },
            DetectorEvent::RegionReleased { region, time_s } => {
                MonitorEvent::RegionReleased { region, time_s }
            }
            DetectorEvent::FaultDetected(decision) => MonitorEvent::FaultDetected(decision),
        }
    }
}

/// Both halves' running totals.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct MonitorCounters {
    /// The residual pipeline's.
    pub pipeline: Counters,
    /// The detector's.
    pub detector: DetectorCounters,
}

/// A residual pipeline feeding a [`Detector`]. Push samples as they arrive, then call
/// [`Monitor::poll`] until it returns `None`, after every push: exactly the contract of the
/// pipeline underneath, whose event buffer is sized for one push at a time.
///
/// `poll` moves one pipeline event at a time through the detector, so when an event is
/// returned the detector's state is the state right after the step that caused it. Pushing,
/// polling and [`Monitor::reset`] never allocate, except to build a [`FaultDecision`] once.
#[derive(Debug, Clone)]
pub struct Monitor {
    pipeline: ResidualPipeline,
    detector: Detector,
    /// Events of the pipeline event being handed out. Refilled only when empty, so it never
    /// holds more than one pipeline event's worth and never grows past its initial capacity.
    pending: VecDeque<MonitorEvent>,
    step_events: bool,
}

impl Monitor {
    /// Builds the pipeline and checks that it runs on the grid the models were trained on.
    pub fn new(detector: Detector, config: PipelineConfig) -> Result<Monitor, DetectorError> {
        let pipeline = ResidualPipeline::new(config)?;
        if !rates_match(detector.rate_hz(), config.rate_hz) {
            return Err(DetectorError::RateMismatch {
                model: format!("the {} models", detector.airframe()),
                found_hz: detector.rate_hz(),
                reference: "the residual pipeline".to_string(),
                expected_hz: config.rate_hz,
            });
        }
        Ok(Monitor {
            pipeline,
            detector,
            // A step event plus whatever the detector made of that step.
            pending: VecDeque::with_capacity(MAX_EVENTS_PER_UPDATE + 1),
            step_events: false,
        })
    }

    /// Whether [`Monitor::poll`] also returns every residual step (off by default). Meant for
    /// replay and evaluation, which record per-step probabilities.
    pub fn set_step_events(&mut self, enabled: bool) {
        self.step_events = enabled;
    }

    /// Feeds one measured-attitude sample; its `time_s` is the clock every event is stamped
    /// with.
    pub fn push_measured(&mut self, sample: &MeasuredSample) {
        self.pipeline.push_measured(sample);
    }

    /// Feeds one attitude-setpoint sample (same clock as the measured samples).
    pub fn push_setpoint(&mut self, sample: &SetpointSample) {
        self.pipeline.push_setpoint(sample);
    }

    /// The next event, or `None` once everything pushed so far has been handled.
    pub fn poll(&mut self) -> Option<MonitorEvent> {
        loop {
            if let Some(event) = self.pending.pop_front() {
                return Some(event);
            }
            let event = self.pipeline.poll()?;
            match &event {
                PipelineEvent::SegmentReset { time_s, reason } => {
                    self.pending.push_back(MonitorEvent::SegmentReset {
                        time_s: *time_s,
                        reason: *reason,
                    });
                }
                PipelineEvent::Step(step) if self.step_events => {
                    self.pending.push_back(MonitorEvent::Step(*step));
                }
                PipelineEvent::Step(_) => {}
            }
            for detected in self.detector.update(&event) {
                self.pending.push_back(detected.into());
            }
        }
    }

    /// Back to the freshly built state: pipeline streams forgotten, pending events discarded,
    /// detector reset (flags cleared). Counters are kept.
    pub fn reset(&mut self) {
        self.pipeline.reset();
        self.detector.reset();
        self.pending.clear();
    }

    /// The fault flags.
    pub fn flags(&self) -> &FaultFlags {
        self.detector.flags()
    }

    pub fn status(&self) -> DetectorStatus {
        self.detector.status()
    }

    pub fn detector(&self) -> &Detector {
        &self.detector
    }

    pub fn pipeline_config(&self) -> &PipelineConfig {
        self.pipeline.config()
    }

    pub fn counters(&self) -> MonitorCounters {
        MonitorCounters {
            pipeline: *self.pipeline.counters(),
            detector: *self.detector.counters(),
        }
    }

    /// Gives the detector back (e.g. to build a monitor with another pipeline configuration).
    pub fn into_detector(self) -> Detector {
        self.detector
    }
}

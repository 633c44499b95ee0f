//! Residual pipeline and detector in one: the single entry point of every front end.

use std::collections::VecDeque;

use rotorfdi_residual::{
    CommandSample, Counters, MeasuredSample, PipelineConfig, PipelineEvent, ResetReason,
    ResidualPipeline, ResidualStep, SetpointSample,
};
use serde::{Deserialize, Serialize};

use super::balance::TorqueBalanceCheck;
use super::build::rates_match;
use super::cascade::Detector;
use super::error::DetectorError;
use super::events::{
    DetectorCounters, DetectorEvent, DetectorStatus, FaultDecision, MAX_EVENTS_PER_UPDATE,
    SeverityEstimate,
};
use super::flags::FaultFlags;
use super::severity::{SEVERITY_SETTLE_S, SeverityEstimator};

/// What [`Monitor::poll`] hands out. Every time is on the samples' own clock.
// `Step` is the large variant (a step's every column, ~350 bytes) and the one sent 50 times a
// second: boxing it would put an allocation on the per-step path, which must have none
// (`tests/detector_no_alloc.rs`).
#[allow(clippy::large_enum_variant)]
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
    /// How much thrust the flagged rotor has left, [`super::SEVERITY_SETTLE_S`] after the
    /// decision (only with motor commands for every rotor and an airframe, see
    /// [`Monitor::with_airframe`]).
    SeverityEstimated(SeverityEstimate),
    /// The model set that decides changed: to the with-commands set once its windows are
    /// full of steps carrying motor commands, back to attitude only when the commands stop
    /// (or stop covering every rotor). Evidence of one set never carries over to the other.
    InputsChanged {
        /// Time of the step from which `inputs` decide.
        time_s: f64,
        /// The set that decides from this step on.
        inputs: InputSet,
    },
}

/// Which model set decides ([`Monitor::with_commands`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum InputSet {
    /// The attitude-only models: the default, and the fallback whenever commands are missing.
    Attitude,
    /// The models that also read the motor commands.
    Commands,
}

impl InputSet {
    pub fn name(self) -> &'static str {
        match self {
            InputSet::Attitude => "attitude only",
            InputSet::Commands => "attitude + motor commands",
        }
    }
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
    /// The attitude-only cascade. While the with-commands set decides it only keeps its
    /// windows full ([`Detector::observe`]) and catches up in one burst when it takes over.
    detector: Detector,
    /// The with-commands cascade, fed only steps whose commands cover every rotor; any other
    /// step restarts its windows, so none of its windows mixes the two kinds of step.
    commands: Option<Detector>,
    /// Whether the with-commands cascade holds steps since its last restart.
    commands_fed: bool,
    /// Whether the with-commands set reads the torque-mismatch columns (found once, when added).
    commands_need_torque: bool,
    /// The set whose events are handed out and whose flags count.
    active: InputSet,
    /// Which autopilot output drives which rotor: how front ends turn an output stream into
    /// per-rotor commands for this airframe.
    output_map: rotorfdi_sim::OutputMap,
    /// The airframe the models were trained for, when the monitor was built from a file: what
    /// front ends compare a log's or a vehicle's own description with.
    airframe: Option<std::sync::Arc<rotorfdi_sim::Airframe>>,
    /// Events of the pipeline event being handed out. Refilled only when empty, so it never
    /// holds more than one pipeline event's worth and never grows past its initial capacity.
    pending: VecDeque<MonitorEvent>,
    step_events: bool,
    /// How much thrust a flagged rotor has left, from the commands (with the airframe).
    severity: Option<SeverityEstimator>,
    /// The decision awaiting its severity estimate: (motor, first evidence, decision time),
    /// due [`SEVERITY_SETTLE_S`] later or as soon as the vehicle reallocates the rotor away.
    severity_due: Option<(usize, f64, f64)>,
    /// The torque-balance check, when the with-commands set's thresholds ask for it and the
    /// airframe is known: it decides where the cascade stayed silent.
    balance: Option<TorqueBalanceCheck>,
    /// A decision of the cascade the torque balance has not borne out yet, and until when it
    /// may ([`super::TorqueBalanceConfig::confirm_lost_share`]).
    held: Option<(FaultDecision, f64)>,
    /// The flags as reported while a decision is held: those before it.
    shown_flags: FaultFlags,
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
            commands: None,
            commands_fed: false,
            commands_need_torque: false,
            active: InputSet::Attitude,
            output_map: rotorfdi_sim::OutputMap::default(),
            airframe: None,
            // A step event, a severity estimate, an inputs change, whatever the deciding set
            // made of that step, and a torque-balance decision with its estimate.
            pending: VecDeque::with_capacity(MAX_EVENTS_PER_UPDATE + 5),
            step_events: false,
            severity: None,
            severity_due: None,
            balance: None,
            held: None,
            shown_flags: detector.flags().clone(),
            detector,
        })
    }

    /// Adds the with-commands model set: it decides whenever its windows are full of steps
    /// that carry motor commands for every rotor, the attitude-only set otherwise. It must be
    /// for the same airframe, regions and grid rate.
    pub fn with_commands(mut self, commands: Detector) -> Result<Monitor, DetectorError> {
        let same = commands.airframe() == self.detector.airframe()
            && commands.partition() == self.detector.partition();
        if !same {
            return Err(DetectorError::SetMismatch(format!(
                "the with-commands models are for {} with {} regions, the attitude models for {} with {}",
                commands.airframe(),
                commands.partition().regions.len(),
                self.detector.airframe(),
                self.detector.partition().regions.len()
            )));
        }
        if !rates_match(commands.rate_hz(), self.detector.rate_hz()) {
            return Err(DetectorError::RateMismatch {
                model: "the with-commands models".to_string(),
                found_hz: commands.rate_hz(),
                reference: "the attitude models".to_string(),
                expected_hz: self.detector.rate_hz(),
            });
        }
        self.commands_need_torque = commands.reads_torque_columns();
        self.commands = Some(commands);
        self.refresh_balance();
        Ok(self)
    }

    /// Sets the airframe's output wiring ([`Monitor::output_map`]; default: motor i on output i).
    pub fn with_output_map(mut self, map: rotorfdi_sim::OutputMap) -> Monitor {
        self.output_map = map;
        self
    }

    /// Sets the airframe the models were trained for (and its output wiring).
    /// The airframe's `B` also gives decisions their severity estimate when commands arrive
    /// ([`SeverityEstimator`]).
    pub fn with_airframe(mut self, airframe: rotorfdi_sim::Airframe) -> Monitor {
        self.output_map = airframe.outputs.clone();
        let b = rotorfdi_sim::Effectiveness::from_airframe(&airframe);
        // The torque-mismatch columns, from the inputs training derives them from too.
        let t = rotorfdi_sim::TorqueInputs::of(&airframe);
        let torque =
            rotorfdi_residual::TorqueModel::new(&t.accel, t.thrust_expo, t.motor_time_constant_s);
        self.pipeline.set_torque_model(torque.ok());
        if b.rotor_count() == self.detector.partition().rotor_count {
            self.severity = Some(SeverityEstimator::new(
                &airframe,
                self.pipeline.config().rate_hz,
                self.output_map.thrust_expo,
            ));
        }
        self.airframe = Some(std::sync::Arc::new(airframe));
        self.refresh_balance();
        self
    }

    /// Builds the torque-balance check from the with-commands set's thresholds (or, for a
    /// monitor without one, the attitude set's: the check reads the commands, not the models)
    /// and the airframe, or drops it when neither asks for it or the airframe is missing.
    fn refresh_balance(&mut self) {
        let config = match self.commands.as_ref() {
            Some(commands) => commands.config().torque_balance,
            None => self.detector.config().torque_balance,
        };
        self.balance = match (config, self.airframe.as_deref()) {
            (Some(config), Some(airframe)) => Some(TorqueBalanceCheck::new(
                airframe,
                config,
                self.output_map.thrust_expo,
            )),
            _ => None,
        };
    }

    /// The airframe the models were trained for, if the monitor was told
    /// ([`Monitor::with_airframe`]; [`crate::detector::load_monitor`] always does).
    pub fn airframe(&self) -> Option<&rotorfdi_sim::Airframe> {
        self.airframe.as_deref()
    }

    /// The airframe's output wiring, for front ends that map output streams to rotors.
    pub fn output_map(&self) -> &rotorfdi_sim::OutputMap {
        &self.output_map
    }

    /// Whether motor commands are of any use to this monitor: a with-commands set decides
    /// from them, or the severity estimate reads them (an airframe was given). Front ends
    /// request and convert the vehicle's outputs only then.
    pub fn reads_commands(&self) -> bool {
        self.commands.is_some() || self.severity.is_some()
    }

    /// The torque-balance check, if a set's thresholds switched it on and the airframe is known.
    pub fn torque_balance(&self) -> Option<&TorqueBalanceCheck> {
        self.balance.as_ref()
    }

    /// The with-commands set, if the monitor has one.
    pub fn commands_detector(&self) -> Option<&Detector> {
        self.commands.as_ref()
    }

    /// The set that decides now.
    pub fn inputs(&self) -> InputSet {
        self.active
    }

    /// Replaces the attitude-only set's thresholds (see [`Detector::set_config`]) and resets.
    pub fn set_detector_config(
        &mut self,
        config: super::DetectorConfig,
    ) -> Result<(), DetectorError> {
        self.detector.set_config(config)?;
        self.refresh_balance();
        self.reset();
        Ok(())
    }

    /// Replaces the with-commands set's thresholds and resets; an error without such a set.
    pub fn set_commands_detector_config(
        &mut self,
        config: super::DetectorConfig,
    ) -> Result<(), DetectorError> {
        let Some(commands) = self.commands.as_mut() else {
            return Err(DetectorError::SetMismatch(
                "no with-commands model set to configure".to_string(),
            ));
        };
        commands.set_config(config)?;
        self.refresh_balance();
        self.reset();
        Ok(())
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

    /// Feeds one motor-command sample (same clock). Optional: see [`Monitor::with_commands`].
    pub fn push_commands(&mut self, sample: &CommandSample) {
        self.pipeline.push_commands(sample);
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
            self.estimate_severity(&event);
            let before = self.pending.len();
            self.dispatch(&event);
            self.check_balance(&event, before);
            if self.severity.is_some() {
                for queued in self.pending.iter().skip(before) {
                    // A balance decision carries its own estimate, already queued.
                    if let MonitorEvent::FaultDetected(d) = queued
                        && d.basis != super::DecisionBasis::TorqueBalance
                    {
                        self.severity_due =
                            Some((d.motor, d.first_evidence_time_s, d.decision_time_s));
                        if let Some(severity) = self.severity.as_mut() {
                            severity.watch(d.motor);
                        }
                    }
                }
            }
        }
    }

    /// Feeds the severity estimator, and once a decision's settling time has passed queues its
    /// estimate (none if the commands stopped meanwhile).
    fn estimate_severity(&mut self, event: &PipelineEvent) {
        let Some(severity) = self.severity.as_mut() else {
            return;
        };
        let step = match event {
            PipelineEvent::Step(step) => step,
            PipelineEvent::SegmentReset { .. } => {
                severity.reset();
                return;
            }
        };
        severity.observe(step);
        let Some((motor, evidence_s, decided_s)) = self.severity_due else {
            return;
        };
        // A vehicle that reallocates on the flag stops commanding the rotor: the estimate is
        // made then, from the steps before.
        if step.time_s < decided_s + SEVERITY_SETTLE_S && !severity.reallocated() {
            return;
        }
        self.severity_due = None;
        severity.unwatch();
        if let Some(remaining) = severity.estimate(motor, evidence_s) {
            self.pending
                .push_back(MonitorEvent::SeverityEstimated(SeverityEstimate {
                    motor,
                    remaining,
                    decision_time_s: decided_s,
                    time_s: step.time_s,
                }));
        }
    }

    /// Feeds the torque-balance check, if there is one (see [`Monitor::run_balance`]). It is
    /// taken out of the monitor for the step, so the deciding set can be borrowed beside it.
    fn check_balance(&mut self, event: &PipelineEvent, before: usize) {
        if let Some(mut balance) = self.balance.take() {
            self.run_balance(&mut balance, event, before);
            self.balance = Some(balance);
        }
    }

    /// Holds the cascade's new decisions (queued from `before` on) that the balance does not
    /// bear out, lets a held one go or takes it back, and decides a rotor the balance found
    /// while the deciding set is silent.
    fn run_balance(
        &mut self,
        balance: &mut TorqueBalanceCheck,
        event: &PipelineEvent,
        before: usize,
    ) {
        let step = match event {
            PipelineEvent::Step(step) => step,
            PipelineEvent::SegmentReset { .. } => {
                balance.reset();
                // Nothing left to bear a held decision out: it stands.
                if let Some((decision, _)) = self.held.take() {
                    self.pending
                        .push_back(MonitorEvent::FaultDetected(decision));
                }
                return;
            }
        };
        let found = balance.observe(step, self.detector().flags());
        if let Some((decision, until_s)) = self.held.take() {
            match balance.bears_out(decision.motor) {
                Some(false) if step.time_s < until_s => self.held = Some((decision, until_s)),
                Some(false) => {
                    self.detector_mut().retract(decision.motor);
                    self.pending.push_back(MonitorEvent::RegionReleased {
                        region: decision.region,
                        time_s: step.time_s,
                    });
                }
                _ => {
                    let decision = FaultDecision {
                        decision_time_s: step.time_s,
                        ..decision
                    };
                    self.pending
                        .push_back(MonitorEvent::FaultDetected(decision));
                }
            }
        }
        if balance.config().confirm_lost_share > 0.0 {
            let new = (before..self.pending.len()).find(|&k| {
                matches!(&self.pending[k], MonitorEvent::FaultDetected(d)
                    if d.basis != super::DecisionBasis::TorqueBalance
                        && balance.bears_out(d.motor) == Some(false))
            });
            if let Some(k) = new
                && let Some(MonitorEvent::FaultDetected(decision)) = self.pending.remove(k)
            {
                self.shown_flags.copy_from(&decision.mask);
                self.shown_flags.set_healthy(decision.motor);
                let until_s = step.time_s + balance.config().confirm_within_s;
                self.held = Some((decision, until_s));
            }
        }
        let Some(found) = found else {
            return;
        };
        if let Some(decision) = self.detector_mut().decide_by_balance(&found, step.time_s) {
            self.pending
                .push_back(MonitorEvent::FaultDetected(decision));
            // The balance that decided is the settled one the severity estimate waits for,
            // and its baseline was learned before the rotor was suspected: it is the estimate.
            if self.severity.is_some() {
                self.pending
                    .push_back(MonitorEvent::SeverityEstimated(SeverityEstimate {
                        motor: found.motor,
                        remaining: (1.0 - found.lost_share).clamp(0.0, 1.0) as f32,
                        decision_time_s: step.time_s,
                        time_s: step.time_s,
                    }));
            }
        }
    }

    /// Runs the deciding set on one pipeline event (the other one keeps its windows filled)
    /// and queues its events.
    fn dispatch(&mut self, event: &PipelineEvent) {
        let Some(commands) = self.commands.as_mut() else {
            for detected in self.detector.update(event) {
                self.pending.push_back(detected.into());
            }
            return;
        };
        let rotors = commands.partition().rotor_count;
        // A set that reads the torque mismatch is blind without the airframe's torque model
        // (its columns would be 0): it never runs then, and the attitude set decides.
        let usable = self.pipeline.torque_model().is_some() || !self.commands_need_torque;
        let with_commands = match event {
            PipelineEvent::Step(step) if usable && step.commands.covers(rotors) => {
                self.commands_fed = true;
                Some(commands.update(event))
            }
            PipelineEvent::Step(_) if self.commands_fed => {
                // Commands stopped: its windows restart, so none mixes the two kinds of step.
                self.commands_fed = false;
                commands.restart_windows();
                None
            }
            PipelineEvent::SegmentReset { .. } => {
                self.commands_fed = false;
                Some(commands.update(event))
            }
            PipelineEvent::Step(_) => None,
        };
        let commands_status = commands.status();
        // Once the deciding set has latched, it stays the one (its flags are the monitor's).
        // The commands set hands back before the attitude set runs, so the attitude set
        // decides from this very step.
        if self.active == InputSet::Commands && commands_status == DetectorStatus::NoData {
            self.switch_to(InputSet::Attitude, event);
        }
        // The attitude set runs its models only while it decides; otherwise it keeps its
        // windows full, which costs a window push instead of a second cascade.
        let attitude = match self.active {
            InputSet::Attitude => Some(self.detector.update(event)),
            InputSet::Commands => {
                self.detector.observe(event);
                None
            }
        };
        if self.active == InputSet::Attitude
            && commands_status != DetectorStatus::NoData
            && self.detector.status() != DetectorStatus::Latched
        {
            self.switch_to(InputSet::Commands, event);
        }
        let chosen = match self.active {
            InputSet::Attitude => attitude,
            InputSet::Commands => with_commands,
        };
        for detected in chosen.into_iter().flatten() {
            self.pending.push_back(detected.into());
        }
    }

    /// Makes `next` the deciding set and reports it (on a step).
    fn switch_to(&mut self, next: InputSet, event: &PipelineEvent) {
        if self.active == next {
            return;
        }
        self.active = next;
        if let PipelineEvent::Step(step) = event {
            self.pending.push_back(MonitorEvent::InputsChanged {
                time_s: step.time_s,
                inputs: next,
            });
        }
    }

    /// Back to the freshly built state: pipeline streams forgotten, pending events discarded,
    /// detector reset (flags cleared). Counters are kept.
    pub fn reset(&mut self) {
        self.pipeline.reset();
        self.detector.reset();
        if let Some(commands) = self.commands.as_mut() {
            commands.reset();
        }
        self.commands_fed = false;
        self.active = InputSet::Attitude;
        self.pending.clear();
        if let Some(severity) = self.severity.as_mut() {
            severity.reset();
        }
        self.severity_due = None;
        if let Some(balance) = self.balance.as_mut() {
            balance.reset();
        }
        self.held = None;
    }

    /// Watches for a second failure after a decision (both sets; see [`Detector::rearm`]): the
    /// flags stay, the latch is released, the windows refill. Call it once the autopilot has
    /// reallocated on the flags.
    pub fn rearm(&mut self) {
        // Both sets carry every flag, whichever decided: the next decision may be the other's.
        let flags = self.detector().flags.clone();
        self.detector.flags = flags.clone();
        self.detector.rearm();
        if let Some(commands) = self.commands.as_mut() {
            commands.flags = flags;
            commands.rearm();
        }
        // The balance carries on: a vehicle that reallocated no longer commands the flagged
        // rotor, so the deficit it left is gone from the commands too, and the baseline (the
        // vehicle's own offset) is still the vehicle's. Learning it afresh would leave the
        // first seconds after the rearm without a gate.
        if let Some(balance) = self.balance.as_mut() {
            balance.rearm();
        }
    }

    /// Sets the thrust curve of the vehicle's motor commands (`u = (1 − e)·c + e·c²`, see
    /// [`rotorfdi_sim::OutputMap::thrust_expo`]) that the severity estimate reads them through.
    /// The torque-mismatch columns keep the airframe file's curve, the one training used (near
    /// half command every curve has a slope near 1, and the columns drop a constant offset).
    pub fn set_thrust_expo(&mut self, thrust_expo: f64) {
        self.output_map.thrust_expo = thrust_expo;
        if let Some(severity) = self.severity.as_mut() {
            severity.set_thrust_expo(thrust_expo);
        }
        if let Some(balance) = self.balance.as_mut() {
            balance.set_thrust_expo(thrust_expo);
        }
    }

    /// The fault flags (of the set that decided, once one has); while a decision waits for
    /// the torque balance to bear it out, the flags before it.
    pub fn flags(&self) -> &FaultFlags {
        if self.held.is_some() {
            return &self.shown_flags;
        }
        self.detector().flags()
    }

    pub fn status(&self) -> DetectorStatus {
        self.detector().status()
    }

    /// The set that decides now ([`Monitor::inputs`]): its probabilities, thresholds, flags.
    pub fn detector(&self) -> &Detector {
        match (self.active, self.commands.as_ref()) {
            (InputSet::Commands, Some(commands)) => commands,
            _ => &self.detector,
        }
    }

    /// The set that decides now, to decide or take back a decision for it.
    fn detector_mut(&mut self) -> &mut Detector {
        match (self.active, self.commands.as_mut()) {
            (InputSet::Commands, Some(commands)) => commands,
            _ => &mut self.detector,
        }
    }

    /// The attitude-only set, whichever decides.
    pub fn attitude_detector(&self) -> &Detector {
        &self.detector
    }

    pub fn pipeline_config(&self) -> &PipelineConfig {
        self.pipeline.config()
    }

    pub fn counters(&self) -> MonitorCounters {
        MonitorCounters {
            pipeline: *self.pipeline.counters(),
            detector: *self.detector().counters(),
        }
    }

    /// Gives the detector back (e.g. to build a monitor with another pipeline configuration).
    pub fn into_detector(self) -> Detector {
        self.detector
    }
}

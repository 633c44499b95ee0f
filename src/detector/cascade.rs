//! The detector state machine: windows, votes, confirmation, location, latch.

use rotorfdi_residual::{PipelineEvent, ResidualStep};
use rotorfdi_sim::Partition;

use super::config::{DetectorConfig, LocatorUndecided};
use super::error::DetectorError;
use super::events::{
    DecisionBasis, DetectorCounters, DetectorEvent, DetectorEvents, FaultDecision,
};
use super::flags::FaultFlags;
use super::stages::{LocatorStage, Probabilities, RegionStage};
use super::votes::{LocatorEvidence, Run, top_class, top_class_among};

mod inspect;

/// Locating the motor inside a confirmed region.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Locating {
    first_evidence_time_s: f64,
    confirmed_time_s: f64,
    evidence: LocatorEvidence,
}

#[derive(Debug, Clone, Copy, PartialEq)]
enum Phase {
    /// Some window is not full.
    Filling,
    /// Running the region model; `since_ready` counts steps since the windows filled. `lead`
    /// is the voted region's locator evidence once `locator_lead_votes` let it start.
    Watching {
        since_ready: u64,
        run: Option<Run>,
        lead: Option<LocatorEvidence>,
    },
    /// Running the confirmed region's locator.
    Locating(Locating),
    /// Decided; waiting for `reset`.
    Latched,
}

/// The region → locator cascade for one airframe. See the module documentation.
#[derive(Debug, Clone)]
pub struct Detector {
    pub(super) config: DetectorConfig,
    pub(super) partition: Partition,
    pub(super) airframe: String,
    pub(super) rate_hz: f64,
    pub(super) region: RegionStage,
    /// In `partition.regions` order.
    pub(super) locators: Vec<LocatorStage>,
    pub(super) flags: FaultFlags,
    pub(super) region_probabilities: Probabilities,
    pub(super) locator_probabilities: Probabilities,
    /// Per-class sums of locator probabilities since the confirmation (mean-probability rule).
    pub(super) locator_sums: Vec<f32>,
    pub(super) counters: DetectorCounters,
    pub(super) decision: Option<FaultDecision>,
    phase: Phase,
}

impl Detector {
    /// Assembles a detector from validated parts (see `build.rs`).
    #[allow(clippy::too_many_arguments)]
    pub(super) fn assemble(
        config: DetectorConfig,
        partition: Partition,
        airframe: String,
        rate_hz: f64,
        region: RegionStage,
        locators: Vec<LocatorStage>,
        flags: FaultFlags,
    ) -> Detector {
        let region_probabilities = Probabilities::with_capacity(region.class_regions.len());
        let widest = locators
            .iter()
            .map(|l| l.class_motors.len())
            .max()
            .unwrap_or(0);
        Detector {
            config,
            partition,
            airframe,
            rate_hz,
            region,
            locators,
            flags,
            region_probabilities,
            locator_probabilities: Probabilities::with_capacity(widest),
            locator_sums: vec![0.0; widest],
            counters: DetectorCounters::default(),
            decision: None,
            phase: Phase::Filling,
        }
    }

    /// Feeds one pipeline event and returns what it caused, oldest first. Never allocates,
    /// except to build the [`FaultDecision`] on the one step that decides.
    pub fn update(&mut self, event: &PipelineEvent) -> DetectorEvents {
        let mut events = DetectorEvents::new();
        match event {
            PipelineEvent::SegmentReset { .. } => {
                self.counters.segment_resets += 1;
                if self.phase != Phase::Latched {
                    self.restart();
                }
            }
            PipelineEvent::Step(step) => self.on_step(step, &mut events),
        }
        events
    }

    /// Feeds one pipeline event into the windows only, for a set on standby (the monitor's
    /// attitude set while the commands decide): no model runs, no vote counts, nothing is
    /// reported. The next [`Detector::update`] brings the region streams up to date from the
    /// windows in one burst and starts a fresh run of votes, so the set can decide from the
    /// step it takes over. Never allocates.
    pub(super) fn observe(&mut self, event: &PipelineEvent) {
        let step = match event {
            PipelineEvent::SegmentReset { .. } => {
                self.update(event);
                return;
            }
            PipelineEvent::Step(step) => step,
        };
        self.counters.steps += 1;
        if self.phase == Phase::Latched || !self.admit(step) {
            return;
        }
        self.region.observe(step);
        for locator in &mut self.locators {
            locator.push(step);
        }
        self.region_probabilities.clear();
        self.locator_probabilities.clear();
        self.phase = if self.windows_full() {
            Phase::Watching {
                since_ready: 0,
                run: None,
                lead: None,
            }
        } else {
            Phase::Filling
        };
    }

    /// Watches for another failure after a decision: the latch is released and the windows
    /// restart (so no window holds the first failure's transient), the flags stay, and a
    /// locator naming a flagged motor again is let go ([`DetectorEvent::RegionReleased`]), not
    /// decided. For the vehicle once its autopilot has reallocated on the flags. Nothing
    /// happens unless latched.
    pub fn rearm(&mut self) {
        if self.phase == Phase::Latched {
            self.restart();
        }
    }

    /// Back to the freshly built state: flags cleared, latch released, windows emptied, votes
    /// forgotten. Counters are kept.
    pub fn reset(&mut self) {
        self.flags.clear();
        self.decision = None;
        self.restart();
    }

    /// Replaces the thresholds (validated first) and [`Detector::reset`]s, so no run of votes
    /// straddles two configurations.
    pub fn set_config(&mut self, config: DetectorConfig) -> Result<(), DetectorError> {
        config.validate()?;
        self.config = config;
        self.region.configure(&self.config);
        self.reset();
        Ok(())
    }

    fn region_index(&self, number: usize) -> Option<usize> {
        self.partition
            .regions
            .iter()
            .position(|r| r.number == number)
    }

    /// Empties every window and forgets every vote; flags and latch are the caller's business.
    /// Empties the windows and forgets the votes, as a segment reset does but without counting
    /// one (the monitor's with-commands set when the commands stop); a latch stays.
    pub(super) fn restart_windows(&mut self) {
        if self.phase != Phase::Latched {
            self.restart();
        }
    }

    fn restart(&mut self) {
        self.region.restart();
        for locator in &mut self.locators {
            locator.reset();
        }
        self.region_probabilities.clear();
        self.locator_probabilities.clear();
        self.locator_sums.fill(0.0);
        self.phase = Phase::Filling;
    }

    fn windows_full(&self) -> bool {
        self.region.is_full() && self.locators.iter().all(LocatorStage::is_full)
    }

    fn on_step(&mut self, step: &ResidualStep, events: &mut DetectorEvents) {
        self.counters.steps += 1;
        if self.phase == Phase::Latched {
            return;
        }
        if !self.admit(step) {
            return;
        }
        let time_s = step.time_s;
        self.counters.lstm_steps += self.region.push(step, time_s);
        for locator in &mut self.locators {
            locator.push(step);
        }
        if self.phase == Phase::Filling {
            if !self.windows_full() {
                return;
            }
            self.phase = Phase::Watching {
                since_ready: 0,
                run: None,
                lead: None,
            };
            events.push(DetectorEvent::Ready { time_s });
        }
        if let Phase::Watching {
            since_ready,
            run,
            lead,
        } = self.phase
        {
            self.phase = self.watch(since_ready, run, lead, time_s, events);
        }
        if let Phase::Locating(locating) = self.phase {
            self.phase = self.locate(locating, time_s, events);
        }
    }

    /// Whether `step` may enter the windows. The pipeline only emits finite steps; a
    /// non-finite one can only come from another producer, and would poison every window it
    /// enters for a whole window length: it ends the segment instead.
    fn admit(&mut self, step: &ResidualStep) -> bool {
        let finite = step.time_s.is_finite() && step.features.iter().all(|f| f.is_finite());
        if !finite {
            self.counters.invalid_steps += 1;
            self.restart();
        }
        finite
    }

    /// One step of the watching phase: run the region model if due, count the vote, run the
    /// voted region's locator ahead of the confirmation if configured, confirm.
    fn watch(
        &mut self,
        since_ready: u64,
        run: Option<Run>,
        lead: Option<LocatorEvidence>,
        time_s: f64,
        events: &mut DetectorEvents,
    ) -> Phase {
        let due = since_ready.is_multiple_of(u64::from(self.config.region_every));
        let since_ready = since_ready.saturating_add(1);
        if !due {
            return Phase::Watching {
                since_ready,
                run,
                lead,
            };
        }
        let vote = self.classify_region(time_s);
        let run = Run::after(run, vote, time_s);
        // Evidence gathered ahead of the confirmation only counts for the region it was
        // gathered for, in one unbroken run of votes.
        let lead = match (run, lead) {
            (Some(run), Some(lead)) if lead.region == run.target => Some(lead),
            _ => None,
        };
        match run {
            Some(run) if run.votes >= self.config.region_consecutive => {
                self.counters.region_confirmations += 1;
                if let Some(region) = self.partition.regions.get(run.target) {
                    events.push(DetectorEvent::RegionConfirmed {
                        region: region.number,
                        first_evidence_time_s: run.first_time_s,
                        time_s,
                    });
                }
                let evidence = self.evidence_or_fresh(lead, run.target);
                Phase::Locating(Locating {
                    first_evidence_time_s: run.first_time_s,
                    confirmed_time_s: time_s,
                    evidence,
                })
            }
            Some(run)
                if run.votes + self.config.locator_lead_votes >= self.config.region_consecutive =>
            {
                let mut evidence = self.evidence_or_fresh(lead, run.target);
                self.run_locator(&mut evidence, time_s);
                Phase::Watching {
                    since_ready,
                    run: Some(run),
                    lead: Some(evidence),
                }
            }
            run => Phase::Watching {
                since_ready,
                run,
                lead: None,
            },
        }
    }

    /// Runs the region model; returns the index of the region it votes for, if any.
    fn classify_region(&mut self, time_s: f64) -> Option<usize> {
        let (probabilities, cost) = self.region.classify()?;
        self.counters.region_runs += 1;
        self.counters.lstm_steps += cost;
        self.region_probabilities.store(probabilities, time_s);
        let Some((class, p)) = top_class(probabilities) else {
            self.counters.nonfinite_outputs += 1;
            return None;
        };
        // "No fault" on top, or a region without enough confidence: no vote.
        let region = self.region.class_regions.get(class).copied().flatten()?;
        if p >= self.config.region_confidence {
            self.counters.region_votes += 1;
            Some(region)
        } else {
            None
        }
    }

    /// The lead evidence if there is any, else none for `region`, with the probability sums
    /// cleared for it.
    fn evidence_or_fresh(
        &mut self,
        lead: Option<LocatorEvidence>,
        region: usize,
    ) -> LocatorEvidence {
        lead.unwrap_or_else(|| {
            self.locator_sums.fill(0.0);
            LocatorEvidence::none(region)
        })
    }

    /// Runs `evidence`'s locator once and adds its output: probability sums, run count, and
    /// the streak of consecutive confident votes.
    fn run_locator(&mut self, evidence: &mut LocatorEvidence, time_s: f64) {
        let Some(stage) = self.locators.get_mut(evidence.region) else {
            return;
        };
        // Always full once ready (all windows fill and reset together); wait if not.
        let Some((probabilities, cost)) = stage.classify() else {
            return;
        };
        self.counters.locator_runs += 1;
        self.counters.lstm_steps += cost;
        self.locator_probabilities.store(probabilities, time_s);
        let Some((class, p)) = top_class(probabilities) else {
            // No evidence: neither a run towards the wait limit nor part of a streak.
            self.counters.nonfinite_outputs += 1;
            evidence.streak = None;
            evidence.steady = None;
            return;
        };
        for (sum, &p) in self.locator_sums.iter_mut().zip(probabilities) {
            *sum += p;
        }
        evidence.runs = evidence.runs.saturating_add(1);
        // A locator's "no fault" is no vote for any motor: it breaks the streak.
        let names_motor = stage.class_motors.get(class).is_some_and(Option::is_some);
        let vote = (names_motor && p >= self.config.locator_confidence).then_some(class);
        evidence.streak = Run::after(evidence.streak, vote, time_s);
        let steady_vote =
            (names_motor && p >= self.config.locator_steady_confidence).then_some(class);
        evidence.steady = Run::after(evidence.steady, steady_vote, time_s);
    }

    /// One step of the locating phase: run the locator, count the vote, decide.
    fn locate(
        &mut self,
        mut locating: Locating,
        time_s: f64,
        events: &mut DetectorEvents,
    ) -> Phase {
        let single = self
            .locators
            .get(locating.evidence.region)
            .is_some_and(LocatorStage::is_single);
        if single {
            // One rotor in the region: confirming it named the rotor; there is no model.
            if self.names_flagged_motor(&locating, 0) {
                return self.release(locating.evidence.region, time_s, events);
            }
            return match self.decide(&locating, 0, DecisionBasis::OnlyRotorInRegion, time_s) {
                Some(decision) => {
                    events.push(DetectorEvent::FaultDetected(decision));
                    Phase::Latched
                }
                None => Phase::Locating(locating),
            };
        }
        self.run_locator(&mut locating.evidence, time_s);
        let evidence = locating.evidence;
        let classes = self.locator_probabilities.len;
        let decided = match evidence.streak {
            Some(streak) if streak.votes >= self.config.locator_consecutive => {
                Some((streak.target, DecisionBasis::ConsecutiveVotes))
            }
            _ if self.steady_decides(&evidence) => evidence
                .steady
                .map(|steady| (steady.target, DecisionBasis::SteadyVotes)),
            _ if evidence.runs >= self.config.locator_max_wait_steps => {
                match self.config.locator_undecided {
                    LocatorUndecided::MeanProbability => self
                        .top_motor_class(evidence.region, classes)
                        .map(|class| (class, DecisionBasis::MeanProbability)),
                    LocatorUndecided::Release => {
                        return self.release(evidence.region, time_s, events);
                    }
                }
            }
            _ => None,
        };
        match decided {
            // After a rearm: the evidence is the failure already flagged (and reallocated),
            // not a new one.
            Some((class, _)) if self.names_flagged_motor(&locating, class) => {
                self.release(evidence.region, time_s, events)
            }
            Some((class, basis)) => match self.decide(&locating, class, basis, time_s) {
                Some(decision) => {
                    events.push(DetectorEvent::FaultDetected(decision));
                    Phase::Latched
                }
                None => Phase::Locating(locating),
            },
            None => Phase::Locating(locating),
        }
    }

    /// Whether the steady streak is long enough to decide (never when the rule is off).
    fn steady_decides(&self, evidence: &LocatorEvidence) -> bool {
        let needed = self.config.locator_steady_consecutive;
        needed > 0 && evidence.steady.is_some_and(|steady| steady.votes >= needed)
    }

    /// Lets the region at `region` (an index) go without a flag: back to fresh region votes,
    /// the windows stay full.
    fn release(&mut self, region: usize, time_s: f64, events: &mut DetectorEvents) -> Phase {
        self.counters.regions_released += 1;
        if let Some(region) = self.partition.regions.get(region) {
            events.push(DetectorEvent::RegionReleased {
                region: region.number,
                time_s,
            });
        }
        Phase::Watching {
            since_ready: 0,
            run: None,
            lead: None,
        }
    }

    /// The motor class of `region`'s locator with the largest probability sum over its first
    /// `classes` outputs; a `no_fault` class is never the guess. `None` if a sum is not finite.
    fn top_motor_class(&self, region: usize, classes: usize) -> Option<usize> {
        let class_motors = &self.locators.get(region)?.class_motors;
        let sums = self.locator_sums.get(..classes)?;
        top_class_among(sums, |c| class_motors.get(c).is_some_and(Option::is_some))
            .map(|(class, _)| class)
    }

    /// Whether locator `class` of the located region is a motor flagged already.
    fn names_flagged_motor(&self, locating: &Locating, class: usize) -> bool {
        self.locators
            .get(locating.evidence.region)
            .and_then(|l| l.class_motors.get(class).copied().flatten())
            .is_some_and(|motor| self.flags.is_failed(motor))
    }

    /// Takes back the decision just made for `motor` (the torque balance did not bear it out,
    /// see [`super::TorqueBalanceConfig::confirm_lost_share`]): its flag is cleared, the latch
    /// released and the windows restart. Nothing happens unless latched on that motor.
    pub(super) fn retract(&mut self, motor: usize) {
        if self.phase != Phase::Latched || self.decision.as_ref().map(|d| d.motor) != Some(motor) {
            return;
        }
        self.flags.set_healthy(motor);
        self.decision = None;
        self.counters.retracted += 1;
        self.restart();
    }

    /// Decides `found` from the torque-balance check ([`super::TorqueBalanceCheck`]) at
    /// `time_s` and latches, unless the detector is latched already or the motor is flagged or
    /// outside the airframe. The monitor calls it only while the cascade is silent.
    pub(super) fn decide_by_balance(
        &mut self,
        found: &super::BalanceDecision,
        time_s: f64,
    ) -> Option<FaultDecision> {
        if self.phase == Phase::Latched || self.flags.is_failed(found.motor) {
            return None;
        }
        let region = self.partition.region_of(found.motor)?;
        let (number, name) = (region.number, region.name);
        self.flags.set_failed(found.motor).ok()?;
        let decision = FaultDecision {
            region: number,
            region_name: name.to_string(),
            motor: found.motor,
            mask: self.flags.clone(),
            basis: DecisionBasis::TorqueBalance,
            region_probabilities: self.region_probabilities.as_slice().to_vec(),
            locator_probabilities: Vec::new(),
            first_evidence_time_s: found.first_evidence_time_s,
            region_confirmed_time_s: time_s,
            decision_time_s: time_s,
            locator_runs: 0,
        };
        self.counters.decisions += 1;
        self.decision = Some(decision.clone());
        self.phase = Phase::Latched;
        Some(decision)
    }

    /// Sets the flag and builds the decision (the only allocation of the hot path).
    fn decide(
        &mut self,
        locating: &Locating,
        class: usize,
        basis: DecisionBasis,
        time_s: f64,
    ) -> Option<FaultDecision> {
        let region = self.partition.regions.get(locating.evidence.region)?;
        let motor = (*self
            .locators
            .get(locating.evidence.region)?
            .class_motors
            .get(class)?)?;
        // Cannot fail: construction checked every locator motor against the rotor count.
        self.flags.set_failed(motor).ok()?;
        let locator_probabilities = match basis {
            DecisionBasis::ConsecutiveVotes | DecisionBasis::SteadyVotes => {
                self.locator_probabilities.as_slice().to_vec()
            }
            DecisionBasis::MeanProbability => {
                let runs = locating.evidence.runs.max(1) as f32;
                let classes = self.locator_probabilities.len;
                self.locator_sums[..classes]
                    .iter()
                    .map(|sum| sum / runs)
                    .collect()
            }
            DecisionBasis::OnlyRotorInRegion => vec![1.0],
            DecisionBasis::TorqueBalance => Vec::new(),
        };
        let decision = FaultDecision {
            region: region.number,
            region_name: region.name.to_string(),
            motor,
            mask: self.flags.clone(),
            basis,
            region_probabilities: self.region_probabilities.as_slice().to_vec(),
            locator_probabilities,
            first_evidence_time_s: locating.first_evidence_time_s,
            region_confirmed_time_s: locating.confirmed_time_s,
            decision_time_s: time_s,
            locator_runs: locating.evidence.runs,
        };
        self.counters.decisions += 1;
        self.decision = Some(decision.clone());
        Some(decision)
    }
}

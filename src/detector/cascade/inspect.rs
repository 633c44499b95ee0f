//! What a detector can be asked: its flags, status, latest outputs, models and counters.
//! Read-only views for front ends and tests; the state machine is in the parent module.

use rotorfdi_lstm::Model;
use rotorfdi_sim::Partition;

use super::{Detector, Phase};
use crate::detector::config::DetectorConfig;
use crate::detector::events::{DetectorCounters, DetectorStatus, FaultDecision};
use crate::detector::flags::FaultFlags;
use crate::detector::stages::LocatorStage;

impl Detector {
    /// The fault flags: all clear until a decision, then exactly the decided motor.
    pub fn flags(&self) -> &FaultFlags {
        &self.flags
    }

    pub fn status(&self) -> DetectorStatus {
        match self.phase {
            Phase::Filling => DetectorStatus::NoData,
            Phase::Watching { .. } | Phase::Locating(_) => DetectorStatus::Ready,
            Phase::Latched => DetectorStatus::Latched,
        }
    }

    /// The latched decision, if any.
    pub fn decision(&self) -> Option<&FaultDecision> {
        self.decision.as_ref()
    }

    /// The confirmed region's number while locating, or the decided one once latched.
    pub fn confirmed_region(&self) -> Option<usize> {
        match self.phase {
            Phase::Locating(locating) => self.partition.regions.get(locating.evidence.region),
            Phase::Latched => self
                .decision
                .as_ref()
                .and_then(|d| self.partition.regions.iter().find(|r| r.number == d.region)),
            Phase::Filling | Phase::Watching { .. } => None,
        }
        .map(|region| region.number)
    }

    /// Probabilities of the latest region-model run, in its class order; empty until the first
    /// run after a (segment) reset.
    pub fn region_probabilities(&self) -> &[f32] {
        self.region_probabilities.as_slice()
    }

    /// Time of the step whose window gave [`Detector::region_probabilities`].
    pub fn region_probabilities_time_s(&self) -> Option<f64> {
        self.region_probabilities.time_s
    }

    /// Probabilities of the latest locator run (the confirmed region's locator, or with
    /// `locator_lead_votes` the voted region's ahead of the confirmation), in its class order;
    /// empty until a locator has run since the last (segment) reset.
    pub fn locator_probabilities(&self) -> &[f32] {
        self.locator_probabilities.as_slice()
    }

    /// Time of the step whose window gave [`Detector::locator_probabilities`].
    pub fn locator_probabilities_time_s(&self) -> Option<f64> {
        self.locator_probabilities.time_s
    }

    pub fn config(&self) -> &DetectorConfig {
        &self.config
    }

    pub fn partition(&self) -> &Partition {
        &self.partition
    }

    /// The airframe name every model was checked against.
    pub fn airframe(&self) -> &str {
        &self.airframe
    }

    /// The grid rate every model was trained on, Hz.
    pub fn rate_hz(&self) -> f64 {
        self.rate_hz
    }

    /// The region classifier (its metadata holds the class labels and targets).
    ///
    /// For an ensemble this is its first member; [`Detector::region_models`] lists all.
    pub fn region_model(&self) -> &Model {
        self.region.model()
    }

    /// Every model of the region stage: one, or the members of an ensemble whose outputs the
    /// detector averages.
    pub fn region_models(&self) -> impl Iterator<Item = &Model> {
        self.region.members.iter().map(|m| &m.model)
    }

    /// The locator of region `number`, if the partition has that region.
    ///
    /// For an ensemble this is its first member, which speaks for the others' classes and
    /// window (construction checked that they agree); [`Detector::locator_models`] lists all.
    pub fn locator_model(&self, number: usize) -> Option<&Model> {
        let index = self.region_index(number)?;
        self.locators.get(index).and_then(LocatorStage::model)
    }

    /// Every model of region `number`'s locator: one, or the members of an ensemble whose
    /// outputs the detector averages. Empty if the partition has no such region.
    pub fn locator_models(&self, number: usize) -> impl Iterator<Item = &Model> {
        self.region_index(number)
            .and_then(|index| self.locators.get(index))
            .into_iter()
            .flat_map(|stage| stage.members.iter().map(|m| &m.model))
    }

    /// Whether any model reads a column only a pipeline given the airframe's torque model
    /// computes ([`rotorfdi_residual::Feature::needs_torque_model`]).
    pub fn reads_torque_columns(&self) -> bool {
        let region = self.region.members.iter().map(|m| &m.window);
        let locators =
            (self.locators.iter()).flat_map(|stage| stage.members.iter().map(|m| &m.window));
        region
            .chain(locators)
            .any(|window| (window.spec().features.iter()).any(|f| f.needs_torque_model()))
    }

    /// Steps after a (segment) reset until every window is full and classification starts.
    pub fn steps_to_ready(&self) -> usize {
        self.locators
            .iter()
            .map(LocatorStage::length)
            .fold(self.region.length(), usize::max)
    }

    pub fn counters(&self) -> &DetectorCounters {
        &self.counters
    }
}

//! Why a detector could not be built. Nearly every error here is a model set that does not fit
//! the vehicle (another airframe, another partition, a locator missing), found at start-up
//! rather than as a wrong motor in flight, so each names the model (or file) and both sides of
//! the disagreement.

use std::path::PathBuf;

use rotorfdi_lstm::{LoadError, ModelRole};
use rotorfdi_residual::{ConfigError, SpecError};

/// Everything that can go wrong constructing a [`super::Detector`] or [`super::Monitor`].
#[derive(Debug, thiserror::Error)]
pub enum DetectorError {
    /// A [`super::DetectorConfig`] field is out of range.
    #[error("detector config: {field} = {value} is invalid, must be {requirement}")]
    InvalidConfig {
        /// The field name as written in configuration files.
        field: &'static str,
        /// The rejected value.
        value: f64,
        /// What the field must satisfy.
        requirement: &'static str,
    },
    /// Fault flags (and so a detector) need between 1 and [`super::MAX_ROTORS`] rotors.
    #[error(
        "{rotor_count} rotors: fault flags support 1..={} rotors",
        super::MAX_ROTORS
    )]
    RotorCountUnsupported {
        /// The rotor count asked for.
        rotor_count: usize,
    },
    /// A 1-based motor number outside the airframe.
    #[error("motor {motor} is outside 1..={rotor_count}")]
    MotorOutOfRange {
        /// The rejected motor number.
        motor: usize,
        /// Rotors on the airframe.
        rotor_count: usize,
    },
    /// The partition is not a partition of the rotors into numbered regions.
    #[error("invalid partition: {reason}")]
    InvalidPartition {
        /// What is wrong with it.
        reason: String,
    },
    /// A model has the wrong [`ModelRole`] for the slot it was given in.
    #[error("{model}: role is {found:?}, expected {expected}")]
    WrongRole {
        /// Which model (or file).
        model: String,
        /// The role the slot needs.
        expected: String,
        /// The role in the model's metadata.
        found: ModelRole,
    },
    /// A model was trained for another airframe.
    #[error("{model}: trained for airframe {found:?}, but the vehicle is {expected:?}")]
    AirframeMismatch {
        /// Which model (or file).
        model: String,
        /// The vehicle's airframe name.
        expected: String,
        /// The airframe in the model's metadata.
        found: String,
    },
    /// The with-commands model set is for another vehicle than the attitude-only set.
    #[error("{0}")]
    SetMismatch(String),
    /// A model was trained for another rotor count.
    #[error("{model}: trained for {found} rotors, but the airframe has {expected}")]
    RotorCountMismatch {
        /// Which model (or file).
        model: String,
        /// The partition's rotor count.
        expected: usize,
        /// The rotor count in the model's metadata.
        found: usize,
    },
    /// The region model must have exactly one "no fault" class (class target `None`).
    #[error("{model}: has {found} \"no fault\" classes (class target null), needs exactly 1")]
    NoFaultClassCount {
        /// Which model (or file).
        model: String,
        /// How many `None` targets it has.
        found: usize,
    },
    /// A partition region is not exactly one class of the region model.
    #[error("{model}: region {region} is the target of {found} classes, needs exactly 1")]
    RegionClassCount {
        /// Which model (or file).
        model: String,
        /// The partition region number.
        region: usize,
        /// How many classes target it.
        found: usize,
    },
    /// The region model has a class for a region the partition does not have.
    #[error("{model}: class {label:?} targets region {region}, which the partition does not have")]
    RegionClassUnknown {
        /// Which model (or file).
        model: String,
        /// The class label.
        label: String,
        /// The region number it targets.
        region: u32,
    },
    /// A locator's classes are not exactly its region's motors (and at most one `no_fault`).
    #[error(
        "{model}: classes target motors {found:?}, but region {region} holds motors {expected:?}"
    )]
    LocatorMotorsMismatch {
        /// Which model (or file).
        model: String,
        /// The region the locator is for.
        region: usize,
        /// The region's motors, ascending.
        expected: Vec<usize>,
        /// The locator's class targets, in class order.
        found: Vec<Option<u32>>,
    },
    /// No region model was given.
    #[error("no region model")]
    NoRegionModel,
    /// A partition region has no locator.
    #[error("no locator model for region {region} ({name}, motors {motors:?})")]
    MissingLocator {
        /// The region number.
        region: usize,
        /// The region's name.
        name: &'static str,
        /// Its motors.
        motors: Vec<usize>,
    },
    /// A locator for a region the partition does not have.
    #[error("{model}: locator for region {region}, which the partition does not have")]
    UnexpectedLocator {
        /// Which model (or file).
        model: String,
        /// The region in the locator's metadata.
        region: u32,
    },
    /// Two locators claim the same region.
    #[error("{model}: a second locator for region {region}")]
    DuplicateLocator {
        /// The second model (or file) claiming the region.
        model: String,
        /// The region number.
        region: u32,
    },
    /// A member of an ensemble does not match the ensemble's first model.
    #[error("{model}: differs from the first model of {ensemble} ensemble in {what}")]
    EnsembleMismatch {
        /// The member (or file) that differs.
        model: String,
        /// Which ensemble: "the region model", "region 2's locator".
        ensemble: String,
        /// What differs, with the member's value.
        what: String,
    },
    /// A model's feature names or normalisation cannot make a window.
    #[error("{model}: {source}")]
    WindowSpec {
        /// Which model (or file).
        model: String,
        /// Why the window specification was rejected.
        #[source]
        source: SpecError,
    },
    /// Models disagree about the grid rate, or the pipeline runs another rate.
    #[error(
        "{model} was trained on a {found_hz} Hz grid, but {reference} runs at {expected_hz} Hz"
    )]
    RateMismatch {
        /// Which model (or file).
        model: String,
        /// The rate it was trained on.
        found_hz: f64,
        /// What it is compared against ("the region model", "the residual pipeline").
        reference: String,
        /// The reference's rate.
        expected_hz: f64,
    },
    /// A model file could not be loaded (the error names the file).
    #[error(transparent)]
    Load(#[from] LoadError),
    /// A model directory lacks the locator file of a partition region.
    #[error("no locator for region {region} ({name}): {} does not exist", path.display())]
    MissingLocatorFile {
        /// The region number.
        region: usize,
        /// The region's name.
        name: &'static str,
        /// The file that was expected.
        path: PathBuf,
    },
    /// A model directory holds a locator file for a region the partition does not have.
    #[error("{}: locator file for region {region}, which the partition does not have", path.display())]
    UnexpectedFile {
        /// The file.
        path: PathBuf,
        /// The region number in its name.
        region: usize,
    },
    /// A locator ensemble member file numbered 0 or 1 (members are numbered from 2; the plain
    /// `locator-rN.safetensors` is the first).
    #[error("{}: ensemble members are numbered from 2 (locator-rN-2.safetensors); the first is locator-rN.safetensors", path.display())]
    MemberNumber {
        /// The file.
        path: PathBuf,
    },
    /// A model directory could not be listed.
    #[error("cannot list model directory {}: {source}", path.display())]
    ReadDir {
        /// The directory.
        path: PathBuf,
        /// The underlying error.
        #[source]
        source: std::io::Error,
    },
    /// The residual pipeline configuration is invalid.
    #[error("residual pipeline: {0}")]
    Pipeline(#[from] ConfigError),
    /// The thresholds file shipped with the weights could not be read or parsed.
    #[error("{}: {reason}", path.display())]
    ThresholdsFile {
        /// `detector.json`.
        path: PathBuf,
        /// What was wrong.
        reason: String,
    },
}

//! Model metadata: everything a detector needs to feed a model correctly and interpret its output,
//! stored inside the weight file so the two can never drift apart.

use std::collections::HashSet;

use serde::{Deserialize, Serialize};

use crate::error::LoadError;

/// The metadata layout this build writes and reads.
pub const FORMAT_VERSION: u32 = 1;

/// Key of the safetensors `__metadata__` entry that holds the [`ModelMeta`] JSON.
pub const METADATA_KEY: &str = "rotorfdi";

/// What a model classifies.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum ModelRole {
    /// Classifies which region of the airframe (if any) holds a faulty rotor.
    Region,
    /// Classifies which motor inside one region is faulty.
    Locator {
        /// The region number this locator is responsible for.
        region: u32,
    },
}

/// Metadata carried in the safetensors header under [`METADATA_KEY`].
///
/// Fields are public so a training pipeline can fill them in directly; [`ModelMeta::validate`]
/// (run on every load and save) enforces the invariants.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ModelMeta {
    /// Layout version; must equal [`FORMAT_VERSION`].
    pub format_version: u32,
    /// Region classifier or per-region locator.
    pub role: ModelRole,
    /// Airframe name, e.g. `"hexadecarotor"`.
    pub airframe: String,
    /// Number of rotors on the airframe.
    pub rotor_count: usize,
    /// Input feature names in column order.
    pub features: Vec<String>,
    /// Per-feature mean for normalization `(x - mean) / std`.
    pub mean: Vec<f32>,
    /// Per-feature standard deviation for normalization; finite and positive.
    pub std: Vec<f32>,
    /// Window length in time steps the model was trained on.
    pub window: usize,
    /// Sample rate of the grid the model was trained on, in Hz.
    pub rate_hz: f64,
    /// Class labels, in output order.
    pub labels: Vec<String>,
    /// Per class: region number (region model) or 1-based motor number (locator); `None` =
    /// no fault (every region model has one, a locator may).
    pub class_targets: Vec<Option<u32>>,
    /// Free-form provenance: dataset seed, git commit, training time, ...
    #[serde(default)]
    pub provenance: serde_json::Value,
}

impl ModelMeta {
    /// Serializes to the compact JSON stored in the safetensors header.
    pub fn to_json(&self) -> String {
        // Cannot fail: every map key is a string and serde_json writes non-finite floats as null.
        serde_json::to_string(self).unwrap_or_else(|err| {
            unreachable!("ModelMeta always serializes to JSON: {err}");
        })
    }

    /// Parses metadata JSON and checks its internal consistency ([`ModelMeta::validate`]).
    pub fn from_json(json: &str) -> Result<ModelMeta, LoadError> {
        let meta: ModelMeta = serde_json::from_str(json).map_err(|err| {
            LoadError::metadata(format!(
                "\"{METADATA_KEY}\" is not valid metadata JSON: {err}"
            ))
        })?;
        meta.validate()?;
        Ok(meta)
    }

    /// Number of input features.
    pub fn num_features(&self) -> usize {
        self.features.len()
    }

    /// Checks the invariants that do not depend on the tensors.
    pub fn validate(&self) -> Result<(), LoadError> {
        let fail = |reason: String| Err(LoadError::metadata(reason));
        if self.format_version != FORMAT_VERSION {
            return fail(format!(
                "format_version {} is not supported (this build reads {FORMAT_VERSION})",
                self.format_version
            ));
        }
        if self.airframe.is_empty() {
            return fail("airframe name is empty".into());
        }
        if self.rotor_count == 0 {
            return fail("rotor_count is 0".into());
        }
        let n = self.features.len();
        if n == 0 {
            return fail("features is empty".into());
        }
        if self.mean.len() != n || self.std.len() != n {
            return fail(format!(
                "features has {n} names but mean has {} and std has {} values",
                self.mean.len(),
                self.std.len()
            ));
        }
        if let Some(dup) = first_duplicate(&self.features) {
            return fail(format!("feature {dup:?} is listed twice"));
        }
        for ((name, &mean), &std) in self.features.iter().zip(&self.mean).zip(&self.std) {
            if !mean.is_finite() {
                return fail(format!(
                    "mean of feature {name:?} is {mean}, must be finite"
                ));
            }
            // Written as a negated comparison so NaN is rejected too.
            if !(std.is_finite() && std > 0.0) {
                return fail(format!(
                    "std of feature {name:?} is {std}, must be finite and > 0"
                ));
            }
        }
        if self.window == 0 {
            return fail("window is 0 steps".into());
        }
        if !(self.rate_hz.is_finite() && self.rate_hz > 0.0) {
            return fail(format!(
                "rate_hz is {}, must be finite and > 0",
                self.rate_hz
            ));
        }
        if self.labels.is_empty() {
            return fail("labels is empty".into());
        }
        if self.labels.len() != self.class_targets.len() {
            return fail(format!(
                "labels has {} entries but class_targets has {}",
                self.labels.len(),
                self.class_targets.len()
            ));
        }
        if let Some(dup) = first_duplicate(&self.labels) {
            return fail(format!("label {dup:?} is listed twice"));
        }
        if let Some(dup) = first_duplicate(&self.class_targets) {
            return fail(format!("class target {dup:?} is listed twice"));
        }
        if let ModelRole::Locator { region } = self.role {
            for (label, target) in self.labels.iter().zip(&self.class_targets) {
                match *target {
                    // A no-fault class (at most one: duplicates are refused above).
                    None => {}
                    Some(motor) if motor >= 1 && (motor as usize) <= self.rotor_count => {}
                    other => {
                        return fail(format!(
                            "locator for region {region}: class {label:?} targets {other:?}, \
                             must be a motor number in 1..={}",
                            self.rotor_count
                        ));
                    }
                }
            }
        }
        Ok(())
    }

    /// Checks the metadata against the sizes found in the tensors.
    pub(crate) fn check_against(
        &self,
        input_size: usize,
        num_classes: usize,
    ) -> Result<(), LoadError> {
        if self.features.len() != input_size {
            return Err(LoadError::metadata(format!(
                "features has {} names but lstm.weight_ih_l0 expects input {input_size}",
                self.features.len()
            )));
        }
        if self.labels.len() != num_classes {
            return Err(LoadError::metadata(format!(
                "labels has {} entries but fc.weight has {num_classes} classes",
                self.labels.len()
            )));
        }
        Ok(())
    }
}

fn first_duplicate<T: Eq + std::hash::Hash>(items: &[T]) -> Option<&T> {
    let mut seen = HashSet::with_capacity(items.len());
    items.iter().find(|item| !seen.insert(*item))
}

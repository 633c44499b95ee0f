//! From trained weights to model files: metadata, provenance and the check that the inference
//! engine loads what was written.

use std::path::Path;
use std::process::Command;

use rotorfdi_lstm::{FORMAT_VERSION, Model, ModelMeta, ModelWeights, save_model};

use crate::TrainError;
use crate::dataset::TaskDataset;

/// The metadata a detector needs to run a model trained on `task`. Normalization is the
/// training split's, so the detector sees inputs distributed as in training.
pub fn model_meta(
    task: &TaskDataset,
    airframe: &str,
    rotor_count: usize,
    provenance: serde_json::Value,
) -> ModelMeta {
    ModelMeta {
        format_version: FORMAT_VERSION,
        role: task.role.clone(),
        airframe: airframe.to_owned(),
        rotor_count,
        features: task.features.iter().map(|f| f.name().to_owned()).collect(),
        mean: task.mean.clone(),
        std: task.std.clone(),
        window: task.window,
        rate_hz: task.rate_hz,
        labels: task.classes.iter().map(|c| c.label.clone()).collect(),
        class_targets: task.classes.iter().map(|c| c.target).collect(),
        provenance,
    }
}

/// Writes `weights` with `meta` to `path`, then loads the file back with the inference engine
/// and returns it, so a file that would be refused at flight time is refused here instead.
pub fn export_model(
    path: &Path,
    meta: &ModelMeta,
    weights: &ModelWeights,
) -> Result<Model, TrainError> {
    save_model(path, meta, weights)?;
    Ok(Model::from_file(path)?)
}

/// `git rev-parse HEAD` of the working directory, or `"unknown"` outside a repository.
pub fn git_commit() -> String {
    Command::new("git")
        .args(["rev-parse", "HEAD"])
        .output()
        .ok()
        .filter(|out| out.status.success())
        .and_then(|out| String::from_utf8(out.stdout).ok())
        .map(|s| s.trim().to_owned())
        .filter(|s| !s.is_empty())
        .unwrap_or_else(|| "unknown".into())
}

/// Hex form of a dataset digest for JSON (u64 exceeds what JSON readers keep exact).
pub fn digest_hex(digest: u64) -> String {
    format!("{digest:016x}")
}

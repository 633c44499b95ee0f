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
        features: task
            .features
            .iter()
            .map(|f| f.name().into_owned())
            .collect(),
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

/// `git rev-parse HEAD` of the working directory, with `-dirty` appended when the code,
/// airframes or scenarios that determine a dataset and a training run differ from that commit
/// (a run from an uncommitted tree recorded the parent commit as its own before); `"unknown"`
/// outside a repository. Output files (`weights/`) are not inputs and do not count.
pub fn git_commit() -> String {
    git_commit_in(Path::new("."))
}

fn git_commit_in(dir: &Path) -> String {
    let git = |args: &[&str]| {
        Command::new("git")
            .current_dir(dir)
            .args(args)
            .output()
            .ok()
            .filter(|out| out.status.success())
            .and_then(|out| String::from_utf8(out.stdout).ok())
    };
    let Some(head) = git(&["rev-parse", "HEAD"])
        .map(|s| s.trim().to_owned())
        .filter(|s| !s.is_empty())
    else {
        return "unknown".into();
    };
    let inputs = [":/crates", ":/src", ":/sim", ":/Cargo.toml", ":/Cargo.lock"];
    let mut status = vec!["status", "--porcelain", "--untracked-files=no", "--"];
    status.extend(inputs);
    match git(&status) {
        Some(changes) if changes.trim().is_empty() => head,
        Some(_) => format!("{head}-dirty"),
        None => format!("{head}-unknown-state"),
    }
}

/// Hex form of a dataset digest for JSON (u64 exceeds what JSON readers keep exact).
pub fn digest_hex(digest: u64) -> String {
    format!("{digest:016x}")
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_run_from_an_uncommitted_tree_is_recorded_as_dirty() {
        let dir = std::env::temp_dir().join(format!("rotorfdi-git-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        std::fs::create_dir_all(dir.join("crates")).unwrap();
        std::fs::create_dir_all(dir.join("weights")).unwrap();
        let git = |args: &[&str]| {
            Command::new("git")
                .current_dir(&dir)
                .args([
                    "-c",
                    "user.name=t",
                    "-c",
                    "user.email=t@t",
                    "-c",
                    "commit.gpgsign=false",
                ])
                .args(args)
                .status()
                .is_ok_and(|s| s.success())
        };
        if !git(&["init", "-q"]) {
            eprintln!("skipping: git is not available");
            return;
        }
        std::fs::write(dir.join("crates/code.rs"), "a").unwrap();
        std::fs::write(dir.join("weights/model.bin"), "a").unwrap();
        assert!(git(&["add", "."]) && git(&["commit", "-q", "-m", "first"]));
        let clean = git_commit_in(&dir);
        assert_eq!(clean.len(), 40, "{clean}");

        // New weights are what a run writes, not what it ran.
        std::fs::write(dir.join("weights/model.bin"), "b").unwrap();
        assert_eq!(git_commit_in(&dir), clean);
        // Changed code is.
        std::fs::write(dir.join("crates/code.rs"), "b").unwrap();
        assert_eq!(git_commit_in(&dir), format!("{clean}-dirty"));
        let _ = std::fs::remove_dir_all(&dir);
    }
}

//! Things several subcommands need: scenario lists and loading the detector.

use std::path::{Path, PathBuf};

use anyhow::{Context, Result};
use rotorfdi::Monitor;
use rotorfdi_sim::Airframe;

/// Where a default data path (`weights`, `sim/airframes/hexadecarotor.toml`) lies: relative to
/// the working directory when it is there (a checkout), else where `scripts/install.sh` puts
/// the shipped data beside an installed binary, `<prefix>/share/rotorfdi/<path>` for
/// `<prefix>/bin/rotorfdi`. Neither there: the relative path, so the error names it.
pub fn shipped(relative: &str) -> PathBuf {
    let here = PathBuf::from(relative);
    if here.exists() {
        return here;
    }
    let installed = std::env::current_exe().ok().and_then(|exe| {
        let prefix = exe.parent()?.parent()?;
        Some(prefix.join("share/rotorfdi").join(relative))
    });
    installed.filter(|path| path.exists()).unwrap_or(here)
}

/// The weights folder for `airframe`: `given` (`--weights`) when there is one, else the
/// shipped `weights/<airframe name>/`. An airframe without a shipped set is an error that
/// lists the sets there are and how to train one.
pub fn weights_for(given: Option<&Path>, airframe: &Airframe) -> Result<PathBuf> {
    if let Some(dir) = given {
        return Ok(dir.to_path_buf());
    }
    let dir = shipped(&format!("weights/{}", airframe.name));
    if dir.is_dir() {
        return Ok(dir);
    }
    let mut sets: Vec<String> = std::fs::read_dir(shipped("weights"))
        .map(|entries| {
            entries
                .filter_map(|e| e.ok())
                .filter(|e| e.path().join(rotorfdi::detector::REGION_FILE).is_file())
                .map(|e| e.file_name().to_string_lossy().into_owned())
                .collect()
        })
        .unwrap_or_default();
    sets.sort();
    anyhow::bail!(
        "no weights for airframe {:?}: {} does not exist (sets shipped: {}); train one with \
         `AIRFRAME=<airframe file> scripts/train_shipped.sh` or pass --weights",
        airframe.name,
        dir.display(),
        if sets.is_empty() {
            "none".to_string()
        } else {
            sets.join(", ")
        }
    )
}

#[cfg(feature = "lab")]
/// Every scenario file named directly or inside a named folder, sorted for determinism.
pub fn scenario_files(paths: &[PathBuf]) -> Result<Vec<PathBuf>> {
    let mut files = Vec::new();
    for p in paths {
        if p.is_dir() {
            let mut inside: Vec<PathBuf> = std::fs::read_dir(p)
                .with_context(|| format!("reading {}", p.display()))?
                .filter_map(|e| e.ok().map(|e| e.path()))
                .filter(|p| p.extension().is_some_and(|x| x == "toml"))
                .collect();
            inside.sort();
            files.extend(inside);
        } else {
            files.push(p.clone());
        }
    }
    if files.is_empty() {
        anyhow::bail!("no scenario files found in {paths:?}");
    }
    Ok(files)
}

/// The detector for `airframe` from the weights in `dir`, with their thresholds, in a monitor.
pub fn load_monitor(dir: &Path, airframe: &Airframe) -> Result<Monitor> {
    rotorfdi::detector::load_monitor(dir, airframe)
        .with_context(|| format!("loading the detector from {}", dir.display()))
}

#[cfg(feature = "lab")]
/// [`load_monitor`] without the with-commands set (`weights/commands/`): attitude only.
pub fn load_attitude_monitor(dir: &Path, airframe: &Airframe) -> Result<Monitor> {
    rotorfdi::detector::load_attitude_monitor(dir, airframe)
        .with_context(|| format!("loading the detector from {}", dir.display()))
}

//! Things several subcommands need: scenario lists and loading the detector.

use std::path::{Path, PathBuf};

use anyhow::{Context, Result, bail};
use rotorfdi::{Detector, DetectorConfig, Monitor};
use rotorfdi_residual::PipelineConfig;
use rotorfdi_sim::{Airframe, Effectiveness};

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
        bail!("no scenario files found in {paths:?}");
    }
    Ok(files)
}

/// The detector for `airframe` from the weights in `dir`, wrapped in a monitor with the
/// default pipeline at the models' grid rate.
pub fn load_monitor(dir: &Path, airframe: &Airframe) -> Result<Monitor> {
    let partition = Effectiveness::from_airframe(airframe).partition();
    let config = detector_config(dir)?;
    let detector = Detector::load_dir(dir, &partition, &airframe.name, config)
        .with_context(|| format!("loading the detector from {}", dir.display()))?;
    let pipeline = PipelineConfig {
        rate_hz: detector.rate_hz(),
        ..PipelineConfig::default()
    };
    Ok(Monitor::new(detector, pipeline)?)
}

/// The detector thresholds shipped with the weights (`detector.json`), else the defaults.
pub fn detector_config(dir: &Path) -> Result<DetectorConfig> {
    let path = dir.join("detector.json");
    match std::fs::read_to_string(&path) {
        Ok(text) => {
            serde_json::from_str(&text).with_context(|| format!("parsing {}", path.display()))
        }
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => Ok(DetectorConfig::default()),
        Err(e) => Err(e).with_context(|| format!("reading {}", path.display())),
    }
}

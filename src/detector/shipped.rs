//! Loading a shipped model set the way every front end does: the weights folder, its
//! `detector.json` thresholds, and the default residual pipeline at the models' grid rate.

use std::path::Path;

use rotorfdi_residual::PipelineConfig;
use rotorfdi_sim::{Airframe, Effectiveness};

use super::{Detector, DetectorConfig, DetectorError, Monitor};

/// File next to the weights that holds the tuned [`DetectorConfig`].
pub const THRESHOLDS_FILE: &str = "detector.json";

/// Folder inside a weights folder that holds the with-commands model set (its own models and
/// `detector.json`); optional.
pub const COMMANDS_DIR: &str = "commands";

/// The thresholds shipped in `dir` ([`THRESHOLDS_FILE`]), or the defaults when there is none.
pub fn shipped_config(dir: &Path) -> Result<DetectorConfig, DetectorError> {
    let path = dir.join(THRESHOLDS_FILE);
    match std::fs::read_to_string(&path) {
        Ok(text) => serde_json::from_str(&text).map_err(|e| DetectorError::ThresholdsFile {
            path,
            reason: e.to_string(),
        }),
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => Ok(DetectorConfig::default()),
        Err(e) => Err(DetectorError::ThresholdsFile {
            path,
            reason: e.to_string(),
        }),
    }
}

/// The detector for `airframe` from the weights in `dir` with their shipped thresholds, in a
/// monitor with the default pipeline at the models' rate: what the daemon, replay, eval and
/// the demo all run. When `dir` holds a [`COMMANDS_DIR`] set, the monitor carries it too and
/// decides from it whenever the stream delivers motor commands ([`Monitor::with_commands`]).
pub fn load_monitor(dir: &Path, airframe: &Airframe) -> Result<Monitor, DetectorError> {
    let monitor = load_attitude_monitor(dir, airframe)?;
    let commands_dir = dir.join(COMMANDS_DIR);
    if !commands_dir.is_dir() {
        return Ok(monitor);
    }
    let partition = Effectiveness::from_airframe(airframe).partition();
    let commands = Detector::load_dir(
        &commands_dir,
        &partition,
        &airframe.name,
        shipped_config(&commands_dir)?,
    )?;
    monitor.with_commands(commands)
}

/// [`load_monitor`] without the with-commands set: attitude only, whatever the stream carries.
pub fn load_attitude_monitor(dir: &Path, airframe: &Airframe) -> Result<Monitor, DetectorError> {
    let partition = Effectiveness::from_airframe(airframe).partition();
    let detector = Detector::load_dir(dir, &partition, &airframe.name, shipped_config(dir)?)?;
    let pipeline = PipelineConfig {
        rate_hz: detector.rate_hz(),
        ..PipelineConfig::default()
    };
    Ok(Monitor::new(detector, pipeline)?.with_airframe(airframe.clone()))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_broken_thresholds_file_names_itself() {
        let dir = std::env::temp_dir().join(format!("rotorfdi-thresholds-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        std::fs::write(dir.join(THRESHOLDS_FILE), "{ not json").unwrap();
        let err = shipped_config(&dir).unwrap_err().to_string();
        assert!(err.contains("detector.json"), "{err}");
        std::fs::remove_file(dir.join(THRESHOLDS_FILE)).unwrap();
        assert_eq!(shipped_config(&dir).unwrap(), DetectorConfig::default());
        let _ = std::fs::remove_dir(&dir);
    }
}

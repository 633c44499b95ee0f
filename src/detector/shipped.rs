//! Loading a shipped model set the way every front end does: the weights folder, its
//! `detector.json` thresholds, and the default residual pipeline at the models' grid rate.

use std::path::Path;

use rotorfdi_residual::PipelineConfig;
use rotorfdi_sim::{Airframe, Effectiveness};

use super::{Detector, DetectorConfig, DetectorError, Monitor};

/// File next to the weights that holds the tuned [`DetectorConfig`].
pub const THRESHOLDS_FILE: &str = "detector.json";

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
/// the demo all run.
pub fn load_monitor(dir: &Path, airframe: &Airframe) -> Result<Monitor, DetectorError> {
    let partition = Effectiveness::from_airframe(airframe).partition();
    let detector = Detector::load_dir(dir, &partition, &airframe.name, shipped_config(dir)?)?;
    let pipeline = PipelineConfig {
        rate_hz: detector.rate_hz(),
        ..PipelineConfig::default()
    };
    Monitor::new(detector, pipeline)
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

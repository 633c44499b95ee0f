//! The cascade's thresholds.

use serde::{Deserialize, Serialize};

use super::error::DetectorError;

/// Thresholds of the voting cascade (see the module documentation for the semantics).
///
/// **The defaults are provisional.** They are reasonable starting points for 50 Hz models whose
/// outputs are well calibrated, chosen before any evaluation data existed; they are meant to be
/// re-tuned from the evaluation's detection-delay versus false-alarm curves and will change.
/// Anything that depends on them (front-end configuration files, documentation of expected
/// latency) should read them from here rather than copy the numbers.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct DetectorConfig {
    /// Run the region model on every k-th step once the windows are full (default 1 = every
    /// step). Consecutive votes count region-model runs, so the time a confirmation takes grows
    /// with k.
    pub region_every: u32,
    /// How the region model classifies (default 0: the whole window from zero state on every
    /// run, exactly as trained). `k >= 1` uses staggered streams instead: a zero-state stream
    /// starts every `k` steps and each run reads the stream that has seen between the window
    /// length `W` and `W + k - 1` steps, for `⌈(W + k - 1) / k⌉` LSTM steps per 50 Hz step
    /// instead of `W` per run (`k = 1` gives the same outputs as 0 at the same cost).
    pub region_stream_spacing: u32,
    /// A region-model run votes for a region only if that region is the top class with at least
    /// this probability (default 0.9).
    pub region_confidence: f32,
    /// Consecutive votes for the same region that confirm it (default 5).
    pub region_consecutive: u32,
    /// The locator of the region being voted for starts this many region runs before the run
    /// that would confirm it (default 0: at the confirming run, the paper's cascade). Its votes
    /// from those runs count towards the decision once the region is confirmed, so the motor
    /// can be decided on the confirming step itself; nothing is decided before the
    /// confirmation, so false alarms still need `region_consecutive` region votes. At most
    /// `region_consecutive - 1`.
    pub locator_lead_votes: u32,
    /// A locator run votes for a motor only if it is the top class with at least this
    /// probability (default 0.6).
    pub locator_confidence: f32,
    /// Consecutive votes for the same motor that decide it (default 3).
    pub locator_consecutive: u32,
    /// A second, slower way to decide (default 0: off): this many consecutive locator runs
    /// whose top class is the same motor with at least `locator_steady_confidence`. A locator
    /// that names one motor run after run but never reaches `locator_confidence` (a weak-yaw
    /// vehicle telling a coaxial pair apart) is believed after this many runs instead of
    /// being released at `locator_max_wait_steps`. Measured on `rotorfdi eval`, every setting
    /// that shortens the latency tail also names more wrong motors, and the lowest ones flag
    /// false confirmations the release would have let go (README, "Why the targets are
    /// missed"); the shipped thresholds leave it off.
    pub locator_steady_consecutive: u32,
    /// The probability a run's top motor needs to count towards `locator_steady_consecutive`
    /// (default 0.5).
    pub locator_steady_confidence: f32,
    /// If no motor has been decided after this many locator runs following the region
    /// confirmation, do what `locator_undecided` says (default 25, half a second at 50 Hz).
    pub locator_max_wait_steps: u32,
    /// What a locator that stayed unconfident for `locator_max_wait_steps` runs leads to
    /// (default: decide by mean probability).
    pub locator_undecided: LocatorUndecided,
    /// The torque-balance check beside the cascade (with motor commands and the airframe only;
    /// default: off). See [`super::TorqueBalanceCheck`].
    pub torque_balance: Option<super::TorqueBalanceConfig>,
}

/// What the cascade does when a confirmed region's locator never named a motor with
/// `locator_confidence` for `locator_consecutive` runs in `locator_max_wait_steps` runs.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum LocatorUndecided {
    /// Decide the motor with the highest mean probability over those runs: a region the
    /// region model was sure of always ends in a flag.
    #[default]
    MeanProbability,
    /// Release the region and watch again from fresh votes, flagging nothing: a locator that
    /// cannot name a motor is taken as evidence against the fault. A real failure is confirmed
    /// again and located later; a false confirmation costs a delay instead of a flag.
    Release,
}

impl Default for DetectorConfig {
    fn default() -> Self {
        DetectorConfig {
            region_every: 1,
            region_stream_spacing: 0,
            region_confidence: 0.9,
            region_consecutive: 5,
            locator_lead_votes: 0,
            locator_confidence: 0.6,
            locator_consecutive: 3,
            locator_steady_consecutive: 0,
            locator_steady_confidence: 0.5,
            locator_max_wait_steps: 25,
            locator_undecided: LocatorUndecided::MeanProbability,
            torque_balance: None,
        }
    }
}

impl DetectorConfig {
    /// Checks every field: counts at least 1, confidences finite and in `(0, 1]`.
    pub fn validate(&self) -> Result<(), DetectorError> {
        let counts = [
            ("region_every", self.region_every),
            ("region_consecutive", self.region_consecutive),
            ("locator_consecutive", self.locator_consecutive),
            ("locator_max_wait_steps", self.locator_max_wait_steps),
        ];
        for (field, value) in counts {
            if value == 0 {
                return Err(DetectorError::InvalidConfig {
                    field,
                    value: f64::from(value),
                    requirement: "at least 1",
                });
            }
        }
        if self.locator_lead_votes >= self.region_consecutive {
            return Err(DetectorError::InvalidConfig {
                field: "locator_lead_votes",
                value: f64::from(self.locator_lead_votes),
                requirement: "less than region_consecutive",
            });
        }
        let confidences = [
            ("region_confidence", self.region_confidence),
            ("locator_confidence", self.locator_confidence),
            ("locator_steady_confidence", self.locator_steady_confidence),
        ];
        for (field, value) in confidences {
            // Negated so that NaN fails too. A threshold of 0 would let any output vote; above 1
            // nothing ever could.
            if !(value.is_finite() && value > 0.0 && value <= 1.0) {
                return Err(DetectorError::InvalidConfig {
                    field,
                    value: f64::from(value),
                    requirement: "finite and in (0, 1]",
                });
            }
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn defaults_are_valid_and_documented_values() {
        let config = DetectorConfig::default();
        config.validate().unwrap();
        assert_eq!(config.region_every, 1);
        assert_eq!(config.region_stream_spacing, 0);
        assert_eq!(config.region_consecutive, 5);
        assert_eq!(config.locator_lead_votes, 0);
        assert_eq!(config.locator_consecutive, 3);
        assert_eq!(config.locator_max_wait_steps, 25);
        assert_eq!(config.locator_steady_consecutive, 0);
        assert_eq!(config.locator_steady_confidence, 0.5);
        assert_eq!(config.region_confidence, 0.9);
        assert_eq!(config.locator_confidence, 0.6);
    }

    #[test]
    fn invalid_fields_are_named() {
        let cases = [
            (
                DetectorConfig {
                    region_every: 0,
                    ..Default::default()
                },
                "region_every",
            ),
            (
                DetectorConfig {
                    locator_max_wait_steps: 0,
                    ..Default::default()
                },
                "locator_max_wait_steps",
            ),
            (
                DetectorConfig {
                    region_consecutive: 4,
                    locator_lead_votes: 4,
                    ..Default::default()
                },
                "locator_lead_votes",
            ),
            (
                DetectorConfig {
                    region_confidence: f32::NAN,
                    ..Default::default()
                },
                "region_confidence",
            ),
            (
                DetectorConfig {
                    locator_confidence: 1.5,
                    ..Default::default()
                },
                "locator_confidence",
            ),
            (
                DetectorConfig {
                    region_confidence: 0.0,
                    ..Default::default()
                },
                "region_confidence",
            ),
        ];
        for (config, name) in cases {
            match config.validate() {
                Err(DetectorError::InvalidConfig { field, .. }) => assert_eq!(field, name),
                other => panic!("{name}: expected InvalidConfig, got {other:?}"),
            }
        }
    }

    #[test]
    fn serde_fills_missing_fields_and_rejects_unknown_ones() {
        let config: DetectorConfig = serde_json::from_str(r#"{"region_consecutive": 7}"#).unwrap();
        assert_eq!(config.region_consecutive, 7);
        assert_eq!(config.locator_consecutive, 3);
        assert!(serde_json::from_str::<DetectorConfig>(r#"{"region_votes": 7}"#).is_err());
    }
}

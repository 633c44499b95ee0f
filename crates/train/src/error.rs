//! The one error type of the training crate. Each variant says which stage failed, so a failed
//! overnight run can be diagnosed from its last line.

use std::path::PathBuf;

/// Why dataset generation, training or export failed.
#[derive(Debug, thiserror::Error)]
pub enum TrainError {
    /// The dataset or training configuration is unusable.
    #[error("invalid configuration: {0}")]
    Config(String),
    /// The simulator refused a flight.
    #[error("simulating flight {flight} (seed {seed}): {source}")]
    Simulation {
        /// Index of the flight in the plan.
        flight: usize,
        /// The flight's seed.
        seed: u64,
        /// The simulator's error.
        #[source]
        source: rotorfdi_sim::SimError,
    },
    /// The residual pipeline refused its configuration.
    #[error("residual pipeline: {0}")]
    Pipeline(#[from] rotorfdi_residual::ConfigError),
    /// A split has no windows at all, so a model cannot be trained or judged on it.
    #[error("{task}: the {split} split has no windows (generate more flights)")]
    EmptySplit {
        /// Which model's dataset.
        task: String,
        /// `train`, `validation` or `test`.
        split: &'static str,
    },
    /// A tensor operation failed inside candle.
    #[cfg(feature = "training")]
    #[error("tensor operation: {0}")]
    Candle(#[from] candle_core::Error),
    /// Training diverged (the loss became NaN or infinite).
    #[error("training diverged at epoch {epoch}: loss {loss}")]
    Diverged {
        /// 1-based epoch.
        epoch: usize,
        /// The offending loss.
        loss: f64,
    },
    /// The trained weights could not be turned into a model file.
    #[error("exporting the model: {0}")]
    Save(#[from] rotorfdi_lstm::SaveError),
    /// Exported weights were rejected by the inference engine.
    #[error("exported weights do not load: {0}")]
    Load(#[from] rotorfdi_lstm::LoadError),
    /// A file could not be written or read.
    #[error("{}: {source}", path.display())]
    Io {
        /// The file.
        path: PathBuf,
        /// Why.
        #[source]
        source: std::io::Error,
    },
    /// The model card could not be serialized.
    #[error("model card JSON: {0}")]
    Json(#[from] serde_json::Error),
}

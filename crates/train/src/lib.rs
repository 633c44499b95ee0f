//! Training for the rotorfdi classifiers: simulated flights in, safetensors models out.
//!
//! The detector runs two kinds of LSTM: a region classifier over 130-step windows (`no_fault`
//! or one class per region of the airframe's partition), and, per region, a locator over
//! 150-step windows that names the stopped motor. Their inputs are columns of the residual
//! pipeline chosen per model ([`DatasetConfig::region_features`], `locator_features`): by
//! default the paper's (roll and pitch residuals and their rates; all six residuals), and
//! optionally the setpoint's own Euler rates, which tell a setpoint that moved from a vehicle
//! that did. This crate builds their datasets from the simulator, trains them with
//! candle on the CPU and writes files the `rotorfdi-lstm` engine loads.
//!
//! # Dataset design
//!
//! A dataset is a list of flights, each fully determined by its seed ([`plan_flights`]):
//! fault-free flights, then for every motor a number of flights in which that motor stops at a
//! random time. Scenarios rotate with the flight index, so every motor is seen in every kind of
//! manoeuvre ([`DatasetConfig::scenario_weights`] gives a scenario more slots of the rotation:
//! the hard ones are not spread evenly), and the simulator's domain randomization (mass,
//! inertia, gains, noise, wind, publication jitter and drops) varies the rest. The fault time
//! is drawn after the simulator has drawn the flight's duration, inside the part of the flight that leaves a full pre-fault
//! window and the whole labelled post-fault band.
//!
//! Features come from `rotorfdi_residual::residuals_of`, the very pipeline the detector runs on
//! live data: the simulator's published attitude (with gyro rates) and attitude setpoint, with
//! their vehicle-clock timestamps (`timestamp_us * 1e-6`), jitter and drops, go in; 50 Hz
//! residual steps and segment resets come out. Training on anything else (for instance the
//! simulator's true state on its own grid) would teach the models features the detector never
//! computes. Windows never cross a segment reset and never start in the warm-up
//! ([`DatasetConfig::warmup_s`]). Candidate windows start every
//! [`DatasetConfig::stride`] steps.
//!
//! # Labelling
//!
//! The paper labels a window by the majority class of its steps. A window then only becomes
//! "faulty" once more than half of it lies after the failure, so a classifier trained that way
//! learns to stay silent for half a window (1.3 s for the region model) after a motor stops:
//! exactly the time a multirotor with a dead rotor has least of. Here a window is labelled by
//! where its *end* lies relative to the failure ([`LabelRule`]):
//!
//! * it ends before the failure: `no_fault`;
//! * it ends at least `min_post_fault_steps` (default 5 steps, 0.1 s) and at most
//!   `max_post_fault_s` (default 3 s) after it: the faulty region (or motor);
//! * it ends in the first few steps after the failure: **excluded**. The rotor is still
//!   spinning down and the residuals have barely moved; calling these windows faulty would
//!   teach the model to fire on noise, and calling them `no_fault` would teach it to ignore the
//!   very onset it must catch. Leaving them out lets the model decide on its own when the
//!   evidence is enough;
//! * it ends later than `max_post_fault_s` after the failure: excluded too. By then the
//!   detector has fired and the vehicle is in a post-fault regime the model need not learn.
//!
//! `no_fault` windows therefore come from fault-free flights and from the pre-fault part of
//! faulty flights, which also teaches the model that a manoeuvre alone is not a fault.
//!
//! # Balance and split
//!
//! Classes are balanced to target counts ([`BalanceTargets`], by default the paper's: 2,100
//! `no_fault` and 2,000 per region for the region model, 600 per motor for each locator), shared
//! out over the splits by their fractions. Within a class the windows are sampled without
//! replacement from a seeded generator; only when a class has fewer candidates than its target
//! are candidates repeated (counted in [`SplitSummary::repeated`]).
//!
//! The split is **by flight**, never by window ([`assign_splits`]). Windows of one flight at a
//! stride of a few steps overlap almost entirely; splitting them at random would put near
//! copies of every test window in the training set and report accuracy the detector will never
//! have in the air. Flights are grouped by fault motor so every split sees every class, and each
//! group is shuffled and cut by the fractions.
//!
//! # Augmentation and normalization
//!
//! The training split (only) is augmented as in the paper, by amplitude scaling: each window is
//! multiplied by its own factor, uniform in `[0.8, 1.2]` by default, standing in for airframes
//! that react more or less strongly. Small Gaussian noise (a fraction of each feature's spread)
//! is added on top. Validation and test windows stay as simulated, so their scores say how the
//! model does on data like the detector's.
//!
//! Each feature is normalized by the mean and standard deviation of the final training split;
//! these numbers travel in the model file's metadata, so the detector applies the same
//! transform. Fitting them on all data would leak the test split into the model.
//!
//! # Determinism
//!
//! Every random choice draws from its own ChaCha8 stream, seeded from the run seed and a tag
//! naming what is drawn and for which flight, class or window. Flights are simulated on
//! several threads, but each depends only on its own seed and is stored by plan index, so the
//! dataset is bit-identical for any thread count ([`Dataset::digest`] makes that checkable).
//! Training is deterministic too: initial weights and epoch shuffles are seeded, and candle's
//! CPU kernels do not reorder sums between runs.
//!
//! # Training
//!
//! Everything below needs the `training` feature (on by default), which brings candle. Without
//! it the crate is the dataset half alone: what `rotorfdi eval` needs to score models on fresh
//! labelled windows, in a binary that must stay small enough for a companion computer.
//!
//! [`LstmClassifier`] is an LSTM stack (one layer in the paper's configuration) whose last
//! hidden state feeds a dense layer; the loss is softmax cross-entropy. It trains with AdamW on
//! shuffled mini-batches, with global gradient-norm clipping, halves the learning rate each
//! time the validation loss has not improved for `lr_decay_patience` epochs, and stops early
//! once it has not improved for `patience` epochs; the weights of the best epoch are restored
//! ([`train()`]). The test split is evaluated once, at the end, and reported only.
//!
//! # Export
//!
//! Parameters live in candle `Var`s in PyTorch's layout (gate order i, f, g, o), so export is a
//! copy into `rotorfdi_lstm::ModelWeights` and `save_model` with a full `ModelMeta`: role,
//! airframe, feature order, normalization, window, rate, labels and class targets (region
//! numbers or motor numbers), plus provenance (dataset seed and sizes, hyperparameters, epochs,
//! training time, git commit, per-class validation and test metrics). Each written file is
//! loaded back with the inference engine before the run counts as done. [`train_all`] does the
//! whole job and also writes `model-card.json` with the same information for every model.
#![forbid(unsafe_code)]

mod augment;
mod config;
mod dataset;
mod error;
mod export;
mod flights;
mod metrics;
mod mining;
#[cfg(feature = "training")]
mod model;
mod progress;
#[cfg(feature = "training")]
mod run;
mod sampling;
#[cfg(feature = "training")]
mod schedule;
mod seeds;
#[cfg(feature = "training")]
mod train;
mod windows;

pub use augment::feature_stats;
pub use config::{
    Augmentation, BalanceTargets, DatasetConfig, LabelRule, MINING_SAMPLE_FACTOR, SplitFractions,
    YawStepAugmentation,
};
pub use dataset::{
    ClassSpec, Dataset, Miner, REGION_FEATURES, Split, SplitSummary, TaskDataset, locator_dataset,
    locator_dataset_mined, region_dataset, region_dataset_mined,
};
pub use error::TrainError;
pub use export::{digest_hex, export_model, git_commit, model_meta};
pub use flights::{
    EVALUATION_SEED_BIT, FaultTiming, FlightFeatures, FlightSet, FlightSpec, Segment,
    assign_splits, flight_segments, generate_flights, plan_flights, scenario_rotation,
    simulate_flight, torque_model_of, training_flight_seed,
};
pub use metrics::{ClassMetrics, Metrics};
#[cfg(feature = "training")]
pub use model::LstmClassifier;
pub use progress::Progress;
#[cfg(feature = "training")]
pub use run::{
    DatasetSizes, ModelCard, ModelEntry, ModelSelection, RunConfig, train_all, train_members,
    train_models,
};
#[cfg(feature = "training")]
pub use train::{EpochReport, TrainConfig, TrainOutcome, evaluate, train};
pub use windows::{WindowLabel, WindowRef, candidate_windows};

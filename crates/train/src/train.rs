//! The training loop: AdamW on mini-batches, seeded shuffling, early stopping on validation
//! loss, restoring the best epoch, and the final validation and test scores.

use std::time::Instant;

use candle_core::backprop::GradStore;
use candle_core::{Tensor, Var};
use candle_nn::{AdamW, Optimizer, ParamsAdamW};
use rotorfdi_lstm::ModelWeights;
use serde::{Deserialize, Serialize};

use crate::TrainError;
use crate::dataset::{Dataset, TaskDataset};
use crate::metrics::Metrics;
use crate::model::LstmClassifier;
use crate::progress::Progress;
use crate::schedule::{Plateau, PlateauStep};
use crate::seeds::{self, tag};

/// Hyperparameters of one model's training run.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct TrainConfig {
    /// Hidden width of each LSTM layer (paper: one layer, 130 for the region model, 150 for
    /// the locators).
    pub hidden: Vec<usize>,
    /// Upper bound on epochs; early stopping usually ends sooner.
    pub max_epochs: usize,
    /// Windows per optimizer step.
    pub batch_size: usize,
    /// Windows per evaluation forward pass (no gradients, so it can be larger).
    pub eval_batch_size: usize,
    /// AdamW learning rate.
    pub learning_rate: f64,
    /// AdamW decoupled weight decay.
    pub weight_decay: f64,
    /// Stop after this many epochs without a validation-loss improvement.
    pub patience: usize,
    /// Smallest decrease of the validation loss that counts as an improvement.
    pub min_delta: f64,
    /// After every `lr_decay_patience` epochs without an improvement, the learning rate is
    /// multiplied by this (see `schedule.rs`).
    #[serde(default = "default_lr_decay_factor")]
    pub lr_decay_factor: f64,
    /// Epochs without an improvement before each decay (0: constant rate).
    #[serde(default = "default_lr_decay_patience")]
    pub lr_decay_patience: usize,
    /// Rescale the gradient to at most this global L2 norm (LSTMs occasionally spike).
    pub clip_grad_norm: Option<f64>,
    /// Seed of the initial weights and the epoch shuffles.
    pub seed: u64,
}

fn default_lr_decay_factor() -> f64 {
    0.5
}

fn default_lr_decay_patience() -> usize {
    3
}

impl TrainConfig {
    /// Defaults around a hidden width.
    pub fn with_hidden(hidden: usize, seed: u64) -> Self {
        Self {
            hidden: vec![hidden],
            max_epochs: 60,
            batch_size: 64,
            eval_batch_size: 512,
            learning_rate: 2e-3,
            weight_decay: 1e-4,
            patience: 8,
            min_delta: 1e-4,
            lr_decay_factor: default_lr_decay_factor(),
            lr_decay_patience: default_lr_decay_patience(),
            clip_grad_norm: Some(1.0),
            seed,
        }
    }

    fn validate(&self) -> Result<(), TrainError> {
        if self.hidden.is_empty() || self.hidden.contains(&0) {
            return Err(TrainError::Config(format!(
                "hidden sizes {:?} must be non-empty and positive",
                self.hidden
            )));
        }
        if self.batch_size == 0 || self.eval_batch_size == 0 {
            return Err(TrainError::Config("batch sizes must be at least 1".into()));
        }
        let rate_ok = self.learning_rate.is_finite() && self.learning_rate > 0.0;
        let decay_ok = self.weight_decay.is_finite() && self.weight_decay >= 0.0;
        let factor_ok = self.lr_decay_factor > 0.0 && self.lr_decay_factor <= 1.0;
        if !factor_ok {
            return Err(TrainError::Config(format!(
                "lr_decay_factor {} must be in (0, 1]",
                self.lr_decay_factor
            )));
        }
        if !(rate_ok && decay_ok) {
            return Err(TrainError::Config(format!(
                "learning rate {} must be > 0 and weight decay {} >= 0",
                self.learning_rate, self.weight_decay
            )));
        }
        Ok(())
    }
}

/// What one epoch achieved.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct EpochReport {
    /// 1-based epoch.
    pub epoch: usize,
    /// Mean training loss over the epoch's batches (while the weights moved).
    pub train_loss: f64,
    /// Training accuracy over the same batches.
    pub train_accuracy: f64,
    /// Validation loss after the epoch.
    pub validation_loss: f64,
    /// Validation accuracy after the epoch.
    pub validation_accuracy: f64,
    /// Wall time of the epoch including validation, seconds.
    pub seconds: f64,
    /// Learning rate the epoch trained at.
    pub learning_rate: f64,
}

/// The result of [`train`].
#[derive(Debug, Clone)]
pub struct TrainOutcome {
    /// Weights of the best epoch (lowest validation loss).
    pub weights: ModelWeights,
    /// That epoch, 1-based (0 if no epoch ran).
    pub best_epoch: usize,
    /// Epochs actually run.
    pub epochs_run: usize,
    /// Whether patience ran out before `max_epochs`.
    pub stopped_early: bool,
    /// Per-epoch reports.
    pub history: Vec<EpochReport>,
    /// Best weights on the validation split.
    pub validation: Metrics,
    /// Best weights on the test split (reported only; never used for a decision).
    pub test: Metrics,
    /// Wall time of the whole run, seconds.
    pub training_time_s: f64,
}

/// A split normalized once, ready to be batched.
struct Prepared<'a> {
    data: Vec<f32>,
    split: &'a Dataset,
}

impl Prepared<'_> {
    fn batch(
        &self,
        indices: &[usize],
        model: &LstmClassifier,
    ) -> Result<(Tensor, Tensor), TrainError> {
        let n = self.split.window_len();
        let mut values = Vec::with_capacity(indices.len() * n);
        let mut labels = Vec::with_capacity(indices.len());
        for &i in indices {
            values.extend_from_slice(&self.data[i * n..(i + 1) * n]);
            labels.push(self.split.labels[i]);
        }
        let shape = (indices.len(), self.split.window, self.split.num_features);
        let x = Tensor::from_vec(values, shape, model.device())?;
        let y = Tensor::from_vec(labels, indices.len(), model.device())?;
        Ok((x, y))
    }
}

/// Trains a fresh model on `task` and returns the best weights with their scores.
pub fn train(
    task: &TaskDataset,
    config: &TrainConfig,
    progress: &Progress,
) -> Result<TrainOutcome, TrainError> {
    config.validate()?;
    for (split, dataset) in [("train", &task.train), ("validation", &task.validation)] {
        if dataset.is_empty() {
            return Err(TrainError::EmptySplit {
                task: task.name(),
                split,
            });
        }
    }
    let started = Instant::now();
    let model = LstmClassifier::new(
        task.features.len(),
        &config.hidden,
        task.classes.len(),
        config.seed,
    )?;
    let train_set = Prepared {
        data: task.normalized(&task.train),
        split: &task.train,
    };
    let validation_set = Prepared {
        data: task.normalized(&task.validation),
        split: &task.validation,
    };
    let vars = model.vars();
    let params = ParamsAdamW {
        lr: config.learning_rate,
        weight_decay: config.weight_decay,
        ..ParamsAdamW::default()
    };
    let mut optimizer = AdamW::new(vars.clone(), params)?;
    let mut shuffle_rng = seeds::rng(config.seed, &[tag::SHUFFLE]);
    let mut order: Vec<usize> = (0..task.train.len()).collect();

    let bar = progress.bar(config.max_epochs as u64, &task.name());
    let mut history = Vec::new();
    let mut best = (0usize, model.to_weights()?);
    let mut plateau = Plateau::new(
        config.learning_rate,
        config.min_delta,
        config.patience,
        config.lr_decay_factor,
        config.lr_decay_patience,
    );
    for epoch in 1..=config.max_epochs {
        let epoch_start = Instant::now();
        seeds::shuffle(&mut order, &mut shuffle_rng);
        let (mut loss_sum, mut correct) = (0.0f64, 0usize);
        let batches = order.len().div_ceil(config.batch_size);
        for (b, indices) in order.chunks(config.batch_size).enumerate() {
            let (x, y) = train_set.batch(indices, &model)?;
            let logits = model.forward(&x)?;
            let loss = candle_nn::loss::cross_entropy(&logits, &y)?;
            let loss_value = f64::from(loss.to_scalar::<f32>()?);
            if !loss_value.is_finite() {
                return Err(TrainError::Diverged {
                    epoch,
                    loss: loss_value,
                });
            }
            let mut grads = loss.backward()?;
            if let Some(max_norm) = config.clip_grad_norm {
                clip_gradients(&mut grads, &vars, max_norm)?;
            }
            optimizer.step(&grads)?;
            loss_sum += loss_value * indices.len() as f64;
            correct += count_correct(&logits, &y)?;
            bar.set_message(format!(
                "epoch {epoch} batch {}/{batches} loss {:.4}",
                b + 1,
                loss_sum / ((b * config.batch_size + indices.len()) as f64)
            ));
        }
        let validation = evaluate_prepared(&model, task, &validation_set, config.eval_batch_size)?;
        let report = EpochReport {
            epoch,
            train_loss: loss_sum / order.len() as f64,
            train_accuracy: correct as f64 / order.len() as f64,
            validation_loss: validation.loss,
            validation_accuracy: validation.accuracy,
            seconds: epoch_start.elapsed().as_secs_f64(),
            learning_rate: plateau.rate(),
        };
        progress.log(&bar, &format!(
            "{} epoch {epoch}: train loss {:.4} acc {:.3} | validation loss {:.4} acc {:.3} (lr {:.1e}, {:.1} s)",
            task.name(),
            report.train_loss,
            report.train_accuracy,
            report.validation_loss,
            report.validation_accuracy,
            report.learning_rate,
            report.seconds
        ));
        bar.inc(1);
        history.push(report);
        match plateau.after_epoch(validation.loss) {
            PlateauStep::Improved => best = (epoch, model.to_weights()?),
            PlateauStep::Wait => {}
            PlateauStep::Decay(rate) => optimizer.set_learning_rate(rate),
            PlateauStep::Stop => break,
        }
    }
    bar.finish_and_clear();
    let (best_epoch, weights) = best;
    model.load_weights(&weights)?;
    let validation = evaluate_prepared(&model, task, &validation_set, config.eval_batch_size)?;
    let test = evaluate(&model, task, &task.test, config.eval_batch_size)?;
    let epochs_run = history.len();
    Ok(TrainOutcome {
        weights,
        best_epoch,
        epochs_run,
        stopped_early: epochs_run < config.max_epochs,
        history,
        validation,
        test,
        training_time_s: started.elapsed().as_secs_f64(),
    })
}

/// Scores `model` on one split of `task` (raw windows; normalized here with the task's stats).
pub fn evaluate(
    model: &LstmClassifier,
    task: &TaskDataset,
    dataset: &Dataset,
    batch_size: usize,
) -> Result<Metrics, TrainError> {
    let prepared = Prepared {
        data: task.normalized(dataset),
        split: dataset,
    };
    evaluate_prepared(model, task, &prepared, batch_size)
}

fn evaluate_prepared(
    model: &LstmClassifier,
    task: &TaskDataset,
    prepared: &Prepared<'_>,
    batch_size: usize,
) -> Result<Metrics, TrainError> {
    let n = prepared.split.len();
    let mut predicted = Vec::with_capacity(n);
    let mut loss_sum = 0.0;
    let indices: Vec<usize> = (0..n).collect();
    for chunk in indices.chunks(batch_size.max(1)) {
        let (x, y) = prepared.batch(chunk, model)?;
        let logits = model.forward_detached(&x)?;
        let loss = candle_nn::loss::cross_entropy(&logits, &y)?;
        loss_sum += f64::from(loss.to_scalar::<f32>()?) * chunk.len() as f64;
        predicted.extend(logits.argmax(1)?.to_vec1::<u32>()?);
    }
    Ok(Metrics::from_predictions(
        &task.classes,
        &prepared.split.labels,
        &predicted,
        loss_sum,
    ))
}

fn count_correct(logits: &Tensor, labels: &Tensor) -> Result<usize, TrainError> {
    let predicted = logits.argmax(1)?.to_vec1::<u32>()?;
    let truth = labels.to_vec1::<u32>()?;
    Ok(predicted.iter().zip(&truth).filter(|(p, t)| p == t).count())
}

/// Scales every gradient by `max_norm / norm` when their global L2 norm exceeds `max_norm`.
fn clip_gradients(grads: &mut GradStore, vars: &[Var], max_norm: f64) -> Result<(), TrainError> {
    let mut total = 0.0f64;
    for var in vars {
        if let Some(g) = grads.get(var) {
            total += f64::from(g.sqr()?.sum_all()?.to_scalar::<f32>()?);
        }
    }
    let norm = total.sqrt();
    if norm > max_norm {
        let scale = max_norm / norm;
        for var in vars {
            if let Some(g) = grads.remove(var) {
                grads.insert(var, (g * scale)?);
            }
        }
    }
    Ok(())
}

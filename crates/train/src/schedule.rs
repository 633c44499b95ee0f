//! Early stopping and learning-rate decay on a validation-loss plateau.
//!
//! With a constant AdamW rate the validation accuracy of the locators swung by a point or more
//! from one epoch to the next long after the loss stopped falling (0.988, 0.979, 0.972 on three
//! consecutive epochs): the steps were too large to settle into the minimum. Cutting the rate
//! each time the loss stalls for a few epochs lets the last epochs refine instead of bounce,
//! and the best epoch is still the one restored.

/// What to do after an epoch.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum PlateauStep {
    /// The validation loss improved: keep these weights as the best so far.
    Improved,
    /// No improvement, go on at the same rate.
    Wait,
    /// No improvement for a while: go on at this lower rate.
    Decay(f64),
    /// No improvement for `patience` epochs: stop.
    Stop,
}

/// Tracks the best validation loss and the epochs since it.
#[derive(Debug, Clone)]
pub struct Plateau {
    best_loss: f64,
    since_best: usize,
    rate: f64,
    min_delta: f64,
    patience: usize,
    decay_factor: f64,
    decay_patience: usize,
}

impl Plateau {
    /// Starts at learning rate `rate`. A loss counts as an improvement when it is more than
    /// `min_delta` below the best; after `patience` epochs without one, stop; after every
    /// `decay_patience` of them (0: never), multiply the rate by `decay_factor`.
    pub fn new(
        rate: f64,
        min_delta: f64,
        patience: usize,
        decay_factor: f64,
        decay_patience: usize,
    ) -> Self {
        Self {
            best_loss: f64::INFINITY,
            since_best: 0,
            rate,
            min_delta,
            patience,
            decay_factor,
            decay_patience,
        }
    }

    /// The rate to train the next epoch at.
    pub fn rate(&self) -> f64 {
        self.rate
    }

    /// Takes one epoch's validation loss.
    pub fn after_epoch(&mut self, validation_loss: f64) -> PlateauStep {
        if validation_loss < self.best_loss - self.min_delta {
            self.best_loss = validation_loss;
            self.since_best = 0;
            return PlateauStep::Improved;
        }
        self.since_best += 1;
        if self.since_best >= self.patience {
            PlateauStep::Stop
        } else if self.decay_patience > 0 && self.since_best.is_multiple_of(self.decay_patience) {
            self.rate *= self.decay_factor;
            PlateauStep::Decay(self.rate)
        } else {
            PlateauStep::Wait
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn decays_every_few_stalled_epochs_and_stops_at_patience() {
        let mut plateau = Plateau::new(1e-3, 1e-4, 8, 0.5, 3);
        assert_eq!(plateau.after_epoch(1.0), PlateauStep::Improved);
        assert_eq!(plateau.after_epoch(0.5), PlateauStep::Improved);
        // Within min_delta of the best: not an improvement.
        assert_eq!(plateau.after_epoch(0.49995), PlateauStep::Wait);
        assert_eq!(plateau.after_epoch(0.6), PlateauStep::Wait);
        assert_eq!(plateau.after_epoch(0.6), PlateauStep::Decay(5e-4));
        assert_eq!(plateau.rate(), 5e-4);
        // An improvement resets the count but not the rate.
        assert_eq!(plateau.after_epoch(0.4), PlateauStep::Improved);
        assert_eq!(plateau.rate(), 5e-4);
        let steps: Vec<PlateauStep> = (0..8).map(|_| plateau.after_epoch(0.45)).collect();
        assert_eq!(
            steps,
            vec![
                PlateauStep::Wait,
                PlateauStep::Wait,
                PlateauStep::Decay(2.5e-4),
                PlateauStep::Wait,
                PlateauStep::Wait,
                PlateauStep::Decay(1.25e-4),
                PlateauStep::Wait,
                PlateauStep::Stop,
            ]
        );
    }

    #[test]
    fn zero_decay_patience_keeps_the_rate() {
        let mut plateau = Plateau::new(2e-3, 0.0, 4, 0.5, 0);
        plateau.after_epoch(1.0);
        let steps: Vec<PlateauStep> = (0..4).map(|_| plateau.after_epoch(1.0)).collect();
        assert_eq!(
            steps,
            vec![
                PlateauStep::Wait,
                PlateauStep::Wait,
                PlateauStep::Wait,
                PlateauStep::Stop
            ]
        );
        assert_eq!(plateau.rate(), 2e-3);
    }
}

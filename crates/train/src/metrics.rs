//! Classification metrics: confusion matrix and per-class precision, recall and F1.

use serde::Serialize;

use crate::dataset::ClassSpec;

/// One class's scores. Precision is 0 for a class never predicted, recall 0 for a class
/// absent from the data (its support is then 0, which says so).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ClassMetrics {
    /// Class label.
    pub label: String,
    /// Windows of this class.
    pub support: usize,
    /// Of the windows predicted as this class, the share that are.
    pub precision: f64,
    /// Of the windows of this class, the share predicted as it.
    pub recall: f64,
    /// Harmonic mean of precision and recall.
    pub f1: f64,
}

/// Scores of a model on one split.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Metrics {
    /// Windows evaluated.
    pub windows: usize,
    /// Mean cross-entropy.
    pub loss: f64,
    /// Share of windows classified correctly.
    pub accuracy: f64,
    /// `confusion[true][predicted]` window counts.
    pub confusion: Vec<Vec<usize>>,
    /// Per-class scores, in class order.
    pub per_class: Vec<ClassMetrics>,
}

impl Metrics {
    /// Scores from true and predicted class indices and the summed loss.
    pub fn from_predictions(
        classes: &[ClassSpec],
        truth: &[u32],
        predicted: &[u32],
        loss_sum: f64,
    ) -> Self {
        let c = classes.len();
        let mut confusion = vec![vec![0usize; c]; c];
        for (&t, &p) in truth.iter().zip(predicted) {
            if let Some(cell) = confusion
                .get_mut(t as usize)
                .and_then(|row| row.get_mut(p as usize))
            {
                *cell += 1;
            }
        }
        let windows = truth.len().min(predicted.len());
        let correct: usize = (0..c).map(|k| confusion[k][k]).sum();
        let ratio = |num: usize, den: usize| {
            if den == 0 {
                0.0
            } else {
                num as f64 / den as f64
            }
        };
        let per_class = classes
            .iter()
            .enumerate()
            .map(|(k, class)| {
                let support: usize = confusion[k].iter().sum();
                let predicted_k: usize = confusion.iter().map(|row| row[k]).sum();
                let precision = ratio(confusion[k][k], predicted_k);
                let recall = ratio(confusion[k][k], support);
                let f1 = if precision + recall > 0.0 {
                    2.0 * precision * recall / (precision + recall)
                } else {
                    0.0
                };
                ClassMetrics {
                    label: class.label.clone(),
                    support,
                    precision,
                    recall,
                    f1,
                }
            })
            .collect();
        Self {
            windows,
            loss: if windows == 0 {
                0.0
            } else {
                loss_sum / windows as f64
            },
            accuracy: ratio(correct, windows),
            confusion,
            per_class,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn scores_match_a_hand_computed_confusion_matrix() {
        let classes: Vec<ClassSpec> = ["a", "b", "c"]
            .iter()
            .map(|l| ClassSpec {
                label: (*l).into(),
                target: None,
            })
            .collect();
        let truth = [0, 0, 0, 1, 1, 2];
        let predicted = [0, 0, 1, 1, 0, 1];
        let m = Metrics::from_predictions(&classes, &truth, &predicted, 3.0);
        assert_eq!(
            m.confusion,
            vec![vec![2, 1, 0], vec![1, 1, 0], vec![0, 1, 0]]
        );
        assert!((m.accuracy - 0.5).abs() < 1e-12);
        assert!((m.loss - 0.5).abs() < 1e-12);
        assert!((m.per_class[0].precision - 2.0 / 3.0).abs() < 1e-12);
        assert!((m.per_class[0].recall - 2.0 / 3.0).abs() < 1e-12);
        assert!((m.per_class[1].precision - 1.0 / 3.0).abs() < 1e-12);
        assert!((m.per_class[1].recall - 0.5).abs() < 1e-12);
        assert_eq!(m.per_class[2].f1, 0.0);
        assert_eq!(m.per_class[2].support, 1);
    }
}

//! Property tests over random architectures and inputs.

use proptest::prelude::*;
use rotorfdi_lstm::{Model, ModelWeights};

use crate::common;

fn architecture() -> impl Strategy<Value = (usize, Vec<usize>, usize, u64)> {
    (
        1usize..8,
        prop::collection::vec(1usize..20, 1..4),
        1usize..7,
        any::<u64>(),
    )
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(48))]

    #[test]
    fn window_equals_stream_and_outputs_are_distributions(
        (input, hidden, classes, seed) in architecture(),
        steps in 1usize..40,
        scale in 0.1f32..20.0,
    ) {
        let weights = ModelWeights::random(input, &hidden, classes, seed);
        let meta = common::region_meta(input, classes);
        let mut model = Model::from_weights(meta, &weights).unwrap();
        let window: Vec<f32> = common::rows(steps, input, seed as u32)
            .into_iter()
            .map(|x| x * scale)
            .collect();
        let whole = model.classify_window(&window).unwrap().to_vec();
        prop_assert!(whole.iter().all(|p| (0.0..=1.0).contains(p)));
        prop_assert!((whole.iter().sum::<f32>() - 1.0).abs() < 1e-5);
        model.reset();
        let mut streamed = Vec::new();
        for row in window.chunks_exact(input) {
            streamed = model.step(row).unwrap().to_vec();
        }
        prop_assert_eq!(streamed, whole);
    }

    #[test]
    fn bytes_round_trip_preserves_everything(
        (input, hidden, classes, seed) in architecture(),
    ) {
        let weights = ModelWeights::random(input, &hidden, classes, seed);
        let meta = common::region_meta(input, classes);
        let bytes = rotorfdi_lstm::to_bytes(&meta, &weights).unwrap();
        let mut loaded = Model::from_bytes(&bytes).unwrap();
        prop_assert_eq!(loaded.weights(), weights.clone());
        prop_assert_eq!(loaded.hidden_sizes(), hidden.as_slice());
        let mut direct = Model::from_weights(meta, &weights).unwrap();
        let window = common::rows(12, input, 1);
        let a = loaded.classify_window(&window).unwrap().to_vec();
        prop_assert_eq!(a, direct.classify_window(&window).unwrap().to_vec());
    }
}

//! Staggered streams against whole-window classification, the reference they approximate.

use rotorfdi_lstm::{InputError, Model, ModelWeights, StaggeredStreams};

use crate::common;

fn model(input: usize, hidden: &[usize], classes: usize, seed: u64) -> Model {
    let weights = ModelWeights::random(input, hidden, classes, seed);
    Model::from_weights(common::region_meta(input, classes), &weights).unwrap()
}

#[test]
fn each_output_is_the_window_of_the_rows_its_stream_has_seen() {
    let (input, window, total) = (3, 7, 40);
    // Two layers, so the hand-off between layers inside a stream is covered too.
    let mut model = model(input, &[5, 4], 4, 1);
    let rows = common::rows(total, input, 9);
    for spacing in [1, 2, 3, 7, 10] {
        let mut streams = StaggeredStreams::new(&model, window, spacing);
        assert_eq!(
            streams.steps_per_row(),
            (window + spacing - 1).div_ceil(spacing)
        );
        let mut outputs = 0;
        for (index, row) in rows.chunks_exact(input).enumerate() {
            let seen = index + 1;
            let got = streams.push(&model, row).unwrap().map(<[f32]>::to_vec);
            if seen < window {
                assert!(got.is_none(), "spacing {spacing}, row {index}");
                continue;
            }
            let start = (seen - window) / spacing * spacing;
            let length = seen - start;
            assert!((window..window + spacing).contains(&length));
            let reference = model
                .classify_window(&rows[start * input..seen * input])
                .unwrap()
                .to_vec();
            // Same arithmetic in the same order: bit-identical, not merely close.
            assert_eq!(got, Some(reference), "spacing {spacing}, row {index}");
            outputs += 1;
        }
        assert_eq!(outputs, total - window + 1);
    }
}

#[test]
fn spacing_one_is_the_sliding_window_itself() {
    let (input, window) = (4, 13);
    let mut model = model(input, &[8], 5, 2);
    let rows = common::rows(60, input, 4);
    let mut streams = StaggeredStreams::new(&model, window, 1);
    for end in 1..=60 {
        let got = streams
            .push(&model, &rows[(end - 1) * input..end * input])
            .unwrap()
            .map(<[f32]>::to_vec);
        if end >= window {
            let reference = model
                .classify_window(&rows[(end - window) * input..end * input])
                .unwrap();
            assert_eq!(got.as_deref(), Some(reference));
        }
    }
}

#[test]
fn reset_starts_over_like_a_fresh_ring() {
    let input = 2;
    let model = model(input, &[4], 3, 3);
    let mut fresh = StaggeredStreams::new(&model, 5, 3);
    let mut reused = StaggeredStreams::new(&model, 5, 3);
    for row in common::rows(13, input, 12).chunks_exact(input) {
        reused.push(&model, row).unwrap();
    }
    reused.reset();
    for row in common::rows(30, input, 11).chunks_exact(input) {
        let a = fresh.push(&model, row).unwrap().map(<[f32]>::to_vec);
        let b = reused.push(&model, row).unwrap().map(<[f32]>::to_vec);
        assert_eq!(a, b);
    }
}

#[test]
fn a_wrong_row_or_another_model_is_an_error_not_a_panic() {
    let small = model(3, &[4], 2, 4);
    let other = model(3, &[6], 2, 5);
    let mut streams = StaggeredStreams::new(&small, 4, 2);
    assert!(matches!(
        streams.push(&small, &[0.0; 2]),
        Err(InputError::StepLength {
            expected: 3,
            found: 2
        })
    ));
    assert!(matches!(
        streams.push(&other, &[0.0; 3]),
        Err(InputError::StreamShape)
    ));
}

/// The streams compute the first layer's input share of the gates once per row for all of
/// them; at the shipped with-commands shape (46 inputs, hidden 32: four row blocks, 79 columns)
/// that must still be the window's arithmetic to the bit.
#[test]
fn shared_input_projection_is_bit_identical_at_the_shipped_commands_shape() {
    let (input, window, spacing, total) = (46, 30, 6, 70);
    let mut model = model(input, &[32], 5, 7);
    let rows = common::rows(total, input, 21);
    let mut streams = StaggeredStreams::new(&model, window, spacing);
    for (index, row) in rows.chunks_exact(input).enumerate() {
        let seen = index + 1;
        let got = streams.push(&model, row).unwrap().map(<[f32]>::to_vec);
        if seen < window {
            continue;
        }
        let start = (seen - window) / spacing * spacing;
        let reference = model
            .classify_window(&rows[start * input..seen * input])
            .unwrap()
            .to_vec();
        assert_eq!(got, Some(reference), "row {index}");
    }
}

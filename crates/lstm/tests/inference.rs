//! Behaviour of the inference API: round trips, streaming vs whole-window equivalence, state
//! isolation, normalization and input validation.

use rotorfdi_lstm::{InputError, Model, ModelMeta, ModelRole, ModelWeights, save_model};

use crate::common;
use common::{region_meta, rows};

const INPUT: usize = 4;
const CLASSES: usize = 5;

fn model(hidden: &[usize], seed: u64) -> Model {
    let weights = ModelWeights::random(INPUT, hidden, CLASSES, seed);
    Model::from_weights(region_meta(INPUT, CLASSES), &weights).unwrap()
}

fn stream_all(model: &mut Model, window: &[f32]) -> Vec<f32> {
    let mut last = Vec::new();
    for row in window.chunks_exact(model.input_size()) {
        last = model.step(row).unwrap().to_vec();
    }
    last
}

#[test]
fn save_then_load_gives_identical_weights_meta_and_outputs() {
    let weights = ModelWeights::random(INPUT, &[16, 8], CLASSES, 42);
    let mut meta = region_meta(INPUT, CLASSES);
    meta.provenance = serde_json::json!({ "seed": 42, "commit": "abc123" });
    let path = std::env::temp_dir().join(format!(
        "rotorfdi-lstm-{}-roundtrip.safetensors",
        std::process::id()
    ));
    save_model(&path, &meta, &weights).unwrap();
    let mut loaded = Model::from_file(&path).unwrap();
    std::fs::remove_file(&path).unwrap();
    let mut direct = Model::from_weights(meta.clone(), &weights).unwrap();

    assert_eq!(loaded.weights(), weights);
    assert_eq!(loaded.meta(), &meta);
    let window = rows(130, INPUT, 1);
    assert_eq!(
        loaded.classify_window(&window).unwrap(),
        direct.classify_window(&window).unwrap()
    );
    assert_eq!(
        stream_all(&mut loaded, &window),
        stream_all(&mut direct, &window)
    );

    // Re-exporting a loaded model reproduces the file byte for byte.
    let reloaded = Model::from_bytes(&loaded.to_bytes().unwrap()).unwrap();
    assert_eq!(reloaded.to_bytes().unwrap(), loaded.to_bytes().unwrap());
}

#[test]
fn classify_window_equals_reset_plus_step() {
    for hidden in [&[7][..], &[12, 8], &[5, 9, 3]] {
        let mut model = model(hidden, 5);
        let window = rows(60, INPUT, 2);
        let whole = model.classify_window(&window).unwrap().to_vec();
        let whole_logits = model.logits().to_vec();
        // Dirty the stream first so reset has something to clear.
        stream_all(&mut model, &rows(10, INPUT, 9));
        model.reset();
        assert_eq!(stream_all(&mut model, &window), whole, "hidden {hidden:?}");
        assert_eq!(model.logits(), whole_logits.as_slice());
    }
}

#[test]
fn classify_window_leaves_the_stream_untouched() {
    let mut interleaved = model(&[12, 8], 3);
    let mut reference = model(&[12, 8], 3);
    let stream = rows(40, INPUT, 4);
    let other = rows(25, INPUT, 5);
    for row in stream.chunks_exact(INPUT) {
        interleaved.classify_window(&other).unwrap();
        assert_eq!(interleaved.step(row).unwrap(), reference.step(row).unwrap());
    }
}

#[test]
fn state_carries_across_steps() {
    let mut model = model(&[12], 8);
    let row = &rows(1, INPUT, 6)[..];
    let first = model.step(row).unwrap().to_vec();
    let second = model.step(row).unwrap().to_vec();
    assert_ne!(
        first, second,
        "the same input after a step must see a different state"
    );
    model.reset();
    assert_eq!(model.step(row).unwrap(), first.as_slice());
}

#[test]
fn outputs_are_probabilities() {
    let mut model = model(&[12, 8], 10);
    let window = rows(130, INPUT, 7);
    let probs = model.classify_window(&window).unwrap();
    assert_eq!(probs.len(), CLASSES);
    assert!(probs.iter().all(|p| (0.0..=1.0).contains(p)));
    assert!((probs.iter().sum::<f32>() - 1.0).abs() < 1e-6);
}

#[test]
fn raw_variants_normalize_with_the_metadata() {
    let mut model = model(&[12, 8], 11);
    let (mean, std) = (model.meta().mean.clone(), model.meta().std.clone());
    let raw = rows(50, INPUT, 8);
    let normalized: Vec<f32> = raw
        .iter()
        .enumerate()
        .map(|(i, x)| (x - mean[i % INPUT]) / std[i % INPUT])
        .collect();
    assert_ne!(
        raw, normalized,
        "the test metadata must actually change the input"
    );
    let from_raw = model.classify_raw_window(&raw).unwrap().to_vec();
    assert_eq!(
        model.classify_window(&normalized).unwrap(),
        from_raw.as_slice()
    );
    assert_ne!(model.classify_window(&raw).unwrap(), from_raw.as_slice());

    model.reset();
    let streamed_raw: Vec<f32> = raw
        .chunks_exact(INPUT)
        .map(|row| model.step_raw(row).unwrap()[0])
        .collect();
    model.reset();
    let streamed: Vec<f32> = normalized
        .chunks_exact(INPUT)
        .map(|row| model.step(row).unwrap()[0])
        .collect();
    assert_eq!(streamed_raw, streamed);
}

#[test]
fn wrong_input_lengths_are_errors_and_leave_state_alone() {
    let mut model = model(&[6], 12);
    let mut reference = model.clone();
    let row = rows(1, INPUT, 1);
    model.step(&row).unwrap();
    reference.step(&row).unwrap();

    assert_eq!(
        model.classify_window(&[]),
        Err(InputError::WindowLength {
            len: 0,
            input_size: INPUT
        })
    );
    assert_eq!(
        model.classify_window(&rows(3, INPUT, 1)[..INPUT * 3 - 1]),
        Err(InputError::WindowLength {
            len: INPUT * 3 - 1,
            input_size: INPUT
        })
    );
    assert_eq!(
        model.classify_raw_window(&[0.0; INPUT + 1]),
        Err(InputError::WindowLength {
            len: INPUT + 1,
            input_size: INPUT
        })
    );
    assert_eq!(
        model.step(&[0.0; INPUT + 1]),
        Err(InputError::StepLength {
            expected: INPUT,
            found: INPUT + 1
        })
    );
    assert_eq!(
        model.step_raw(&[]),
        Err(InputError::StepLength {
            expected: INPUT,
            found: 0
        })
    );
    let message = model.step(&[0.0; 2]).unwrap_err().to_string();
    assert!(
        message.contains("2 values") && message.contains(&INPUT.to_string()),
        "{message}"
    );
    assert_eq!(model.step(&row).unwrap(), reference.step(&row).unwrap());
}

#[test]
fn non_finite_inputs_propagate_without_panicking_and_reset_recovers() {
    let mut model = model(&[12, 8], 13);
    let mut window = rows(10, INPUT, 3);
    window[5] = f32::NAN;
    assert!(
        model
            .classify_window(&window)
            .unwrap()
            .iter()
            .all(|p| p.is_nan())
    );
    window[5] = f32::INFINITY;
    let probs = model.classify_window(&window).unwrap();
    assert_eq!(probs.len(), CLASSES);

    let clean = rows(1, INPUT, 2);
    let expected = model.clone().step(&clean).unwrap().to_vec();
    model.step(&[f32::NAN; INPUT]).unwrap();
    assert!(
        model.step(&clean).unwrap().iter().all(|p| p.is_nan()),
        "NaN state persists"
    );
    model.reset();
    assert_eq!(model.step(&clean).unwrap(), expected.as_slice());
}

#[test]
fn accessors_report_the_architecture() {
    let model = model(&[12, 8, 3], 1);
    assert_eq!(model.input_size(), INPUT);
    assert_eq!(model.hidden_sizes(), &[12, 8, 3]);
    assert_eq!(model.num_classes(), CLASSES);
    assert_eq!(model.meta().window, 130);
}

#[test]
fn metadata_json_round_trips_with_the_documented_role_tags() {
    let mut meta: ModelMeta = region_meta(INPUT, CLASSES);
    let json = meta.to_json();
    assert!(json.contains(r#""role":{"kind":"region"}"#), "{json}");
    assert_eq!(ModelMeta::from_json(&json).unwrap(), meta);

    meta.role = ModelRole::Locator { region: 2 };
    meta.class_targets = vec![Some(1), Some(2), Some(9), Some(10), Some(16)];
    let json = meta.to_json();
    assert!(
        json.contains(r#""role":{"kind":"locator","region":2}"#),
        "{json}"
    );
    assert_eq!(ModelMeta::from_json(&json).unwrap(), meta);
}

#[test]
fn random_weights_are_deterministic_and_scaled_like_pytorch() {
    let a = ModelWeights::random(INPUT, &[16, 4], CLASSES, 99);
    assert_eq!(a, ModelWeights::random(INPUT, &[16, 4], CLASSES, 99));
    assert_ne!(a, ModelWeights::random(INPUT, &[16, 4], CLASSES, 100));
    let bound = 1.0 / 16f32.sqrt();
    assert!(a.layers[0].w_hh.iter().all(|w| w.abs() <= bound));
    assert!(a.layers[0].w_hh.iter().any(|w| w.abs() > 0.9 * bound));
    assert!(a.fc_w.iter().all(|w| w.abs() <= 0.5));
    assert_eq!(a.hidden_sizes(), vec![16, 4]);
    assert_eq!(a.layers[1].input_size, 16);
}

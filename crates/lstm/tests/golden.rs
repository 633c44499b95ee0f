//! Compares the engine against the independent numpy reference in `fixtures/make_golden.py`.
//! Only the committed fixture files are read; numpy is not needed to run this test.

use std::path::{Path, PathBuf};

use rotorfdi_lstm::{Model, ModelRole};
use serde::Deserialize;

const TOLERANCE: f32 = 1e-5;

#[derive(Deserialize)]
struct Golden {
    model: String,
    input_size: usize,
    hidden_sizes: Vec<usize>,
    num_classes: usize,
    steps: usize,
    inputs: Vec<f32>,
    raw_inputs: Vec<f32>,
    window_probs: Vec<f32>,
    step_probs: Vec<Vec<f32>>,
    raw_window_probs: Vec<f32>,
    continued_inputs: Vec<f32>,
    continued_step_probs: Vec<Vec<f32>>,
}

fn fixture(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("tests/fixtures")
        .join(name)
}

fn load(name: &str) -> (Model, Golden) {
    let json = std::fs::read_to_string(fixture(&format!("{name}.json"))).unwrap();
    let golden: Golden = serde_json::from_str(&json).unwrap();
    let model = Model::from_file(&fixture(&golden.model)).unwrap();
    (model, golden)
}

fn assert_close(what: &str, actual: &[f32], expected: &[f32]) {
    assert_eq!(actual.len(), expected.len(), "{what}: length");
    for (j, (a, e)) in actual.iter().zip(expected).enumerate() {
        assert!(
            (a - e).abs() <= TOLERANCE,
            "{what}[{j}]: rust {a} vs numpy {e} (diff {})",
            (a - e).abs()
        );
    }
}

fn check(name: &str) {
    let (mut model, golden) = load(name);
    assert_eq!(model.input_size(), golden.input_size);
    assert_eq!(model.hidden_sizes(), golden.hidden_sizes.as_slice());
    assert_eq!(model.num_classes(), golden.num_classes);
    assert_eq!(golden.inputs.len(), golden.steps * golden.input_size);

    let probs = model.classify_window(&golden.inputs).unwrap().to_vec();
    assert_close(&format!("{name} window"), &probs, &golden.window_probs);

    let raw = model
        .classify_raw_window(&golden.raw_inputs)
        .unwrap()
        .to_vec();
    assert_close(
        &format!("{name} raw window"),
        &raw,
        &golden.raw_window_probs,
    );

    model.reset();
    for (t, (row, expected)) in golden
        .inputs
        .chunks_exact(golden.input_size)
        .zip(&golden.step_probs)
        .enumerate()
    {
        let probs = model.step(row).unwrap();
        assert_close(&format!("{name} step {t}"), probs, expected);
    }
    // An interleaved whole-window call must not disturb the stream.
    model.classify_window(&golden.continued_inputs).unwrap();
    for (t, (row, expected)) in golden
        .continued_inputs
        .chunks_exact(golden.input_size)
        .zip(&golden.continued_step_probs)
        .enumerate()
    {
        let probs = model.step(row).unwrap();
        assert_close(&format!("{name} continued step {t}"), probs, expected);
    }
}

#[test]
fn two_layer_model_matches_numpy() {
    check("two_layer");
}

#[test]
fn one_layer_model_matches_numpy() {
    check("one_layer");
}

#[test]
fn fixture_metadata_is_read_from_the_python_written_header() {
    let (model, _) = load("one_layer");
    let meta = model.meta();
    assert_eq!(meta.role, ModelRole::Locator { region: 2 });
    assert_eq!(meta.window, 150);
    assert_eq!(
        meta.class_targets,
        vec![Some(1), Some(2), Some(9), Some(10), Some(11)]
    );
    assert_eq!(meta.provenance["generator"], "make_golden.py");
    let (model, _) = load("two_layer");
    assert_eq!(model.meta().role, ModelRole::Region);
    assert_eq!(model.meta().class_targets[0], None);
    assert_eq!(model.meta().features.len(), 6);
}

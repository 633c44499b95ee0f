//! The candle training model and the inference engine compute the same function from the same
//! weights, and the candle cell agrees with candle_nn's PyTorch-layout LSTM.

use std::collections::HashMap;

use candle_core::{DType, Device, IndexOp, Tensor};
use candle_nn::rnn::{LSTMConfig, RNN};
use rotorfdi_lstm::{FORMAT_VERSION, Model, ModelMeta, ModelRole, ModelWeights};
use rotorfdi_train::LstmClassifier;

/// Deterministic pseudo-random inputs in roughly [-2, 2], like normalized features.
fn inputs(len: usize, seed: u64) -> Vec<f32> {
    let mut state = seed;
    (0..len)
        .map(|_| {
            state = state
                .wrapping_mul(6_364_136_223_846_793_005)
                .wrapping_add(1_442_695_040_888_963_407);
            ((state >> 40) as f32 / (1u64 << 24) as f32) * 4.0 - 2.0
        })
        .collect()
}

fn meta(input: usize, classes: usize, window: usize) -> ModelMeta {
    ModelMeta {
        format_version: FORMAT_VERSION,
        role: ModelRole::Region,
        airframe: "test".into(),
        rotor_count: 8,
        features: (0..input).map(|i| format!("f{i}")).collect(),
        mean: vec![0.0; input],
        std: vec![1.0; input],
        window,
        rate_hz: 50.0,
        labels: (0..classes).map(|i| format!("c{i}")).collect(),
        class_targets: (0..classes)
            .map(|i| if i == 0 { None } else { Some(i as u32) })
            .collect(),
        provenance: serde_json::Value::Null,
    }
}

fn check_against_engine(input: usize, hidden: &[usize], classes: usize, steps: usize) {
    let weights = ModelWeights::random(input, hidden, classes, 42);
    let candle_model = LstmClassifier::from_weights(&weights).unwrap();
    assert_eq!(
        candle_model.to_weights().unwrap(),
        weights,
        "weights round-trip exactly"
    );
    let mut engine = Model::from_weights(meta(input, classes, steps), &weights).unwrap();

    let batch = 3;
    let data = inputs(batch * steps * input, 7);
    let x = Tensor::from_slice(&data, (batch, steps, input), &Device::Cpu).unwrap();
    let logits = candle_model.forward(&x).unwrap();
    let detached = candle_model.forward_detached(&x).unwrap();
    let probabilities = candle_nn::ops::softmax_last_dim(&logits).unwrap();
    let logits: Vec<Vec<f32>> = logits.to_vec2().unwrap();
    let probabilities: Vec<Vec<f32>> = probabilities.to_vec2().unwrap();
    assert_eq!(logits, detached.to_vec2::<f32>().unwrap());

    for (b, window) in data.chunks_exact(steps * input).enumerate() {
        let engine_probs = engine.classify_window(window).unwrap().to_vec();
        let engine_logits = engine.logits().to_vec();
        for c in 0..classes {
            let (a, e) = (logits[b][c], engine_logits[c]);
            assert!((a - e).abs() < 1e-5, "logit {b},{c}: candle {a} engine {e}");
            let (a, e) = (probabilities[b][c], engine_probs[c]);
            assert!((a - e).abs() < 1e-5, "prob {b},{c}: candle {a} engine {e}");
        }
    }
}

#[test]
fn single_layer_matches_the_inference_engine() {
    check_against_engine(4, &[13], 5, 40);
}

#[test]
fn stacked_layers_match_the_inference_engine() {
    check_against_engine(6, &[9, 7], 4, 25);
}

#[test]
fn cell_matches_candle_nn_lstm_gate_order() {
    let (input, hidden, classes, steps, batch) = (5, 11, 3, 30, 2);
    let weights = ModelWeights::random(input, &[hidden], classes, 9);
    let layer = &weights.layers[0];
    let device = Device::Cpu;
    let tensor = |v: &[f32], shape: &[usize]| Tensor::from_slice(v, shape, &device).unwrap();
    let rows = 4 * hidden;
    let tensors = HashMap::from([
        (
            "weight_ih_l0".to_owned(),
            tensor(&layer.w_ih, &[rows, input]),
        ),
        (
            "weight_hh_l0".to_owned(),
            tensor(&layer.w_hh, &[rows, hidden]),
        ),
        ("bias_ih_l0".to_owned(), tensor(&layer.b_ih, &[rows])),
        ("bias_hh_l0".to_owned(), tensor(&layer.b_hh, &[rows])),
    ]);
    let vb = candle_nn::VarBuilder::from_tensors(tensors, DType::F32, &device);
    let reference = candle_nn::rnn::lstm(input, hidden, LSTMConfig::default(), vb).unwrap();

    let data = inputs(batch * steps * input, 3);
    let x = tensor(&data, &[batch, steps, input]);
    let states = reference.seq(&x).unwrap();
    let h = states.last().unwrap().h();
    let fc_w = tensor(&weights.fc_w, &[classes, hidden]);
    let fc_b = tensor(&weights.fc_b, &[classes]);
    let expected: Vec<Vec<f32>> = h
        .matmul(&fc_w.t().unwrap())
        .unwrap()
        .broadcast_add(&fc_b)
        .unwrap()
        .to_vec2()
        .unwrap();
    let ours: Vec<Vec<f32>> = LstmClassifier::from_weights(&weights)
        .unwrap()
        .forward(&x)
        .unwrap()
        .to_vec2()
        .unwrap();
    for b in 0..batch {
        for c in 0..classes {
            assert!((expected[b][c] - ours[b][c]).abs() < 1e-5);
        }
    }
    // The reference really depends on the input (guards against a vacuous comparison).
    let first: Vec<f32> = h.i(0).unwrap().to_vec1().unwrap();
    let second: Vec<f32> = h.i(1).unwrap().to_vec1().unwrap();
    assert_ne!(first, second);
}

#[test]
fn load_weights_restores_a_snapshot() {
    let model = LstmClassifier::new(4, &[6], 3, 1).unwrap();
    let other = ModelWeights::random(4, &[6], 3, 99);
    assert_ne!(model.to_weights().unwrap(), other);
    model.load_weights(&other).unwrap();
    assert_eq!(model.to_weights().unwrap(), other);
    let wrong = ModelWeights::random(4, &[7], 3, 99);
    assert!(model.load_weights(&wrong).is_err());
}

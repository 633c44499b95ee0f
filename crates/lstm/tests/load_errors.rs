//! Every way a model file can be rejected, and that each message names the culprit.

use rotorfdi_lstm::{LoadError, Model, ModelRole, ModelWeights, SaveError, save_model};
use safetensors::Dtype;
use serde_json::json;

use crate::common;
use common::{RawFile, region_meta, valid_file};

fn load_error(file: &RawFile) -> LoadError {
    Model::from_bytes(&file.to_bytes()).unwrap_err()
}

fn assert_mentions(err: &LoadError, needles: &[&str]) {
    let message = err.to_string();
    for needle in needles {
        assert!(
            message.contains(needle),
            "{message:?} should mention {needle:?}"
        );
    }
}

fn temp_path(name: &str) -> std::path::PathBuf {
    std::env::temp_dir().join(format!("rotorfdi-lstm-{}-{name}", std::process::id()))
}

#[test]
fn the_unedited_file_loads() {
    let model = Model::from_bytes(&valid_file().to_bytes()).unwrap();
    assert_eq!(model.hidden_sizes(), &[12, 8]);
}

#[test]
fn missing_tensors_are_named() {
    for name in [
        "lstm.bias_hh_l1",
        "lstm.weight_hh_l0",
        "lstm.bias_ih_l0",
        "fc.weight",
        "fc.bias",
    ] {
        let mut file = valid_file();
        file.tensors.remove(name);
        let err = load_error(&file);
        assert!(
            matches!(&err, LoadError::MissingTensor { name: n } if n == name),
            "{err}"
        );
        assert_mentions(&err, &[name]);
    }
}

#[test]
fn a_gap_in_layer_numbering_reports_the_first_missing_layer() {
    let weights = ModelWeights::random(6, &[12, 8, 8], 5, 3);
    let mut file = RawFile::parse(&rotorfdi_lstm::to_bytes(&region_meta(6, 5), &weights).unwrap());
    for name in ["weight_ih", "weight_hh", "bias_ih", "bias_hh"] {
        file.tensors.remove(&format!("lstm.{name}_l1"));
    }
    let err = load_error(&file);
    assert!(
        matches!(&err, LoadError::MissingTensor { name } if name == "lstm.weight_ih_l1"),
        "{err}"
    );
}

#[test]
fn no_layers_at_all_is_a_missing_first_layer() {
    let mut file = valid_file();
    file.tensors.retain(|name, _| name.starts_with("fc."));
    assert_mentions(&load_error(&file), &["missing tensor lstm.weight_ih_l0"]);
}

#[test]
fn wrong_shapes_name_the_tensor_and_both_shapes() {
    // (tensor, bad shape, expected shape) for a 6 -> [12, 8] -> 5 model.
    let cases: [(&str, &[usize], &[usize]); 6] = [
        ("lstm.weight_ih_l1", &[32, 11], &[32, 12]),
        ("lstm.weight_hh_l1", &[36, 8], &[32, 8]),
        ("lstm.bias_ih_l0", &[47], &[48]),
        ("lstm.bias_hh_l1", &[32, 1], &[32]),
        ("fc.weight", &[5, 7], &[5, 8]),
        ("fc.bias", &[4], &[5]),
    ];
    for (name, bad, expected) in cases {
        let mut file = valid_file();
        file.set_f32_shape(name, bad);
        let err = load_error(&file);
        match &err {
            LoadError::Shape {
                name: n,
                expected: e,
                found,
            } => {
                assert_eq!(n, name);
                assert_eq!(e, expected);
                assert_eq!(found, bad);
            }
            other => panic!("{name}: expected a Shape error, got {other}"),
        }
        assert_mentions(&err, &[name, &format!("{bad:?}"), &format!("{expected:?}")]);
    }
}

#[test]
fn a_matrix_stored_as_a_vector_is_a_rank_error() {
    let mut file = valid_file();
    file.set_f32_shape("lstm.weight_hh_l0", &[48 * 12]);
    let err = load_error(&file);
    assert!(
        matches!(&err, LoadError::Rank { name, expected_rank: 2, .. } if name == "lstm.weight_hh_l0")
    );
    assert_mentions(&err, &["lstm.weight_hh_l0", "2-D", "[576]"]);
}

#[test]
fn first_layer_input_disagreeing_with_features_is_a_metadata_error() {
    let mut file = valid_file();
    let mut meta = file.meta_json();
    meta["features"] = json!(["roll", "pitch", "roll_rate", "pitch_rate"]);
    meta["mean"] = json!([0.0, 0.0, 0.0, 0.0]);
    meta["std"] = json!([1.0, 1.0, 1.0, 1.0]);
    file.set_meta_json(&meta);
    let err = load_error(&file);
    assert!(matches!(err, LoadError::Metadata { .. }));
    assert_mentions(
        &err,
        &["features has 4 names but lstm.weight_ih_l0 expects input 6"],
    );
}

#[test]
fn label_count_disagreeing_with_fc_is_a_metadata_error() {
    let mut file = valid_file();
    let mut meta = file.meta_json();
    meta["labels"] = json!(["M1", "M2", "M9", "M10"]);
    meta["class_targets"] = json!([1, 2, 9, 10]);
    file.set_meta_json(&meta);
    assert_mentions(
        &load_error(&file),
        &["labels has 4 entries", "fc.weight has 5 classes"],
    );
}

#[test]
fn non_f32_dtypes_are_rejected_by_name() {
    for (dtype, width, spelled) in [
        (Dtype::F64, 8, "F64"),
        (Dtype::F16, 2, "F16"),
        (Dtype::BF16, 2, "BF16"),
    ] {
        let mut file = valid_file();
        file.set_dtype("lstm.weight_hh_l0", dtype, width);
        let err = load_error(&file);
        assert!(
            matches!(&err, LoadError::Dtype { name, found } if name == "lstm.weight_hh_l0" && found == spelled),
            "{err}"
        );
        assert_mentions(&err, &["lstm.weight_hh_l0", spelled, "F32"]);
    }
}

#[test]
fn missing_metadata_is_reported() {
    let mut file = valid_file();
    file.metadata = None;
    let err = load_error(&file);
    assert!(matches!(err, LoadError::Metadata { .. }));
    assert_mentions(&err, &["rotorfdi"]);

    let mut file = valid_file();
    file.metadata = Some([("format".to_owned(), "pt".to_owned())].into());
    assert_mentions(&load_error(&file), &["no __metadata__ key \"rotorfdi\""]);
}

#[test]
fn unparsable_metadata_json_is_reported() {
    let mut file = valid_file();
    file.metadata = Some([("rotorfdi".to_owned(), "{\"format_version\": 1,".to_owned())].into());
    assert_mentions(&load_error(&file), &["not valid metadata JSON"]);

    let mut file = valid_file();
    let mut meta = file.meta_json();
    meta.as_object_mut().unwrap().remove("window");
    file.set_meta_json(&meta);
    assert_mentions(&load_error(&file), &["window"]);

    let mut file = valid_file();
    let mut meta = file.meta_json();
    meta["role"] = json!({ "kind": "spinner" });
    file.set_meta_json(&meta);
    assert_mentions(&load_error(&file), &["not valid metadata JSON"]);
}

#[test]
fn self_inconsistent_metadata_is_reported() {
    let cases: Vec<(serde_json::Value, &str)> = vec![
        (json!({ "format_version": 2 }), "format_version 2"),
        (
            json!({ "std": [1.0, 1.0, 0.0, 1.0, 1.0, 1.0] }),
            "std of feature \"feature_2\" is 0",
        ),
        (
            json!({ "std": [1.0, 1.0, 1.0, -3.0, 1.0, 1.0] }),
            "must be finite and > 0",
        ),
        (json!({ "mean": [0.0, 0.0] }), "mean has 2"),
        (json!({ "window": 0 }), "window is 0"),
        (json!({ "rate_hz": 0.0 }), "rate_hz"),
        (json!({ "rotor_count": 0 }), "rotor_count"),
        (
            json!({ "class_targets": [null, 1, 2, 3] }),
            "class_targets has 4",
        ),
        (
            json!({ "labels": ["a", "b", "a", "c", "d"] }),
            "label \"a\" is listed twice",
        ),
        (
            json!({ "class_targets": [null, 1, 1, 3, 4] }),
            "class target Some(1) is listed twice",
        ),
        (
            json!({ "role": { "kind": "locator", "region": 2 }, "class_targets": [1, 2, 3, 4, 17] }),
            "must be a motor number in 1..=16",
        ),
        (
            json!({ "role": { "kind": "locator", "region": 2 }, "class_targets": [0, 2, 3, 4, 5] }),
            "targets Some(0)",
        ),
        (
            json!({ "role": { "kind": "locator", "region": 2 }, "class_targets": [null, null, 3, 4, 5] }),
            "class target None is listed twice",
        ),
    ];
    for (patch, needle) in cases {
        let mut file = valid_file();
        let mut meta = file.meta_json();
        for (key, value) in patch.as_object().unwrap() {
            meta[key] = value.clone();
        }
        file.set_meta_json(&meta);
        let err = load_error(&file);
        assert!(matches!(err, LoadError::Metadata { .. }), "{patch}: {err}");
        assert_mentions(&err, &[needle]);
    }
}

#[test]
fn extra_tensors_are_rejected_rather_than_ignored() {
    for name in [
        "lstm.weight_ih_l0_reverse",
        "lstm.weight_hr_l0",
        "lstm.weight_ih_l01",
        "dropout.mask",
    ] {
        let mut file = valid_file();
        file.set_f32_shape(name, &[4]);
        let err = load_error(&file);
        assert!(
            matches!(&err, LoadError::UnexpectedTensor { name: n } if n == name),
            "{name}: {err}"
        );
    }
}

#[test]
fn bytes_that_are_not_safetensors_are_a_format_error() {
    for bytes in [&b""[..], b"garbage!", &valid_file().to_bytes()[..100]] {
        let err = Model::from_bytes(bytes).unwrap_err();
        assert!(matches!(err, LoadError::Format { .. }), "{err}");
    }
}

#[test]
fn file_errors_name_the_path() {
    let missing = temp_path("does-not-exist.safetensors");
    let err = Model::from_file(&missing).unwrap_err();
    assert!(matches!(err, LoadError::Io { .. }));
    assert_mentions(&err, &[&missing.display().to_string()]);

    let broken = temp_path("broken.safetensors");
    let mut file = valid_file();
    file.tensors.remove("fc.bias");
    std::fs::write(&broken, file.to_bytes()).unwrap();
    let err = Model::from_file(&broken).unwrap_err();
    std::fs::remove_file(&broken).unwrap();
    assert!(
        matches!(&err, LoadError::InFile { source, .. } if matches!(**source, LoadError::MissingTensor { .. }))
    );
    assert_mentions(
        &err,
        &[&broken.display().to_string(), "missing tensor fc.bias"],
    );
}

#[test]
fn inconsistent_in_memory_weights_are_rejected() {
    let meta = region_meta(6, 5);
    let good = ModelWeights::random(6, &[12, 8], 5, 1);

    let mut short = good.clone();
    short.layers[1].w_hh.pop();
    let err = Model::from_weights(meta.clone(), &short).unwrap_err();
    assert!(matches!(
        err,
        LoadError::WeightLength { found_len: 255, .. }
    ));
    assert_mentions(&err, &["lstm.weight_hh_l1", "[32, 8]", "256 values", "255"]);

    let mut unchained = good.clone();
    unchained.layers[1].input_size = 11;
    assert_mentions(
        &Model::from_weights(meta.clone(), &unchained).unwrap_err(),
        &["lstm.weight_ih_l1", "[32, 11]", "expected [32, 12]"],
    );

    let empty_layer = ModelWeights::random(6, &[12, 0], 5, 1);
    let err = Model::from_weights(meta.clone(), &empty_layer).unwrap_err();
    assert!(matches!(err, LoadError::ZeroSize { .. }), "{err}");

    let no_layers = ModelWeights::random(6, &[], 5, 1);
    assert!(matches!(
        Model::from_weights(meta.clone(), &no_layers).unwrap_err(),
        LoadError::MissingTensor { .. }
    ));

    // A locator may have one no-fault class, but every other class must be a rotor.
    let mut locator = meta;
    locator.role = ModelRole::Locator { region: 1 };
    assert!(Model::from_weights(locator.clone(), &good).is_ok());
    locator.class_targets[1] = Some(17);
    assert!(matches!(
        Model::from_weights(locator, &good).unwrap_err(),
        LoadError::Metadata { .. }
    ));
}

#[test]
fn save_refuses_what_load_would_reject() {
    let weights = ModelWeights::random(6, &[12], 5, 1);
    let path = temp_path("refused.safetensors");
    let err = save_model(&path, &region_meta(4, 5), &weights).unwrap_err();
    assert!(
        matches!(err, SaveError::Invalid(LoadError::Metadata { .. })),
        "{err}"
    );
    assert!(
        !path.exists(),
        "nothing may be written for an invalid model"
    );

    let unwritable = temp_path("no-such-dir").join("model.safetensors");
    let err = save_model(&unwritable, &region_meta(6, 5), &weights).unwrap_err();
    assert!(matches!(err, SaveError::Io { .. }));
    assert!(err.to_string().contains(&unwritable.display().to_string()));
}

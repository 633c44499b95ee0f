//! Helpers shared by the integration tests.
#![allow(dead_code)]

use rotorfdi_lstm::{FORMAT_VERSION, ModelMeta, ModelRole, ModelWeights};

/// Valid region-model metadata for `input` features and `classes` classes.
pub fn region_meta(input: usize, classes: usize) -> ModelMeta {
    ModelMeta {
        format_version: FORMAT_VERSION,
        role: ModelRole::Region,
        airframe: "hexadecarotor".into(),
        rotor_count: 16,
        features: (0..input).map(|j| format!("feature_{j}")).collect(),
        mean: (0..input).map(|j| 0.1 * j as f32).collect(),
        std: (0..input).map(|j| 1.0 + 0.5 * j as f32).collect(),
        window: 130,
        rate_hz: 50.0,
        labels: (0..classes).map(|c| format!("class_{c}")).collect(),
        class_targets: (0..classes)
            .map(|c| if c == 0 { None } else { Some(c as u32) })
            .collect(),
        provenance: serde_json::json!({ "test": true }),
    }
}

/// Deterministic pseudo-random rows in roughly [-2, 2].
pub fn rows(steps: usize, input: usize, seed: u32) -> Vec<f32> {
    (0..steps * input)
        .map(|i| {
            let t = (i as u32)
                .wrapping_mul(2_654_435_761)
                .wrapping_add(seed.wrapping_mul(97));
            (t >> 8) as f32 / (1u32 << 24) as f32 * 4.0 - 2.0
        })
        .collect()
}

use std::collections::{BTreeMap, HashMap};

use safetensors::tensor::TensorView;
use safetensors::{Dtype, SafeTensors};

/// An editable copy of a safetensors file: tensors by name plus the header metadata.
pub struct RawFile {
    pub tensors: BTreeMap<String, (Dtype, Vec<usize>, Vec<u8>)>,
    pub metadata: Option<HashMap<String, String>>,
}

impl RawFile {
    pub fn parse(bytes: &[u8]) -> RawFile {
        let (_, header) = SafeTensors::read_metadata(bytes).unwrap();
        let st = SafeTensors::deserialize(bytes).unwrap();
        let tensors = st
            .tensors()
            .into_iter()
            .map(|(name, view)| {
                (
                    name,
                    (view.dtype(), view.shape().to_vec(), view.data().to_vec()),
                )
            })
            .collect();
        RawFile {
            tensors,
            metadata: header.metadata().clone(),
        }
    }

    pub fn to_bytes(&self) -> Vec<u8> {
        let views: Vec<(&str, TensorView<'_>)> = self
            .tensors
            .iter()
            .map(|(name, (dtype, shape, data))| {
                (
                    name.as_str(),
                    TensorView::new(*dtype, shape.clone(), data).unwrap(),
                )
            })
            .collect();
        safetensors::serialize(views, self.metadata.clone()).unwrap()
    }

    /// Replaces a tensor with F32 zeros of `shape`.
    pub fn set_f32_shape(&mut self, name: &str, shape: &[usize]) {
        let len: usize = shape.iter().product();
        self.tensors.insert(
            name.to_owned(),
            (Dtype::F32, shape.to_vec(), vec![0u8; 4 * len]),
        );
    }

    /// Re-encodes an existing tensor in another dtype of `bytes_per_value`, keeping its shape.
    pub fn set_dtype(&mut self, name: &str, dtype: Dtype, bytes_per_value: usize) {
        let (_, shape, _) = self.tensors[name].clone();
        let len: usize = shape.iter().product();
        self.tensors.insert(
            name.to_owned(),
            (dtype, shape, vec![0u8; bytes_per_value * len]),
        );
    }

    pub fn meta_json(&self) -> serde_json::Value {
        serde_json::from_str(&self.metadata.as_ref().unwrap()["rotorfdi"]).unwrap()
    }

    pub fn set_meta_json(&mut self, value: &serde_json::Value) {
        self.metadata
            .get_or_insert_with(HashMap::new)
            .insert("rotorfdi".into(), value.to_string());
    }
}

/// Bytes of a valid model with input 6, hidden [12, 8], 5 classes.
pub fn valid_file() -> RawFile {
    let weights = ModelWeights::random(6, &[12, 8], 5, 11);
    RawFile::parse(&rotorfdi_lstm::to_bytes(&region_meta(6, 5), &weights).unwrap())
}

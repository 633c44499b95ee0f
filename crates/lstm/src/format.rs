//! safetensors reading and writing, with PyTorch tensor names and layouts.
//!
//! Reading is strict: every tensor must be F32 with the shape the rest of the model implies, and
//! no tensor may be left over. A leftover tensor (a `_reverse` direction, a projection) would
//! change the function the network computes, so loading it "successfully" would be worse than
//! failing.

use std::collections::{HashMap, HashSet};
use std::path::Path;

use safetensors::tensor::TensorView;
use safetensors::{Dtype, SafeTensorError, SafeTensors};

use crate::error::{LoadError, SaveError};
use crate::meta::{METADATA_KEY, ModelMeta};
use crate::weights::{GATES, LayerWeights, ModelWeights, names};

const F32_BYTES: usize = std::mem::size_of::<f32>();

/// Parses a safetensors buffer into validated metadata and weights.
pub(crate) fn parse(bytes: &[u8]) -> Result<(ModelMeta, ModelWeights), LoadError> {
    let format_error = |err: SafeTensorError| LoadError::Format {
        message: err.to_string(),
    };
    let (_, header) = SafeTensors::read_metadata(bytes).map_err(format_error)?;
    let meta_json = header
        .metadata()
        .as_ref()
        .and_then(|entries| entries.get(METADATA_KEY))
        .ok_or_else(|| {
            LoadError::metadata(format!(
                "the safetensors header has no __metadata__ key \"{METADATA_KEY}\""
            ))
        })?;
    let meta = ModelMeta::from_json(meta_json)?;

    let tensors = SafeTensors::deserialize(bytes).map_err(format_error)?;
    let weights = read_weights(&tensors)?;
    meta.check_against(weights.input_size(), weights.num_classes)?;
    Ok((meta, weights))
}

fn read_weights(tensors: &SafeTensors<'_>) -> Result<ModelWeights, LoadError> {
    let layer_count = count_layers(tensors)?;
    let mut expected_names: HashSet<String> = HashSet::new();
    let mut layers = Vec::with_capacity(layer_count);
    let mut previous_hidden = None;

    for k in 0..layer_count {
        let [n_ih, n_hh, n_bih, n_bhh] = [
            names::weight_ih(k),
            names::weight_hh(k),
            names::bias_ih(k),
            names::bias_hh(k),
        ];
        let (shape_ih, w_ih) = read_f32(tensors, &n_ih)?;
        let (shape_hh, w_hh) = read_f32(tensors, &n_hh)?;
        expect_rank(&n_ih, &shape_ih, 2)?;
        expect_rank(&n_hh, &shape_hh, 2)?;
        // The recurrent matrix is square per gate, so its column count *is* H.
        let hidden_size = shape_hh[1];
        let rows = GATES * hidden_size;
        let input_size = previous_hidden.unwrap_or(shape_ih[1]);
        expect_shape(&n_hh, &shape_hh, &[rows, hidden_size])?;
        expect_shape(&n_ih, &shape_ih, &[rows, input_size])?;
        let (shape_bih, b_ih) = read_f32(tensors, &n_bih)?;
        expect_shape(&n_bih, &shape_bih, &[rows])?;
        let (shape_bhh, b_hh) = read_f32(tensors, &n_bhh)?;
        expect_shape(&n_bhh, &shape_bhh, &[rows])?;

        layers.push(LayerWeights {
            input_size,
            hidden_size,
            w_ih,
            w_hh,
            b_ih,
            b_hh,
        });
        previous_hidden = Some(hidden_size);
        expected_names.extend([n_ih, n_hh, n_bih, n_bhh]);
    }

    let last_hidden = previous_hidden.unwrap_or(0);
    let (shape_fc_w, fc_w) = read_f32(tensors, names::FC_WEIGHT)?;
    expect_rank(names::FC_WEIGHT, &shape_fc_w, 2)?;
    let num_classes = shape_fc_w[0];
    expect_shape(names::FC_WEIGHT, &shape_fc_w, &[num_classes, last_hidden])?;
    let (shape_fc_b, fc_b) = read_f32(tensors, names::FC_BIAS)?;
    expect_shape(names::FC_BIAS, &shape_fc_b, &[num_classes])?;
    expected_names.extend([names::FC_WEIGHT.to_owned(), names::FC_BIAS.to_owned()]);

    // Sorted so the reported name does not depend on hash order.
    let mut stored = tensors.names();
    stored.sort_unstable();
    if let Some(extra) = stored.iter().find(|name| !expected_names.contains(**name)) {
        return Err(LoadError::UnexpectedTensor {
            name: (*extra).to_owned(),
        });
    }

    let weights = ModelWeights {
        layers,
        num_classes,
        fc_w,
        fc_b,
    };
    weights.validate()?;
    Ok(weights)
}

/// Layers are numbered contiguously from 0; the count is how many `lstm.weight_ih_l{k}` exist.
fn count_layers(tensors: &SafeTensors<'_>) -> Result<usize, LoadError> {
    let stored = tensors.names();
    let mut indices: Vec<usize> = stored
        .iter()
        .filter_map(|name| {
            let k = name
                .strip_prefix(names::WEIGHT_IH_PREFIX)?
                .parse::<usize>()
                .ok()?;
            // Only canonical spellings count: "l01" is not layer 1 but an unexpected tensor.
            (names::weight_ih(k) == *name).then_some(k)
        })
        .collect();
    indices.sort_unstable();
    for (expected, &found) in indices.iter().enumerate() {
        if found != expected {
            return Err(LoadError::MissingTensor {
                name: names::weight_ih(expected),
            });
        }
    }
    if indices.is_empty() {
        return Err(LoadError::MissingTensor {
            name: names::weight_ih(0),
        });
    }
    Ok(indices.len())
}

fn read_f32(tensors: &SafeTensors<'_>, name: &str) -> Result<(Vec<usize>, Vec<f32>), LoadError> {
    let view = tensors.tensor(name).map_err(|_| LoadError::MissingTensor {
        name: name.to_owned(),
    })?;
    if view.dtype() != Dtype::F32 {
        return Err(LoadError::Dtype {
            name: name.to_owned(),
            found: format!("{:?}", view.dtype()),
        });
    }
    // safetensors is little-endian by definition; copying also sidesteps alignment.
    let (words, _) = view.data().as_chunks::<F32_BYTES>();
    let values = words.iter().map(|word| f32::from_le_bytes(*word)).collect();
    Ok((view.shape().to_vec(), values))
}

fn expect_rank(name: &str, shape: &[usize], rank: usize) -> Result<(), LoadError> {
    if shape.len() == rank {
        Ok(())
    } else {
        Err(LoadError::Rank {
            name: name.to_owned(),
            expected_rank: rank,
            found: shape.to_vec(),
        })
    }
}

fn expect_shape(name: &str, found: &[usize], expected: &[usize]) -> Result<(), LoadError> {
    if found == expected {
        Ok(())
    } else {
        Err(LoadError::Shape {
            name: name.to_owned(),
            expected: expected.to_vec(),
            found: found.to_vec(),
        })
    }
}

/// Serializes metadata and weights to safetensors bytes after validating both, so everything
/// written here is guaranteed to load.
pub fn to_bytes(meta: &ModelMeta, weights: &ModelWeights) -> Result<Vec<u8>, SaveError> {
    weights.validate().map_err(SaveError::Invalid)?;
    meta.validate().map_err(SaveError::Invalid)?;
    meta.check_against(weights.input_size(), weights.num_classes)
        .map_err(SaveError::Invalid)?;

    let mut tensors: Vec<(String, Vec<usize>, &[f32])> = Vec::new();
    for (k, layer) in weights.layers.iter().enumerate() {
        tensors.extend(layer.named(k));
    }
    tensors.push((
        names::FC_WEIGHT.to_owned(),
        weights.fc_w_shape(),
        &weights.fc_w,
    ));
    tensors.push((
        names::FC_BIAS.to_owned(),
        vec![weights.num_classes],
        &weights.fc_b,
    ));

    let encoded: Vec<(String, Vec<usize>, Vec<u8>)> = tensors
        .into_iter()
        .map(|(name, shape, values)| {
            let bytes = values.iter().flat_map(|v| v.to_le_bytes()).collect();
            (name, shape, bytes)
        })
        .collect();
    let serialize_error = |err: SafeTensorError| SaveError::Serialize {
        message: err.to_string(),
    };
    let mut views = Vec::with_capacity(encoded.len());
    for (name, shape, bytes) in &encoded {
        let view = TensorView::new(Dtype::F32, shape.clone(), bytes).map_err(serialize_error)?;
        views.push((name.as_str(), view));
    }
    let header = HashMap::from([(METADATA_KEY.to_owned(), meta.to_json())]);
    safetensors::serialize(views, Some(header)).map_err(serialize_error)
}

/// Writes a model file that [`crate::Model::from_file`] reads back bit-exactly.
pub fn save_model(path: &Path, meta: &ModelMeta, weights: &ModelWeights) -> Result<(), SaveError> {
    let bytes = to_bytes(meta, weights)?;
    std::fs::write(path, bytes).map_err(|source| SaveError::Io {
        path: path.to_owned(),
        source,
    })
}

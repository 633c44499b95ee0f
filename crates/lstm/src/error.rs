//! Error types. Loading errors are deliberately specific: a model that fails to load is almost
//! always a mismatch between what a training script wrote and what this crate expects, and the
//! fastest fix is a message that names the tensor and both shapes.

use std::path::PathBuf;

/// Why a model could not be loaded (or built from in-memory weights).
#[derive(Debug, thiserror::Error)]
pub enum LoadError {
    /// The model file could not be read at all.
    #[error("cannot read model file {}: {source}", path.display())]
    Io {
        /// The file that was being read.
        path: PathBuf,
        /// The underlying I/O error.
        #[source]
        source: std::io::Error,
    },
    /// The file was read but its contents are not a loadable model; wraps the reason.
    #[error("model file {}: {source}", path.display())]
    InFile {
        /// The file whose contents were rejected.
        path: PathBuf,
        /// What was wrong with the contents.
        #[source]
        source: Box<LoadError>,
    },
    /// The bytes are not a valid safetensors container.
    #[error("not a valid safetensors file: {message}")]
    Format {
        /// The parser's explanation.
        message: String,
    },
    /// A tensor the architecture requires is absent.
    #[error("missing tensor {name}")]
    MissingTensor {
        /// PyTorch-style tensor name, e.g. `lstm.weight_hh_l1`.
        name: String,
    },
    /// A tensor is present that this inference engine would silently ignore. Rejected because
    /// ignoring it would compute a different function: `lstm.weight_ih_l0_reverse` means a
    /// bidirectional LSTM, `lstm.weight_hr_l0` an LSTM with projections.
    #[error(
        "unexpected tensor {name}: only a unidirectional LSTM stack (no projection) followed by fc is supported"
    )]
    UnexpectedTensor {
        /// The name of the unrecognised tensor.
        name: String,
    },
    /// A tensor has the wrong number of dimensions, so its sizes cannot even be interpreted.
    #[error("tensor {name} must be {expected_rank}-D, found shape {found:?}")]
    Rank {
        /// Tensor name.
        name: String,
        /// Required number of dimensions.
        expected_rank: usize,
        /// The shape actually stored.
        found: Vec<usize>,
    },
    /// A tensor has the right rank but sizes inconsistent with the rest of the model.
    #[error("tensor {name} has shape {found:?}, expected {expected:?}")]
    Shape {
        /// Tensor name.
        name: String,
        /// The shape implied by the other tensors.
        expected: Vec<usize>,
        /// The shape actually stored.
        found: Vec<usize>,
    },
    /// A flat in-memory weight vector has the wrong number of elements for its declared sizes.
    #[error("tensor {name} should hold shape {expected:?} ({} values) but has {found_len} values", expected.iter().product::<usize>())]
    WeightLength {
        /// Tensor name.
        name: String,
        /// The PyTorch shape implied by the declared sizes.
        expected: Vec<usize>,
        /// Number of values actually present.
        found_len: usize,
    },
    /// A size is zero: an empty layer or no classes cannot produce a meaningful output.
    #[error(
        "tensor {name} has shape {shape:?} with a zero dimension; every size must be at least 1"
    )]
    ZeroSize {
        /// Tensor name.
        name: String,
        /// The offending shape.
        shape: Vec<usize>,
    },
    /// A tensor is stored in a dtype other than F32.
    #[error(
        "tensor {name} has dtype {found}; only F32 is supported (convert the weights before saving)"
    )]
    Dtype {
        /// Tensor name.
        name: String,
        /// The stored dtype, as safetensors spells it (`F16`, `BF16`, `F64`, ...).
        found: String,
    },
    /// The `rotorfdi` metadata is missing, unparsable, self-inconsistent, or disagrees with the
    /// tensors.
    #[error("model metadata: {reason}")]
    Metadata {
        /// Human-readable explanation.
        reason: String,
    },
}

impl LoadError {
    pub(crate) fn metadata(reason: impl Into<String>) -> Self {
        LoadError::Metadata {
            reason: reason.into(),
        }
    }
}

/// Why a model could not be saved.
#[derive(Debug, thiserror::Error)]
pub enum SaveError {
    /// The metadata or weights are inconsistent; saving them would produce an unloadable file.
    #[error("refusing to save an inconsistent model: {0}")]
    Invalid(#[source] LoadError),
    /// The safetensors serializer rejected the tensors.
    #[error("safetensors serialization failed: {message}")]
    Serialize {
        /// The serializer's explanation.
        message: String,
    },
    /// Writing the file failed.
    #[error("cannot write model file {}: {source}", path.display())]
    Io {
        /// The file that was being written.
        path: PathBuf,
        /// The underlying I/O error.
        #[source]
        source: std::io::Error,
    },
}

/// Why an inference call rejected its input. Returned before any state is touched, so a
/// rejected call leaves the streaming state exactly as it was.
#[derive(Debug, Clone, Copy, PartialEq, Eq, thiserror::Error)]
pub enum InputError {
    /// A window must hold a whole, non-zero number of rows of `input_size` values.
    #[error(
        "window has {len} values, which is not a positive whole number of rows of {input_size} features"
    )]
    WindowLength {
        /// Number of values passed.
        len: usize,
        /// Features per time step the model expects.
        input_size: usize,
    },
    /// A single streaming step must hold exactly `input_size` values.
    #[error("step input has {found} values, expected {expected}")]
    StepLength {
        /// Features per time step the model expects.
        expected: usize,
        /// Number of values passed.
        found: usize,
    },
    /// Staggered streams were pushed with a model of another shape than they were built for.
    #[error("staggered streams were built for a model of another shape (input or hidden sizes)")]
    StreamShape,
}

//! Allocation-free f32 inference for the rotorfdi classifiers: a stack of LSTM layers, a fully
//! connected layer, and a softmax.
//!
//! # Why a hand-written engine
//!
//! The detector runs one region classifier and, once a region is flagged, a locator per region,
//! at 50 Hz on a flight computer. The networks are tiny (a handful of features, hidden widths
//! in the tens), so a general tensor framework would spend more time dispatching than computing
//! and would allocate on every call. A real-time loop must not allocate: allocation latency is
//! unbounded and it can fail. This crate therefore does one thing: it turns weights into a
//! fixed set of buffers at load time and afterwards only reads and writes those buffers.
//! `tests/no_alloc.rs` enforces this with a counting global allocator.
//!
//! # Interchange with training
//!
//! Weights live in safetensors files under PyTorch's own names, shapes and gate order
//! (`lstm.weight_ih_l{k}` `[4H, I]`, `lstm.weight_hh_l{k}` `[4H, H]`, `lstm.bias_ih_l{k}`,
//! `lstm.bias_hh_l{k}`, `fc.weight` `[C, H]`, `fc.bias`; gates `i, f, g, o`). A `state_dict`
//! of `nn.LSTM(batch_first=True)` + `nn.Linear` trained in PyTorch, or weights from candle,
//! load unchanged; the layer count is the number of `lstm.weight_ih_l*` tensors. The metadata a
//! detector needs to feed the model correctly (feature order, normalization, window length,
//! rate, label meanings) travels in the same file, as JSON under the `__metadata__` key
//! [`METADATA_KEY`], so weights and their interpretation cannot drift apart ([`ModelMeta`]).
//!
//! Loading is strict. Anything this engine would otherwise silently misinterpret is an error
//! naming the tensor and both shapes: a wrong dtype (only F32 is accepted; no implicit
//! conversion from F16/BF16/F64), an inconsistent shape, a missing tensor, an extra tensor
//! (a bidirectional `_reverse` or projection weight would change the function computed), or
//! metadata that disagrees with the tensors. [`save_model`] validates the same way before
//! writing, so the training crate cannot produce a file this crate refuses.
//!
//! # The hot path
//!
//! Following RTNeural, each layer's four gates are fused at load into one row-major matrix
//! `[4H x (I + H + 1)]`: input weights, recurrent weights and the summed bias as a last column.
//! Each layer keeps a concatenated vector `[x, h, 1]`, so a time step is a single matrix-vector
//! product followed by an element-wise gate update that writes the new `h` straight back into
//! that vector. The fused matrix is stored in blocks of 32 rows, column-major inside a block,
//! so the product accumulates 32 independent rows side by side in registers: plain safe loops
//! that LLVM vectorizes, with no horizontal sums and no chain of dependent adds (a dot product
//! per row, tried first, was bound by the add latency). The dense layer reuses the concat
//! vector too: the last layer's `[h, 1]` is contiguous, so fc is a fused `[C x (H + 1)]`
//! product of dot products with eight partial sums. The gate activations run over whole contiguous gate slices with a branch-free
//! `exp` (Cephes' polynomial, relative error ~2e-7) instead of the standard library's libm calls,
//! which cannot vectorize and took slower paths on a trained model's saturated gates: that
//! halved the shipped models' window time. Accuracy is checked against an independent numpy
//! implementation (`tests/fixtures/make_golden.py`) to 1e-5.
//!
//! # Two ways to run
//!
//! [`Model::classify_window`] classifies a whole window from zero state, as the networks were
//! trained. [`Model::step`] streams one row at a time with carried state ([`Model::reset`]
//! clears it). They use separate state buffers, so mixing them is safe, and feeding a window
//! row by row after a reset yields exactly the window result. Both expect normalized features;
//! the `_raw` variants apply the metadata's `(x - mean) / std` on the way in. Bad input lengths
//! return [`InputError`]; non-finite values are not checked and simply propagate to the output.
//!
//! A detector that wants a window classification on every row pays `W` steps per row with
//! `classify_window`. [`StaggeredStreams`] gets nearly the same answer for a fraction of that: a
//! zero-state stream starts every `spacing` rows and each row is classified by the stream that
//! has seen `W` to `W + spacing - 1` rows, for `⌈(W + spacing - 1) / spacing⌉` steps per row
//! (exactly the window result at `spacing = 1`).
#![forbid(unsafe_code)]

mod error;
mod format;
mod kernel;
mod meta;
mod model;
mod stagger;
mod weights;

pub use error::{InputError, LoadError, SaveError};
pub use format::{save_model, to_bytes};
pub use meta::{FORMAT_VERSION, METADATA_KEY, ModelMeta, ModelRole};
pub use model::Model;
pub use stagger::StaggeredStreams;
pub use weights::{GATES, LayerWeights, ModelWeights, names};

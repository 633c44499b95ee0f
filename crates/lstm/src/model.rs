//! The inference engine: fused weights plus every buffer inference needs, sized once at load.

use std::path::Path;

use crate::error::{InputError, LoadError, SaveError};
use crate::format;
use crate::kernel::{dot, sigmoid, softmax, tanh};

/// Gate rows computed together, each in its own accumulator lane: 32 f32 are eight SSE (four
/// AVX) registers, which leaves room for the weights and the broadcast input. 16 and 64 were
/// measured too and were slower at hidden 32 and 150.
const ROW_BLOCK: usize = 32;
use crate::meta::ModelMeta;
use crate::weights::{GATES, LayerWeights, ModelWeights};

/// One LSTM layer with all four gates fused into a single matrix.
///
/// Fused row `r` is `[w_ih[r, :], w_hh[r, :], b_ih[r] + b_hh[r]]`: multiplying it by the
/// layer's concatenated vector `[x, h, 1]` yields gate pre-activation `r`, bias included. The
/// rows are stored in blocks of [`ROW_BLOCK`], column-major inside a block, so a step walks the
/// concat vector once per block and accumulates `ROW_BLOCK` rows side by side: every lane is an
/// independent sum (no horizontal reductions, no dependency chain through one accumulator) and
/// the block's accumulators stay in registers. Measured against one dot product per row: 0.84
/// vs 1.06 µs per step at hidden 32, 8.7–9.8 vs 10.4–11 µs at hidden 150.
#[derive(Debug, Clone)]
pub(crate) struct FusedLayer {
    pub(crate) input_size: usize,
    pub(crate) hidden_size: usize,
    /// `blocks[(b * used + j) * ROW_BLOCK + lane]` = fused row `b * ROW_BLOCK + lane`, column
    /// `j`, with `used = I + H + 1`; zero for rows past `4H`.
    blocks: Vec<f32>,
}

/// Carried state of one layer. `concat` is laid out `[x (I), h (H), 1]`, so `h` lives
/// exactly where the fused matrix wants it and updating it in place needs no copy.
#[derive(Debug, Clone)]
pub(crate) struct LayerState {
    concat: Vec<f32>,
    cell: Vec<f32>,
}

impl FusedLayer {
    fn new(weights: &LayerWeights) -> Self {
        let (input_size, hidden_size) = (weights.input_size, weights.hidden_size);
        let used = input_size + hidden_size + 1;
        // The fused rows, row-major, then rearranged into column-major row blocks: block `b`,
        // column `j` holds the weights of rows `b * ROW_BLOCK..(b + 1) * ROW_BLOCK` for concat
        // entry `j` (zero past the last row).
        let mut fused_rows = vec![0.0; GATES * hidden_size * used];
        let rows = fused_rows
            .chunks_exact_mut(used)
            .zip(weights.w_ih.chunks_exact(input_size))
            .zip(weights.w_hh.chunks_exact(hidden_size))
            .zip(weights.b_ih.iter().zip(&weights.b_hh));
        for (((row, w_ih), w_hh), (b_ih, b_hh)) in rows {
            let (x_part, rest) = row.split_at_mut(input_size);
            let (h_part, bias) = rest.split_at_mut(hidden_size);
            x_part.copy_from_slice(w_ih);
            h_part.copy_from_slice(w_hh);
            bias[0] = b_ih + b_hh;
        }
        let block_count = (GATES * hidden_size).div_ceil(ROW_BLOCK);
        let mut blocks = vec![0.0; block_count * used * ROW_BLOCK];
        for (r, row) in fused_rows.chunks_exact(used).enumerate() {
            let (block, lane) = (r / ROW_BLOCK, r % ROW_BLOCK);
            for (j, &w) in row.iter().enumerate() {
                blocks[(block * used + j) * ROW_BLOCK + lane] = w;
            }
        }
        FusedLayer {
            input_size,
            hidden_size,
            blocks,
        }
    }

    fn hidden_range(&self) -> std::ops::Range<usize> {
        self.input_size..self.input_size + self.hidden_size
    }

    pub(crate) fn zero_state(&self) -> LayerState {
        let mut state = LayerState {
            concat: vec![0.0; self.input_size + self.hidden_size + 1],
            cell: vec![0.0; self.hidden_size],
        };
        state.concat[self.input_size + self.hidden_size] = 1.0;
        state
    }

    /// Zeroes `x`, `h` and `c`; the constant 1 is never written elsewhere.
    pub(crate) fn reset(&self, state: &mut LayerState) {
        state.concat[..self.input_size + self.hidden_size].fill(0.0);
        state.cell.fill(0.0);
    }

    /// One time step. The input part of `state.concat` must already hold this step's input.
    fn advance(&self, state: &mut LayerState, gates: &mut [f32]) {
        let used = self.input_size + self.hidden_size + 1;
        let blocks = self.blocks.chunks_exact(used * ROW_BLOCK);
        for (out, block) in gates[..GATES * self.hidden_size]
            .chunks_mut(ROW_BLOCK)
            .zip(blocks)
        {
            let mut acc = [0.0f32; ROW_BLOCK];
            accumulate(&mut acc, block, &state.concat[..used]);
            out.copy_from_slice(&acc[..out.len()]);
        }
        self.activate(state, gates);
    }

    /// Length of the buffer [`FusedLayer::project_input`] fills: every row block's lanes.
    pub(crate) fn projection_len(&self) -> usize {
        (GATES * self.hidden_size).div_ceil(ROW_BLOCK) * ROW_BLOCK
    }

    /// The input columns' share of every gate pre-activation, `W_ih · x`, accumulated exactly
    /// as [`FusedLayer::advance`] does before it reaches the hidden columns. Streams that read
    /// the same row compute it once and each finish it with [`FusedLayer::advance_projected`]:
    /// the sums run in the same order, so the result is bit for bit that of `advance`.
    pub(crate) fn project_input(&self, x: &[f32], projection: &mut [f32]) {
        let used = self.input_size + self.hidden_size + 1;
        let blocks = self.blocks.chunks_exact(used * ROW_BLOCK);
        for (out, block) in projection.chunks_exact_mut(ROW_BLOCK).zip(blocks) {
            let mut acc = [0.0f32; ROW_BLOCK];
            accumulate(&mut acc, block, &x[..self.input_size]);
            out.copy_from_slice(&acc);
        }
    }

    /// One time step from a row's [`FusedLayer::project_input`]: only the hidden columns and
    /// the bias are this state's own. The input part of `state.concat` is not read.
    pub(crate) fn advance_projected(
        &self,
        projection: &[f32],
        state: &mut LayerState,
        gates: &mut [f32],
    ) {
        let used = self.input_size + self.hidden_size + 1;
        let own = &state.concat[self.input_size..used];
        let blocks = self.blocks.chunks_exact(used * ROW_BLOCK);
        let partials = projection.chunks_exact(ROW_BLOCK);
        for ((out, block), partial) in gates[..GATES * self.hidden_size]
            .chunks_mut(ROW_BLOCK)
            .zip(blocks)
            .zip(partials)
        {
            let mut acc = [0.0f32; ROW_BLOCK];
            acc.copy_from_slice(partial);
            accumulate(&mut acc, &block[self.input_size * ROW_BLOCK..], own);
            out.copy_from_slice(&acc[..out.len()]);
        }
        self.activate(state, gates);
    }

    /// Gate activations and the cell update, from the pre-activations in `gates`.
    fn activate(&self, state: &mut LayerState, gates: &mut [f32]) {
        let hidden = self.hidden_size;
        let gates = &mut gates[..GATES * hidden];
        // PyTorch gate order along the 4H axis: input, forget, cell candidate, output.
        // Activations first, each over a contiguous slice, so each loop vectorizes.
        // (The input and forget gates are adjacent, so one loop covers both: over `chain`ed
        // halves LLVM kept the loop scalar, and it was half of a streamed step.)
        let (input_and_forget, rest) = gates.split_at_mut(2 * hidden);
        for g in input_and_forget.iter_mut() {
            *g = sigmoid(*g);
        }
        let (input_gate, forget_gate) = input_and_forget.split_at(hidden);
        let (candidate, output_gate) = rest.split_at_mut(hidden);
        for g in output_gate.iter_mut() {
            *g = sigmoid(*g);
        }
        for g in candidate.iter_mut() {
            *g = tanh(*g);
        }
        let h = &mut state.concat[self.hidden_range()];
        let lanes = state
            .cell
            .iter_mut()
            .zip(h)
            .zip(input_gate.iter().zip(forget_gate.iter()))
            .zip(candidate.iter().zip(output_gate.iter()));
        for (((c, h), (&i, &f)), (&g, &o)) in lanes {
            let cell = f * *c + i * g;
            *c = cell;
            *h = o * tanh(cell);
        }
    }
}

/// `acc[lane] += Σ_j column_j[lane] · x[j]`, walking the columns of one row block in order
/// (the order every caller relies on to get the same bits).
///
/// Kept out of line on purpose: inlined into [`FusedLayer::advance_projected`], whose
/// accumulators start from the shared projection, LLVM stopped vectorizing the column loop and
/// a staggered push took 21 µs instead of 8 (hidden 32, six streams); out of line it is
/// compiled once, vectorized, for every caller.
#[inline(never)]
fn accumulate(acc: &mut [f32; ROW_BLOCK], block: &[f32], x: &[f32]) {
    let (columns, _) = block.as_chunks::<ROW_BLOCK>();
    for (column, &xj) in columns.iter().zip(x) {
        for (a, &w) in acc.iter_mut().zip(column) {
            *a += w * xj;
        }
    }
}

/// How the first layer's input is produced from the caller's row.
#[derive(Clone, Copy)]
pub(crate) enum Feed<'a> {
    /// The row is already normalized.
    AsGiven,
    /// Apply `(x - mean) / std` on the way in.
    Normalize { mean: &'a [f32], std: &'a [f32] },
}

/// Runs one time step through the whole stack, feeding each layer's new `h` to the next.
pub(crate) fn advance_stack(
    layers: &[FusedLayer],
    states: &mut [LayerState],
    gates: &mut [f32],
    row: &[f32],
    feed: Feed<'_>,
) {
    let (Some((first, upper)), Some((state, upper_states))) =
        (layers.split_first(), states.split_first_mut())
    else {
        return;
    };
    let input = &mut state.concat[..first.input_size];
    match feed {
        Feed::AsGiven => input.copy_from_slice(row),
        Feed::Normalize { mean, std } => {
            for (((dst, &x), &m), &s) in input.iter_mut().zip(row).zip(mean).zip(std) {
                *dst = (x - m) / s;
            }
        }
    }
    first.advance(state, gates);
    advance_upper(first, state, upper, upper_states, gates);
}

/// [`advance_stack`] for a row whose first-layer input share is already in `projection`
/// ([`FusedLayer::project_input`]); bit for bit the same step.
pub(crate) fn advance_stack_projected(
    layers: &[FusedLayer],
    states: &mut [LayerState],
    gates: &mut [f32],
    projection: &[f32],
) {
    let (Some((first, upper)), Some((state, upper_states))) =
        (layers.split_first(), states.split_first_mut())
    else {
        return;
    };
    first.advance_projected(projection, state, gates);
    advance_upper(first, state, upper, upper_states, gates);
}

/// The layers above the first, each fed the `h` the layer below just computed.
fn advance_upper(
    first: &FusedLayer,
    first_state: &LayerState,
    layers: &[FusedLayer],
    states: &mut [LayerState],
    gates: &mut [f32],
) {
    let mut previous_hidden = &first_state.concat[first.hidden_range()];
    for (layer, state) in layers.iter().zip(states.iter_mut()) {
        state.concat[..layer.input_size].copy_from_slice(previous_hidden);
        layer.advance(state, gates);
        previous_hidden = &state.concat[layer.hidden_range()];
    }
}

/// A loaded model: metadata, fused weights and all scratch and state buffers.
///
/// Every buffer is allocated in the constructor; [`Model::classify_window`], [`Model::step`] and
/// [`Model::reset`] (and their `_raw` variants) never allocate. The streaming state used by
/// `step` and the scratch state used by `classify_window` are separate, so whole-window
/// classification can be interleaved with streaming without disturbing it.
#[derive(Debug, Clone)]
pub struct Model {
    meta: ModelMeta,
    source: ModelWeights,
    hidden_sizes: Vec<usize>,
    layers: Vec<FusedLayer>,
    /// `[C x fc_stride]`, row `c` = `[fc_w[c, :], fc_b[c]]`, applied to the last layer's `[h, 1]`.
    fc: Vec<f32>,
    fc_stride: usize,
    stream: Vec<LayerState>,
    window_state: Vec<LayerState>,
    gates: Vec<f32>,
    logits: Vec<f32>,
    probs: Vec<f32>,
}

impl Model {
    /// Loads a safetensors model file. Every error except [`LoadError::Io`] comes wrapped in
    /// [`LoadError::InFile`], so the message always names the file.
    pub fn from_file(path: &Path) -> Result<Model, LoadError> {
        let bytes = std::fs::read(path).map_err(|source| LoadError::Io {
            path: path.to_owned(),
            source,
        })?;
        Model::from_bytes(&bytes).map_err(|err| LoadError::InFile {
            path: path.to_owned(),
            source: Box::new(err),
        })
    }

    /// Loads a model from safetensors bytes.
    pub fn from_bytes(bytes: &[u8]) -> Result<Model, LoadError> {
        let (meta, weights) = format::parse(bytes)?;
        Model::from_weights(meta, &weights)
    }

    /// Builds a model from in-memory weights, validating them against each other and `meta`.
    pub fn from_weights(meta: ModelMeta, weights: &ModelWeights) -> Result<Model, LoadError> {
        weights.validate()?;
        meta.validate()?;
        meta.check_against(weights.input_size(), weights.num_classes)?;

        let layers: Vec<FusedLayer> = weights.layers.iter().map(FusedLayer::new).collect();
        let last_hidden = weights.last_hidden_size();
        let fc_stride = last_hidden + 1;
        let mut fc = vec![0.0; weights.num_classes * fc_stride];
        let fc_rows = fc
            .chunks_exact_mut(fc_stride)
            .zip(weights.fc_w.chunks_exact(last_hidden))
            .zip(&weights.fc_b);
        for ((row, w), &b) in fc_rows {
            row[..last_hidden].copy_from_slice(w);
            row[last_hidden] = b;
        }
        let max_gates = layers
            .iter()
            .map(|layer| GATES * layer.hidden_size)
            .max()
            .unwrap_or(0);
        let fresh_states = || {
            layers
                .iter()
                .map(FusedLayer::zero_state)
                .collect::<Vec<_>>()
        };
        Ok(Model {
            stream: fresh_states(),
            window_state: fresh_states(),
            hidden_sizes: weights.hidden_sizes(),
            gates: vec![0.0; max_gates],
            logits: vec![0.0; weights.num_classes],
            probs: vec![0.0; weights.num_classes],
            fc,
            fc_stride,
            layers,
            meta,
            source: weights.clone(),
        })
    }

    /// The metadata stored with the weights.
    pub fn meta(&self) -> &ModelMeta {
        &self.meta
    }

    /// Features per time step.
    pub fn input_size(&self) -> usize {
        self.layers.first().map_or(0, |layer| layer.input_size)
    }

    /// Hidden width of each LSTM layer, input side first.
    pub fn hidden_sizes(&self) -> &[usize] {
        &self.hidden_sizes
    }

    /// Number of output classes.
    pub fn num_classes(&self) -> usize {
        self.probs.len()
    }

    /// The exact weights the model was built from (unfused, biases still separate).
    pub fn weights(&self) -> ModelWeights {
        self.source.clone()
    }

    /// Serializes this model (metadata and weights) to safetensors bytes.
    pub fn to_bytes(&self) -> Result<Vec<u8>, SaveError> {
        format::to_bytes(&self.meta, &self.source)
    }

    /// Runs a fresh (zero-state) pass over a whole window of already-normalized features,
    /// row-major `[steps x input_size]`, and returns the class probabilities (softmax of
    /// `fc(h_last)`). Any positive number of steps is accepted; the model was trained on
    /// `meta().window`. Does not touch the streaming state. Never allocates.
    pub fn classify_window(&mut self, window: &[f32]) -> Result<&[f32], InputError> {
        self.run_window(window, false)
    }

    /// Like [`Model::classify_window`], but applies the metadata normalization
    /// `(x - mean) / std` to each raw feature row on the way in.
    pub fn classify_raw_window(&mut self, window: &[f32]) -> Result<&[f32], InputError> {
        self.run_window(window, true)
    }

    /// Streaming: zeroes the carried `(h, c)` of every layer.
    pub fn reset(&mut self) {
        for (layer, state) in self.layers.iter().zip(self.stream.iter_mut()) {
            layer.reset(state);
        }
    }

    /// Streaming: advances one time step of already-normalized features with the carried
    /// state and returns the probabilities for the new `h`. Never allocates.
    pub fn step(&mut self, x: &[f32]) -> Result<&[f32], InputError> {
        self.run_step(x, false)
    }

    /// Like [`Model::step`], but applies the metadata normalization to the raw row first.
    pub fn step_raw(&mut self, x: &[f32]) -> Result<&[f32], InputError> {
        self.run_step(x, true)
    }

    /// Logits (pre-softmax outputs) of the most recent successful `classify_*` or `step*` call.
    pub fn logits(&self) -> &[f32] {
        &self.logits
    }

    fn feed(meta: &ModelMeta, normalize: bool) -> Feed<'_> {
        if normalize {
            Feed::Normalize {
                mean: &meta.mean,
                std: &meta.std,
            }
        } else {
            Feed::AsGiven
        }
    }

    fn run_window(&mut self, window: &[f32], normalize: bool) -> Result<&[f32], InputError> {
        let input_size = self.input_size();
        if window.is_empty() || !window.len().is_multiple_of(input_size) {
            return Err(InputError::WindowLength {
                len: window.len(),
                input_size,
            });
        }
        for (layer, state) in self.layers.iter().zip(self.window_state.iter_mut()) {
            layer.reset(state);
        }
        let feed = Self::feed(&self.meta, normalize);
        for row in window.chunks_exact(input_size) {
            advance_stack(
                &self.layers,
                &mut self.window_state,
                &mut self.gates,
                row,
                feed,
            );
        }
        self.emit(false);
        Ok(&self.probs)
    }

    fn run_step(&mut self, x: &[f32], normalize: bool) -> Result<&[f32], InputError> {
        let input_size = self.input_size();
        if x.len() != input_size {
            return Err(InputError::StepLength {
                expected: input_size,
                found: x.len(),
            });
        }
        let feed = Self::feed(&self.meta, normalize);
        advance_stack(&self.layers, &mut self.stream, &mut self.gates, x, feed);
        self.emit(true);
        Ok(&self.probs)
    }

    /// Applies fc and softmax to the last layer's `h` of the chosen state stack.
    fn emit(&mut self, streaming: bool) {
        let states = if streaming {
            &self.stream
        } else {
            &self.window_state
        };
        let head = OutputHead {
            layers: &self.layers,
            fc: &self.fc,
            fc_stride: self.fc_stride,
        };
        head.emit(states, &mut self.logits, &mut self.probs);
    }

    /// The parts of the model a state stack needs to be stepped and read out by another owner
    /// of state (the staggered streams): layers, fused fc.
    pub(crate) fn output_head(&self) -> OutputHead<'_> {
        OutputHead {
            layers: &self.layers,
            fc: &self.fc,
            fc_stride: self.fc_stride,
        }
    }

    /// The largest gate buffer any layer needs (`4H` of the widest layer).
    pub(crate) fn gate_buffer_len(&self) -> usize {
        self.gates.len()
    }
}

/// Borrowed view of the fused layers and the dense layer, enough to advance and read out any
/// state stack shaped for this model.
pub(crate) struct OutputHead<'a> {
    pub(crate) layers: &'a [FusedLayer],
    fc: &'a [f32],
    fc_stride: usize,
}

impl OutputHead<'_> {
    /// A zero state stack for these layers.
    pub(crate) fn zero_states(&self) -> Vec<LayerState> {
        self.layers.iter().map(FusedLayer::zero_state).collect()
    }

    /// Zeroes `(x, h, c)` of every layer of `states`.
    pub(crate) fn reset(&self, states: &mut [LayerState]) {
        for (layer, state) in self.layers.iter().zip(states.iter_mut()) {
            layer.reset(state);
        }
    }

    /// `softmax(fc([h_last, 1]))` of `states` into `logits` and `probs`.
    pub(crate) fn emit(&self, states: &[LayerState], logits: &mut [f32], probs: &mut [f32]) {
        let (Some(layer), Some(state)) = (self.layers.last(), states.last()) else {
            return;
        };
        // `[h, 1]` is contiguous in the concat vector, matching the fused `[fc_w, fc_b]` rows.
        let h_and_one = &state.concat[layer.input_size..layer.input_size + layer.hidden_size + 1];
        for (logit, row) in logits.iter_mut().zip(self.fc.chunks_exact(self.fc_stride)) {
            *logit = dot(row, h_and_one);
        }
        softmax(logits, probs);
    }
}

//! Staggered streams: window-like classification at a fraction of a window's cost.
//!
//! The classifiers were trained on windows that start from zero state. Re-running the whole
//! `W`-step window on every new row ([`Model::classify_window`]) reproduces that exactly but
//! costs `W` LSTM steps per row. One stream carried forever costs one step but sees sequences
//! far longer than anything in training. Staggered streams sit in between: a fresh zero-state
//! stream starts every `spacing` rows, every live stream advances once per row, and each row's
//! output comes from the one stream that has seen between `W` and `W + spacing - 1` rows. That is
//! exactly a window classification whose window is up to `spacing - 1` rows longer than
//! trained, and it costs `⌈(W + spacing - 1) / spacing⌉` steps per row. `spacing = 1` is
//! bit-for-bit [`Model::classify_window`] on the last `W` rows (same cost); `spacing = W` is at
//! most two steps per row.
//!
//! All storage is allocated in [`StaggeredStreams::new`]; [`StaggeredStreams::push`] and
//! [`StaggeredStreams::reset`] never allocate.

use crate::error::InputError;
use crate::model::{LayerState, Model, advance_stack_projected};

/// A ring of zero-start LSTM streams over one model's layers; see the module documentation.
#[derive(Debug, Clone)]
pub struct StaggeredStreams {
    window: usize,
    spacing: usize,
    /// Shape of the model these streams were built for (input size, then hidden sizes).
    shape: Vec<usize>,
    /// `slots[j]` holds the stream started at row `s` with `(s / spacing) % slots.len() == j`.
    slots: Vec<Vec<LayerState>>,
    /// Rows pushed since the last reset.
    rows: u64,
    /// The first layer's input share of this row's gates, computed once for every stream
    /// (they all read the same row): [`crate::model::FusedLayer::project_input`].
    projection: Vec<f32>,
    gates: Vec<f32>,
    logits: Vec<f32>,
    probs: Vec<f32>,
}

fn shape_of(model: &Model) -> Vec<usize> {
    std::iter::once(model.input_size())
        .chain(model.hidden_sizes().iter().copied())
        .collect()
}

impl StaggeredStreams {
    /// Streams for `model`, each classified once it has seen `window` rows, a new one started
    /// every `spacing` rows. Both are clamped to at least 1.
    pub fn new(model: &Model, window: usize, spacing: usize) -> StaggeredStreams {
        let window = window.max(1);
        let spacing = spacing.max(1);
        let head = model.output_head();
        let slot_count = (window + spacing - 1).div_ceil(spacing);
        StaggeredStreams {
            window,
            spacing,
            shape: shape_of(model),
            slots: (0..slot_count).map(|_| head.zero_states()).collect(),
            rows: 0,
            projection: vec![0.0; head.layers.first().map_or(0, |l| l.projection_len())],
            gates: vec![0.0; model.gate_buffer_len()],
            logits: vec![0.0; model.num_classes()],
            probs: vec![0.0; model.num_classes()],
        }
    }

    /// Rows a stream has seen when it is first classified.
    pub fn window(&self) -> usize {
        self.window
    }

    /// Rows between the starts of consecutive streams.
    pub fn spacing(&self) -> usize {
        self.spacing
    }

    /// LSTM steps per pushed row: the number of streams kept alive.
    pub fn steps_per_row(&self) -> usize {
        self.slots.len()
    }

    /// Forgets every stream; the next push starts afresh (a segment boundary).
    pub fn reset(&mut self) {
        self.rows = 0;
    }

    /// Advances every stream by one already-normalized row and, once `window` rows have been
    /// pushed since the reset, returns the probabilities of the stream that has seen between
    /// `window` and `window + spacing - 1` of them. `model` must be the model the streams were
    /// built for. Never allocates.
    pub fn push(&mut self, model: &Model, row: &[f32]) -> Result<Option<&[f32]>, InputError> {
        if row.len() != model.input_size() {
            return Err(InputError::StepLength {
                expected: model.input_size(),
                found: row.len(),
            });
        }
        if !self
            .shape
            .iter()
            .eq(std::iter::once(&model.input_size()).chain(model.hidden_sizes()))
        {
            return Err(InputError::StreamShape);
        }
        let head = model.output_head();
        let spacing = self.spacing as u64;
        let slot_count = self.slots.len() as u64;
        let slot_of = |start: u64| ((start / spacing) % slot_count) as usize;
        let row_index = self.rows;
        if row_index.is_multiple_of(spacing)
            && let Some(states) = self.slots.get_mut(slot_of(row_index))
        {
            head.reset(states);
        }
        // Slots not started yet advance too; their state is zeroed when they start. Stepping
        // every slot keeps the loop branch-free and costs at most one step more than needed.
        // Every stream reads this row, so its share of the first layer's gates is computed
        // once: half of a step's multiply-adds for a 46-input, hidden-32 model.
        if let Some(first) = head.layers.first() {
            first.project_input(row, &mut self.projection);
        }
        for states in &mut self.slots {
            advance_stack_projected(head.layers, states, &mut self.gates, &self.projection);
        }
        self.rows = row_index.saturating_add(1);
        let seen = self.rows;
        let window = self.window as u64;
        if seen < window {
            return Ok(None);
        }
        // The stream that started at the multiple of `spacing` in
        // `[seen - window - spacing + 1, seen - window]` has seen `window..window + spacing` rows.
        let start = (seen - window) / spacing * spacing;
        let Some(states) = self.slots.get(slot_of(start)) else {
            return Ok(None);
        };
        head.emit(states, &mut self.logits, &mut self.probs);
        Ok(Some(&self.probs))
    }
}

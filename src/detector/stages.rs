//! The models' stages inside the cascade: each model with its window (and, for the region
//! model, the optional staggered streams), and the buffer that keeps a model's latest output.

use rotorfdi_lstm::{Model, StaggeredStreams};
use rotorfdi_residual::{ResidualStep, Window};

use super::config::DetectorConfig;

/// The region classifier: one model, or an ensemble of models trained apart whose outputs
/// are averaged (construction checked that the members share classes, features and window
/// length). `class_regions[c]` is the index into `partition.regions` that class `c` stands
/// for, `None` for "no fault".
#[derive(Debug, Clone)]
pub(super) struct RegionStage {
    pub(super) members: Vec<RegionMember>,
    pub(super) class_regions: Vec<Option<usize>>,
    /// The members' mean output of the latest classification.
    mean: MeanOutput,
}

/// One model of the region stage with its window.
#[derive(Debug, Clone)]
pub(super) struct RegionMember {
    pub(super) model: Model,
    pub(super) window: Window,
    /// Present when `region_stream_spacing > 0`: the model then classifies from these
    /// streams, advanced on every step, instead of re-running the window.
    streams: Option<StaggeredStreams>,
    /// The streams' output for the current step, if they have one.
    stream_output: Probabilities,
    /// Rows went into the window without advancing the streams ([`RegionStage::observe`]):
    /// the next push restarts them over the window's rows.
    streams_behind: bool,
}

impl RegionMember {
    pub(super) fn new(model: Model, window: Window) -> Self {
        let stream_output = Probabilities::with_capacity(model.num_classes());
        RegionMember {
            model,
            window,
            streams: None,
            stream_output,
            streams_behind: false,
        }
    }
}

impl RegionStage {
    /// `members` is not empty and agrees on classes and windows (checked by the builder).
    pub(super) fn new(members: Vec<RegionMember>, class_regions: Vec<Option<usize>>) -> Self {
        let mean = MeanOutput::new(class_regions.len());
        RegionStage {
            members,
            class_regions,
            mean,
        }
    }

    /// The first member, whose metadata speaks for the stage.
    pub(super) fn model(&self) -> &Model {
        &self.members[0].model
    }

    /// Steps until every member's window is full.
    pub(super) fn length(&self) -> usize {
        longest_window(self.members.iter().map(|m| &m.window))
    }

    pub(super) fn is_full(&self) -> bool {
        self.members.iter().all(|m| m.window.is_full())
    }

    /// (Re)builds the streams the configuration asks for; allocates, so only at configuration.
    pub(super) fn configure(&mut self, config: &DetectorConfig) {
        for member in &mut self.members {
            member.streams = match config.region_stream_spacing {
                0 => None,
                spacing => Some(StaggeredStreams::new(
                    &member.model,
                    member.window.spec().length,
                    spacing as usize,
                )),
            };
            member.stream_output.clear();
        }
    }

    pub(super) fn restart(&mut self) {
        for member in &mut self.members {
            member.window.reset();
            if let Some(streams) = &mut member.streams {
                streams.reset();
            }
            member.stream_output.clear();
            member.streams_behind = false;
        }
    }

    /// Pushes the step into every window and advances the streams, if any; returns the LSTM
    /// steps that took. Streams left behind by [`RegionStage::observe`] first start over on
    /// the rows the window holds (one burst of up to `window` rows), so this step has the
    /// output a window classification of those rows would give.
    pub(super) fn push(&mut self, step: &ResidualStep, time_s: f64) -> u64 {
        let mut cost = 0;
        for member in &mut self.members {
            member.window.push(step);
            let Some(streams) = &mut member.streams else {
                continue;
            };
            let width = member.window.spec().width();
            let rows = if member.streams_behind {
                member.streams_behind = false;
                streams.reset();
                member.window.rows()
            } else {
                member.window.latest_row().unwrap_or(&[])
            };
            let mut output = None;
            for row in rows.chunks_exact(width) {
                cost += streams.steps_per_row() as u64;
                output = streams.push(&member.model, row).ok().flatten();
            }
            match output {
                Some(probabilities) => member.stream_output.store(probabilities, time_s),
                None => member.stream_output.clear(),
            }
        }
        cost
    }

    /// Pushes the step into every window only: no model runs (a set on standby). The streams
    /// catch up on the next [`RegionStage::push`].
    pub(super) fn observe(&mut self, step: &ResidualStep) {
        for member in &mut self.members {
            member.window.push(step);
            member.streams_behind = member.streams.is_some();
            member.stream_output.clear();
        }
    }

    /// The region stage's output for this step (the mean over the members of the streams'
    /// output if configured, else of a window run) and the LSTM steps computing it took;
    /// `None` until every member has an output. Never allocates.
    pub(super) fn classify(&mut self) -> Option<(&[f32], u64)> {
        self.mean.clear();
        let mut cost = 0;
        for member in &mut self.members {
            let probabilities = if member.streams.is_some() {
                member.stream_output.time_s?;
                member.stream_output.as_slice()
            } else {
                let window = member.window.as_contiguous()?;
                cost += member.window.spec().length as u64;
                member.model.classify_window(window).ok()?
            };
            self.mean.add(probabilities);
        }
        Some((self.mean.finish(), cost))
    }
}

/// One region's locator: one model, or an ensemble of models trained apart whose outputs are
/// averaged. `class_motors[c]` is the 1-based motor of class `c`, `None` for a `no_fault`
/// class; construction checked that every member has the same classes in the same order and
/// reads the same features over the same length (each keeps its own window because each
/// normalises with its own training statistics).
#[derive(Debug, Clone)]
pub(super) struct LocatorStage {
    pub(super) members: Vec<LocatorMember>,
    pub(super) class_motors: Vec<Option<usize>>,
    /// The members' mean output of the latest run.
    mean: MeanOutput,
}

/// One model of a locator stage with its window.
#[derive(Debug, Clone)]
pub(super) struct LocatorMember {
    pub(super) model: Model,
    pub(super) window: Window,
}

impl LocatorStage {
    /// `members` is not empty and agrees on classes and windows (checked by the builder).
    pub(super) fn new(members: Vec<LocatorMember>, class_motors: Vec<Option<usize>>) -> Self {
        let mean = MeanOutput::new(class_motors.len());
        LocatorStage {
            members,
            class_motors,
            mean,
        }
    }

    /// The stage of a region of one rotor (a quadrotor's, a hexa's rotor on the y axis): no
    /// model and no window, because confirming the region already names the rotor. The
    /// cascade decides on the confirmation itself ([`LocatorStage::is_single`]).
    pub(super) fn single(motor: usize) -> Self {
        LocatorStage {
            members: Vec::new(),
            class_motors: vec![Some(motor)],
            mean: MeanOutput::new(1),
        }
    }

    /// True for a one-rotor region's stage ([`LocatorStage::single`]).
    pub(super) fn is_single(&self) -> bool {
        self.members.is_empty()
    }

    /// The first member, whose metadata speaks for the stage (classes, window, features);
    /// `None` for a one-rotor region, which has no model.
    pub(super) fn model(&self) -> Option<&Model> {
        self.members.first().map(|m| &m.model)
    }

    pub(super) fn push(&mut self, step: &ResidualStep) {
        for member in &mut self.members {
            member.window.push(step);
        }
    }

    pub(super) fn reset(&mut self) {
        for member in &mut self.members {
            member.window.reset();
        }
    }

    pub(super) fn is_full(&self) -> bool {
        self.members.iter().all(|m| m.window.is_full())
    }

    /// Steps until every member's window is full.
    pub(super) fn length(&self) -> usize {
        longest_window(self.members.iter().map(|m| &m.window))
    }

    /// Runs every member on its window and returns the mean of their probabilities with the
    /// LSTM steps that took; `None` while a window is not full or when a member refuses its
    /// input. Never allocates.
    pub(super) fn classify(&mut self) -> Option<(&[f32], u64)> {
        self.mean.clear();
        let mut cost = 0;
        for member in &mut self.members {
            let window = member.window.as_contiguous()?;
            self.mean.add(member.model.classify_window(window).ok()?);
            cost += member.window.spec().length as u64;
        }
        Some((self.mean.finish(), cost))
    }
}

/// Steps until the longest of `windows` is full.
fn longest_window<'a>(windows: impl Iterator<Item = &'a Window>) -> usize {
    windows.map(|w| w.spec().length).max().unwrap_or(0)
}

/// The mean of an ensemble's outputs for one run, in a buffer sized at construction (both
/// stages average their members the same way): `clear`, `add` each member's probabilities,
/// then `finish`.
#[derive(Debug, Clone)]
struct MeanOutput {
    values: Vec<f32>,
    added: usize,
}

impl MeanOutput {
    fn new(classes: usize) -> Self {
        MeanOutput {
            values: vec![0.0; classes],
            added: 0,
        }
    }

    fn clear(&mut self) {
        self.values.fill(0.0);
        self.added = 0;
    }

    fn add(&mut self, probabilities: &[f32]) {
        for (sum, &p) in self.values.iter_mut().zip(probabilities) {
            *sum += p;
        }
        self.added += 1;
    }

    /// The mean of the outputs added since `clear`.
    fn finish(&mut self) -> &[f32] {
        let count = self.added.max(1) as f32;
        for value in &mut self.values {
            *value /= count;
        }
        &self.values
    }
}

/// The latest output of one model, in a buffer sized at construction.
#[derive(Debug, Clone)]
pub(super) struct Probabilities {
    values: Vec<f32>,
    pub(super) len: usize,
    pub(super) time_s: Option<f64>,
}

impl Probabilities {
    pub(super) fn with_capacity(capacity: usize) -> Self {
        Probabilities {
            values: vec![0.0; capacity],
            len: 0,
            time_s: None,
        }
    }

    pub(super) fn store(&mut self, probabilities: &[f32], time_s: f64) {
        let len = probabilities.len().min(self.values.len());
        self.values[..len].copy_from_slice(&probabilities[..len]);
        self.len = len;
        self.time_s = Some(time_s);
    }

    pub(super) fn clear(&mut self) {
        self.len = 0;
        self.time_s = None;
    }

    pub(super) fn as_slice(&self) -> &[f32] {
        &self.values[..self.len]
    }
}

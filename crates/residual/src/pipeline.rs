//! The streaming residual pipeline: validation, ordering, segmentation,
//! per-stream resampling and the combination of both streams into
//! [`ResidualStep`]s on the grid.

use crate::attitude::{Attitude, AttitudeError, wrap_angle};
use crate::commands::{CommandColumns, CommandSample, CommandTracker, MAX_COMMANDS};
use crate::resample::{GridValue, StreamResampler, StreamSample, grid_time};
use crate::ring::FixedRing;
use crate::torque::{TorqueModel, TorqueTracker};
use crate::tracking::TrackingModel;
use crate::{FEATURE_COUNT, Feature, ResidualStep};
use serde::{Deserialize, Serialize};
use thiserror::Error;

/// Highest accepted grid rate. Bounds the setpoint derivative (|Δangle| ≤ π per
/// step) far inside `f32`.
pub const MAX_RATE_HZ: f64 = 1e6;

/// Upper bound on the per-stream grid buffer implied by a configuration.
pub const MAX_BUFFER_GRID_POINTS: usize = 1 << 20;

/// Samples with `|time_s * rate_hz|` above this are rejected as out of range:
/// grid indices stay exact integers in `f64` with consecutive grid times many
/// ulps apart (≈ 22 000 years of timestamps at 50 Hz).
pub const MAX_GRID_INDEX: f64 = (1u64 << 45) as f64;

/// Gyro rates beyond this (rad/s, about 57 000 °/s, far past any MEMS gyro
/// range) are rejected as out of range; keeps every rate feature finite in f32.
pub const MAX_BODY_RATE_RAD_S: f64 = 1e3;

/// A sample of the vehicle's estimated attitude (and optionally its gyro).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct MeasuredSample {
    pub time_s: f64,
    pub attitude: Attitude,
    /// Gyro body rates `[p, q, r]` in FRD, rad/s. Without them the measured
    /// Euler rates are the backward difference of the resampled angles.
    pub body_rates: Option<[f64; 3]>,
}

/// A sample of the attitude controller's setpoint.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct SetpointSample {
    pub time_s: f64,
    pub attitude: Attitude,
    /// Collective thrust setpoint, normalized 0..1 of full thrust, when the source carries it
    /// (PX4 `thrust_body`, MAVLink `ATTITUDE_TARGET.thrust`). Below
    /// [`PipelineConfig::min_thrust`] the vehicle is not flying (disarmed, on the ground, or
    /// idling after landing): the setpoint means nothing and the segment ends.
    #[serde(default)]
    pub thrust: Option<f64>,
}

/// Grid rate and gap tolerance.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct PipelineConfig {
    /// Output grid rate, Hz (default 50).
    pub rate_hz: f64,
    /// Longest tolerated interval between consecutive samples of one stream,
    /// seconds (default 0.1). Must exceed the slowest stream's period.
    pub max_gap_s: f64,
    /// Collective thrust setpoint (0..1) below which the vehicle counts as not flying
    /// (default 0.1: PX4 keeps at least `MPC_THR_MIN` = 0.12 while airborne, and no practical
    /// multirotor hovers below a quarter of full thrust). Setpoints below it are dropped and
    /// end the segment, so a vehicle on the bench or on the ground never reaches the detector.
    pub min_thrust: f64,
}

impl Default for PipelineConfig {
    fn default() -> Self {
        Self {
            rate_hz: 50.0,
            max_gap_s: 0.1,
            min_thrust: 0.1,
        }
    }
}

/// A configuration the pipeline cannot run with.
#[derive(Debug, Clone, Copy, PartialEq, Error)]
pub enum ConfigError {
    #[error("rate_hz must be finite, > 0 and <= {MAX_RATE_HZ} (got {0})")]
    InvalidRate(f64),
    #[error("max_gap_s must be finite and > 0 (got {0})")]
    InvalidMaxGap(f64),
    #[error("min_thrust must be finite and in [0, 1) (got {0})")]
    InvalidMinThrust(f64),
    #[error(
        "rate_hz * max_gap_s needs {needed} buffered grid points, more than {MAX_BUFFER_GRID_POINTS}"
    )]
    BufferTooLarge { needed: f64 },
}

impl PipelineConfig {
    pub fn validate(&self) -> Result<(), ConfigError> {
        if !(self.min_thrust.is_finite() && (0.0..1.0).contains(&self.min_thrust)) {
            return Err(ConfigError::InvalidMinThrust(self.min_thrust));
        }
        self.buffer_capacity().map(|_| ())
    }

    /// Grid points buffered per stream: enough for one stream to run
    /// `4 × max_gap_s` (plus slack) ahead of the other before the lagging one
    /// is declared gapped.
    pub fn buffer_capacity(&self) -> Result<usize, ConfigError> {
        if !(self.rate_hz.is_finite() && self.rate_hz > 0.0 && self.rate_hz <= MAX_RATE_HZ) {
            return Err(ConfigError::InvalidRate(self.rate_hz));
        }
        if !(self.max_gap_s.is_finite() && self.max_gap_s > 0.0) {
            return Err(ConfigError::InvalidMaxGap(self.max_gap_s));
        }
        let needed = (self.max_gap_s * self.rate_hz * 4.0).ceil() + 8.0;
        if needed > MAX_BUFFER_GRID_POINTS as f64 {
            return Err(ConfigError::BufferTooLarge { needed });
        }
        Ok(needed as usize)
    }
}

/// Which input stream.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub enum Stream {
    Measured,
    Setpoint,
}

impl Stream {
    fn slot(self) -> usize {
        match self {
            Stream::Measured => 0,
            Stream::Setpoint => 1,
        }
    }

    fn other(self) -> Stream {
        match self {
            Stream::Measured => Stream::Setpoint,
            Stream::Setpoint => Stream::Measured,
        }
    }
}

/// Why a segment ended.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub enum ResetReason {
    /// `stream` had no sample for `gap_s` > `max_gap_s` (either measured
    /// between its own samples, or by the other stream running so far ahead
    /// that the buffer overflowed).
    Gap { stream: Stream, gap_s: f64 },
    /// `stream`'s clock went back by `by_s` ≥ `max_gap_s` (autopilot reboot).
    ClockWentBack { stream: Stream, by_s: f64 },
    /// A NaN or infinite time, angle or rate.
    NonFinite { stream: Stream },
    /// A quaternion with zero or near-zero norm.
    InvalidQuaternion { stream: Stream },
    /// A finite but unusable value: a time beyond [`MAX_GRID_INDEX`] grid
    /// steps or a gyro rate beyond [`MAX_BODY_RATE_RAD_S`].
    OutOfRange { stream: Stream },
    /// The collective thrust setpoint fell below [`PipelineConfig::min_thrust`]: the vehicle
    /// is not flying. Steps resume with the first setpoint above it.
    NotFlying { thrust: f64 },
}

/// What [`ResidualPipeline::poll`] hands out.
// A step carries its command columns inline: boxing them would allocate on every step, and
// events live in a ring sized at construction.
#[allow(clippy::large_enum_variant)]
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub enum PipelineEvent {
    Step(ResidualStep),
    /// The current segment ended; consumers must reset their windows.
    SegmentReset {
        time_s: f64,
        reason: ResetReason,
    },
}

/// Running totals, for diagnostics. Never reset by [`ResidualPipeline::reset`].
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct Counters {
    /// Measured samples pushed (all of them, valid or not).
    pub measured_samples: u64,
    /// Setpoint samples pushed (all of them, valid or not).
    pub setpoint_samples: u64,
    /// Steps emitted.
    pub steps: u64,
    /// SegmentReset events emitted (one per segment that produced steps).
    pub resets: u64,
    /// Samples dropped for repeating their stream's previous timestamp.
    pub duplicates: u64,
    /// Samples dropped for arriving less than `max_gap_s` late (reordering).
    pub out_of_order: u64,
    /// Samples rejected for non-finite, out-of-range or degenerate values.
    pub invalid: u64,
    /// Timestamps that went back by `max_gap_s` or more.
    pub clock_jumps: u64,
    /// Gaps detected (each ended a segment).
    pub gaps: u64,
    /// Events overwritten because `poll` was not called often enough.
    pub events_dropped: u64,
    /// Setpoints dropped because their thrust said the vehicle was not flying.
    pub not_flying: u64,
    /// Motor-command samples pushed (all of them, valid or not).
    #[serde(default)]
    pub command_samples: u64,
    /// Command samples rejected (a non-finite time or command, or one outside the normalised
    /// range); each also drops the held commands.
    #[serde(default)]
    pub invalid_commands: u64,
    /// Steps emitted with command columns.
    #[serde(default)]
    pub command_steps: u64,
}

#[derive(Debug, Clone)]
struct StreamState {
    resampler: StreamResampler,
    /// This stream's grid values waiting for the other stream's.
    pending: FixedRing<GridValue>,
    /// Latest accepted timestamp; survives resets caused by bad values so that
    /// duplicates and reordering are still recognised afterwards.
    last_time: Option<f64>,
}

/// The one residual pipeline. See the crate documentation for the design.
#[derive(Debug, Clone)]
pub struct ResidualPipeline {
    config: PipelineConfig,
    streams: [StreamState; 2],
    events: FixedRing<PipelineEvent>,
    counters: Counters,
    /// Whether a step was emitted since the last SegmentReset (or the start).
    segment_has_steps: bool,
    /// The online fit of what the controller's tracking explains (the innovation columns).
    tracking: TrackingModel,
    /// The held motor commands (the command columns).
    commands: CommandTracker,
    /// The torque-mismatch columns' filters and the airframe's torque model, if given.
    torque: TorqueTracker,
}

/// Whether a setpoint's thrust says the vehicle is not flying. A non-finite thrust is not
/// evidence either way (the attitude carries the sample's validity).
fn not_flying(thrust: Option<f64>, min_thrust: f64) -> Option<f64> {
    thrust.filter(|t| t.is_finite() && *t < min_thrust)
}

/// Why a sample was rejected before it reached the resampler.
fn reject_reason(error: AttitudeError, stream: Stream) -> ResetReason {
    match error {
        AttitudeError::NonFinite => ResetReason::NonFinite { stream },
        AttitudeError::ZeroNorm => ResetReason::InvalidQuaternion { stream },
    }
}

impl ResidualPipeline {
    /// Validate `config` and allocate every buffer the pipeline will ever use.
    pub fn new(config: PipelineConfig) -> Result<Self, ConfigError> {
        config.validate()?;
        let capacity = config.buffer_capacity()?;
        let stream = StreamState {
            resampler: StreamResampler::new(config.rate_hz),
            pending: FixedRing::new(capacity, GridValue::default()),
            last_time: None,
        };
        let filler = PipelineEvent::Step(ResidualStep::new(0.0, [0.0; FEATURE_COUNT]));
        Ok(Self {
            config,
            streams: [stream.clone(), stream],
            // One push yields at most one grid value per buffer slot plus a
            // reset, so this never overflows when polled after every push.
            events: FixedRing::new(capacity + 4, filler),
            counters: Counters::default(),
            segment_has_steps: false,
            tracking: TrackingModel::new(config.rate_hz),
            commands: CommandTracker::new(config.rate_hz),
            torque: TorqueTracker::new(config.rate_hz),
        })
    }

    /// Gives the pipeline the airframe's torque model, so that steps with commands carry the
    /// torque-mismatch columns ([`crate::torque`]); without one they are 0.
    pub fn set_torque_model(&mut self, model: Option<TorqueModel>) {
        self.torque.set_model(model);
    }

    /// The torque model given with [`ResidualPipeline::set_torque_model`].
    pub fn torque_model(&self) -> Option<&TorqueModel> {
        self.torque.model()
    }

    pub fn config(&self) -> &PipelineConfig {
        &self.config
    }

    /// Feed one measured-attitude sample. Without `body_rates` the measured
    /// Euler rates fall back to the backward difference of the resampled
    /// measured angles.
    pub fn push_measured(&mut self, sample: &MeasuredSample) {
        self.counters.measured_samples += 1;
        self.push(
            Stream::Measured,
            sample.time_s,
            &sample.attitude,
            sample.body_rates,
        );
    }

    /// Feed one attitude-setpoint sample.
    pub fn push_setpoint(&mut self, sample: &SetpointSample) {
        self.counters.setpoint_samples += 1;
        if let Some(thrust) = not_flying(sample.thrust, self.config.min_thrust) {
            self.counters.not_flying += 1;
            let when = if sample.time_s.is_finite() {
                sample.time_s
            } else {
                self.latest_time()
            };
            // Emits once per segment; later idle setpoints find nothing left to end. The
            // measured stream keeps its clock, so take-off resumes without a false gap.
            self.end_segment(when, ResetReason::NotFlying { thrust });
            return;
        }
        self.push(Stream::Setpoint, sample.time_s, &sample.attitude, None);
    }

    /// Feed one motor-command sample (same clock as the attitude streams). Optional: steps
    /// carry command columns only while commands arrive (see [`crate::commands`]). A bad
    /// sample is counted and drops the held commands; it never ends a segment.
    pub fn push_commands(&mut self, sample: &CommandSample) {
        self.counters.command_samples += 1;
        if !self.commands.push(sample) {
            self.counters.invalid_commands += 1;
        }
    }

    /// Drain events made computable by the pushes so far (call in a loop until
    /// `None`, ideally after every push). Never allocates.
    pub fn poll(&mut self) -> Option<PipelineEvent> {
        self.events.pop_front()
    }

    pub fn counters(&self) -> &Counters {
        &self.counters
    }

    /// Back to the freshly constructed state (pending events discarded, no
    /// event emitted); counters are kept.
    pub fn reset(&mut self) {
        for stream in &mut self.streams {
            stream.resampler.clear();
            stream.pending.clear();
            stream.last_time = None;
        }
        self.events.clear();
        self.segment_has_steps = false;
        self.tracking.clear();
        self.commands.clear();
        self.torque.clear();
    }

    fn validate(
        &self,
        stream: Stream,
        time_s: f64,
        attitude: &Attitude,
        body_rates: Option<[f64; 3]>,
    ) -> Result<StreamSample, ResetReason> {
        if !time_s.is_finite() {
            return Err(ResetReason::NonFinite { stream });
        }
        if (time_s * self.config.rate_hz).abs() > MAX_GRID_INDEX {
            return Err(ResetReason::OutOfRange { stream });
        }
        let attitude = attitude
            .to_unit_quaternion()
            .map_err(|e| reject_reason(e, stream))?;
        if let Some(rates) = body_rates {
            if rates.iter().any(|r| !r.is_finite()) {
                return Err(ResetReason::NonFinite { stream });
            }
            if rates.iter().any(|r| r.abs() > MAX_BODY_RATE_RAD_S) {
                return Err(ResetReason::OutOfRange { stream });
            }
        }
        Ok(StreamSample {
            time_s,
            attitude,
            body_rates,
        })
    }

    fn push(
        &mut self,
        stream: Stream,
        time_s: f64,
        attitude: &Attitude,
        body_rates: Option<[f64; 3]>,
    ) {
        let sample = match self.validate(stream, time_s, attitude, body_rates) {
            Ok(sample) => sample,
            Err(reason) => {
                self.counters.invalid += 1;
                let when = if time_s.is_finite() {
                    time_s
                } else {
                    self.latest_time()
                };
                self.end_segment(when, reason);
                return;
            }
        };
        let max_gap = self.config.max_gap_s;
        let state = &self.streams[stream.slot()];
        if let Some(last) = state.last_time {
            if time_s == last {
                self.counters.duplicates += 1;
                return;
            }
            if time_s < last {
                let by_s = last - time_s;
                if by_s < max_gap {
                    self.counters.out_of_order += 1;
                    return;
                }
                self.counters.clock_jumps += 1;
                self.end_segment(time_s, ResetReason::ClockWentBack { stream, by_s });
                // Both streams come from the same (rebooted) clock: the other
                // stream's old timestamps must not make its first new sample
                // look like a second clock jump.
                self.streams[stream.other().slot()].last_time = None;
            } else if let Some(previous) = state.resampler.previous_time() {
                let gap_s = time_s - previous;
                if gap_s > max_gap {
                    self.counters.gaps += 1;
                    self.end_segment(time_s, ResetReason::Gap { stream, gap_s });
                }
            }
        }
        self.streams[stream.slot()].last_time = Some(time_s);
        self.accept(stream, sample);
    }

    /// Resample an accepted sample into this stream's pending grid values and
    /// combine whatever both streams now share.
    fn accept(&mut self, stream: Stream, sample: StreamSample) {
        let (this, other) = (stream.slot(), stream.other().slot());
        while let Some(value) = self.streams[this].resampler.produce_next(&sample) {
            if self.streams[this].pending.is_full() {
                if let Some(other_time) = self.streams[other].resampler.previous_time() {
                    // The other stream is so far behind that it cannot catch
                    // up without a gap of its own: end the segment now rather
                    // than leave a hole in it. This sample starts the next one.
                    self.counters.gaps += 1;
                    let gap_s = sample.time_s - other_time;
                    let reason = ResetReason::Gap {
                        stream: stream.other(),
                        gap_s,
                    };
                    self.end_segment(sample.time_s, reason);
                    break;
                }
                // The other stream has not started: our oldest value could
                // only ever be matched by a sample older than any it will
                // send first, so it is simply discarded.
                self.streams[this].pending.pop_front();
            }
            // Cannot fail: a slot was freed above if the ring was full.
            let _ = self.streams[this].pending.push_back(value);
            if !self.combine_or_end(sample.time_s) {
                return;
            }
        }
        self.streams[this].resampler.commit(sample);
        // A stream's first sample fixes where it starts: the other stream's
        // pending values before that point are now unreachable, and must not
        // linger to fill its buffer.
        self.combine_or_end(sample.time_s);
    }

    /// [`Self::combine`], ending the segment if a step came out non-finite.
    /// Returns whether the segment goes on.
    fn combine_or_end(&mut self, time_s: f64) -> bool {
        match self.combine() {
            Ok(()) => true,
            Err(reason) => {
                self.counters.invalid += 1;
                self.end_segment(time_s, reason);
                false
            }
        }
    }

    /// Pair up pending grid values with equal indices into steps and discard
    /// those the other stream can no longer reach.
    fn combine(&mut self) -> Result<(), ResetReason> {
        loop {
            let measured = self.streams[0].pending.front().copied();
            let setpoint = self.streams[1].pending.front().copied();
            match (measured, setpoint) {
                (Some(m), Some(s)) => {
                    if m.index < s.index {
                        self.streams[0].pending.pop_front();
                    } else if s.index < m.index {
                        self.streams[1].pending.pop_front();
                    } else {
                        self.streams[0].pending.pop_front();
                        self.streams[1].pending.pop_front();
                        let step = self.build_step(&m, &s)?;
                        self.counters.steps += 1;
                        self.segment_has_steps = true;
                        self.emit(PipelineEvent::Step(step));
                    }
                }
                (Some(m), None) => {
                    if !self.unreachable_by(1, m.index) {
                        return Ok(());
                    }
                    self.streams[0].pending.pop_front();
                }
                (None, Some(s)) => {
                    if !self.unreachable_by(0, s.index) {
                        return Ok(());
                    }
                    self.streams[1].pending.pop_front();
                }
                (None, None) => return Ok(()),
            }
        }
    }

    fn unreachable_by(&self, slot: usize, index: i64) -> bool {
        self.streams[slot]
            .resampler
            .next_index()
            .is_some_and(|next| index < next)
    }

    fn build_step(
        &mut self,
        measured: &GridValue,
        setpoint: &GridValue,
    ) -> Result<ResidualStep, ResetReason> {
        let mut features = [0.0f32; FEATURE_COUNT];
        let mut residuals = [0.0; 3];
        for axis in 0..3 {
            residuals[axis] = wrap_angle(setpoint.angles[axis] - measured.angles[axis]);
            features[axis] = residuals[axis] as f32;
            features[axis + 3] = (setpoint.rates[axis] - measured.rates[axis]) as f32;
            features[axis + 6] = setpoint.rates[axis] as f32;
        }
        let innovations = self.tracking.step(residuals, setpoint.rates);
        for (axis, innovation) in innovations.iter().enumerate() {
            features[Feature::RollInnovation.column() + axis] = *innovation as f32;
        }
        features[Feature::RollSetpoint.column()] = wrap_angle(setpoint.angles[0]) as f32;
        features[Feature::PitchSetpoint.column()] = wrap_angle(setpoint.angles[1]) as f32;
        // The input bounds make this unreachable; it is the last line of
        // defence for the promise that every step is finite.
        if features.iter().any(|f| !f.is_finite()) {
            return Err(ResetReason::NonFinite {
                stream: Stream::Measured,
            });
        }
        let time_s = grid_time(measured.index, self.config.rate_hz);
        let mut commands: CommandColumns = self.commands.columns_at(time_s, self.config.max_gap_s);
        if self.torque.model().is_some() {
            let mut held = [0.0f32; MAX_COMMANDS];
            let n = commands.commands_into(&mut held);
            (commands.torque_mismatch, commands.torque_innovation) =
                self.torque
                    .step(&held[..n], measured.angles, measured.rates);
        }
        if commands.count > 0 {
            self.counters.command_steps += 1;
        }
        Ok(ResidualStep {
            time_s,
            features,
            commands,
        })
    }

    fn emit(&mut self, event: PipelineEvent) {
        if let Err(event) = self.events.push_back(event) {
            self.events.pop_front();
            self.counters.events_dropped += 1;
            let _ = self.events.push_back(event);
        }
    }

    /// End the current segment, then forget both streams' resampling state.
    /// SegmentReset is emitted only if steps went out since the last one:
    /// that is exactly when a consumer holds steps it must discard, and it
    /// keeps one outage (say a run of bad samples while the other stream is
    /// still arriving) from producing a burst of resets.
    fn end_segment(&mut self, time_s: f64, reason: ResetReason) {
        if self.segment_has_steps {
            self.segment_has_steps = false;
            self.counters.resets += 1;
            self.emit(PipelineEvent::SegmentReset { time_s, reason });
        }
        for stream in &mut self.streams {
            stream.resampler.clear();
            stream.pending.clear();
        }
        self.tracking.break_history();
        self.commands.break_history();
        self.torque.break_history();
    }

    fn latest_time(&self) -> f64 {
        self.streams
            .iter()
            .filter_map(|s| s.last_time)
            .reduce(f64::max)
            .unwrap_or(0.0)
    }
}

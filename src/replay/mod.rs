//! Flight-log replay: a recorded flight through the same [`Monitor`] the daemon runs, with a
//! summary, the paper's Figure 18 plot and an annotated MCAP of what the detector saw.
//!
//! # One pipeline, the log's clock
//!
//! A replay is only evidence about the live system if it *is* the live system minus the radio.
//! So there is no replay detector: a log becomes the same [`Sample`](crate::feed::Sample) stream a live link
//! delivers ([`flight_samples`]), merged by time exactly like the simulator's in-memory flights
//! ([`crate::feed::merge`]), and is pushed through a clone of the daemon's [`Monitor`] sample
//! by sample, polling after every push ([`replay`]). Every time reported is a grid time on the
//! log's own vehicle clock, because the monitor never reads a clock; a replay therefore runs
//! as fast as the CPU allows and still reproduces the live decisions and their times. A sim
//! flight written to MCAP and replayed gives the decisions that
//! [`crate::eval`] gets from feeding the flight in memory (`tests/replay_sim.rs` checks this).
//!
//! # What a log has to have
//!
//! Attitude and attitude setpoint; body rates are used when present, otherwise the residual
//! pipeline differences the angles. The conversion takes what each record carries (quaternion
//! if present, else Euler angles) and adds only one thing: an Euler setpoint without yaw
//! (MAVLink `NAV_CONTROLLER_OUTPUT`) gets the measured yaw at its time, so its yaw residual is
//! zero instead of undefined. A file that is a valid log but lacks attitude or setpoints is
//! *read but unusable* ([`FileStatus::Unusable`], with [`rotorfdi_flightlog::FlightData::missing`]'s
//! sentence naming what it does have); only a file that cannot be read at all is an error.
//!
//! # Outputs
//!
//! * [`ReplayEvent`]: the daemon's detector events, same tags and fields, vehicle times only.
//! * [`FileSummary`]: formats, sources, measured sample rates, gaps and resets, detections, the
//!   log's own fault markers (RflyMAD's `rfly_ctrl_lxl`, our simulator's fault events) and the
//!   residual jump at each: mean |roll| and |pitch| residual in the second before against the
//!   second after, the quickest check that a marker and the residual agree.
//! * [`plot_png`]: three residual panels, the region model's top class with the locator's motor,
//!   and vertical lines at truth and decisions (Figure 18 of the paper).
//! * [`write_annotated`]: residuals, class probabilities, flags and events as JSON channels on the
//!   vehicle clock, for Foxglove beside the original file.
//!
//! The loop records one fixed-size [`StepRecord`] per grid step and appends model outputs to
//! two flat tables, so apart from amortised vector growth it allocates only when the detector
//! decides; everything expensive (plots, JSON) happens after it.

mod airframe;
mod annotate;
mod engine;
mod events;
mod input;
#[cfg(feature = "plot")]
mod plot;
mod plot_options;
mod summary;

pub use annotate::{
    EVENTS_TOPIC, FDI_TOPIC, LOCATOR_TOPIC, REGION_TOPIC, RESIDUAL_TOPIC, write_annotated,
};
pub use engine::{LocatorOutput, ModelOutput, Replay, ReplayCounters, StepRecord, Trace, replay};
pub use events::ReplayEvent;
pub use input::{
    ALLOCATED_SETPOINTS, CommandsUsed, FlightSamples, InputStats, MIN_OUTPUT_RATE_HZ, StreamStats,
    flight_samples, flight_samples_with_commands, median_rate_hz,
};
#[cfg(feature = "plot")]
pub use plot::plot_png;
pub use plot_options::PlotOptions;
pub use summary::{
    DetectedFault, FileStatus, FileSummary, MARKER_WINDOW_S, MarkerSummary, ResetNote,
    marker_motor, mean_abs_roll_pitch_deg,
};

use rotorfdi_flightlog::{FlightData, LogError, read_flight};
use rotorfdi_sim::import::Verdict;

pub use airframe::{AirframeCheck, check_flight};

/// Without the `plot` feature (the lean daemon build) there is no figure to draw: the reason,
/// never an empty file.
#[cfg(not(feature = "plot"))]
pub fn plot_png(
    _path: &std::path::Path,
    _replay: &Replay,
    _markers: &[MarkerSummary],
    _options: &PlotOptions,
) -> Result<(), ReplayError> {
    Err(ReplayError::Plot(
        "this rotorfdi was built without the `plot` feature (rebuild with default features)"
            .to_owned(),
    ))
}

use crate::Monitor;

/// What can go wrong producing a replay's outputs.
#[derive(Debug, thiserror::Error)]
pub enum ReplayError {
    /// Reading the log, or writing the annotated MCAP, failed.
    #[error(transparent)]
    Log(#[from] LogError),
    /// Drawing or encoding the plot failed.
    #[error("plot failed: {0}")]
    Plot(String),
    /// An event could not be turned into JSON.
    #[error("JSON encoding failed: {0}")]
    Json(String),
}

/// One file, read and (when usable) replayed.
#[derive(Debug, Clone)]
pub struct FileReplay {
    /// What the reader found.
    pub flight: FlightData,
    /// The conversion's counts (zero for an unusable file).
    pub input: InputStats,
    /// The replay, `None` when the file lacks attitude or setpoints.
    pub replay: Option<Replay>,
    /// The summary of all of it.
    pub summary: FileSummary,
}

/// How a replay treats a log whose vehicle is not the weights' airframe.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct ReplayOptions {
    /// Replay a log even when it describes another vehicle than the weights' airframe. Its
    /// flags then name rotors of the wrong vehicle; the summary and a warning say so.
    pub force_airframe: bool,
}

/// Reads a log from its bytes and replays it through a copy of `monitor`. `name` is how the
/// summary refers to the file. An error means the file could not be read at all; a readable
/// file without attitude or setpoints comes back with `replay: None` and an
/// [`FileStatus::Unusable`] summary, one that describes another vehicle than the monitor's
/// airframe with `replay: None` and [`FileStatus::Refused`] (unless `options` force it).
pub fn replay_bytes(
    name: &str,
    bytes: &[u8],
    monitor: &Monitor,
    options: ReplayOptions,
) -> Result<FileReplay, LogError> {
    let flight = read_flight(bytes)?;
    Ok(replay_flight(name, flight, monitor, options))
}

/// [`replay_bytes`] for a log already read.
pub fn replay_flight(
    name: &str,
    flight: FlightData,
    monitor: &Monitor,
    options: ReplayOptions,
) -> FileReplay {
    let unreplayed = |flight: FlightData, summary: FileSummary| FileReplay {
        flight,
        input: InputStats::default(),
        replay: None,
        summary,
    };
    if flight.missing().is_some() {
        let summary = FileSummary::of_flight(name, &flight, None, None);
        return unreplayed(flight, summary);
    }
    let check = airframe::check_flight(monitor, &flight);
    if let (Verdict::Mismatch { reason }, false) = (&check.verdict, options.force_airframe) {
        let mut summary = FileSummary::of_flight(name, &flight, None, None);
        summary.status = FileStatus::Refused {
            reason: format!("{reason}; its flags would name the wrong rotors"),
        };
        summary.airframe_check = Some(check.note);
        return unreplayed(flight, summary);
    }
    // Commands only where a set or the severity estimate reads them (an attitude-only set
    // decides exactly as without them).
    let converted = if monitor.reads_commands() {
        // The setpoints are allocated through the weights' airframe, so only for a log whose
        // vehicle was checked to be it: a quad's setpoints through a 16-rotor's mix would be
        // sixteen commands of nothing (an output stream cannot make that mistake: four outputs
        // do not map onto sixteen rotors).
        let matched = matches!(check.verdict, Verdict::Match { .. });
        let mix = monitor.airframe().filter(|_| matched).map(|a| {
            rotorfdi_sim::Px4Mix::from_effectiveness(&rotorfdi_sim::Effectiveness::from_airframe(a))
        });
        flight_samples_with_commands(
            &flight,
            monitor.output_map(),
            mix.as_ref(),
            monitor.detector().partition().rotor_count,
        )
    } else {
        flight_samples(&flight)
    };
    // The log's own thrust curve, where it has one, as the daemon asks the vehicle for it;
    // commands allocated from the setpoints are thrust shares already.
    let logged_curve = if converted.commands.thrust_space {
        Some(0.0)
    } else {
        crate::detector::thrust_curve_of(&flight.parameters)
    };
    let result = match logged_curve {
        Some(expo) => {
            let mut monitor = monitor.clone();
            monitor.set_thrust_expo(expo);
            replay(&monitor, &converted.samples)
        }
        None => replay(monitor, &converted.samples),
    };
    let mut summary = FileSummary::of_flight(name, &flight, Some(&converted.stats), Some(&result));
    summary
        .commands_source
        .clone_from(&converted.commands.source);
    if let Some(warning) = check.warning {
        summary.warnings.push(warning);
    }
    summary.airframe_check = Some(check.note);
    FileReplay {
        flight,
        input: converted.stats,
        replay: Some(result),
        summary,
    }
}

//! The fault detector: a region → locator cascade of LSTM classifiers with voting and a latch,
//! free of I/O, fed through one [`Monitor`] by every front end.
//!
//! # The cascade
//!
//! A rotor failure on a redundant multirotor first shows up as the attitude residual
//! (setpoint − measured) of the part of the airframe that lost thrust. The airframe's rotors are
//! grouped into regions by the signs of their roll and pitch moments ([`Partition`]); a fault
//! anywhere in one region pushes the residual the same way, so a *region* model can tell the
//! region apart from "no fault" well, while telling rotors inside a region apart takes a
//! specialist. [`Detector`] therefore runs two stages on sliding windows of residual steps:
//!
//! 1. The region model runs on its window (130 steps at 50 Hz for the paper's models) every
//!    `region_every`-th step. A run whose top class is a region with probability at least
//!    `region_confidence` is a *vote* for that region. `region_consecutive` consecutive votes
//!    for the same region *confirm* it. With `region_stream_spacing` k > 0 a "run" reads
//!    [`StaggeredStreams`](rotorfdi_lstm::StaggeredStreams) instead of re-running the window: a
//!    zero-state stream starts every k steps and each step is classified by the stream that has
//!    seen 130 to 129 + k steps, for ⌈(129 + k) / k⌉ LSTM steps per step instead of 130 (the
//!    shipped k = 26: 6 steps; measured on `rotorfdi eval` to decide as well as the window).
//! 2. From the confirming step on, that region's locator runs on its own window (150 steps)
//!    every step. A run whose top motor has probability at least `locator_confidence` votes for
//!    it; `locator_consecutive` consecutive votes decide the motor. Optionally
//!    (`locator_steady_consecutive` > 0, off in the shipped thresholds) a longer run of runs whose
//!    top motor is the same with the lower `locator_steady_confidence` decides too: a trade of
//!    accuracy for latency, since what such a locator hesitates over is nearly always the failed
//!    rotor's coaxial partner. If no motor is decided within
//!    `locator_max_wait_steps` runs, `locator_undecided` says what follows
//!    ([`LocatorUndecided`]): by default the motor with the highest mean probability over those
//!    runs is taken (once a region is confirmed a fault is believed, and a flight controller
//!    told "a rotor in the front-right failed, not sure which" cannot reallocate, so the best
//!    available answer beats none); with `release` the region is let go without a flag
//!    ([`DetectorEvent::RegionReleased`]) and region votes start afresh. A locator that cannot
//!    name a motor is then evidence against the fault: a false confirmation costs nothing, and
//!    a real failure is confirmed again and located a little later, on windows that hold more
//!    of it (on `rotorfdi eval` this turned wrong guesses into right answers and removed a
//!    false flag, see the README).
//!
//!    A region's locator may be an *ensemble*: several models trained apart (other flights,
//!    other seeds) on the same classes and window, each with its own window buffer (each
//!    normalises with its own statistics). Every run classifies with all of them and votes on
//!    the mean of their probabilities. Models trained on different flights make different
//!    mistakes on the top/bottom rotor pairs the locators confuse, and the mean is steadier
//!    from step to step than either, so it can be trusted with fewer consecutive votes (see
//!    the README for the measured effect). Members load from `locator-rN-2.safetensors`,
//!    `-3`, … beside `locator-rN.safetensors` ([`Detector::load_dir`]).
//!
//!    With `locator_lead_votes` n > 0 the locator of the region being voted for starts n region
//!    runs before the run that would confirm it, and its votes (and probability sums) from those
//!    runs count once the region is confirmed, so the motor can be decided on the confirming
//!    step. Nothing is decided before the confirmation, so a false alarm still takes
//!    `region_consecutive` region votes; lead evidence is dropped when the run of region votes
//!    breaks or switches region. The locator's runs overlap the region's instead of following
//!    them: on `rotorfdi eval` this cut the median latency by 70 ms at unchanged accuracy.
//!
//! The decision sets the rotor's flag in [`FaultFlags`] (the paper's boolean vector `f`, one
//! bit per rotor) and is reported once, as a [`FaultDecision`] with the probabilities it rested
//! on and three times: the first vote of the confirming run (*first evidence*), the region
//! confirmation, and the decision. Evaluation reads model latency from the first, voting and
//! location latency from the others. Once confirmed, the region model no longer runs: the
//! locator stage is committed until it decides, releases the region or the windows restart.
//!
//! # Why votes
//!
//! A single window's probabilities flicker: a gust, an aggressive manoeuvre or a setpoint step
//! can look like a fault for a few steps. A false alarm is expensive, because the allocator
//! then stops using a healthy rotor. Requiring several consecutive confident votes costs a
//! fixed, known latency (four extra steps, 80 ms, for five votes at 50 Hz) and removes the
//! isolated spikes; the confidence threshold drops ambiguous outputs. Any non-vote (another
//! region, "no fault", too little confidence) breaks a run, so the evidence has to be
//! continuous. With `region_every > 1` the votes counted are consecutive *runs*, the steps in
//! between neither add nor break. The thresholds are [`DetectorConfig`] fields whose defaults
//! are provisional, to be tuned from evaluation data.
//!
//! # Why latch
//!
//! The models are trained on the vehicle flying with all rotors until one fails. After the
//! failure the controller reallocates and the residuals enter a regime no model has seen, so
//! any further decision would be a guess; and the allocator's reconfiguration is a one-way step
//! that must not flicker with the classifier. So after one decision the detector latches: flags
//! stay set, nothing is classified, and only an explicit [`Detector::reset`] (an operator or
//! ground-station action, or the start of a new evaluation run) clears them. A segment reset
//! does not: a telemetry gap does not repair a motor.
//!
//! # Windows and readiness
//!
//! Every model owns a [`Window`](rotorfdi_residual::Window) specified by its metadata (length,
//! features by name, normalisation), and every residual step is pushed into all of them. A
//! window is only meaningful if its steps are contiguous, so a
//! [`PipelineEvent::SegmentReset`](rotorfdi_residual::PipelineEvent) (gap, clock jump, bad
//! sample) empties all windows and forgets all votes, including a confirmed region still being
//! located: evidence is never combined across a gap. Until *every* window is full again the
//! status is [`DetectorStatus::NoData`] and nothing is classified, since the models were
//! trained on full windows only. One readiness for all stages costs, after each reset, the
//! difference between the longest and the region window (20 steps for the paper's models), and
//! buys a status that means the same for both stages and a confirmed region that never waits
//! for a locator window. The step that fills the last window emits
//! [`DetectorEvent::Ready`] and is classified at once.
//!
//! # Two model sets: attitude only, and with the motor commands
//!
//! A [`Monitor`] may carry a second cascade whose models also read the motor commands
//! ([`Monitor::with_commands`]; `weights/commands/` for the shipped set). Which one decides is
//! chosen per step by what the stream delivers, never by configuration: the commands set sees
//! only steps whose commands cover every rotor and restarts its windows on any other step, so
//! none of its windows mixes steps with and without commands. The commands set decides once its
//! windows are full, the attitude set otherwise, and [`MonitorEvent::InputsChanged`] reports
//! every switch. Once a set has decided, the monitor latches on it. Both sets are built for the
//! same airframe, regions and grid rate, checked when the second is added.
//!
//! Only the deciding set runs its models. The attitude set on standby still pushes every step
//! into its windows (nanoseconds), so when the commands stop it restarts its region streams
//! over the rows its windows hold (one burst, once per switch: 130 rows through six streams,
//! 780 LSTM steps or about 1 ms for the shipped region model) and votes from the step it takes
//! over: the with-commands path costs one cascade, not two, and the hand-over loses no window.
//!
//! # The torque balance beside the cascade
//!
//! With commands and the airframe, a set's thresholds may switch on a [`TorqueBalanceCheck`]
//! (`torque_balance` in its `detector.json`): Newton's balance of the torque the commands ask
//! for against the torque that turned the body, a rule of physics rather than a model. It
//! does two things the windows cannot. It *decides* a rotor the cascade never flagged (a stop
//! hidden in a stick slam stays a torque deficit for the rest of the flight, long after the
//! transient the models read has passed; [`DecisionBasis::TorqueBalance`]), and it *holds* a
//! cascade decision whose rotor the balance does not show as losing torque
//! (`confirm_lost_share`), taking it back after `confirm_within_s` if it never does: what the
//! models read as a failure in a manoeuvre shaped unlike their training is rarely a lost
//! rotor's torque. While a decision is held, [`Monitor::flags`] shows the flags before it.
//!
//! # The injected clock, one path for every front end
//!
//! The detector never reads a clock. Every time it reports is the time of a residual step,
//! which the pipeline places on the grid `k / rate_hz` of the *samples'* timestamps, i.e. the
//! vehicle's clock. Time is injected through the data, so a replay of a log reproduces the
//! decisions and times of the live run bit for bit, at whatever speed it is replayed; tests are
//! deterministic; and the latencies measured in evaluation are vehicle time, not the time a
//! laptop took. That is also why [`Monitor`] exists: the live daemon, log replay and the
//! evaluation harness all build a [`Monitor`] (pipeline plus detector, with the model rate
//! checked against the grid rate), push samples, and poll events. There is no second way to
//! run the detector that could drift from the first.
//!
//! # Real-time behaviour
//!
//! Windows, model buffers and probability buffers are allocated at construction; an update
//! returns its events in a fixed-size inline [`DetectorEvents`], so the 50 Hz loop does not
//! allocate except to build the one [`FaultDecision`]. Nothing panics on bad input: a step with
//! a non-finite value (which the pipeline never emits, but another producer might) restarts the
//! windows like a segment reset, and a model output with a non-finite probability is no
//! evidence either way. Construction is where the strictness is: the region model, the
//! locators, the partition and the airframe must agree exactly ([`Detector::new`],
//! [`Detector::load_dir`]), so a model set trained for another vehicle is refused before
//! flight rather than naming a wrong motor during it.
//!
//! [`Partition`]: rotorfdi_sim::Partition

mod balance;
mod build;
mod cascade;
mod config;
mod error;
mod events;
mod files;
mod flags;
mod monitor;
mod severity;
mod shipped;
mod stages;
mod votes;

pub use balance::{BalanceDecision, BalanceReading, TorqueBalanceCheck, TorqueBalanceConfig};
pub use cascade::Detector;
pub use config::{DetectorConfig, LocatorUndecided};
pub use error::DetectorError;
pub use events::{
    DecisionBasis, DetectorCounters, DetectorEvent, DetectorEvents, DetectorStatus, FaultDecision,
    MAX_EVENTS_PER_UPDATE, SeverityEstimate,
};
pub use files::{
    REGION_FILE, locator_file_name, locator_member_file_name, region_member_file_name,
};
pub use flags::{FaultFlags, MAX_ROTORS};
pub use monitor::{InputSet, Monitor, MonitorCounters, MonitorEvent};
pub use severity::{
    BASELINE_S, SEVERITY_SETTLE_S, SEVERITY_STEPS, SeverityEstimator, THRUST_CURVE_PARAMETERS,
    thrust_curve_of,
};
pub use shipped::{
    COMMANDS_DIR, THRESHOLDS_FILE, load_attitude_monitor, load_monitor, shipped_config,
};

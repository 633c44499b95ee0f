//! One file's replay in a few numbers: what was read, what was found, how the residual moved
//! at each recorded fault.

use rotorfdi_flightlog::{FaultMarker, FlightData};
use rotorfdi_residual::Feature;
use serde::{Deserialize, Serialize};

use super::engine::{Replay, ReplayCounters, StepRecord};
use super::events::ReplayEvent;
use super::input::InputStats;
use crate::feed::seconds;

/// How long before and after a fault marker the residual is averaged, seconds.
pub const MARKER_WINDOW_S: f64 = 1.0;

/// The prefix `rotorfdi-flightlog` puts before a simulator fault event's JSON.
const SIM_FAULT_EVENT_PREFIX: &str = "fault event: ";

/// Whether a file could be used.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "status", rename_all = "snake_case")]
pub enum FileStatus {
    /// Read and replayed.
    Replayed,
    /// Read, but it lacks attitude or setpoint data: `reason` says what is missing and what
    /// the file has instead.
    Unusable {
        /// [`FlightData::missing`]'s sentence.
        reason: String,
    },
    /// Read, but its vehicle is not the weights' airframe (another rotor count, geometry or
    /// numbering, as its parameters or heartbeat say): not replayed, because its flags would
    /// name the wrong rotors. `--force-airframe` replays it anyway.
    Refused {
        /// What differs.
        reason: String,
    },
    /// Could not be read at all (not a supported log, damaged container, I/O error).
    Unreadable {
        /// The reason, with its causes.
        error: String,
    },
}

/// A ground-truth fault instant recorded in the log, and the residual around it.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct MarkerSummary {
    /// Vehicle clock, seconds.
    pub time_s: f64,
    /// What the log says happened.
    pub description: String,
    /// The failed motor, when the log names it (our simulator's fault events do).
    pub motor: Option<usize>,
    /// Mean |roll| and |pitch| residual over the [`MARKER_WINDOW_S`] before the marker,
    /// degrees; `None` without residual steps there.
    pub residual_before_deg: Option<[f64; 2]>,
    /// The same over the [`MARKER_WINDOW_S`] from the marker on.
    pub residual_after_deg: Option<[f64; 2]>,
}

impl MarkerSummary {
    /// Mean of the roll and pitch means, before and after, degrees.
    pub fn jump_deg(&self) -> Option<(f64, f64)> {
        let mean = |v: [f64; 2]| (v[0] + v[1]) / 2.0;
        Some((
            mean(self.residual_before_deg?),
            mean(self.residual_after_deg?),
        ))
    }
}

/// A fault decision, reduced to what a reader compares with the ground truth.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct DetectedFault {
    /// Failed motor, 1-based.
    pub motor: usize,
    /// Region number.
    pub region: usize,
    /// Region name.
    pub region_name: String,
    /// Vehicle time of the first vote of the confirming run, seconds.
    pub first_evidence_time_s: f64,
    /// Vehicle time of the region confirmation, seconds.
    pub region_confirmed_time_s: f64,
    /// Vehicle time of the decision, seconds.
    pub decision_time_s: f64,
    /// Its estimated remaining effectiveness (0 stopped, 1 healthy), when the log carries
    /// motor commands.
    #[serde(default)]
    pub remaining_estimate: Option<f32>,
}

/// A segment reset: when and why.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ResetNote {
    /// Vehicle time, seconds.
    pub time_s: f64,
    /// The pipeline's reason.
    pub reason: String,
}

/// Everything the replay found out about one file.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct FileSummary {
    /// The file, as named on the command line.
    pub file: String,
    /// Replayed, unusable or unreadable.
    #[serde(flatten)]
    pub status: FileStatus,
    /// Container format, when the file could be read.
    pub format: Option<String>,
    /// Log span, seconds (as the format's reader measures it).
    pub duration_s: Option<f64>,
    /// Start of the log on the vehicle clock, seconds.
    pub log_start_s: Option<f64>,
    /// Where attitude came from.
    pub attitude_source: Option<String>,
    /// Where setpoints came from.
    pub setpoint_source: Option<String>,
    /// Sample counts and rates.
    pub input: Option<InputStats>,
    /// Where the motor commands came from (an output stream, or PX4's torque and thrust
    /// setpoints allocated through the airframe); `None` where none were read.
    #[serde(default)]
    pub commands_source: Option<String>,
    /// Pipeline and detector totals.
    pub counters: Option<ReplayCounters>,
    /// Every segment reset.
    pub resets: Vec<ResetNote>,
    /// Every fault decision.
    pub faults: Vec<DetectedFault>,
    /// Fault markers / ground truth found in the log, with the residual around them.
    pub markers: Vec<MarkerSummary>,
    /// Records the reader could not use.
    pub skipped: u64,
    /// The reader's notes.
    pub warnings: Vec<String>,
    /// The log's vehicle against the weights' airframe (`match: …`, `mismatch: …`,
    /// `unknown: …`); `None` before a replay got that far.
    pub airframe_check: Option<String>,
    /// Wall seconds of the replay loop.
    pub replay_wall_s: Option<f64>,
}

impl FileSummary {
    /// A file that could not be read.
    pub fn unreadable(file: &str, error: String) -> Self {
        Self::empty(file, FileStatus::Unreadable { error })
    }

    /// A file that was read: unusable when [`FlightData::missing`] says so, else replayed
    /// (then `replay` and `input` must be given).
    pub fn of_flight(
        file: &str,
        flight: &FlightData,
        input: Option<&InputStats>,
        replay: Option<&Replay>,
    ) -> Self {
        let status = match (flight.missing(), replay) {
            (Some(reason), _) => FileStatus::Unusable { reason },
            (None, Some(_)) => FileStatus::Replayed,
            (None, None) => FileStatus::Unusable {
                reason: "not replayed".to_string(),
            },
        };
        let mut summary = Self::empty(file, status);
        summary.format = Some(flight.format.to_string());
        summary.duration_s = Some(flight.duration_s);
        summary.log_start_s = flight.log_start_us.map(seconds);
        summary.attitude_source.clone_from(&flight.attitude_source);
        summary.setpoint_source.clone_from(&flight.setpoint_source);
        summary.input = input.copied();
        summary.skipped = flight.skipped;
        summary.warnings.clone_from(&flight.warnings);
        let steps = replay.map_or(&[][..], |r| r.trace.steps.as_slice());
        summary.markers = flight
            .fault_markers
            .iter()
            .map(|m| marker_summary(m, steps))
            .collect();
        if let Some(replay) = replay {
            if replay.counters.steps == 0 && replay.counters.not_flying > 0 {
                summary.warnings.push(format!(
                    "no residual steps: the vehicle was not flying ({} setpoints with collective \
                     thrust below the pipeline's minimum)",
                    replay.counters.not_flying
                ));
            } else if replay.counters.steps == 0 {
                let rate = |r: Option<f64>| r.map_or("?".to_string(), |r| format!("{r:.1}"));
                summary.warnings.push(format!(
                    "no residual steps: attitude at {} Hz and setpoint at {} Hz, but the \
                     pipeline needs a sample of each at least every {} s",
                    rate(input.and_then(|i| i.attitude.rate_hz)),
                    rate(input.and_then(|i| i.setpoint.rate_hz)),
                    replay.max_gap_s
                ));
            }
            summary.counters = Some(replay.counters);
            summary.replay_wall_s = Some(replay.wall_s);
            for event in &replay.events {
                match event {
                    ReplayEvent::Reset {
                        vehicle_time_s,
                        reason,
                        ..
                    } => summary.resets.push(ResetNote {
                        time_s: *vehicle_time_s,
                        reason: reason.clone(),
                    }),
                    ReplayEvent::FaultDetected {
                        region,
                        region_name,
                        motor,
                        first_evidence_time_s,
                        region_confirmed_time_s,
                        decision_time_s,
                        ..
                    } => summary.faults.push(DetectedFault {
                        motor: *motor,
                        region: *region,
                        region_name: region_name.clone(),
                        first_evidence_time_s: *first_evidence_time_s,
                        region_confirmed_time_s: *region_confirmed_time_s,
                        decision_time_s: *decision_time_s,
                        remaining_estimate: None,
                    }),
                    ReplayEvent::SeverityEstimated {
                        motor, remaining, ..
                    } => {
                        if let Some(fault) = summary.faults.iter_mut().rfind(|f| f.motor == *motor)
                        {
                            fault.remaining_estimate = Some(*remaining);
                        }
                    }
                    ReplayEvent::Ready { .. }
                    | ReplayEvent::InputsChanged { .. }
                    | ReplayEvent::RegionConfirmed { .. }
                    | ReplayEvent::RegionReleased { .. } => {}
                }
            }
        }
        summary
    }

    fn empty(file: &str, status: FileStatus) -> Self {
        FileSummary {
            file: file.to_string(),
            status,
            format: None,
            duration_s: None,
            log_start_s: None,
            attitude_source: None,
            setpoint_source: None,
            input: None,
            commands_source: None,
            counters: None,
            resets: Vec::new(),
            faults: Vec::new(),
            markers: Vec::new(),
            skipped: 0,
            warnings: Vec::new(),
            airframe_check: None,
            replay_wall_s: None,
        }
    }

    /// Replay speed: log seconds per wall second.
    pub fn speed(&self) -> Option<f64> {
        let wall = self.replay_wall_s?;
        let duration = self.duration_s?;
        (wall > 0.0).then(|| duration / wall)
    }

    /// The header of [`FileSummary::markdown_row`]'s table (two lines, no trailing newline).
    pub fn markdown_header() -> &'static str {
        "| file | format | span s | att Hz | sp Hz | steps | resets | detected | markers: mean abs roll & pitch residual, 1 s before → after | status |\n\
         |---|---|---|---|---|---|---|---|---|---|"
    }

    /// One Markdown table row; times relative to the log start.
    pub fn markdown_row(&self) -> String {
        let origin = self.log_start_s.unwrap_or(0.0);
        let opt = |v: Option<f64>, digits: usize| {
            v.map_or("–".to_string(), |v| format!("{v:.digits$}"))
        };
        let rate = |f: fn(&InputStats) -> Option<f64>| opt(self.input.as_ref().and_then(f), 0);
        let detected = if self.faults.is_empty() {
            "none".to_string()
        } else {
            self.faults
                .iter()
                .map(|f| format!("motor {} @ {:.2} s", f.motor, f.decision_time_s - origin))
                .collect::<Vec<_>>()
                .join(", ")
        };
        let markers = if self.markers.is_empty() {
            "–".to_string()
        } else {
            self.markers
                .iter()
                .map(|m| {
                    let jump = m.jump_deg().map_or("no residual".to_string(), |(b, a)| {
                        format!("{b:.2}° → {a:.2}°")
                    });
                    format!("@ {:.2} s: {jump}", m.time_s - origin)
                })
                .collect::<Vec<_>>()
                .join("; ")
        };
        let status = match &self.status {
            FileStatus::Replayed
                if self
                    .counters
                    .is_some_and(|c| c.steps == 0 && c.not_flying > 0) =>
            {
                "ok, but no residual steps (not flying)".to_string()
            }
            FileStatus::Replayed if self.counters.is_some_and(|c| c.steps == 0) => {
                "ok, but no residual steps (streams too slow)".to_string()
            }
            FileStatus::Replayed => "ok".to_string(),
            FileStatus::Unusable { reason } => format!("unusable: {reason}"),
            FileStatus::Refused { reason } => format!("refused: {reason}"),
            FileStatus::Unreadable { error } => format!("unreadable: {error}"),
        };
        let cell = |s: &str| s.replace('|', "\\|").replace('\n', " ");
        format!(
            "| {} | {} | {} | {} | {} | {} | {} | {} | {} | {} |",
            cell(&self.file),
            self.format.as_deref().unwrap_or("–"),
            opt(self.duration_s, 1),
            rate(|s| s.attitude.rate_hz),
            rate(|s| s.setpoint.rate_hz),
            self.counters
                .map_or("–".to_string(), |c| c.steps.to_string()),
            self.counters
                .map_or("–".to_string(), |c| c.segment_resets.to_string()),
            cell(&detected),
            cell(&markers),
            cell(&status),
        )
    }
}

/// The motor named by one of our simulator's fault events (`fault event: {"motor": 8, ...}`).
pub fn marker_motor(marker: &FaultMarker) -> Option<usize> {
    let json = marker.description.strip_prefix(SIM_FAULT_EVENT_PREFIX)?;
    let value: serde_json::Value = serde_json::from_str(json).ok()?;
    value
        .get("motor")?
        .as_u64()
        .and_then(|m| usize::try_from(m).ok())
}

fn marker_summary(marker: &FaultMarker, steps: &[StepRecord]) -> MarkerSummary {
    let time_s = seconds(marker.time_us);
    MarkerSummary {
        time_s,
        description: marker.description.clone(),
        motor: marker_motor(marker),
        residual_before_deg: mean_abs_roll_pitch_deg(steps, time_s - MARKER_WINDOW_S, time_s),
        residual_after_deg: mean_abs_roll_pitch_deg(steps, time_s, time_s + MARKER_WINDOW_S),
    }
}

/// Mean |roll| and |pitch| residual of the steps in `[from, to)`, degrees.
pub fn mean_abs_roll_pitch_deg(steps: &[StepRecord], from: f64, to: f64) -> Option<[f64; 2]> {
    let start = steps.partition_point(|s| s.time_s < from);
    let end = steps.partition_point(|s| s.time_s < to);
    let window = steps.get(start..end)?;
    if window.is_empty() {
        return None;
    }
    let mut sums = [0.0_f64; 2];
    for step in window {
        sums[0] += f64::from(step.features[Feature::Roll.column()]).abs();
        sums[1] += f64::from(step.features[Feature::Pitch.column()]).abs();
    }
    let n = window.len() as f64;
    Some(sums.map(|s| (s / n).to_degrees()))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::detector::DetectorStatus;

    fn step(time_s: f64, roll: f32, pitch: f32) -> StepRecord {
        StepRecord {
            time_s,
            features: std::array::from_fn(|i| [roll, pitch].get(i).copied().unwrap_or(0.0)),
            region: None,
            locator: None,
            status: DetectorStatus::Ready,
            confirmed_region: None,
            mask: 0,
        }
    }

    #[test]
    fn residual_means_use_half_open_windows_and_absolute_values() {
        let steps: Vec<StepRecord> = (0..100)
            .map(|k| {
                let t = k as f64 * 0.02;
                if t < 1.0 {
                    step(t, if k % 2 == 0 { 0.01 } else { -0.01 }, 0.0)
                } else {
                    step(t, 0.1, -0.2)
                }
            })
            .collect();
        let before = mean_abs_roll_pitch_deg(&steps, 0.0, 1.0).unwrap();
        let after = mean_abs_roll_pitch_deg(&steps, 1.0, 2.0).unwrap();
        assert!(
            (before[0] - 0.01_f64.to_degrees()).abs() < 1e-4,
            "{before:?}"
        );
        assert_eq!(before[1], 0.0);
        assert!((after[0] - 0.1_f64.to_degrees()).abs() < 1e-4);
        assert!((after[1] - 0.2_f64.to_degrees()).abs() < 1e-4);
        assert_eq!(mean_abs_roll_pitch_deg(&steps, 5.0, 6.0), None);
    }

    #[test]
    fn sim_fault_events_name_their_motor_and_other_markers_do_not() {
        let sim = FaultMarker {
            time_us: 1,
            description: r#"fault event: {"motor":8,"time_s":20.0}"#.to_string(),
        };
        let rfly = FaultMarker {
            time_us: 1,
            description: "rfly_ctrl_lxl mode 0→1: index 1000000000".to_string(),
        };
        assert_eq!(marker_motor(&sim), Some(8));
        assert_eq!(marker_motor(&rfly), None);
    }

    /// Cell separators: pipes not escaped with a backslash.
    fn separators(line: &str) -> usize {
        let bytes = line.as_bytes();
        (0..bytes.len())
            .filter(|&i| bytes[i] == b'|' && (i == 0 || bytes[i - 1] != b'\\'))
            .count()
    }

    #[test]
    fn markdown_cells_escape_pipes_and_rows_match_the_header() {
        let s = FileSummary::unreadable("a|b.bin", "bad | worse".to_string());
        let row = s.markdown_row();
        assert!(
            row.contains("a\\|b.bin") && row.contains("bad \\| worse"),
            "{row}"
        );
        for line in FileSummary::markdown_header().lines() {
            assert_eq!(separators(line), separators(&row), "{line} vs {row}");
        }
    }
}

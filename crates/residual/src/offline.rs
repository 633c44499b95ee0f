//! Offline convenience for training and replay: recorded streams pushed
//! through the very same [`ResidualPipeline`] the live daemon runs.

use crate::commands::CommandSample;
use crate::pipeline::{
    ConfigError, Counters, MAX_GRID_INDEX, MeasuredSample, PipelineConfig, PipelineEvent,
    ResidualPipeline, SetpointSample,
};
use crate::torque::TorqueModel;
use std::ops::Range;

/// Merge both recorded streams by time, drive one [`ResidualPipeline`] with
/// them and collect its events. See [`residuals_with_counters`].
pub fn residuals_of(
    measured: &[MeasuredSample],
    setpoints: &[SetpointSample],
    config: PipelineConfig,
) -> Result<Vec<PipelineEvent>, ConfigError> {
    residuals_with_counters(measured, setpoints, config).map(|(events, _)| events)
}

/// [`residuals_of`], also returning the pipeline's final counters.
///
/// Each slice keeps its own order: it is not sorted, so disorder in a log
/// reaches the pipeline exactly as a live link would deliver it. The two are
/// interleaved by a merge on time, measured first on ties. A log spanning an
/// autopilot reboot has its clock restart; a plain merge on time would then
/// push one stream's whole post-reboot part before the other's pre-reboot
/// tail. So each slice is first cut into clock epochs (at every timestamp
/// that goes back by `max_gap_s` or more, the pipeline's own clock-jump
/// rule), and epoch `i` of one stream is merged with epoch `i` of the other.
pub fn residuals_with_counters(
    measured: &[MeasuredSample],
    setpoints: &[SetpointSample],
    config: PipelineConfig,
) -> Result<(Vec<PipelineEvent>, Counters), ConfigError> {
    residuals_with_commands(measured, setpoints, &[], config, None)
}

/// [`residuals_with_counters`] with the optional motor-command stream merged in as well
/// (epoch by epoch like the others; on equal times measured, then setpoint, then commands,
/// the order an autopilot publishes them in one control cycle). `torque` is the airframe's
/// torque model for the torque-mismatch columns ([`ResidualPipeline::set_torque_model`]).
pub fn residuals_with_commands(
    measured: &[MeasuredSample],
    setpoints: &[SetpointSample],
    commands: &[CommandSample],
    config: PipelineConfig,
    torque: Option<TorqueModel>,
) -> Result<(Vec<PipelineEvent>, Counters), ConfigError> {
    let mut pipeline = ResidualPipeline::new(config)?;
    pipeline.set_torque_model(torque);
    let mut events = Vec::new();
    let times: [Vec<f64>; 3] = [
        measured.iter().map(|s| s.time_s).collect(),
        setpoints.iter().map(|s| s.time_s).collect(),
        commands.iter().map(|s| s.time_s).collect(),
    ];
    let mut starts = [0usize; 3];
    while (0..3).any(|i| starts[i] < times[i].len()) {
        let epochs: [Range<usize>; 3] =
            std::array::from_fn(|i| next_epoch(&times[i], starts[i], &config));
        for i in 0..3 {
            starts[i] = epochs[i].end;
        }
        let mut next = epochs.clone().map(|e| e.start);
        loop {
            // The stream whose next sample is earliest; lower stream index first on ties.
            let mut pick: Option<(usize, f64)> = None;
            for i in 0..3 {
                if next[i] < epochs[i].end {
                    let t = times[i][next[i]];
                    if pick.is_none_or(|(_, best)| t.total_cmp(&best).is_lt()) {
                        pick = Some((i, t));
                    }
                }
            }
            let Some((stream, _)) = pick else { break };
            let index = next[stream];
            next[stream] += 1;
            match stream {
                0 => pipeline.push_measured(&measured[index]),
                1 => pipeline.push_setpoint(&setpoints[index]),
                _ => pipeline.push_commands(&commands[index]),
            }
            while let Some(event) = pipeline.poll() {
                events.push(event);
            }
        }
    }
    Ok((events, *pipeline.counters()))
}

/// The index range of the clock epoch starting at `start`: it ends just before
/// the first timestamp that goes back by `max_gap_s` or more from the latest
/// usable one (ignoring values the pipeline would reject anyway).
fn next_epoch(times: &[f64], start: usize, config: &PipelineConfig) -> Range<usize> {
    let mut latest: Option<f64> = None;
    for (offset, &time) in times.iter().enumerate().skip(start) {
        if !time.is_finite() || (time * config.rate_hz).abs() > MAX_GRID_INDEX {
            continue;
        }
        match latest {
            Some(last) if time <= last - config.max_gap_s => {
                return start..offset;
            }
            Some(last) if time < last => {}
            _ => latest = Some(time),
        }
    }
    start..times.len().max(start)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn epochs_split_at_clock_jumps_only() {
        let config = PipelineConfig::default();
        let times = [0.0, 0.02, 0.01, f64::NAN, 0.04, 5.0, 0.0, 0.02, 1e300, 0.04];
        assert_eq!(next_epoch(&times, 0, &config), 0..6);
        assert_eq!(next_epoch(&times, 6, &config), 6..10);
        assert_eq!(next_epoch(&times, 10, &config), 10..10);
        assert_eq!(next_epoch(&[], 0, &config), 0..0);
    }
}

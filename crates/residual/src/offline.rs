//! Offline convenience for training and replay: recorded streams pushed
//! through the very same [`ResidualPipeline`] the live daemon runs.

use crate::pipeline::{
    ConfigError, Counters, MAX_GRID_INDEX, MeasuredSample, PipelineConfig, PipelineEvent,
    ResidualPipeline, SetpointSample,
};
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
    let mut pipeline = ResidualPipeline::new(config)?;
    let mut events = Vec::new();
    let measured_times: Vec<f64> = measured.iter().map(|s| s.time_s).collect();
    let setpoint_times: Vec<f64> = setpoints.iter().map(|s| s.time_s).collect();
    let (mut measured_start, mut setpoint_start) = (0, 0);
    while measured_start < measured.len() || setpoint_start < setpoints.len() {
        let measured_epoch = next_epoch(&measured_times, measured_start, &config);
        let setpoint_epoch = next_epoch(&setpoint_times, setpoint_start, &config);
        measured_start = measured_epoch.end;
        setpoint_start = setpoint_epoch.end;
        let mut next_measured = measured
            .get(measured_epoch)
            .unwrap_or(&[])
            .iter()
            .peekable();
        let mut next_setpoint = setpoints
            .get(setpoint_epoch)
            .unwrap_or(&[])
            .iter()
            .peekable();
        loop {
            let take_measured = match (next_measured.peek(), next_setpoint.peek()) {
                (Some(m), Some(s)) => m.time_s.total_cmp(&s.time_s).is_le(),
                (Some(_), None) => true,
                (None, Some(_)) => false,
                (None, None) => break,
            };
            if take_measured {
                if let Some(m) = next_measured.next() {
                    pipeline.push_measured(m);
                }
            } else if let Some(s) = next_setpoint.next() {
                pipeline.push_setpoint(s);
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

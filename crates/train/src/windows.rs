//! Cutting flights into candidate windows and labelling them.

use crate::config::LabelRule;
use crate::flights::{FaultTiming, FlightFeatures};

/// What a window shows, by the rule in the crate docs.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum WindowLabel {
    /// Ends before any fault.
    NoFault,
    /// Ends between `min_post_fault_steps` and `max_post_fault_s` after `motor` stopped.
    Faulty {
        /// 1-based motor.
        motor: usize,
        /// Ends at most the rule's `early_s` after the failure.
        early: bool,
    },
    /// Ends too soon after the fault to be sure, or too long after it to be useful: left out.
    Excluded,
}

impl LabelRule {
    /// Labels a window whose last step lies at vehicle-clock time `end_s`, on a grid of
    /// `rate_hz`, in a flight with `fault`.
    pub fn label(&self, fault: Option<&FaultTiming>, end_s: f64, rate_hz: f64) -> WindowLabel {
        let Some(fault) = fault else {
            return WindowLabel::NoFault;
        };
        let after_s = end_s - fault.clock_time_s;
        if after_s < 0.0 {
            return WindowLabel::NoFault;
        }
        // Grid times are exact multiples of the period, the fault time is not: compare in
        // steps with a tolerance far below one step.
        let after_steps = after_s * rate_hz;
        if after_steps + 1e-6 < self.min_post_fault_steps as f64 || after_s > self.max_post_fault_s
        {
            WindowLabel::Excluded
        } else {
            WindowLabel::Faulty {
                motor: fault.motor,
                early: after_s <= self.early_s,
            }
        }
    }
}

/// Where a candidate window lies: flight, segment, and the index of its first step.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord)]
pub struct WindowRef {
    /// Index of the flight in the flight set.
    pub flight: usize,
    /// Segment within the flight.
    pub segment: usize,
    /// First step of the window within the segment.
    pub start: usize,
}

/// Every window of `length` steps, starting every `stride` steps inside each segment and not
/// before the warm-up, with its label. Windows never cross a segment reset.
pub fn candidate_windows(
    flight_index: usize,
    flight: &FlightFeatures,
    length: usize,
    stride: usize,
    rule: &LabelRule,
    rate_hz: f64,
) -> Vec<(WindowRef, WindowLabel)> {
    let mut out = Vec::new();
    for (segment_index, segment) in flight.segments.iter().enumerate() {
        let times = &segment.times_s;
        if length == 0 || times.len() < length {
            continue;
        }
        for start in (0..=times.len() - length).step_by(stride.max(1)) {
            if times[start] < flight.usable_from_s {
                continue;
            }
            let end_s = times[start + length - 1];
            let label = rule.label(flight.fault.as_ref(), end_s, rate_hz);
            out.push((
                WindowRef {
                    flight: flight_index,
                    segment: segment_index,
                    start,
                },
                label,
            ));
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::flights::{FlightSpec, Segment};

    const RATE: f64 = 50.0;

    fn fault_at(clock_time_s: f64) -> FaultTiming {
        FaultTiming {
            motor: 7,
            flight_time_s: 0.0,
            clock_time_s,
            kind: rotorfdi_sim::FaultKind::Stop,
        }
    }

    #[test]
    fn labels_follow_the_post_fault_band() {
        let rule = LabelRule {
            min_post_fault_steps: 5,
            max_post_fault_s: 3.0,
            ..LabelRule::default()
        };
        let fault = fault_at(20.013);
        let label = |end_s: f64| rule.label(Some(&fault), end_s, RATE);
        assert_eq!(label(20.0), WindowLabel::NoFault);
        assert_eq!(
            label(20.02),
            WindowLabel::Excluded,
            "one step after: ambiguous"
        );
        assert_eq!(label(20.1), WindowLabel::Excluded, "4.35 steps after");
        let faulty = |early| WindowLabel::Faulty { motor: 7, early };
        assert_eq!(label(20.12), faulty(true));
        assert_eq!(label(20.5), faulty(true), "0.487 s after: early");
        assert_eq!(label(20.52), faulty(false), "0.507 s after: past early_s");
        assert_eq!(label(23.0), faulty(false));
        assert_eq!(label(23.02), WindowLabel::Excluded, "past max_post_fault_s");
        assert_eq!(rule.label(None, 25.0, RATE), WindowLabel::NoFault);
    }

    #[test]
    fn exactly_min_steps_after_counts_as_faulty() {
        let rule = LabelRule {
            min_post_fault_steps: 5,
            max_post_fault_s: 3.0,
            ..LabelRule::default()
        };
        let fault = fault_at(10.0);
        assert_eq!(
            rule.label(Some(&fault), 10.0 + 5.0 / RATE, RATE),
            WindowLabel::Faulty {
                motor: 7,
                early: true
            }
        );
    }

    #[test]
    fn windows_stay_inside_segments_and_after_warmup() {
        let segment = |first: usize, n: usize| Segment {
            times_s: (first..first + n).map(|k| k as f64 / RATE).collect(),
            steps: vec![[0.0; rotorfdi_residual::COLUMN_COUNT]; n],
        };
        let flight = FlightFeatures {
            spec: FlightSpec {
                index: 0,
                seed: 1,
                scenario: 0,
                fault_motor: None,
            },
            fault: None,
            reallocated: None,
            usable_from_s: 1.0,
            segments: vec![segment(0, 100), segment(200, 7), segment(300, 20)],
        };
        let windows = candidate_windows(3, &flight, 10, 4, &LabelRule::default(), RATE);
        // Segment 0: starts 0,4,...,88 of which those at t >= 1 s (k >= 50): 52..=88 -> 10.
        // Segment 1 is shorter than a window. Segment 2: starts 0,4,8 -> 3.
        assert_eq!(windows.len(), 13);
        assert!(windows.iter().all(|(w, _)| w.flight == 3));
        assert!(
            windows
                .iter()
                .all(|(w, _)| w.start + 10 <= flight.segments[w.segment].steps.len())
        );
        assert_eq!(windows[0].0.start, 52);
        assert!(windows.iter().all(|(_, l)| *l == WindowLabel::NoFault));
    }
}

//! Stream health on the wall clock: arrival rates over a sliding window, and staleness.

use std::collections::VecDeque;

/// Most arrivals a [`RateMeter`] remembers. A window of a few seconds at a few hundred Hz fits;
/// a flood beyond that only makes the measured rate saturate, never allocates more.
const MAX_ARRIVALS: usize = 4096;

/// Arrival times of one stream, to measure its rate over a sliding window.
#[derive(Debug, Clone)]
pub(super) struct RateMeter {
    arrivals: VecDeque<f64>,
}

impl RateMeter {
    pub(super) fn new() -> RateMeter {
        RateMeter {
            arrivals: VecDeque::with_capacity(MAX_ARRIVALS),
        }
    }

    pub(super) fn record(&mut self, now: f64) {
        if self.arrivals.len() == MAX_ARRIVALS {
            self.arrivals.pop_front();
        }
        self.arrivals.push_back(now);
    }

    /// Arrivals per second in `(now - window_s, now]`.
    pub(super) fn rate_hz(&mut self, now: f64, window_s: f64) -> f64 {
        while self.arrivals.front().is_some_and(|t| *t <= now - window_s) {
            self.arrivals.pop_front();
        }
        self.arrivals.len() as f64 / window_s
    }

    pub(super) fn clear(&mut self) {
        self.arrivals.clear();
    }
}

/// Whether the two streams the detector needs are flowing.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(super) enum Flow {
    /// Not both seen yet (start, after a reboot).
    Waiting,
    /// Both arrive within the stale limit.
    Flowing,
    /// At least one stopped; since this wall time.
    Stale { since: f64 },
}

/// Whether the measured rates are good enough.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(super) enum RateState {
    /// Not judged yet.
    Unknown,
    /// Both at or above the required rate.
    Ok,
    /// At least one below.
    Low,
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rate_counts_only_the_window() {
        let mut meter = RateMeter::new();
        for k in 0..100 {
            meter.record(k as f64 * 0.02);
        }
        // Arrivals at 0.00 .. 1.98 s; the window (0.98, 1.98] holds 50 of them.
        assert!((meter.rate_hz(1.98, 1.0) - 50.0).abs() < 1e-9);
        assert_eq!(meter.rate_hz(10.0, 1.0), 0.0);
        for _ in 0..2 * MAX_ARRIVALS {
            meter.record(20.0);
        }
        assert_eq!(meter.rate_hz(20.0, 1.0), MAX_ARRIVALS as f64);
        meter.clear();
        assert_eq!(meter.rate_hz(20.0, 1.0), 0.0);
    }
}

//! Per-stream resampling onto the absolute grid `k / rate`.
//!
//! A [`StreamResampler`] remembers only the previous accepted sample of its
//! stream. When a newer sample arrives, every grid point between the two is
//! now bracketed, and [`StreamResampler::produce_next`] hands them out one at a
//! time (the pipeline decides where each goes; nothing is buffered here).

use crate::attitude::{Quaternion, euler_rates_from_body, quaternion_to_euler, slerp, wrap_angle};

/// One validated sample: finite time, unit quaternion, optional finite gyro.
#[derive(Debug, Clone, Copy)]
pub(crate) struct StreamSample {
    pub(crate) time_s: f64,
    pub(crate) attitude: Quaternion,
    pub(crate) body_rates: Option<[f64; 3]>,
}

/// One stream's value at grid index `index` (time `index / rate`).
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub(crate) struct GridValue {
    pub(crate) index: i64,
    /// `[roll, pitch, yaw]`, radians.
    pub(crate) angles: [f64; 3],
    /// `[roll_rate, pitch_rate, yaw_rate]` Euler angle rates, rad/s.
    pub(crate) rates: [f64; 3],
}

/// Grid time of index `k`. Always computed this one way so that equal indices
/// give bit-identical times everywhere.
pub(crate) fn grid_time(index: i64, rate_hz: f64) -> f64 {
    index as f64 / rate_hz
}

#[derive(Debug, Clone)]
pub(crate) struct StreamResampler {
    rate_hz: f64,
    previous: Option<StreamSample>,
    /// Next grid index this stream will produce (valid once `previous` is set).
    next_index: i64,
    /// Angles produced at `next_index - 1`, for the backward difference.
    last_angles: Option<[f64; 3]>,
}

impl StreamResampler {
    pub(crate) fn new(rate_hz: f64) -> Self {
        Self {
            rate_hz,
            previous: None,
            next_index: 0,
            last_angles: None,
        }
    }

    /// Forget the segment: the next sample starts a new one.
    pub(crate) fn clear(&mut self) {
        self.previous = None;
        self.last_angles = None;
        self.next_index = 0;
    }

    pub(crate) fn previous_time(&self) -> Option<f64> {
        self.previous.map(|p| p.time_s)
    }

    /// The smallest grid index this stream can still produce, once started.
    /// Grid values of the other stream below it can never be matched.
    pub(crate) fn next_index(&self) -> Option<i64> {
        self.previous.map(|_| self.next_index)
    }

    /// The next grid value bracketed by the previous sample and `newer`, or
    /// `None` when all of them have been produced (or there is no previous
    /// sample yet). Call until `None`, then [`Self::commit`] `newer`.
    pub(crate) fn produce_next(&mut self, newer: &StreamSample) -> Option<GridValue> {
        let older = self.previous?;
        let index = self.next_index;
        let time = grid_time(index, self.rate_hz);
        if time > newer.time_s {
            return None;
        }
        let span = newer.time_s - older.time_s;
        // Samples are strictly increasing in time, so span > 0; the clamp
        // absorbs the rounding of `ceil(t * rate) / rate` around `older`.
        let alpha = if span > 0.0 {
            ((time - older.time_s) / span).clamp(0.0, 1.0)
        } else {
            1.0
        };
        let angles = quaternion_to_euler(slerp(older.attitude, newer.attitude, alpha));
        let rates = match (older.body_rates, newer.body_rates) {
            (Some(a), Some(b)) => {
                let gyro = [0, 1, 2].map(|i| a[i] + (b[i] - a[i]) * alpha);
                euler_rates_from_body(angles[0], angles[1], gyro)
            }
            // No gyro on both sides: differentiate the resampled angles. Yaw
            // (and roll, which can also cross ±π when inverted) is unwrapped by
            // wrapping the difference. The first grid point has no predecessor
            // in the segment, so its derivative is defined as zero.
            _ => match self.last_angles {
                Some(last) => [0, 1, 2].map(|i| wrap_angle(angles[i] - last[i]) * self.rate_hz),
                None => [0.0; 3],
            },
        };
        self.last_angles = Some(angles);
        self.next_index = index.saturating_add(1);
        Some(GridValue {
            index,
            angles,
            rates,
        })
    }

    /// Make `sample` the previous sample. The first sample of a segment fixes
    /// the first grid index: the first grid point at or after it.
    pub(crate) fn commit(&mut self, sample: StreamSample) {
        if self.previous.is_none() {
            // The caller bounds |time * rate| far inside i64 and f64's exact
            // integer range, so this conversion is exact and cannot saturate.
            self.next_index = (sample.time_s * self.rate_hz).ceil() as i64;
            self.last_angles = None;
        }
        self.previous = Some(sample);
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::attitude::euler_to_quaternion;

    fn sample(time_s: f64, roll: f64, body_rates: Option<[f64; 3]>) -> StreamSample {
        StreamSample {
            time_s,
            attitude: euler_to_quaternion(roll, 0.0, 0.0),
            body_rates,
        }
    }

    fn drain(resampler: &mut StreamResampler, newer: StreamSample) -> Vec<GridValue> {
        let mut out = Vec::new();
        while let Some(v) = resampler.produce_next(&newer) {
            out.push(v);
        }
        resampler.commit(newer);
        out
    }

    #[test]
    fn produces_each_bracketed_grid_point_once() {
        let mut r = StreamResampler::new(10.0);
        assert!(drain(&mut r, sample(0.05, 0.5, None)).is_empty());
        assert_eq!(r.next_index(), Some(1));
        let first = drain(&mut r, sample(0.35, 0.8, None));
        assert_eq!(first.iter().map(|v| v.index).collect::<Vec<_>>(), [1, 2, 3]);
        // Linear roll ramp 1 rad/s: roll(t) = 0.45 + t.
        for v in &first {
            let t = grid_time(v.index, 10.0);
            assert!((v.angles[0] - (0.45 + t)).abs() < 1e-12);
        }
        assert_eq!(
            first[0].rates, [0.0; 3],
            "first point of a segment has zero derivative"
        );
        assert!((first[1].rates[0] - 1.0).abs() < 1e-9);
        let second = drain(&mut r, sample(0.4, 0.85, None));
        assert_eq!(second.iter().map(|v| v.index).collect::<Vec<_>>(), [4]);
        r.clear();
        assert_eq!(r.previous_time(), None);
    }

    #[test]
    fn gyro_is_interpolated_linearly_when_both_samples_have_it() {
        let mut r = StreamResampler::new(10.0);
        drain(&mut r, sample(0.0, 0.0, Some([0.0, 0.0, 0.0])));
        let values = drain(&mut r, sample(0.4, 0.0, Some([0.4, 0.0, 0.0])));
        let rolls: Vec<f64> = values.iter().map(|v| v.rates[0]).collect();
        for (got, want) in rolls.iter().zip([0.0, 0.1, 0.2, 0.3, 0.4]) {
            assert!((got - want).abs() < 1e-12);
        }
    }
}

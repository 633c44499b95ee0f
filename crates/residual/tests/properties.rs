//! Property tests: whatever arrives, in whatever order, the pipeline never
//! panics, and every step it emits is finite, on the grid, and strictly later
//! than the previous step of its segment.

use proptest::prelude::*;
use rotorfdi_residual::{
    Attitude, MeasuredSample, PipelineConfig, PipelineEvent, ResidualPipeline, SetpointSample,
    Window, WindowSpec,
};

/// How a sample's timestamp relates to its stream's running clock.
#[derive(Debug, Clone)]
enum Timing {
    /// Advance by this many sample periods (jitter and drops).
    Advance(f64),
    /// Repeat the running clock.
    Duplicate,
    /// Arrive this many seconds late (not moving the running clock).
    Late(f64),
    /// The clock jumps back (reboot) and continues from there.
    JumpBack(f64),
    /// Forward by an hour.
    HourJump,
    /// An arbitrary timestamp for this sample only: NaN, ±inf, 1e300, ...
    Wild(f64),
}

#[derive(Debug, Clone)]
struct Op {
    /// Feed whichever stream's clock is behind (keeps the streams overlapping
    /// in time so that steps actually come out); otherwise `setpoint` decides.
    feed_lagging: bool,
    setpoint: bool,
    timing: Timing,
    attitude: Attitude,
    body_rates: Option<[f64; 3]>,
    poll: bool,
}

fn wild_f64() -> impl Strategy<Value = f64> {
    prop_oneof![
        Just(f64::NAN),
        Just(f64::INFINITY),
        Just(f64::NEG_INFINITY),
        Just(1e300),
        Just(-1e300),
        Just(0.0),
        Just(f64::MIN_POSITIVE),
        any::<f64>(),
    ]
}

fn angle() -> impl Strategy<Value = f64> {
    prop_oneof![40 => -4.0..4.0f64, 1 => wild_f64()]
}

fn attitude() -> impl Strategy<Value = Attitude> {
    let component = prop_oneof![40 => -2.0..2.0f64, 1 => wild_f64()];
    prop_oneof![
        8 => (angle(), -1.6..1.6f64, angle()).prop_map(|(roll, pitch, yaw)| Attitude::Euler {
            roll,
            pitch,
            yaw
        }),
        4 => [component.clone(), component.clone(), component.clone(), component]
            .prop_map(Attitude::Quaternion),
        1 => Just(Attitude::Quaternion([0.0; 4])),
        4 => (angle(), 1e-3..1e3f64).prop_map(|(a, scale)| Attitude::Quaternion([
            scale * (a / 2.0).cos(),
            0.0,
            0.0,
            scale * (a / 2.0).sin()
        ])),
    ]
}

fn body_rates() -> impl Strategy<Value = Option<[f64; 3]>> {
    let rate = prop_oneof![40 => -10.0..10.0f64, 1 => wild_f64()];
    proptest::option::weighted(0.7, [rate.clone(), rate.clone(), rate])
}

fn timing() -> impl Strategy<Value = Timing> {
    prop_oneof![
        100 => (0.2..3.0f64).prop_map(Timing::Advance),
        2 => Just(Timing::Duplicate),
        2 => (0.0..0.5f64).prop_map(Timing::Late),
        1 => (0.05..100.0f64).prop_map(Timing::JumpBack),
        1 => Just(Timing::HourJump),
        1 => wild_f64().prop_map(Timing::Wild),
    ]
}

fn op() -> impl Strategy<Value = Op> {
    (
        prop::bool::weighted(0.9),
        any::<bool>(),
        timing(),
        attitude(),
        body_rates(),
        prop::bool::weighted(0.95),
    )
        .prop_map(
            |(feed_lagging, setpoint, timing, attitude, body_rates, poll)| Op {
                feed_lagging,
                setpoint,
                timing,
                attitude,
                body_rates,
                poll,
            },
        )
}

fn config() -> impl Strategy<Value = PipelineConfig> {
    (
        prop_oneof![
            Just(50.0),
            Just(10.0),
            Just(100.0),
            Just(250.0),
            1.0..1000.0f64
        ],
        0.01..0.5f64,
    )
        .prop_map(|(rate_hz, max_gap_s)| PipelineConfig {
            rate_hz,
            max_gap_s,
            ..PipelineConfig::default()
        })
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(256))]

    #[test]
    fn any_input_yields_only_finite_ordered_grid_steps(
        config in config(),
        measured_rate in 1.0..1000.0f64,
        setpoint_rate in 1.0..1000.0f64,
        start in prop_oneof![Just(0.0), -1e4..1e4f64, Just(1.7e9)],
        ops in prop::collection::vec(op(), 0..400),
    ) {
        let mut pipeline = ResidualPipeline::new(config).unwrap();
        let spec = WindowSpec::from_names(
            7,
            &["yaw".to_string(), "roll_rate".to_string()],
            vec![0.0, 0.1],
            vec![1.0, 0.5],
        )
        .unwrap();
        let mut window = Window::new(spec).unwrap();
        let mut clocks = [start, start];
        let mut events = Vec::new();
        for op in &ops {
            let setpoint = if op.feed_lagging { clocks[1] < clocks[0] } else { op.setpoint };
            let (slot, rate) = if setpoint { (1, setpoint_rate) } else { (0, measured_rate) };
            let time_s = match op.timing {
                Timing::Advance(periods) => { clocks[slot] += periods / rate; clocks[slot] }
                Timing::Duplicate => clocks[slot],
                Timing::Late(by) => clocks[slot] - by,
                Timing::JumpBack(by) => { clocks[slot] -= by; clocks[slot] }
                Timing::HourJump => { clocks[slot] += 3600.0; clocks[slot] }
                Timing::Wild(t) => t,
            };
            if setpoint {
                pipeline.push_setpoint(&SetpointSample { time_s, attitude: op.attitude, thrust: None });
            } else {
                pipeline.push_measured(&MeasuredSample {
                    time_s,
                    attitude: op.attitude,
                    body_rates: op.body_rates,
                });
            }
            if op.poll {
                while let Some(event) = pipeline.poll() {
                    match &event {
                        PipelineEvent::Step(step) => window.push(step),
                        PipelineEvent::SegmentReset { .. } => window.reset(),
                    }
                    events.push(event);
                }
            }
        }
        while let Some(event) = pipeline.poll() {
            events.push(event);
        }
        if let Some(rows) = window.as_contiguous() {
            prop_assert_eq!(rows.len(), 14);
        }

        let counters = *pipeline.counters();
        let lossless = counters.events_dropped == 0;
        let mut previous: Option<f64> = None;
        let (mut steps, mut resets) = (0u64, 0u64);
        for event in &events {
            match event {
                PipelineEvent::Step(step) => {
                    steps += 1;
                    prop_assert!(step.time_s.is_finite());
                    prop_assert!(step.features.iter().all(|f| f.is_finite()), "{:?}", step);
                    let k = (step.time_s * config.rate_hz).round();
                    prop_assert_eq!(k / config.rate_hz, step.time_s);
                    if let (true, Some(previous)) = (lossless, previous) {
                        prop_assert!(step.time_s > previous, "{} after {}", step.time_s, previous);
                    }
                    previous = Some(step.time_s);
                }
                PipelineEvent::SegmentReset { time_s, .. } => {
                    resets += 1;
                    prop_assert!(time_s.is_finite());
                    previous = None;
                }
            }
        }
        if lossless {
            prop_assert_eq!(steps, counters.steps);
            prop_assert_eq!(resets, counters.resets);
        }
        let pushed = ops.len() as u64;
        prop_assert_eq!(counters.measured_samples + counters.setpoint_samples, pushed);
    }

    #[test]
    fn well_formed_jittered_streams_never_reset(
        measured_rate in 60.0..400.0f64,
        setpoint_rate in 20.0..200.0f64,
        jitter in 0.0..0.3f64,
        seconds in 1.0..4.0f64,
    ) {
        let config = PipelineConfig::default();
        let mut pipeline = ResidualPipeline::new(config).unwrap();
        let mut next = [0.0f64, 0.0f64];
        let rates = [measured_rate, setpoint_rate];
        let mut steps = 0u64;
        let mut i = 0usize;
        loop {
            let slot = if next[0] <= next[1] { 0 } else { 1 };
            let t = next[slot];
            if t > seconds { break; }
            let attitude = Attitude::Euler { roll: 0.1 * t, pitch: -0.05 * t, yaw: 3.0 * t };
            if slot == 0 {
                pipeline.push_measured(&MeasuredSample { time_s: t, attitude, body_rates: None });
            } else {
                pipeline.push_setpoint(&SetpointSample { time_s: t, attitude, thrust: None });
            }
            i += 1;
            let wobble = jitter * ((i as f64) * 2.3).sin();
            next[slot] += (1.0 + wobble) / rates[slot];
            while let Some(event) = pipeline.poll() {
                prop_assert!(matches!(event, PipelineEvent::Step(_)), "{:?}", event);
                steps += 1;
            }
        }
        // All grid points between the streams' first and last common times.
        let expected = (seconds * config.rate_hz).floor() as u64;
        prop_assert!(steps + 3 >= expected, "{} steps, expected about {}", steps, expected);
    }
}

//! LSTM inference speed: the hand-written engine (`rotorfdi-lstm`) against candle on the same
//! weights, at the shipped size (hidden 32) and the paper's (hidden 130 region / 150 locator).
//!
//! Two shapes, both taken from the shipped models' metadata: the region model (its input
//! features, 130-step window, 5 classes) and a locator (its features, 150 steps, 4 motors). For
//! each shape and hidden size 32, 64, 130 and 150 (random weights, fixed seed, PyTorch's init
//! scale), and for the shipped `region.safetensors` and `locator-r1.safetensors` themselves:
//!
//! * `step`: one streaming [`Model::step`] (carried state), the cost of a cascade update if the
//!   detector streamed;
//! * `window`: one [`Model::classify_window`] over a whole window, what the detector runs on
//!   every 50 Hz step with `region_stream_spacing` 0;
//! * `staggered`: one [`StaggeredStreams::push`] at the shipped `region_stream_spacing`
//!   (`weights/detector.json`), what the shipped detector runs per 50 Hz step instead: a
//!   window-like classification for `⌈(T + k - 1) / k⌉` LSTM steps;
//! * `candle_train`: the same window through the training crate's candle model
//!   ([`LstmClassifier::forward_detached`], batch 1, softmax included);
//! * `candle_nn`: the same window through `candle_nn::rnn::LSTM::seq` plus the dense layer
//!   and softmax.
//!
//! At the end a table gives ns per LSTM step, GFLOP/s, and the candle / engine ratio from
//! criterion's measured medians (and fastest samples), next to an *estimate* of one core's peak. FLOP per LSTM step
//! count the fused gate product, `2 · 4H · (I + H)`, plus the bias (`4H`) and the cell update
//! (`5H` multiply/adds); transcendentals (`5H`) are not counted. A window adds the dense layer.
//!
//! `cargo bench --bench lstm`; about a minute.

mod support;

use std::collections::HashMap;
use std::time::{Duration, SystemTime};

use candle_core::{DType, Device, Tensor};
use candle_nn::rnn::{LSTM, LSTMConfig, RNN};
use criterion::{BenchmarkId, Criterion, Throughput, criterion_group};
use rotorfdi::detector::shipped_config;
use rotorfdi_lstm::{GATES, Model, ModelMeta, ModelWeights, StaggeredStreams};
use rotorfdi_train::LstmClassifier;
use support::{PeakEstimate, Timing, human_ns, measured, weights_dir};

const GROUP: &str = "lstm";
const HIDDEN_SIZES: [usize; 4] = [32, 64, 130, 150];
const SEED: u64 = 2026;

/// One model under test, in every implementation, with an input window.
struct Case {
    /// Criterion parameter, e.g. `region_h130` or `shipped_region`.
    id: String,
    engine: Model,
    candle: LstmClassifier,
    candle_nn: CandleNnLstm,
    window: Vec<f32>,
    steps: usize,
    input: usize,
    hidden: usize,
    classes: usize,
}

/// `candle_nn`'s PyTorch-layout LSTM cell plus the dense layer.
struct CandleNnLstm {
    lstm: LSTM,
    fc_w_t: Tensor,
    fc_b: Tensor,
}

impl CandleNnLstm {
    fn new(weights: &ModelWeights) -> CandleNnLstm {
        let device = Device::Cpu;
        let layer = &weights.layers[0];
        let (input, hidden) = (layer.input_size, layer.hidden_size);
        let rows = GATES * hidden;
        let tensor = |v: &[f32], shape: &[usize]| Tensor::from_slice(v, shape, &device).unwrap();
        let tensors = HashMap::from([
            (
                "weight_ih_l0".to_owned(),
                tensor(&layer.w_ih, &[rows, input]),
            ),
            (
                "weight_hh_l0".to_owned(),
                tensor(&layer.w_hh, &[rows, hidden]),
            ),
            ("bias_ih_l0".to_owned(), tensor(&layer.b_ih, &[rows])),
            ("bias_hh_l0".to_owned(), tensor(&layer.b_hh, &[rows])),
        ]);
        let vb = candle_nn::VarBuilder::from_tensors(tensors, DType::F32, &device);
        let lstm = candle_nn::rnn::lstm(input, hidden, LSTMConfig::default(), vb).unwrap();
        let classes = weights.num_classes;
        CandleNnLstm {
            lstm,
            fc_w_t: tensor(&weights.fc_w, &[classes, hidden])
                .t()
                .unwrap()
                .contiguous()
                .unwrap(),
            fc_b: tensor(&weights.fc_b, &[classes]),
        }
    }

    fn probabilities(&self, x: &Tensor) -> Tensor {
        let states = self.lstm.seq(x).unwrap();
        let h = states.last().unwrap().h();
        let logits = h
            .matmul(&self.fc_w_t)
            .unwrap()
            .broadcast_add(&self.fc_b)
            .unwrap();
        candle_nn::ops::softmax_last_dim(&logits).unwrap()
    }
}

/// Deterministic pseudo-random rows in roughly [-2, 2], like normalized residuals.
fn rows(len: usize, seed: u64) -> Vec<f32> {
    let mut state = seed;
    (0..len)
        .map(|_| {
            state = state
                .wrapping_mul(6_364_136_223_846_793_005)
                .wrapping_add(1_442_695_040_888_963_407);
            ((state >> 40) as f32 / (1u64 << 24) as f32) * 4.0 - 2.0
        })
        .collect()
}

impl Case {
    fn new(id: String, meta: ModelMeta, weights: &ModelWeights) -> Case {
        let steps = meta.window;
        let input = weights.input_size();
        let classes = weights.num_classes;
        let hidden = weights.last_hidden_size();
        assert_eq!(weights.layers.len(), 1, "the benches assume one LSTM layer");
        let engine = Model::from_weights(meta, weights).expect("engine model");
        let candle = LstmClassifier::from_weights(weights).expect("candle model");
        Case {
            id,
            engine,
            candle,
            candle_nn: CandleNnLstm::new(weights),
            window: rows(steps * input, SEED ^ hidden as u64),
            steps,
            input,
            hidden,
            classes,
        }
    }

    /// A random model of the same shape as `shipped` with hidden size `hidden`.
    fn random_like(name: &str, shipped: &Model, hidden: usize) -> Case {
        let meta = shipped.meta().clone();
        let weights = ModelWeights::random(
            shipped.input_size(),
            &[hidden],
            shipped.num_classes(),
            SEED + hidden as u64,
        );
        Case::new(format!("{name}_h{hidden}"), meta, &weights)
    }

    fn shipped(name: &str, model: &Model) -> Case {
        Case::new(
            format!("shipped_{name}"),
            model.meta().clone(),
            &model.weights(),
        )
    }

    fn step_flops(&self) -> f64 {
        let (i, h) = (self.input as f64, self.hidden as f64);
        2.0 * GATES as f64 * h * (i + h) + GATES as f64 * h + 5.0 * h
    }

    fn window_flops(&self) -> f64 {
        let (h, c) = (self.hidden as f64, self.classes as f64);
        self.steps as f64 * self.step_flops() + 2.0 * c * (h + 1.0)
    }

    fn tensor(&self) -> Tensor {
        Tensor::from_slice(&self.window, (1, self.steps, self.input), &Device::Cpu).unwrap()
    }
}

/// The shipped staggered-stream spacing (at least 1, so the bench always has streams to time).
fn shipped_spacing() -> usize {
    let config = shipped_config(&weights_dir()).expect("weights/detector.json");
    (config.region_stream_spacing as usize).max(1)
}

fn cases() -> Vec<Case> {
    let dir = weights_dir();
    let region = Model::from_file(&dir.join("region.safetensors")).expect("shipped region model");
    let locator =
        Model::from_file(&dir.join("locator-r1.safetensors")).expect("shipped locator model");
    let mut cases = vec![
        Case::shipped("region", &region),
        Case::shipped("locator_r1", &locator),
    ];
    for hidden in HIDDEN_SIZES {
        cases.push(Case::random_like("region", &region, hidden));
        cases.push(Case::random_like("locator", &locator, hidden));
    }
    cases
}

fn check_agreement(case: &mut Case) {
    // The three implementations compute the same function: a benchmark of a wrong result
    // would be meaningless.
    let ours = case.engine.classify_window(&case.window).unwrap().to_vec();
    let x = case.tensor();
    let logits = case.candle.forward_detached(&x).unwrap();
    let candle: Vec<f32> = candle_nn::ops::softmax_last_dim(&logits)
        .unwrap()
        .flatten_all()
        .unwrap()
        .to_vec1()
        .unwrap();
    let nn: Vec<f32> = case
        .candle_nn
        .probabilities(&x)
        .flatten_all()
        .unwrap()
        .to_vec1()
        .unwrap();
    for ((a, b), c) in ours.iter().zip(&candle).zip(&nn) {
        assert!(
            (a - b).abs() < 1e-4 && (a - c).abs() < 1e-4,
            "{}: {a} {b} {c}",
            case.id
        );
    }
}

fn lstm(c: &mut Criterion) {
    let mut cases = cases();
    for case in &mut cases {
        check_agreement(case);
    }
    let mut group = c.benchmark_group(GROUP);
    group
        .sample_size(10)
        .warm_up_time(Duration::from_millis(300))
        .measurement_time(Duration::from_millis(700));
    for case in &mut cases {
        group.throughput(Throughput::Elements(1));
        let row: Vec<f32> = case.window[..case.input].to_vec();
        let engine = &mut case.engine;
        engine.reset();
        group.bench_with_input(BenchmarkId::new("step", &case.id), &row, |b, row| {
            b.iter(|| engine.step(std::hint::black_box(row)).unwrap()[0])
        });
        group.throughput(Throughput::Elements(case.steps as u64));
        group.bench_with_input(
            BenchmarkId::new("window", &case.id),
            &case.window,
            |b, window| {
                b.iter(|| {
                    engine
                        .classify_window(std::hint::black_box(window))
                        .unwrap()[0]
                })
            },
        );
        let mut streams = StaggeredStreams::new(engine, case.steps, shipped_spacing());
        for row in case.window.chunks_exact(case.input) {
            streams.push(engine, row).unwrap();
        }
        group.throughput(Throughput::Elements(streams.steps_per_row() as u64));
        group.bench_with_input(BenchmarkId::new("staggered", &case.id), &row, |b, row| {
            b.iter(|| {
                streams
                    .push(engine, std::hint::black_box(row))
                    .unwrap()
                    .map(|p| p[0])
            })
        });
        let (candle, window, shape) = (&case.candle, &case.window, (1, case.steps, case.input));
        group.bench_function(BenchmarkId::new("candle_train", &case.id), |b| {
            b.iter(|| {
                let x = Tensor::from_slice(window, shape, &Device::Cpu).unwrap();
                let logits = candle.forward_detached(&x).unwrap();
                candle_nn::ops::softmax_last_dim(&logits).unwrap()
            })
        });
        let nn = &case.candle_nn;
        group.bench_function(BenchmarkId::new("candle_nn", &case.id), |b| {
            b.iter(|| {
                let x = Tensor::from_slice(window, shape, &Device::Cpu).unwrap();
                nn.probabilities(&x)
            })
        });
    }
    group.finish();
}

fn print_table(since: SystemTime) {
    let cases = cases();
    let peak = PeakEstimate::detect();
    let timing = |function: &str, id: &str| measured(GROUP, function, id, since);
    let spacing = shipped_spacing();
    println!();
    println!("## LSTM inference, one core (criterion: median, fastest sample in brackets)");
    println!();
    println!("{}", peak.describe());
    println!();
    println!(
        "| model | I | H | T | one step | window | staggered (k = {spacing}) | ns per LSTM step in a window | GFLOP/s in a window | candle, train model | candle_nn | candle / window (medians) | candle / staggered |"
    );
    println!("|---|---|---|---|---|---|---|---|---|---|---|---|---|");
    for case in &cases {
        let step = timing("step", &case.id);
        let window = timing("window", &case.id);
        let staggered = timing("staggered", &case.id);
        let staggered_ratio = match (staggered, candle_median(&timing, &case.id)) {
            (Some(s), Some(c)) => format!("{:.0}x", c / s.median_ns),
            _ => "not measured".into(),
        };
        let candle = timing("candle_train", &case.id);
        let nn = timing("candle_nn", &case.id);
        let ratio = match (window, candle, nn) {
            (Some(w), Some(c), Some(n)) => format!(
                "{:.0}x / {:.0}x",
                c.median_ns / w.median_ns,
                n.median_ns / w.median_ns
            ),
            _ => "not measured".into(),
        };
        let steps = case.steps as f64;
        let flops = case.window_flops();
        println!(
            "| {} | {} | {} | {} | {} | {} | {} | {} | {} | {} | {} | {} | {} |",
            case.id,
            case.input,
            case.hidden,
            case.steps,
            both(step, human_ns),
            both(window, human_ns),
            both(staggered, human_ns),
            both(window, |t| format!("{:.0}", t / steps)),
            // Throughput: the fastest sample gives the higher figure, so brackets hold it too.
            both(window, |t| format!("{:.2}", flops / t)),
            both(candle, human_ns),
            both(nn, human_ns),
            ratio,
            staggered_ratio,
        );
    }
    println!();
    println!(
        "one step = one streaming Model::step; window = classify_window over T steps; staggered = \
         one StaggeredStreams::push at spacing k (ceil((T + k - 1) / k) LSTM steps, a window-like \
         output every step); candle columns: the same window (batch 1, softmax included), \
         candle / staggered against the faster candle. GFLOP/s = (T x (8H(I+H) + 9H) + 2C(H+1)) \
         / window time."
    );
}

/// The faster of the two candle medians: the alternative a user would keep.
fn candle_median(timing: &impl Fn(&str, &str) -> Option<Timing>, id: &str) -> Option<f64> {
    let train = timing("candle_train", id).map(|t| t.median_ns);
    let nn = timing("candle_nn", id).map(|t| t.median_ns);
    match (train, nn) {
        (Some(a), Some(b)) => Some(a.min(b)),
        (a, b) => a.or(b),
    }
}

/// `median (fastest)` of a timing, each formatted by `format`.
fn both(timing: Option<Timing>, format: impl Fn(f64) -> String) -> String {
    timing.map_or("not measured".into(), |t| {
        format!("{} ({})", format(t.median_ns), format(t.fastest_ns))
    })
}

criterion_group!(benches, lstm);

fn main() {
    let since = SystemTime::now();
    benches();
    Criterion::default().configure_from_args().final_summary();
    print_table(since);
}

//! Hand-made models whose outputs the detector tests control, shared by the `detector_*` test
//! modules (as `support`), the daemon and replay helpers, and `detector_no_alloc.rs` (a binary
//! of its own, which includes this file by path).
//!
//! # The "code" LSTM
//!
//! One input feature, one hidden unit, no recurrence. The LSTM gate biases are ±100, which the
//! engine's `sigmoid` maps to exactly 1 or exactly 0 in f32 (`exp(100)` overflows), so every
//! step the input gate and output gate are 1 and the forget gate is 0:
//!
//! ```text
//! c_t = 0·c_{t−1} + 1·tanh(x_t) = tanh(x_t)        h_t = tanh(c_t) = tanh(tanh(x_t))
//! ```
//!
//! The output therefore depends on the window's last (normalised) value only, exactly. The fc
//! layer turns `h` into a nearest-centre classifier: with centre `c_k` for class `k`, weight
//! `2βc_k` and bias `−βc_k²` give `logit_k = β(h² − (h − c_k)²)`, so the softmax is
//! `softmax_k(−β(h − c_k)²)`: feeding `h = c_k` makes class `k` the top class with probability
//! close to 1 (0.9997 for centres 0.3 apart and β = 100), and values between centres give
//! mixtures. Centres are evenly spaced in [−0.6, 0.6], inside the range of `tanh(tanh(x))`.
//!
//! The region model reads the roll residual, the locators the pitch residual, so a test drives
//! the two stages independently. Both use non-trivial normalisation (mean and std in the
//! metadata), which pins that the detector feeds its already-normalised windows to the models
//! without normalising twice. Class orders are deliberately not sorted (the "no fault" class
//! sits in the middle of the region classes, locator motors are in descending order), which
//! pins that classes are mapped through `class_targets`, not by position.
#![allow(dead_code)]

use std::path::{Path, PathBuf};

use rotorfdi::detector::{
    Detector, DetectorConfig, DetectorEvent, FaultDecision, REGION_FILE, locator_file_name,
};
use rotorfdi_lstm::{FORMAT_VERSION, LayerWeights, Model, ModelMeta, ModelRole, ModelWeights};
use rotorfdi_residual::{PipelineEvent, ResidualStep};
use rotorfdi_sim::{Airframe, Effectiveness, Partition};

/// Grid rate of every test model.
pub const RATE_HZ: f64 = 50.0;
/// Region window length of the test models (short, so tests run many scenarios quickly).
pub const REGION_WINDOW: usize = 4;
/// Locator window length: longer than the region window, like the paper's 150 vs 130.
pub const LOCATOR_WINDOW: usize = 6;
/// Sharpness of the nearest-centre softmax.
const BETA: f32 = 100.0;

pub const REGION_MEAN: f32 = 0.05;
pub const REGION_STD: f32 = 0.5;
pub const LOCATOR_MEAN: f32 = -0.02;
pub const LOCATOR_STD: f32 = 0.25;

/// Airframe files shipped with the simulator.
pub fn airframe_path(name: &str) -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("sim/airframes")
        .join(format!("{name}.toml"))
}

pub fn partition_of(name: &str) -> Partition {
    let airframe = Airframe::from_file(&airframe_path(name)).unwrap();
    assert_eq!(airframe.name, name);
    Effectiveness::from_airframe(&airframe).partition()
}

/// Every airframe in `sim/airframes`, by name.
pub fn all_airframes() -> Vec<String> {
    let dir = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("sim/airframes");
    let mut names: Vec<String> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|e| e == "toml"))
        .map(|p| p.file_stem().unwrap().to_string_lossy().into_owned())
        .collect();
    names.sort();
    names
}

/// Centre of class `k` of `classes` in `h` space.
pub fn centre(k: usize, classes: usize) -> f32 {
    if classes <= 1 {
        0.0
    } else {
        -0.6 + 1.2 * k as f32 / (classes - 1) as f32
    }
}

/// The code LSTM (see the file documentation) for `classes` classes.
pub fn code_weights(classes: usize) -> ModelWeights {
    let layer = LayerWeights {
        input_size: 1,
        hidden_size: 1,
        // Gate rows i, f, g, o: only the candidate sees the input.
        w_ih: vec![0.0, 0.0, 1.0, 0.0],
        w_hh: vec![0.0; 4],
        b_ih: vec![100.0, -100.0, 0.0, 100.0],
        b_hh: vec![0.0; 4],
    };
    let centres: Vec<f32> = (0..classes).map(|k| centre(k, classes)).collect();
    ModelWeights {
        layers: vec![layer],
        num_classes: classes,
        fc_w: centres.iter().map(|c| 2.0 * BETA * c).collect(),
        fc_b: centres.iter().map(|c| -BETA * c * c).collect(),
    }
}

/// Normalised input that puts `h` at `target`: `x = atanh(atanh(target))`.
pub fn code_input(target: f32) -> f32 {
    f64::from(target).atanh().atanh() as f32
}

/// Metadata shared by the test models.
pub fn meta(
    role: ModelRole,
    airframe: &str,
    rotor_count: usize,
    feature: &str,
    (mean, std, window): (f32, f32, usize),
    class_targets: Vec<Option<u32>>,
) -> ModelMeta {
    ModelMeta {
        format_version: FORMAT_VERSION,
        role,
        airframe: airframe.to_string(),
        rotor_count,
        features: vec![feature.to_string()],
        mean: vec![mean],
        std: vec![std],
        window,
        rate_hz: RATE_HZ,
        labels: class_targets
            .iter()
            .map(|t| match t {
                None => "no_fault".to_string(),
                Some(n) => format!("target_{n}"),
            })
            .collect(),
        class_targets,
        provenance: serde_json::json!({ "test": "detector" }),
    }
}

/// Region class targets: the partition's regions in number order with "no fault" inserted in
/// the middle.
pub fn region_targets(partition: &Partition) -> Vec<Option<u32>> {
    let mut targets: Vec<Option<u32>> = partition
        .regions
        .iter()
        .map(|r| Some(r.number as u32))
        .collect();
    targets.insert(targets.len().div_ceil(2), None);
    targets
}

/// Locator class targets: the region's motors in descending order.
pub fn locator_targets(motors: &[usize]) -> Vec<Option<u32>> {
    motors.iter().rev().map(|&m| Some(m as u32)).collect()
}

pub fn region_model_with(meta: ModelMeta) -> Model {
    let classes = meta.class_targets.len();
    Model::from_weights(meta, &code_weights(classes)).unwrap()
}

pub fn locator_model_with(meta: ModelMeta) -> Model {
    region_model_with(meta)
}

/// Normalised motor commands of `rotors` rotors whose spreads `(c − c̄)/c̄` are `s1` for rotor 1
/// and `s2` for rotor 2, the rest sharing what keeps the mean spread 0 (so the mean command is
/// exactly 0.5): what a rig reading `command_1` and `command_2` sees.
pub fn commands_with_spreads(rotors: usize, s1: f32, s2: f32) -> Vec<f64> {
    let rest = -(f64::from(s1) + f64::from(s2)) / (rotors - 2) as f64;
    let mut c = vec![0.5 * (1.0 + rest); rotors];
    c[0] = 0.5 * (1.0 + f64::from(s1));
    c[1] = 0.5 * (1.0 + f64::from(s2));
    c
}

/// A partition with matching code models.
#[derive(Clone)]
pub struct Rig {
    pub airframe: String,
    pub partition: Partition,
    pub region: Model,
    pub locators: Vec<Model>,
}

impl Rig {
    pub fn new(airframe: &str) -> Rig {
        Rig::reading(airframe, "roll", "pitch")
    }

    /// A rig whose region model reads `region_feature` and whose locators read
    /// `locator_feature` (with the same normalisation and classes as [`Rig::new`]'s), e.g. a
    /// with-commands set reading `command_1` and `command_2`.
    pub fn reading(airframe: &str, region_feature: &str, locator_feature: &str) -> Rig {
        let partition = partition_of(airframe);
        let rotors = partition.rotor_count;
        let region = region_model_with(meta(
            ModelRole::Region,
            airframe,
            rotors,
            region_feature,
            (REGION_MEAN, REGION_STD, REGION_WINDOW),
            region_targets(&partition),
        ));
        let locators = partition
            .regions
            .iter()
            .map(|r| {
                locator_model_with(meta(
                    ModelRole::Locator {
                        region: r.number as u32,
                    },
                    airframe,
                    rotors,
                    locator_feature,
                    (LOCATOR_MEAN, LOCATOR_STD, LOCATOR_WINDOW),
                    locator_targets(&r.motors),
                ))
            })
            .collect();
        Rig {
            airframe: airframe.to_string(),
            partition,
            region,
            locators,
        }
    }

    pub fn hexadecarotor() -> Rig {
        Rig::new("hexadecarotor")
    }

    pub fn detector(&self, config: DetectorConfig) -> Detector {
        Detector::new(
            self.region.clone(),
            self.locators.clone(),
            &self.partition,
            &self.airframe,
            config,
        )
        .unwrap()
    }

    /// Raw roll residual for which the region model's top class targets `region` (`None` = no
    /// fault), with probability close to 1.
    pub fn roll_for(&self, region: Option<usize>) -> f32 {
        let targets = &self.region.meta().class_targets;
        let class = targets
            .iter()
            .position(|t| *t == region.map(|n| n as u32))
            .unwrap();
        code_input(centre(class, targets.len())) * REGION_STD + REGION_MEAN
    }

    /// Raw roll residual halfway (in `h`) between the centres of `region` and the next class:
    /// `region` is still (or ties for) the top class but with low confidence.
    pub fn roll_between(&self, region: usize, fraction: f32) -> f32 {
        let targets = &self.region.meta().class_targets;
        let class = targets
            .iter()
            .position(|t| *t == Some(region as u32))
            .unwrap();
        let k = targets.len();
        let next = if class + 1 < k { class + 1 } else { class - 1 };
        let h = centre(class, k) + fraction * (centre(next, k) - centre(class, k));
        code_input(h) * REGION_STD + REGION_MEAN
    }

    /// Raw pitch residual for which the locator of `motor`'s region names `motor` confidently.
    pub fn pitch_for(&self, motor: usize) -> f32 {
        let locator = self.locator_of_motor(motor);
        let targets = &locator.meta().class_targets;
        let class = targets
            .iter()
            .position(|t| *t == Some(motor as u32))
            .unwrap();
        code_input(centre(class, targets.len())) * LOCATOR_STD + LOCATOR_MEAN
    }

    /// Raw (roll, pitch) residuals of a confident failure of `motor`: the region model names
    /// its region and that region's locator names it.
    pub fn failure_of(&self, motor: usize) -> (f32, f32) {
        (
            self.roll_for(Some(self.region_of(motor))),
            self.pitch_for(motor),
        )
    }

    pub fn region_of(&self, motor: usize) -> usize {
        self.partition.region_of(motor).unwrap().number
    }

    pub fn locator_of_motor(&self, motor: usize) -> &Model {
        self.locator_of_region(self.region_of(motor))
    }

    /// The locator of region `number`.
    pub fn locator_of_region(&self, number: usize) -> &Model {
        let role = ModelRole::Locator {
            region: number as u32,
        };
        self.locators
            .iter()
            .find(|m| m.meta().role == role)
            .unwrap()
    }

    /// What the region model outputs for a window whose last raw roll residual is `roll`
    /// (computed by the model itself, so thresholds can be set exactly at its output).
    pub fn region_output(&self, roll: f32) -> Vec<f32> {
        let x = (roll - REGION_MEAN) / REGION_STD;
        let mut model = self.region.clone();
        model.classify_window(&[x; REGION_WINDOW]).unwrap().to_vec()
    }

    /// What `motor`'s locator outputs for a window whose last raw pitch residual is `pitch`.
    pub fn locator_output(&self, motor: usize, pitch: f32) -> Vec<f32> {
        let x = (pitch - LOCATOR_MEAN) / LOCATOR_STD;
        let mut model = self.locator_of_motor(motor).clone();
        model
            .classify_window(&[x; LOCATOR_WINDOW])
            .unwrap()
            .to_vec()
    }
}

/// Index of the step that fills the last window when feeding starts at step 0.
pub const READY_STEP: usize = LOCATOR_WINDOW - 1;

/// The decisions among `events`, with their steps.
pub fn decision_of(events: &[(usize, DetectorEvent)]) -> Vec<(usize, FaultDecision)> {
    events
        .iter()
        .filter_map(|(k, e)| match e {
            DetectorEvent::FaultDetected(d) => Some((*k, d.clone())),
            _ => None,
        })
        .collect()
}

/// The region confirmations among `events`: (step, region number).
pub fn confirmations(events: &[(usize, DetectorEvent)]) -> Vec<(usize, usize)> {
    events
        .iter()
        .filter_map(|(k, e)| match e {
            DetectorEvent::RegionConfirmed { region, .. } => Some((*k, *region)),
            _ => None,
        })
        .collect()
}

/// Time of step `k`: an arbitrary epoch (not 0) so times cannot be confused with indices.
pub fn time_of(k: usize) -> f64 {
    (5_000 + k) as f64 / RATE_HZ
}

pub fn step_event(k: usize, roll: f32, pitch: f32) -> PipelineEvent {
    PipelineEvent::Step(ResidualStep {
        time_s: time_of(k),
        // The columns after the six residuals stay 0, however many there are.
        features: std::array::from_fn(|i| {
            [roll, pitch, 0.01, 0.0, -0.02]
                .get(i)
                .copied()
                .unwrap_or(0.0)
        }),
        commands: Default::default(),
    })
}

/// Feeds step `k` and collects its events.
pub fn feed(detector: &mut Detector, k: usize, roll: f32, pitch: f32) -> Vec<DetectorEvent> {
    detector.update(&step_event(k, roll, pitch)).collect()
}

/// Feeds steps `from..to` with constant residuals and collects every event with its step.
pub fn feed_range(
    detector: &mut Detector,
    steps: std::ops::Range<usize>,
    roll: f32,
    pitch: f32,
) -> Vec<(usize, DetectorEvent)> {
    let mut events = Vec::new();
    for k in steps {
        for event in feed(detector, k, roll, pitch) {
            events.push((k, event));
        }
    }
    events
}

pub fn argmax(values: &[f32]) -> usize {
    values
        .iter()
        .enumerate()
        .fold((0, f32::NEG_INFINITY), |(bi, bv), (i, &v)| {
            if v > bv { (i, v) } else { (bi, bv) }
        })
        .0
}

/// A fresh, empty folder under the system temp dir, unique per call, removed when the returned
/// guard drops, pass or fail (the replay and daemon tests write logs, weights and figures
/// there; left behind, they piled up by megabytes per run).
pub fn temp_dir(tag: &str) -> tempfile::TempDir {
    tempfile::Builder::new()
        .prefix(&format!("rotorfdi-{tag}-"))
        .tempdir()
        .unwrap()
}

/// Saves `model` as `dir/file` (safetensors with its metadata).
pub fn save_model_as(dir: &Path, file: &str, model: &Model) {
    rotorfdi_lstm::save_model(&dir.join(file), model.meta(), &model.weights()).unwrap();
}

/// Writes `rig`'s models into `dir` in the shipped layout: `region.safetensors` and one
/// `locator-rN.safetensors` per region.
pub fn save_rig(rig: &Rig, dir: &Path) {
    std::fs::create_dir_all(dir).unwrap();
    save_model_as(dir, REGION_FILE, &rig.region);
    for locator in &rig.locators {
        let ModelRole::Locator { region } = locator.meta().role else {
            panic!("not a locator")
        };
        save_model_as(dir, &locator_file_name(region as usize), locator);
    }
}

//! Shared by the `replay_*` tests and the binary-level ones: the repository root, throwaway
//! detectors, temporary folders, the shared real-log folder, the shipped weights and the
//! simulated orbit with one motor stop that the log round trips fly.
#![allow(dead_code)]

use crate::detector_support as support;

use std::path::{Path, PathBuf};

use rotorfdi::Monitor;
use rotorfdi::detector::{DetectorConfig, REGION_FILE};
use rotorfdi_lstm::{Model, ModelMeta, ModelRole};
use rotorfdi_residual::PipelineConfig;

pub use support::{Rig, airframe_path};

/// The repository root.
pub fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

/// Runs `command` to its end and returns its output; the test fails with the command's
/// stderr unless it exited successfully.
pub fn output_ok(command: &mut std::process::Command) -> std::process::Output {
    let output = command.output().expect("the command starts");
    assert!(
        output.status.success(),
        "{command:?} failed: {}",
        String::from_utf8_lossy(&output.stderr)
    );
    output
}

/// Runs the `rotorfdi` binary in the repository root with `args`, whatever its exit status.
pub fn rotorfdi(args: &[&str]) -> std::process::Output {
    std::process::Command::new(env!("CARGO_BIN_EXE_rotorfdi"))
        .current_dir(root())
        .args(args)
        .output()
        .unwrap()
}

/// A command's stdout or stderr as text.
pub fn text(bytes: &[u8]) -> String {
    String::from_utf8_lossy(bytes).into_owned()
}

/// The shared real third-party logs, or `None` (with the reason printed) when absent.
pub fn real_data() -> Option<PathBuf> {
    let dir = root().join("../shared/data/real");
    if dir.is_dir() {
        Some(dir)
    } else {
        println!("skipping: no real logs at {}", dir.display());
        None
    }
}

/// The shipped weights folder, or `None` (with the reason printed) until models are trained.
pub fn shipped_weights() -> Option<PathBuf> {
    let dir = root().join("weights/hexadecarotor");
    if dir.join(REGION_FILE).is_file() {
        Some(dir)
    } else {
        println!("skipping: no shipped weights yet");
        None
    }
}

/// The reference airframe file.
pub fn reference_airframe() -> PathBuf {
    airframe_path("hexadecarotor")
}

/// The reference airframe's orbit (`sim/scenarios/orbit.toml`) with `motor` stopped at
/// `at_s`, randomized by `seed`.
pub fn orbit_with_stop(motor: usize, at_s: f64, seed: u64) -> rotorfdi_sim::Flight {
    use rotorfdi_sim::{Airframe, Fault, Scenario, SimOptions, Simulation};
    let airframe = Airframe::from_file(&reference_airframe()).unwrap();
    let scenario = Scenario::from_file(&root().join("sim/scenarios/orbit.toml")).unwrap();
    Simulation::new(
        &airframe,
        &scenario,
        vec![Fault::stop(motor, at_s)],
        seed,
        SimOptions::default(),
    )
    .unwrap()
    .run()
}

// Not every test file that includes this module uses it.
#[allow(unused_imports)]
pub use support::temp_dir;

/// Region class targets with "no fault" first, then the regions in number order, so that class
/// index = region number (the figure's class axis then reads directly).
fn ordered_region_targets(rig: &Rig) -> Vec<Option<u32>> {
    std::iter::once(None)
        .chain(rig.partition.regions.iter().map(|r| Some(r.number as u32)))
        .collect()
}

/// Code-LSTM models for the reference airframe that react to real residuals: the region model
/// reads the roll residual with spread `roll_std` rad around 0 (a small residual is "no fault",
/// a large one a region), the locators the pitch residual with spread `pitch_std`. See
/// `detector_support.rs` for how these models compute.
pub fn throwaway_rig(roll_std: f32, pitch_std: f32) -> Rig {
    let mut rig = Rig::hexadecarotor();
    let rotors = rig.partition.rotor_count;
    let mut region_meta: ModelMeta = rig.region.meta().clone();
    region_meta.std = vec![roll_std];
    region_meta.mean = vec![0.0];
    region_meta.class_targets = ordered_region_targets(&rig);
    region_meta.labels = region_meta
        .class_targets
        .iter()
        .map(|t| t.map_or("no_fault".to_string(), |n| format!("region_{n}")))
        .collect();
    rig.region = support::region_model_with(region_meta);
    rig.locators = rig
        .partition
        .regions
        .iter()
        .map(|r| {
            let mut meta = support::meta(
                ModelRole::Locator {
                    region: r.number as u32,
                },
                &rig.airframe,
                rotors,
                "pitch",
                (0.0, pitch_std, support::LOCATOR_WINDOW),
                support::locator_targets(&r.motors),
            );
            meta.labels = meta
                .class_targets
                .iter()
                .map(|t| format!("motor_{}", t.unwrap_or(0)))
                .collect();
            support::locator_model_with(meta)
        })
        .collect();
    rig
}

/// Thresholds loose enough that the throwaway models decide on real flights.
pub fn loose_config() -> DetectorConfig {
    DetectorConfig {
        region_confidence: 0.6,
        region_consecutive: 3,
        locator_confidence: 0.5,
        locator_consecutive: 2,
        locator_max_wait_steps: 10,
        ..DetectorConfig::default()
    }
}

/// A monitor over `rig` with `config`, on the default 50 Hz pipeline.
pub fn monitor_of(rig: &Rig, config: DetectorConfig) -> Monitor {
    let pipeline = PipelineConfig {
        rate_hz: support::RATE_HZ,
        ..PipelineConfig::default()
    };
    Monitor::new(rig.detector(config), pipeline).unwrap()
}

/// The default throwaway monitor.
pub fn throwaway_monitor() -> Monitor {
    monitor_of(&throwaway_rig(0.05, 0.05), loose_config())
}

/// Writes `rig`'s models (and `config` as detector.json) into `dir` in the shipped layout.
pub fn write_weights(rig: &Rig, config: &DetectorConfig, dir: &Path) {
    support::save_rig(rig, dir);
    std::fs::write(
        dir.join("detector.json"),
        serde_json::to_string(config).unwrap(),
    )
    .unwrap();
}

/// Loads a model back from bytes (checks the written files are the models).
pub fn reload(path: &Path) -> Model {
    Model::from_file(path).unwrap()
}

/// Every file under `dir` (recursively) whose extension is one of `extensions`, sorted.
pub fn files_with(dir: &Path, extensions: &[&str]) -> Vec<PathBuf> {
    let mut out = Vec::new();
    let mut stack = vec![dir.to_path_buf()];
    while let Some(d) = stack.pop() {
        for entry in std::fs::read_dir(&d).unwrap() {
            let path = entry.unwrap().path();
            if path.is_dir() {
                stack.push(path);
            } else if path
                .extension()
                .and_then(|e| e.to_str())
                .is_some_and(|e| extensions.contains(&e))
            {
                out.push(path);
            }
        }
    }
    out.sort();
    out
}

/// The monitor the CLI builds from the shipped weights for the reference airframe.
pub fn shipped_monitor(dir: &Path) -> Monitor {
    let airframe = rotorfdi_sim::Airframe::from_file(&reference_airframe()).unwrap();
    rotorfdi::detector::load_monitor(dir, &airframe).unwrap()
}

/// The monitor `sim/airframes/<name>.toml`'s shipped set (`weights/<name>/`) builds, as the
/// binary loads it; `None`, with the reason printed, when there is no such set.
pub fn shipped_monitor_of(name: &str) -> Option<Monitor> {
    let weights = root().join("weights").join(name);
    if !weights.join(REGION_FILE).is_file() {
        println!("skipping: no {name} weights");
        return None;
    }
    let airframe = rotorfdi_sim::Airframe::from_file(&airframe_path(name)).unwrap();
    Some(rotorfdi::detector::load_monitor(&weights, &airframe).unwrap())
}

/// Reads and replays the log at `path` through `monitor`; a read or replay error fails the
/// test, naming the file.
pub fn replay_with(
    path: &Path,
    monitor: &Monitor,
    options: rotorfdi::replay::ReplayOptions,
) -> rotorfdi::replay::FileReplay {
    let bytes = std::fs::read(path).unwrap();
    rotorfdi::replay::replay_bytes(&path.display().to_string(), &bytes, monitor, options)
        .unwrap_or_else(|e| panic!("{}: {e}", path.display()))
}

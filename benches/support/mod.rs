//! Shared by the benches through `mod support;`: the shipped detector, simulated flights,
//! reading criterion's own estimates back for the summary tables, and an estimate of one
//! core's floating-point peak.
//!
//! The summary tables printed at the end of a bench run use criterion's own estimates (its
//! `new/estimates.json`), not a second timing loop, so the table and criterion's report always
//! agree. They show the *median* time per iteration and the *fastest sample*: the development
//! machine is shared, the median is the statistic least moved by another job taking the core
//! for a while, and the fastest sample is the best estimate of the uncontended cost (the mean
//! is in criterion's report beside them). Only estimates written by the current process are used: a benchmark skipped by a
//! filter shows as "not measured" instead of a stale figure from an earlier run.
#![allow(dead_code)]

use std::path::{Path, PathBuf};
use std::time::SystemTime;

use rotorfdi::Monitor;
use rotorfdi::feed::{Sample, sim_samples};
use rotorfdi_sim::{Airframe, Fault, Flight, Scenario, SimOptions, Simulation};

/// The residual grid rate the shipped models run at, Hz (also read from the models).
pub const GRID_HZ: f64 = 50.0;

/// The repository root.
pub fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

/// The shipped weights folder.
pub fn weights_dir() -> PathBuf {
    root().join("weights/hexadecarotor")
}

/// The reference airframe the shipped weights were trained for.
pub fn reference_airframe() -> Airframe {
    Airframe::from_file(&root().join("sim/airframes/hexadecarotor.toml")).expect("airframe")
}

/// The shipped detector in a monitor, exactly as every front end loads it.
pub fn shipped_monitor() -> Monitor {
    rotorfdi::detector::load_monitor(&weights_dir(), &reference_airframe())
        .expect("shipped detector")
}

/// One simulated orbit flight of the reference airframe (randomized, deterministic per seed).
pub fn orbit_flight(faults: Vec<Fault>, seed: u64) -> Flight {
    let scenario = Scenario::from_file(&root().join("sim/scenarios/orbit.toml")).expect("scenario");
    Simulation::new(
        &reference_airframe(),
        &scenario,
        faults,
        seed,
        SimOptions::default(),
    )
    .expect("simulation")
    .run()
}

/// A flight's samples and its length on the vehicle clock.
pub struct FlightInput {
    pub samples: Vec<Sample>,
    pub span_s: f64,
}

impl FlightInput {
    pub fn of(flight: &Flight) -> FlightInput {
        FlightInput::from_samples(sim_samples(flight))
    }

    /// The flight's samples with its motor commands.
    pub fn with_commands(flight: &Flight) -> FlightInput {
        FlightInput::from_samples(rotorfdi::feed::sim_samples_with_commands(flight))
    }

    fn from_samples(samples: Vec<Sample>) -> FlightInput {
        let span_s = match (samples.first(), samples.last()) {
            (Some(a), Some(b)) => b.time_s() - a.time_s(),
            _ => 0.0,
        };
        FlightInput { samples, span_s }
    }
}

/// Where criterion keeps its results, resolved the way criterion resolves it:
/// `$CRITERION_HOME`, else `$CARGO_TARGET_DIR/criterion`, else the `criterion` folder of the
/// target directory this bench executable lives in (`target/<profile>/deps/<bench>`).
pub fn criterion_dir() -> PathBuf {
    if let Some(home) = std::env::var_os("CRITERION_HOME") {
        return PathBuf::from(home);
    }
    if let Some(target) = std::env::var_os("CARGO_TARGET_DIR") {
        return PathBuf::from(target).join("criterion");
    }
    std::env::current_exe()
        .ok()
        .and_then(|exe| Some(exe.parent()?.parent()?.parent()?.join("criterion")))
        .unwrap_or_else(|| root().join("target/criterion"))
}

/// What criterion measured for one benchmark, per iteration, in nanoseconds.
#[derive(Debug, Clone, Copy)]
pub struct Timing {
    /// Criterion's median estimate (`estimates.json`).
    pub median_ns: f64,
    /// The fastest sample (`sample.json`: the least of time / iterations). On a shared machine
    /// this is the closest to the uncontended cost, and the right one to compare stages with.
    pub fastest_ns: f64,
}

/// What criterion measured for `group/function/parameter` (`""` for a benchmark without a
/// parameter), if it was measured by this process (started at `since`).
pub fn measured(group: &str, function: &str, parameter: &str, since: SystemTime) -> Option<Timing> {
    let dir = criterion_dir()
        .join(group)
        .join(function)
        .join(parameter)
        .join("new");
    let estimates = json_if_fresh(&dir.join("estimates.json"), since)?;
    let sample = json_if_fresh(&dir.join("sample.json"), since)?;
    let median_ns = estimates.get("median")?.get("point_estimate")?.as_f64()?;
    let numbers = |key: &str| -> Option<Vec<f64>> {
        sample
            .get(key)?
            .as_array()?
            .iter()
            .map(serde_json::Value::as_f64)
            .collect()
    };
    let fastest_ns = numbers("iters")?
        .iter()
        .zip(numbers("times")?)
        .filter(|(iters, _)| **iters > 0.0)
        .map(|(iters, time)| time / iters)
        .fold(f64::INFINITY, f64::min);
    fastest_ns.is_finite().then_some(Timing {
        median_ns,
        fastest_ns,
    })
}

fn json_if_fresh(path: &Path, since: SystemTime) -> Option<serde_json::Value> {
    let modified = std::fs::metadata(path).ok()?.modified().ok()?;
    if modified < since {
        return None;
    }
    serde_json::from_str(&std::fs::read_to_string(path).ok()?).ok()
}

/// An *estimate* of one core's peak single-precision throughput, and how it was made.
pub struct PeakEstimate {
    /// Clock from `/proc/cpuinfo` (`cpu MHz`, the first core), GHz. On a VM this is the
    /// nominal clock the hypervisor reports, not a measured turbo clock.
    pub clock_ghz: Option<f64>,
    /// The widest FMA the CPU has (runtime detection), and its FLOP per cycle.
    pub cpu_isa: &'static str,
    pub cpu_flops_per_cycle: f64,
    /// What this build was compiled for (`cfg!(target_feature)`), and its FLOP per cycle.
    pub build_isa: &'static str,
    pub build_flops_per_cycle: f64,
}

impl PeakEstimate {
    /// Detects FMA / AVX2 / AVX-512 at run time and at compile time. FLOP per cycle assume two
    /// vector FMA pipes (2 × lanes × 2 FLOP), which recent Xeons have; without FMA, one vector
    /// multiply and one vector add per cycle (lanes × 2).
    pub fn detect() -> PeakEstimate {
        let (cpu_isa, cpu_flops_per_cycle) = runtime_isa();
        let (build_isa, build_flops_per_cycle) = if cfg!(target_feature = "avx512f") {
            ("AVX-512 FMA", 64.0)
        } else if cfg!(target_feature = "fma") {
            ("AVX2 FMA", 32.0)
        } else if cfg!(target_feature = "avx") {
            ("AVX, no FMA", 16.0)
        } else if cfg!(any(target_arch = "x86_64", target_arch = "x86")) {
            ("SSE2 (x86-64 baseline), no FMA", 8.0)
        } else {
            ("unknown", 0.0)
        };
        PeakEstimate {
            clock_ghz: cpu_clock_ghz(),
            cpu_isa,
            cpu_flops_per_cycle,
            build_isa,
            build_flops_per_cycle,
        }
    }

    /// GFLOP/s of the CPU's FMA peak on one core.
    pub fn cpu_peak_gflops(&self) -> Option<f64> {
        self.clock_ghz.map(|ghz| ghz * self.cpu_flops_per_cycle)
    }

    /// GFLOP/s this build's instruction set can reach on one core.
    pub fn build_peak_gflops(&self) -> Option<f64> {
        self.clock_ghz.map(|ghz| ghz * self.build_flops_per_cycle)
    }

    /// Two lines saying what the estimate is and how it was made.
    pub fn describe(&self) -> String {
        let clock = self
            .clock_ghz
            .map_or("unknown clock".to_string(), |g| format!("{g:.2} GHz"));
        let gflops = |g: Option<f64>| g.map_or("?".to_string(), |g| format!("{g:.0}"));
        format!(
            "one-core peak ESTIMATE: {clock} (/proc/cpuinfo) x {} FLOP/cycle ({}, runtime \
             detection, 2 FMA pipes assumed) = {} GFLOP/s\n\
             this build targets {} -> {} FLOP/cycle = {} GFLOP/s reachable by the auto-vectorized kernel",
            self.cpu_flops_per_cycle,
            self.cpu_isa,
            gflops(self.cpu_peak_gflops()),
            self.build_isa,
            self.build_flops_per_cycle,
            gflops(self.build_peak_gflops()),
        )
    }
}

#[cfg(any(target_arch = "x86_64", target_arch = "x86"))]
fn runtime_isa() -> (&'static str, f64) {
    if std::is_x86_feature_detected!("avx512f") {
        ("AVX-512 FMA", 64.0)
    } else if std::is_x86_feature_detected!("fma") && std::is_x86_feature_detected!("avx2") {
        ("AVX2 FMA", 32.0)
    } else if std::is_x86_feature_detected!("avx") {
        ("AVX, no FMA", 16.0)
    } else {
        ("SSE2, no FMA", 8.0)
    }
}

#[cfg(not(any(target_arch = "x86_64", target_arch = "x86")))]
fn runtime_isa() -> (&'static str, f64) {
    ("unknown (not x86)", 0.0)
}

fn cpu_clock_ghz() -> Option<f64> {
    let text = std::fs::read_to_string("/proc/cpuinfo").ok()?;
    text.lines()
        .find(|line| line.starts_with("cpu MHz"))
        .and_then(|line| line.split(':').nth(1))
        .and_then(|mhz| mhz.trim().parse::<f64>().ok())
        .map(|mhz| mhz / 1000.0)
}

/// Formats nanoseconds with a sensible unit.
pub fn human_ns(ns: f64) -> String {
    if ns >= 1e6 {
        format!("{:.2} ms", ns / 1e6)
    } else if ns >= 1e3 {
        format!("{:.1} µs", ns / 1e3)
    } else {
        format!("{ns:.0} ns")
    }
}

/// An empty window shaped and normalized like `model`'s input, as the detector builds it.
pub fn window_of(model: &rotorfdi_lstm::Model) -> rotorfdi_residual::Window {
    let meta = model.meta();
    let spec = rotorfdi_residual::WindowSpec::from_names(
        meta.window,
        &meta.features,
        meta.mean.clone(),
        meta.std.clone(),
    )
    .expect("window spec");
    rotorfdi_residual::Window::new(spec).expect("window")
}

//! `rotorfdi replay`: flight logs through the daemon's detector, as fast as the CPU allows.
//!
//! Output modes: by default a readable timeline and summary per file; `--json` prints the
//! detector events as JSON lines in the daemon's shape (each with a `file` field) and one
//! `{"event":"summary",...}` line per file; `--summary` prints one Markdown table row per file
//! instead (with `--json`: only the summary lines). Exit status 0 when every file could be read,
//! whatever was detected, also when a file was readable but lacked attitude or setpoints (that
//! is reported as unusable); 2 when any file could not be read at all, or was refused because
//! its vehicle is not the weights' airframe (`--force-airframe` replays it anyway).

use std::fs::File;
use std::io::BufWriter;
use std::path::{Path, PathBuf};
use std::process::ExitCode;

use anyhow::{Context, Result};
use clap::Args;
use indicatif::{ProgressBar, ProgressStyle};
use rotorfdi::Monitor;
use rotorfdi::replay::{
    FileReplay, FileStatus, FileSummary, PlotOptions, ReplayEvent, ReplayOptions, plot_png,
    replay_bytes, write_annotated,
};
use rotorfdi_sim::Airframe;
use serde::Serialize;

use super::common::load_monitor;

/// Arguments of `rotorfdi replay`.
#[derive(Args, Debug)]
pub struct ReplayArgs {
    /// Flight logs: MCAP (PX4 ROS 2 topics, our simulator), PX4 ULog, MAVLink tlog or ArduPilot DataFlash (.BIN).
    #[arg(required = true)]
    pub files: Vec<PathBuf>,
    /// Folder with region.safetensors, locator-r*.safetensors and optionally detector.json
    /// (default: the shipped set for the airframe, `weights/<airframe name>/`).
    #[arg(long)]
    pub weights: Option<PathBuf>,
    /// Airframe file the weights were trained for.
    #[arg(long, default_value_os_t = super::common::shipped("sim/airframes/hexadecarotor.toml"))]
    pub airframe: PathBuf,
    /// One Markdown table row per file instead of the timeline (with a progress bar).
    #[arg(long)]
    pub summary: bool,
    /// Write the Figure 18 view as PNG here (a folder, one `<name>.png` each, for several files).
    #[arg(long)]
    pub plot: Option<PathBuf>,
    /// Write residuals, probabilities and decisions as MCAP here (a folder for several files).
    #[arg(long)]
    pub mcap_out: Option<PathBuf>,
    /// JSON lines instead of text.
    #[arg(long)]
    pub json: bool,
    /// Replay logs whose vehicle is not the weights' airframe (another rotor count, frame or
    /// motor numbering, as the log's parameters or heartbeat say). Without it such a log is
    /// refused (exit status 2), because its flags would name the wrong rotors.
    #[arg(long)]
    pub force_airframe: bool,
}

/// Runs the subcommand.
pub fn run(args: ReplayArgs) -> Result<ExitCode> {
    if cfg!(not(feature = "plot")) && args.plot.is_some() {
        anyhow::bail!(
            "--plot: this rotorfdi was built without the `plot` feature (the lean daemon build); \
             rebuild with default features to draw figures"
        );
    }
    let airframe = Airframe::from_file(&args.airframe)
        .with_context(|| format!("reading airframe {}", args.airframe.display()))?;
    let weights = super::common::weights_for(args.weights.as_deref(), &airframe)?;
    let monitor = load_monitor(&weights, &airframe)?;
    let several = args.files.len() > 1;
    for dir in [&args.plot, &args.mcap_out].into_iter().flatten() {
        if several {
            std::fs::create_dir_all(dir).with_context(|| format!("creating {}", dir.display()))?;
        }
    }
    let progress = if args.summary {
        let bar = ProgressBar::new(args.files.len() as u64).with_style(
            ProgressStyle::with_template("{bar:40} {pos}/{len} logs {elapsed_precise} {msg}")
                .unwrap_or_else(|_| ProgressStyle::default_bar()),
        );
        if !args.json {
            bar.suspend(|| println!("{}", FileSummary::markdown_header()));
        }
        bar
    } else {
        ProgressBar::hidden()
    };
    let options = ReplayOptions {
        force_airframe: args.force_airframe,
    };
    let mut unreadable = 0usize;
    for path in &args.files {
        let name = path.display().to_string();
        progress.set_message(name.clone());
        let outputs = Outputs {
            plot: args
                .plot
                .as_deref()
                .map(|p| output_path(p, path, "png", several)),
            mcap: args
                .mcap_out
                .as_deref()
                .map(|p| output_path(p, path, "mcap", several)),
        };
        let summary = match replay_file(path, &monitor, options) {
            Ok(done) => {
                let mut summary = done.summary.clone();
                for problem in write_outputs(
                    &done,
                    &outputs,
                    &PlotOptions {
                        title: name.clone(),
                        origin_s: summary.log_start_s.unwrap_or(0.0),
                        ..PlotOptions::default()
                    },
                ) {
                    progress.suspend(|| eprintln!("error: {name}: {problem:#}"));
                    summary.warnings.push(format!("{problem:#}"));
                }
                if let FileStatus::Refused { reason } = &summary.status {
                    unreadable += 1;
                    progress.suspend(|| {
                        eprintln!(
                            "error: {name}: refused: {reason} (--force-airframe replays it anyway)"
                        );
                    });
                }
                if let FileStatus::Unusable { reason } = &summary.status {
                    // The reader's notes say why (e.g. a format definition that does not parse,
                    // with its offset); the text summary of an unusable file shows none.
                    progress.suspend(|| {
                        eprintln!("{name}: read, but cannot be replayed: {reason}");
                        for warning in &summary.warnings {
                            eprintln!("{name}: note: {warning}");
                        }
                    });
                }
                if !args.summary {
                    print_events(&name, &done, args.json);
                }
                summary
            }
            Err(error) => {
                unreadable += 1;
                progress.suspend(|| eprintln!("error: {name}: {error:#}"));
                FileSummary::unreadable(&name, format!("{error:#}"))
            }
        };
        progress.suspend(|| print_summary(&summary, args.summary, args.json));
        progress.inc(1);
    }
    progress.finish_and_clear();
    Ok(if unreadable == 0 {
        ExitCode::SUCCESS
    } else {
        ExitCode::from(2)
    })
}

/// Where a file's optional outputs go.
#[derive(Debug, Clone, Default)]
pub struct Outputs {
    /// PNG path.
    pub plot: Option<PathBuf>,
    /// Annotated MCAP path.
    pub mcap: Option<PathBuf>,
}

/// `given` itself for a single file, else `given/<file stem>.<extension>`.
fn output_path(given: &Path, input: &Path, extension: &str, several: bool) -> PathBuf {
    if several {
        let stem = input
            .file_stem()
            .map_or_else(|| "log".into(), |s| s.to_string_lossy().into_owned());
        given.join(format!("{stem}.{extension}"))
    } else {
        given.to_path_buf()
    }
}

/// Reads and replays one file (the path `replay` and `demo` share).
pub fn replay_file(path: &Path, monitor: &Monitor, options: ReplayOptions) -> Result<FileReplay> {
    let bytes = std::fs::read(path).context("cannot read the file")?;
    Ok(replay_bytes(
        &path.display().to_string(),
        &bytes,
        monitor,
        options,
    )?)
}

/// Writes the plot and annotated MCAP a file asked for; returns what failed.
pub fn write_outputs(
    done: &FileReplay,
    outputs: &Outputs,
    plot: &PlotOptions,
) -> Vec<anyhow::Error> {
    let mut problems = Vec::new();
    let Some(replay) = &done.replay else {
        if outputs.plot.is_some() || outputs.mcap.is_some() {
            problems.push(anyhow::anyhow!(
                "no plot or annotated MCAP: nothing was replayed"
            ));
        }
        return problems;
    };
    if let Some(path) = &outputs.plot
        && let Err(e) = plot_png(path, replay, &done.summary.markers, plot)
    {
        problems.push(anyhow::Error::new(e).context(format!("writing {}", path.display())));
    }
    if let Some(path) = &outputs.mcap
        && let Err(e) = write_mcap(path, replay)
    {
        problems.push(e.context(format!("writing {}", path.display())));
    }
    problems
}

fn write_mcap(path: &Path, replay: &rotorfdi::replay::Replay) -> Result<()> {
    let file = File::create(path)?;
    write_annotated(BufWriter::new(file), replay)?
        .into_inner()
        .map_err(|e| anyhow::anyhow!("flushing: {}", e.error()))?;
    Ok(())
}

#[derive(Serialize)]
struct FileEvent<'a> {
    file: &'a str,
    #[serde(flatten)]
    event: &'a ReplayEvent,
}

#[derive(Serialize)]
struct SummaryLine<'a> {
    event: &'static str,
    #[serde(flatten)]
    summary: &'a FileSummary,
}

fn json_line(value: &impl Serialize) {
    match serde_json::to_string(value) {
        Ok(line) => println!("{line}"),
        Err(e) => eprintln!("error: cannot print JSON: {e}"),
    }
}

/// At most this many segment resets are listed in the text timeline (all are in the JSON).
const TIMELINE_RESETS: usize = 10;

fn print_events(name: &str, done: &FileReplay, json: bool) {
    let Some(replay) = &done.replay else { return };
    if json {
        for event in &replay.events {
            json_line(&FileEvent { file: name, event });
        }
        return;
    }
    let origin = done.summary.log_start_s.unwrap_or(0.0);
    let mut lines: Vec<(f64, String)> = Vec::new();
    let mut resets = 0usize;
    for event in &replay.events {
        let t = event.vehicle_time_s() - origin;
        let text = match event {
            ReplayEvent::Ready { .. } => "windows full, detector watching".to_string(),
            ReplayEvent::InputsChanged { inputs, .. } => {
                format!("deciding from {}", inputs.name())
            }
            ReplayEvent::Reset { reason, .. } => {
                resets += 1;
                if resets > TIMELINE_RESETS {
                    continue;
                }
                format!("segment reset: {reason}")
            }
            ReplayEvent::RegionConfirmed {
                region,
                first_evidence_time_s,
                ..
            } => format!(
                "region {region} confirmed (first evidence at {:.3} s)",
                first_evidence_time_s - origin
            ),
            ReplayEvent::RegionReleased { region, .. } => {
                format!("region {region} released: its locator named no motor, nothing flagged")
            }
            ReplayEvent::FaultDetected {
                motor,
                region,
                region_name,
                basis,
                ..
            } => format!("FAULT: motor {motor} (region {region} {region_name}, {basis:?})"),
            ReplayEvent::SeverityEstimated { text, .. } => text.clone(),
        };
        lines.push((t, text));
    }
    for marker in &done.summary.markers {
        let jump = marker.jump_deg().map_or(String::new(), |(b, a)| {
            format!(" (roll/pitch residual {b:.2}° → {a:.2}°)")
        });
        lines.push((
            marker.time_s - origin,
            format!("marker: {}{jump}", marker.description),
        ));
    }
    lines.sort_by(|a, b| a.0.total_cmp(&b.0));
    println!("== {name}");
    for (t, text) in lines {
        println!("  t = {t:9.3} s  {text}");
    }
    if resets > TIMELINE_RESETS {
        println!("  ... and {} more segment resets", resets - TIMELINE_RESETS);
    }
}

fn print_summary(summary: &FileSummary, table: bool, json: bool) {
    if json {
        json_line(&SummaryLine {
            event: "summary",
            summary,
        });
        return;
    }
    if table {
        println!("{}", summary.markdown_row());
        return;
    }
    match &summary.status {
        FileStatus::Unreadable { error } => {
            println!("== {}\n  unreadable: {error}", summary.file);
            return;
        }
        FileStatus::Unusable { reason: why } | FileStatus::Refused { reason: why } => {
            let what = match &summary.status {
                FileStatus::Refused { .. } => "refused",
                _ => "cannot be replayed",
            };
            println!(
                "== {}\n  {} file, {:.1} s, {what}: {why}",
                summary.file,
                summary.format.as_deref().unwrap_or("?"),
                summary.duration_s.unwrap_or(0.0)
            );
            return;
        }
        FileStatus::Replayed => {}
    }
    if let Some(check) = &summary.airframe_check {
        println!("  airframe {check}");
    }
    let rate = |r: Option<f64>| r.map_or("?".to_string(), |r| format!("{r:.0} Hz"));
    if let Some(input) = &summary.input {
        println!(
            "  {} file, {:.1} s; attitude {} ({} samples, {}, {} with body rates); setpoint {} ({} samples, {}{})",
            summary.format.as_deref().unwrap_or("?"),
            summary.duration_s.unwrap_or(0.0),
            summary.attitude_source.as_deref().unwrap_or("?"),
            input.attitude.samples,
            rate(input.attitude.rate_hz),
            input.with_body_rates,
            summary.setpoint_source.as_deref().unwrap_or("?"),
            input.setpoint.samples,
            rate(input.setpoint.rate_hz),
            if input.yaw_substituted > 0 {
                format!(", measured yaw used for {}", input.yaw_substituted)
            } else {
                String::new()
            },
        );
    }
    if let Some(c) = &summary.counters {
        println!(
            "  {} steps, {} segment resets ({} gaps, {} clock jumps, {} invalid samples), {} setpoints while not flying (thrust < min), {} region runs, {} locator runs",
            c.steps,
            c.segment_resets,
            c.gaps,
            c.clock_jumps,
            c.invalid,
            c.not_flying,
            c.region_runs,
            c.locator_runs
        );
    }
    let detected = if summary.faults.is_empty() {
        "no fault detected".to_string()
    } else {
        summary
            .faults
            .iter()
            .map(|f| match f.remaining_estimate {
                Some(left) => format!(
                    "motor {} ({}, {:.0} % left)",
                    f.motor,
                    f.region_name,
                    100.0 * left
                ),
                None => format!("motor {} ({})", f.motor, f.region_name),
            })
            .collect::<Vec<_>>()
            .join(", ")
    };
    let speed = summary.speed().map_or(String::new(), |s| {
        format!(", replayed at {s:.0}× real time")
    });
    println!("  {detected}{speed}");
    for warning in &summary.warnings {
        println!("  note: {warning}");
    }
}

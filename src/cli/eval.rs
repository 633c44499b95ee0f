//! `rotorfdi eval`: how good are the shipped weights, on flights they have never seen.

use std::path::PathBuf;
use std::process::ExitCode;

use anyhow::{Context, Result};
use clap::Args;
use indicatif::{ProgressBar, ProgressStyle};
use rotorfdi::baseline::BaselineConfig;
use rotorfdi::eval::{
    EvalPlan, SEVERITY_BINS, WindowLabelling, check_targets, detector_rows, evaluate,
    evaluate_reallocated_partial, evaluate_second, is_partial, markdown, partial_markdown,
    reallocated_partial_markdown, second_markdown, severity_accuracy, severity_bin,
    stage_latencies, summarize, targets_markdown, window_markdown, window_tables,
};
use rotorfdi_sim::{Airframe, Effectiveness, PhysicsMember, Scenario};
use rotorfdi_train::DatasetConfig;

use super::common::{load_attitude_monitor, load_monitor, scenario_files};
use rotorfdi::DetectorConfig;

/// Arguments of `rotorfdi eval`.
#[derive(Args, Debug)]
pub struct EvalArgs {
    /// Folder with region.safetensors and locator-r*.safetensors (default: the shipped set
    /// for the airframe, `weights/<airframe name>/`).
    #[arg(long)]
    pub weights: Option<PathBuf>,
    /// Airframe file the weights were trained for.
    #[arg(long, default_value_os_t = super::common::shipped("sim/airframes/hexadecarotor.toml"))]
    pub airframe: PathBuf,
    /// Scenario files or folders.
    #[arg(long, num_args = 1.., default_value = "sim/scenarios")]
    pub scenarios: Vec<PathBuf>,
    /// Failure flights (motors and scenarios cycle).
    #[arg(long, default_value_t = 512)]
    pub failure_flights: usize,
    /// Fault-free flight-hours.
    #[arg(long, default_value_t = 10.0)]
    pub fault_free_hours: f64,
    /// Flights with one partial failure: a rotor left with 0–80 % of its thrust, as a step or
    /// a ramp of up to 2 s, a third shaking like a cut propeller (motors and scenarios cycle).
    /// Scored in a section of their own, by remaining effectiveness; the headline figures and
    /// the targets stay on the stops and fault-free flights.
    #[arg(long, default_value_t = 0)]
    pub partial_failure_flights: usize,
    /// Flights with a second failure: a rotor stops, the simulator reallocates on each of the
    /// monitor's decisions (a closed loop), the monitor is rearmed 2 s after its decision, and
    /// on every other flight a second rotor stops 2-30 s later. Scored in a section of their
    /// own (second-motor accuracy and latency, false second flags on the reallocated flights
    /// without one).
    #[arg(long, default_value_t = 0)]
    pub second_failure_flights: usize,
    /// Flights with one partial failure (drawn as for `--partial-failure-flights`) on which
    /// the simulator reallocates on the monitor's decision, as a vehicle acting on `FDI_MASK`
    /// does: the severity estimate must be made on that vehicle. Scored in a section of their
    /// own, by remaining effectiveness.
    #[arg(long, default_value_t = 0)]
    pub reallocated_partial_flights: usize,
    /// Offset in the evaluation seed space.
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// Print JSON instead of Markdown.
    #[arg(long)]
    pub json: bool,
    /// Failure flights per motor for the window-level tables (0 skips them). Each class's
    /// 600 locator windows come from these flights only, so with few of them one hard flight
    /// moves a class by points: at 32 the worst class was 95.2 % on one seed's flights and
    /// 99.5 % on 96 (whose worst was another motor, 95.8 %). 96 costs ~30 s.
    #[arg(long, default_value_t = 96)]
    pub window_flights: usize,
    /// Label the window tables' windows as the paper does, by majority (faulty only once the
    /// failure is in more than half of the window), to compare with its per-class figures.
    /// The targets are set on the training labelling, so this cannot write the card.
    #[arg(long, conflicts_with = "write_card")]
    pub paper_labelling: bool,
    /// Detector thresholds (JSON, as `detector.json`) instead of the ones shipped with the
    /// weights: for tuning them on a seed of their own before the report run.
    #[arg(long)]
    pub detector_config: Option<PathBuf>,
    /// Thresholds for the with-commands set (`WEIGHTS/commands/`) instead of its shipped ones.
    #[arg(long)]
    pub commands_detector_config: Option<PathBuf>,
    /// Leave the with-commands set (`WEIGHTS/commands/`) out: the cascade decides from the
    /// attitude alone, as on a link that carries no motor outputs.
    #[arg(long)]
    pub attitude_only: bool,
    /// Stress test: put abrupt yaw-setpoint steps into every flight at this many per minute
    /// (drawn per flight between the two values), overriding the scenarios'. Either yaw-step
    /// flag turns them on; the other keeps the training default (0.5-3 per minute, 10-180°).
    #[arg(long, value_names = ["LO", "HI"], num_args = 2)]
    pub yaw_steps_per_minute: Option<Vec<f64>>,
    /// Size of those yaw-setpoint steps, degrees (drawn per step between the two values).
    #[arg(long, value_names = ["LO", "HI"], num_args = 2)]
    pub yaw_step_deg: Option<Vec<f64>>,
    /// Stress test: smooth every flight's path setpoint over this many seconds (drawn per
    /// flight between the two values; 0 = the raw path), overriding the scenarios'.
    #[arg(long, value_names = ["LO", "HI"], num_args = 2)]
    pub trajectory_smoothing_s: Option<Vec<f64>>,
    /// Stress test: stamp this share of flights' attitude setpoints when sent, re-sending
    /// unchanged ones, as ArduPilot's ATTITUDE_TARGET stream does (default: the scenarios',
    /// stamped when computed as PX4's uORB topics are).
    #[arg(long, value_name = "PROBABILITY")]
    pub setpoint_stamped_at_send: Option<f64>,
    /// Fly only this member of the physics family (repeatable, members of different axes
    /// combine: `--physics coast --physics ardupilot`): every stop a coast, every flight
    /// ArduPilot's controller, ... The leave-one-out table scores models trained with
    /// `rotorfdi-train --hold-out-physics NAME` here.
    #[arg(long, value_name = "MEMBER", value_parser = PhysicsMember::parse)]
    pub physics: Vec<PhysicsMember>,
    /// Also store the figures and the target checks under `"evaluation"` in the weights'
    /// `model-card.json`.
    #[arg(long)]
    pub write_card: bool,
}

/// Dataset seed of the window tables: far from the small seeds training runs use.
const WINDOW_DATASET_SEED: u64 = 0x0E7A_1000_0000;

/// The stress settings the flags ask for, checked as a dataset's would be.
fn stress_settings(args: &EvalArgs) -> Result<DatasetConfig> {
    let mut config = DatasetConfig::default();
    config.set_flight_overrides(
        args.yaw_steps_per_minute.as_deref(),
        args.yaw_step_deg.as_deref(),
        args.trajectory_smoothing_s.as_deref(),
        args.setpoint_stamped_at_send,
    );
    config.physics_only = args.physics.clone();
    config.validate().context(
        "--yaw-steps-per-minute / --yaw-step-deg / --trajectory-smoothing-s / \
         --setpoint-stamped-at-send / --physics",
    )?;
    Ok(config)
}

/// Runs the subcommand.
pub fn run(args: EvalArgs) -> Result<ExitCode> {
    let airframe = Airframe::from_file(&args.airframe)?;
    let mut scenarios: Vec<Scenario> = scenario_files(&args.scenarios)?
        .iter()
        .map(|p| Scenario::from_file(p))
        .collect::<Result<_, _>>()?;
    let stress = stress_settings(&args)?;
    for scenario in &mut scenarios {
        stress.override_randomization(&mut scenario.randomization);
    }
    let weights = super::common::weights_for(args.weights.as_deref(), &airframe)?;
    let mut monitor = if args.attitude_only {
        load_attitude_monitor(&weights, &airframe)?
    } else {
        load_monitor(&weights, &airframe)?
    };
    if let Some(path) = &args.detector_config {
        monitor
            .set_detector_config(read_config(path)?)
            .context("the --detector-config thresholds")?;
    }
    if let Some(path) = &args.commands_detector_config {
        monitor
            .set_commands_detector_config(read_config(path)?)
            .context("the --commands-detector-config thresholds")?;
    }
    if args.attitude_only {
        // Attitude only: nothing decides from the commands, though they still reach the
        // severity estimate; an attitude set's torque balance is left out too.
        let config = rotorfdi::DetectorConfig {
            torque_balance: None,
            ..*monitor.detector().config()
        };
        monitor.set_detector_config(config)?;
    }
    let plan = EvalPlan {
        failure_flights: args.failure_flights,
        fault_free_hours: args.fault_free_hours,
        seed: args.seed,
        partial_failure_flights: args.partial_failure_flights,
        ..EvalPlan::default()
    };
    let coaxial: Vec<(usize, usize)> = rotorfdi_sim::physics::coaxial_pairs(&airframe)
        .iter()
        .map(|&(top, bottom)| (top + 1, bottom + 1))
        .collect();
    let started = std::time::Instant::now();
    let tables = if args.window_flights > 0 {
        eprintln!("scoring every model on fresh labelled windows ...");
        window_tables(
            &airframe,
            &scenarios,
            monitor.detector(),
            WINDOW_DATASET_SEED + args.seed,
            args.window_flights,
            if args.paper_labelling {
                WindowLabelling::PaperMajority
            } else {
                WindowLabelling::Training
            },
        )
        .context("window-level evaluation")?
    } else {
        Vec::new()
    };
    let bar = ProgressBar::new(0).with_style(
        ProgressStyle::with_template("{bar:40} {pos}/{len} flights {elapsed_precise} eta {eta}")
            .unwrap_or_else(|_| ProgressStyle::default_bar()),
    );
    let results = evaluate(
        &plan,
        &airframe,
        &scenarios,
        &monitor,
        BaselineConfig::default(),
        &|done, total| {
            bar.set_length(total as u64);
            bar.set_position(done as u64);
        },
    )
    .context("evaluation")?;
    bar.finish_and_clear();
    let seconds = if args.second_failure_flights > 0 {
        eprintln!(
            "flying {} second-failure flights ...",
            args.second_failure_flights
        );
        evaluate_second(
            args.second_failure_flights,
            args.seed,
            &airframe,
            &scenarios,
            &monitor,
        )
        .context("second-failure evaluation")?
    } else {
        Vec::new()
    };
    let reallocated_partials = if args.reallocated_partial_flights > 0 {
        eprintln!(
            "flying {} partial failures on a reallocating vehicle ...",
            args.reallocated_partial_flights
        );
        evaluate_reallocated_partial(
            args.reallocated_partial_flights,
            args.seed,
            &airframe,
            &scenarios,
            &monitor,
            &plan.partial,
        )
        .context("closed-loop partial-failure evaluation")?
    } else {
        Vec::new()
    };
    // The partial section reads every flight (stops too, for their severity); the rest of
    // the report only the stops and the fault-free flights.
    let partial_section = partial_markdown(&results, &coaxial);
    let (partials, results): (Vec<_>, Vec<_>) = results.into_iter().partition(is_partial);
    let severity = serde_json::json!({
        "stops": severity_accuracy(&results),
        "partial_failures": severity_accuracy(&partials),
    });
    let cascade = summarize(&results, |r| r.cascade);
    let baseline = summarize(&results, |r| r.baseline);
    let cascade_stages = stage_latencies(&results);
    let targets = check_targets(&tables, &cascade);
    let detector_config = *monitor.detector().config();
    // What the card and the JSON report share; the card adds the command, the report every
    // flight.
    let figures = |extra: (&str, serde_json::Value)| {
        let mut value = serde_json::json!({
            "plan": plan, "yaw_steps": stress.yaw_steps,
            "trajectory_smoothing_s": stress.trajectory_smoothing_s,
            "setpoint_stamped_at_send": stress.setpoint_stamped_at_send,
            "physics": stress.physics_only,
            "detector_config": detector_config, "windows": tables,
            "cascade": cascade, "cascade_stages": cascade_stages, "baseline": baseline,
            "detectors": detector_rows(&results).into_iter().collect::<Vec<_>>(),
            "inputs": if monitor.commands_detector().is_some() { "attitude + motor commands" } else { "attitude only" },
            "targets": targets, "wall_time_s": started.elapsed().as_secs_f64(),
            "partial_failures": partial_failures_json(&partials), "severity": severity,
            "second_failures": seconds,
            "reallocated_partial_failures": reallocated_partials,
        });
        value[extra.0] = extra.1;
        value
    };
    if args.write_card {
        let command = std::env::args().collect::<Vec<_>>().join(" ");
        write_card(&weights, figures(("command", command.into())))?;
    }
    if args.json {
        let flights = [results.as_slice(), &partials].concat();
        let report = figures(("flights", serde_json::to_value(&flights)?));
        println!("{}", serde_json::to_string_pretty(&report)?);
    } else {
        println!(
            "## rotorfdi eval: {} on {}\n",
            weights.display(),
            airframe.name
        );
        println!(
            "{} failure flights, {:.1} fault-free hours, seed {}, {:.0} s wall time\n",
            plan.failure_flights,
            cascade.fault_free_hours,
            plan.seed,
            started.elapsed().as_secs_f64()
        );
        if !stress.physics_only.is_empty() {
            let names: Vec<&str> = stress.physics_only.iter().map(|m| m.name()).collect();
            println!("Physics: only {} on every flight\n", names.join(" + "));
        }
        if let Some(smoothing) = stress.trajectory_smoothing_s {
            println!("Stress test: every path setpoint smoothed over {smoothing} s\n");
        }
        if let Some(share) = stress.setpoint_stamped_at_send {
            println!(
                "Stress test: attitude setpoints of {:.0} % of flights stamped when sent \
                 (ArduPilot's ATTITUDE_TARGET)\n",
                100.0 * share
            );
        }
        if let Some(steps) = stress.yaw_steps {
            println!(
                "Stress test: abrupt yaw-setpoint steps in every flight, {} per minute of {} \
                 degrees\n",
                steps.per_minute, steps.step_deg
            );
        }
        print!("{}", targets_markdown(&targets));
        print!("{}", window_markdown(&tables));
        print!(
            "{}",
            markdown(
                &results,
                Effectiveness::from_airframe(&airframe).rotor_count(),
                &coaxial
            )
        );
        print!("{partial_section}");
        if !seconds.is_empty() {
            print!("{}", second_markdown(&seconds));
        }
        if !reallocated_partials.is_empty() {
            print!("{}", reallocated_partial_markdown(&reallocated_partials));
        }
    }
    Ok(ExitCode::SUCCESS)
}

/// The same detector with other thresholds for its attitude-only set (validated by the
/// The partial-failure flights' figures by bin of remaining effectiveness.
fn partial_failures_json(partials: &[rotorfdi::eval::FlightResult]) -> serde_json::Value {
    let bins: Vec<serde_json::Value> = SEVERITY_BINS
        .iter()
        .map(|(_, label)| {
            let mine: Vec<_> = partials
                .iter()
                .filter(|r| {
                    r.fault
                        .is_some_and(|f| severity_bin(f.kind.remaining()) == *label)
                })
                .cloned()
                .collect();
            serde_json::json!({"bin": label, "cascade": summarize(&mine, |r| r.cascade)})
        })
        .collect();
    serde_json::json!({"flights": partials.len(), "by_remaining": bins})
}

/// Detector thresholds from a JSON file (as `detector.json`).
fn read_config(path: &std::path::Path) -> Result<DetectorConfig> {
    let text =
        std::fs::read_to_string(path).with_context(|| format!("reading {}", path.display()))?;
    serde_json::from_str(&text).with_context(|| format!("parsing {}", path.display()))
}

/// Puts `evaluation` into the weights' model card, keeping everything else as it is.
fn write_card(weights: &std::path::Path, evaluation: serde_json::Value) -> Result<()> {
    let path = weights.join("model-card.json");
    let text =
        std::fs::read_to_string(&path).with_context(|| format!("reading {}", path.display()))?;
    let mut card: serde_json::Value =
        serde_json::from_str(&text).with_context(|| format!("parsing {}", path.display()))?;
    let Some(fields) = card.as_object_mut() else {
        anyhow::bail!("{}: not a JSON object", path.display());
    };
    fields.insert("evaluation".into(), evaluation);
    let tmp = path.with_extension("json.tmp");
    std::fs::write(&tmp, serde_json::to_string_pretty(&card)? + "\n")
        .with_context(|| format!("writing {}", tmp.display()))?;
    std::fs::rename(&tmp, &path).with_context(|| format!("replacing {}", path.display()))?;
    eprintln!("evaluation written into {}", path.display());
    Ok(())
}

//! `rotorfdi-train`: simulate flights, train the region classifier and one locator per region,
//! write `region.safetensors`, `locator-r{N}.safetensors` and `model-card.json`.
#![forbid(unsafe_code)]

use std::path::{Path, PathBuf};

use anyhow::{Context, Result, bail};
use clap::Parser;
use rotorfdi_residual::Feature;
use rotorfdi_sim::{Airframe, PhysicsMember, Scenario};
use rotorfdi_train::{ModelCard, ModelSelection, Progress, RunConfig, train_members};

/// Train the rotorfdi fault classifiers on simulated flights.
#[derive(Debug, Parser)]
#[command(version, about)]
struct Args {
    /// Airframe TOML file.
    #[arg(long)]
    airframe: PathBuf,
    /// Directory of scenario TOML files (all `*.toml` in it), or a single scenario file.
    #[arg(long)]
    scenarios: PathBuf,
    /// Output directory for the weights and the model card (default: `weights/<airframe name>`,
    /// the folder the detector looks in for that airframe).
    #[arg(long)]
    out: Option<PathBuf>,
    /// Run seed: flights, faults, splits, sampling, augmentation, initial weights, shuffles.
    #[arg(long, default_value_t = 1)]
    seed: u64,
    /// Hidden width of the region classifier.
    #[arg(long)]
    hidden_region: Option<usize>,
    /// Hidden width of the locators.
    #[arg(long)]
    hidden_locator: Option<usize>,
    /// Maximum epochs per model (early stopping may end sooner).
    #[arg(long)]
    epochs: Option<usize>,
    /// Faulty flights per motor; fault-free flights scale along (two per motor flight).
    #[arg(long)]
    flights: Option<usize>,
    /// Region-model windows per class over all splits (no-fault class and each region; the
    /// paper used 2,100 and 2,000).
    #[arg(long, value_names = ["NO_FAULT", "PER_REGION"], num_args = 2)]
    region_windows: Option<Vec<usize>>,
    /// Locator windows per motor over all splits (paper: 600).
    #[arg(long)]
    locator_windows: Option<usize>,
    /// Give each locator a `no_fault` class with this many windows over all splits (default:
    /// none, the paper's locators). The detector then flags nothing while the locator says
    /// "no fault" about a region the region model confirmed.
    #[arg(long)]
    locator_no_fault_windows: Option<usize>,
    /// Locator window length, 50 Hz steps (paper: 150). The detector reads each model's window
    /// from its metadata, so any length deploys as is.
    #[arg(long)]
    locator_window: Option<usize>,
    /// Locator windows count as faulty from this many 50 Hz steps after the failure (default
    /// 10, when the paper's cascade first asks a locator; lower it when the detector's
    /// `locator_lead_votes` asks sooner).
    #[arg(long)]
    locator_min_post_fault_steps: Option<usize>,
    /// Region-model windows count as faulty from this many 50 Hz steps after the failure
    /// (default 5).
    #[arg(long)]
    region_min_post_fault_steps: Option<usize>,
    /// Draw this share of each region's windows from those ending at most SECONDS after the
    /// failure, the rest uniformly from 0.1-3 s (default: all uniform). Shows the model more of
    /// the onset, where the detector has to decide.
    #[arg(long, value_names = ["FRACTION", "SECONDS"], num_args = 2)]
    region_early_windows: Option<Vec<f64>>,
    /// The same for each locator's motor classes.
    #[arg(long, value_names = ["FRACTION", "SECONDS"], num_args = 2)]
    locator_early_windows: Option<Vec<f64>>,
    /// Put abrupt yaw-setpoint steps into every flight at this many per minute (drawn per
    /// flight between the two values), overriding the scenarios'. Either yaw-step flag turns
    /// them on; the other keeps its default (0.5-3 per minute, 10-180 degrees).
    #[arg(long, value_names = ["LO", "HI"], num_args = 2)]
    yaw_steps_per_minute: Option<Vec<f64>>,
    /// Size of those yaw-setpoint steps, degrees (drawn per step between the two values).
    #[arg(long, value_names = ["LO", "HI"], num_args = 2)]
    yaw_step_deg: Option<Vec<f64>>,
    /// Smooth every flight's path setpoint over this many seconds (drawn per flight between
    /// the two values; the trajectory generator's jerk limit, 0 = the raw path), overriding the
    /// scenarios'.
    #[arg(long, value_names = ["LO", "HI"], num_args = 2)]
    trajectory_smoothing_s: Option<Vec<f64>>,
    /// Stamp the attitude setpoints of this share of flights when they are sent, re-sending
    /// unchanged ones (ArduPilot's ATTITUDE_TARGET), overriding the scenarios' (default 0:
    /// stamped when computed, PX4's uORB).
    #[arg(long, value_name = "PROBABILITY")]
    setpoint_stamped_at_send: Option<f64>,
    /// Region-model inputs, comma-separated feature names (default: the paper's
    /// `roll,pitch,roll_rate,pitch_rate`; add e.g. `roll_setpoint_rate,pitch_setpoint_rate`).
    #[arg(long, value_delimiter = ',', value_parser = Feature::parse)]
    region_features: Option<Vec<Feature>>,
    /// Locator inputs, comma-separated feature names (default: the six residuals).
    #[arg(long, value_delimiter = ',', value_parser = Feature::parse)]
    locator_features: Option<Vec<Feature>>,
    /// Fly this scenario N times as often as the others, as NAME=N (repeatable; e.g.
    /// `attitude_steps=3`); 0 leaves it out.
    #[arg(long, value_name = "NAME=N", value_parser = parse_scenario_weight)]
    scenario_weight: Vec<(String, usize)>,
    /// Leave this member of the physics family out of every flight (repeatable; e.g. `coast`,
    /// `ardupilot`, `no_spin_inertia`): a leave-one-out run, scored on it afterwards with
    /// `rotorfdi eval --physics NAME`.
    #[arg(long, value_name = "MEMBER", value_parser = PhysicsMember::parse)]
    hold_out_physics: Vec<PhysicsMember>,
    /// Share of faulty flights whose rotor keeps part of its thrust (a loss of effectiveness,
    /// step or ramp of up to 2 s, some shaking like a cut propeller) instead of stopping.
    #[arg(long, default_value_t = 0.0)]
    partial_failure_share: f64,
    /// Remaining effectiveness of those partial failures, drawn between the two values.
    #[arg(long, value_names = ["LO", "HI"], num_args = 2, default_values_t = [0.0, 0.7])]
    partial_remaining: Vec<f64>,
    /// Share of flights flown on a vehicle that already lost another rotor and was
    /// reallocated before the first window (the second-failure case; `rotorfdi eval
    /// --second-failure-flights` scores it).
    #[arg(long, default_value_t = 0.0)]
    reallocated_share: f64,
    /// Threads simulating flights (the dataset does not depend on it).
    #[arg(long)]
    threads: Option<usize>,
    /// Train only these models (`region` or `locators`) and merge them into the model card
    /// already in `--out`; the others stay as they are.
    #[arg(long, value_enum, default_value_t = Only::All)]
    only: Only,
    /// Write ensemble member K (2, 3, …) of the `--only` models instead of replacing them:
    /// `region-K.safetensors` or `locator-rN-K.safetensors` beside the set in `--out`, which
    /// the detector averages with the plain files; the card lists them with `member_of`, and
    /// the run's dataset settings under `ensemble_members`.
    #[arg(long, value_name = "K", value_parser = clap::value_parser!(u64).range(2..))]
    member: Option<u64>,
    /// Mine the region model's hard no-fault windows with this region model (e.g. the shipped
    /// `weights/region.safetensors`) instead of by residual energy.
    #[arg(long)]
    hard_negative_model: Option<PathBuf>,
    /// Mine each locator's hard no-fault windows (needs `--locator-no-fault-windows`) with this
    /// region model: the healthy windows it most takes for a failure in the locator's region,
    /// where the detector would ask that locator for a motor.
    #[arg(long)]
    locator_hard_negative_model: Option<PathBuf>,
    /// Small datasets, narrow models, five epochs: checks the pipeline in well under a minute.
    #[arg(long)]
    quick: bool,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
enum Only {
    All,
    Region,
    Locators,
}

/// Puts a partial run's models, histories and settings into the card in `out`, recording the
/// run under `"partial_runs"`. Without a card there yet, the partial card is written as is.
/// An ensemble member's run (`member` ≥ 2) leaves the card's `config` (the first members')
/// alone and records its own under `"ensemble_members"`.
fn merge_card(
    out: &Path,
    card: &ModelCard,
    selection: ModelSelection,
    member: usize,
) -> Result<()> {
    let path = out.join("model-card.json");
    let fresh = serde_json::to_value(card)?;
    let merged = match std::fs::read_to_string(&path) {
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => fresh,
        Err(e) => return Err(e).with_context(|| format!("reading {}", path.display())),
        Ok(text) => {
            let mut old: serde_json::Value = serde_json::from_str(&text)
                .with_context(|| format!("parsing {}", path.display()))?;
            let part = match selection {
                ModelSelection::Region => "region",
                _ => "locator",
            };
            for (key, list) in [("models", &fresh["models"]), ("history", &fresh["history"])] {
                let file_of = |v: &serde_json::Value| {
                    if key == "models" {
                        v["file"].clone()
                    } else {
                        v[0].clone()
                    }
                };
                let Some(entries) = old[key].as_array_mut() else {
                    bail!("{}: no {key} list", path.display());
                };
                for new in list.as_array().into_iter().flatten() {
                    match entries.iter_mut().find(|e| file_of(e) == file_of(new)) {
                        Some(slot) => *slot = new.clone(),
                        None => entries.push(new.clone()),
                    }
                }
            }
            let run = serde_json::json!({
                "selection": selection, "git_commit": fresh["git_commit"],
                "created_unix_s": fresh["created_unix_s"], "total_time_s": fresh["total_time_s"],
                "command": std::env::args().collect::<Vec<_>>().join(" "),
            });
            if member <= 1 {
                old["config"]["dataset"] = fresh["config"]["dataset"].clone();
                old["config"][part] = fresh["config"][part].clone();
            } else {
                let files: Vec<_> = card.models.iter().map(|m| m.file.clone()).collect();
                let entry = serde_json::json!({
                    "kind": if part == "region" { "region" } else { "locators" },
                    "member": member, "files": files,
                    "dataset_config": fresh["config"]["dataset"], "training": fresh["config"][part],
                    "run": run, "dataset_generation_s": fresh["dataset_generation_s"],
                    "flights": fresh["flights"],
                });
                match old["ensemble_members"].as_array_mut() {
                    Some(members) => members.push(entry),
                    None => old["ensemble_members"] = serde_json::json!([entry]),
                }
            }
            match old["partial_runs"].as_array_mut() {
                Some(runs) => runs.push(run),
                None => old["partial_runs"] = serde_json::json!([run]),
            }
            old
        }
    };
    std::fs::write(&path, serde_json::to_string_pretty(&merged)? + "\n")
        .with_context(|| format!("writing {}", path.display()))?;
    Ok(())
}

fn scenario_files(path: &Path) -> Result<Vec<PathBuf>> {
    if path.is_file() {
        return Ok(vec![path.to_owned()]);
    }
    let mut files: Vec<PathBuf> = std::fs::read_dir(path)
        .with_context(|| format!("reading scenario directory {}", path.display()))?
        .filter_map(|entry| entry.ok().map(|e| e.path()))
        .filter(|p| p.extension().is_some_and(|ext| ext == "toml"))
        .collect();
    // Sorted so the scenario order, and with it every flight, does not depend on the
    // file system's listing order.
    files.sort();
    if files.is_empty() {
        bail!("no *.toml scenario files in {}", path.display());
    }
    Ok(files)
}

fn main() -> Result<()> {
    let args = Args::parse();
    // candle splits every matrix product over RAYON_NUM_THREADS threads (all cores if unset).
    // At our model sizes the split costs more than it saves: a hidden-64 locator epoch took
    // 34.5 s on two cores and 19.5 s on one, with bit-identical results.
    let cores = std::thread::available_parallelism().map_or(1, |n| n.get());
    if std::env::var_os("RAYON_NUM_THREADS").is_none() && cores > 1 {
        eprintln!(
            "note: RAYON_NUM_THREADS is unset, so training splits each matrix product over \
             {cores} threads; RAYON_NUM_THREADS=1 trains these models faster, with the same \
             weights (flights are still simulated on --threads)"
        );
    }
    if args.member.is_some() && matches!(args.only, Only::All) {
        bail!(
            "--member needs --only region or --only locators: a member joins a set already in --out"
        );
    }
    let airframe = Airframe::from_file(&args.airframe)
        .with_context(|| format!("loading airframe {}", args.airframe.display()))?;
    let scenarios = scenario_files(&args.scenarios)?
        .iter()
        .map(|p| Scenario::from_file(p).with_context(|| format!("loading {}", p.display())))
        .collect::<Result<Vec<_>>>()?;

    let mut config = if args.quick {
        RunConfig::quick(args.seed)
    } else {
        RunConfig::paper(args.seed)
    };
    if let Some(hidden) = args.hidden_region {
        config.region.hidden = vec![hidden];
    }
    if let Some(hidden) = args.hidden_locator {
        config.locator.hidden = vec![hidden];
    }
    if let Some(epochs) = args.epochs {
        config.region.max_epochs = epochs;
        config.locator.max_epochs = epochs;
    }
    if let Some(flights) = args.flights {
        config.dataset.faulty_flights_per_motor = flights;
        config.dataset.fault_free_flights = 2 * flights;
    }
    if let Some(&[no_fault, per_region]) = args.region_windows.as_deref() {
        config.dataset.targets.region_no_fault = no_fault;
        config.dataset.targets.region_per_region = per_region;
    }
    if let Some(per_motor) = args.locator_windows {
        config.dataset.targets.locator_per_motor = per_motor;
    }
    if let Some(windows) = args.locator_no_fault_windows {
        config.dataset.targets.locator_no_fault = windows;
    }
    if let Some(path) = &args.hard_negative_model {
        config.dataset.hard_negative_model = Some(path.clone());
    }
    if let Some(path) = &args.locator_hard_negative_model {
        config.dataset.locator_hard_negative_model = Some(path.clone());
    }
    if let Some(steps) = args.locator_window {
        config.dataset.locator_window = steps;
    }
    if let Some(steps) = args.locator_min_post_fault_steps {
        config.dataset.locator_labels.min_post_fault_steps = steps;
    }
    if let Some(steps) = args.region_min_post_fault_steps {
        config.dataset.labels.min_post_fault_steps = steps;
    }
    if let Some(&[fraction, seconds]) = args.region_early_windows.as_deref() {
        config.dataset.labels.early_fraction = fraction;
        config.dataset.labels.early_s = seconds;
    }
    if let Some(&[fraction, seconds]) = args.locator_early_windows.as_deref() {
        config.dataset.locator_labels.early_fraction = fraction;
        config.dataset.locator_labels.early_s = seconds;
    }
    config.dataset.set_flight_overrides(
        args.yaw_steps_per_minute.as_deref(),
        args.yaw_step_deg.as_deref(),
        args.trajectory_smoothing_s.as_deref(),
        args.setpoint_stamped_at_send,
    );
    if let Some(features) = &args.region_features {
        config.dataset.region_features = features.clone();
    }
    if let Some(features) = &args.locator_features {
        config.dataset.locator_features = features.clone();
    }
    if let Some(threads) = args.threads {
        config.dataset.threads = threads;
    }
    config
        .dataset
        .scenario_weights
        .extend(args.scenario_weight.iter().cloned());
    config
        .dataset
        .physics_held_out
        .extend(args.hold_out_physics.iter().copied());
    config.dataset.partial_failure_share = args.partial_failure_share;
    config.dataset.reallocated_share = args.reallocated_share;
    if let (&[lo, hi], true) = (
        &args.partial_remaining[..],
        args.partial_failure_share > 0.0,
    ) {
        config.dataset.partial.remaining = rotorfdi_sim::Range::Between([lo, hi]);
    }

    eprintln!(
        "airframe {} ({} rotors), {} scenarios, {} fault-free + {} faulty flights, seed {}",
        airframe.name,
        airframe.rotor_count(),
        scenarios.len(),
        config.dataset.fault_free_flights,
        config.dataset.faulty_flights_per_motor * airframe.rotor_count(),
        args.seed
    );
    let selection = match args.only {
        Only::All => ModelSelection::All,
        Only::Region => ModelSelection::Region,
        Only::Locators => ModelSelection::Locators,
    };
    // A quad's or a hexa's regions are one rotor each: no locator to train, so no flights to
    // fly for them (that was 10 of a hexa set's 25 minutes).
    let partition = rotorfdi_sim::Effectiveness::from_airframe(&airframe).partition();
    if selection == ModelSelection::Locators && partition.regions.iter().all(|r| r.motors.len() < 2)
    {
        eprintln!(
            "{}: every region is one rotor, so there is no locator to train",
            airframe.name
        );
        return Ok(());
    }
    let member = match args.member {
        None => 1,
        Some(k) => usize::try_from(k).context("--member")?,
    };
    let out = args
        .out
        .clone()
        .unwrap_or_else(|| PathBuf::from("weights").join(&airframe.name));
    let card = train_members(
        &airframe,
        &scenarios,
        &config,
        selection,
        member,
        &out,
        &Progress::visible(),
    )?;
    if selection != ModelSelection::All {
        merge_card(&out, &card, selection, member)?;
    }
    eprintln!(
        "dataset: {} flights in {:.1} s; total {:.1} s",
        card.flights, card.dataset_generation_s, card.total_time_s
    );
    for model in &card.models {
        let score =
            |m: &Option<rotorfdi_train::Metrics>| m.as_ref().map_or(f64::NAN, |m| m.accuracy);
        eprintln!(
            "{:>24}: {} epochs (best {}), validation accuracy {:.3}, test accuracy {:.3}",
            model.file,
            model.epochs_run,
            model.best_epoch,
            score(&model.validation),
            score(&model.test)
        );
    }
    eprintln!("wrote {}", out.join("model-card.json").display());
    Ok(())
}

/// `NAME=N` of `--scenario-weight`.
fn parse_scenario_weight(text: &str) -> Result<(String, usize), String> {
    let (name, weight) = text
        .split_once('=')
        .ok_or_else(|| format!("{text:?}: expected NAME=N, e.g. attitude_steps=3"))?;
    let weight = weight
        .trim()
        .parse()
        .map_err(|e| format!("{text:?}: weight {weight:?} is not a whole number: {e}"))?;
    Ok((name.trim().to_string(), weight))
}

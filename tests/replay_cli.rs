//! The `replay` and `demo` subcommands as a user runs them: exit codes, the summary table, bad
//! files among good ones, the PNG, the annotated MCAP, JSON lines.

use crate::replay_support;

use std::fs::File;
use std::io::BufWriter;
use std::path::{Path, PathBuf};
use std::process::Output;

use replay_support::*;
use rotorfdi_flightlog::{LogWriter, WriterOptions};
use rotorfdi_sim::{Airframe, Fault, Scenario, SimOptions, Simulation};

const PNG_MAGIC: &[u8] = b"\x89PNG\r\n\x1a\n";

/// A weights folder with throwaway models for the reference airframe.
fn weights(dir: &Path) -> PathBuf {
    let path = dir.join("weights");
    write_weights(&throwaway_rig(0.05, 0.05), &loose_config(), &path);
    path
}

/// A simulated flight with motor 8 stopping at 15 s, as MCAP.
fn sim_log(path: &Path, seed: u64) {
    let airframe = Airframe::from_file(&reference_airframe()).unwrap();
    let scenario = Scenario::from_file(&root().join("sim/scenarios/hover_low.toml")).unwrap();
    let flight = Simulation::new(
        &airframe,
        &scenario,
        vec![Fault::stop(8, 15.0)],
        seed,
        SimOptions::default(),
    )
    .unwrap()
    .run();
    let file = BufWriter::new(File::create(path).unwrap());
    rotorfdi_sim::log::write_mcap(&flight, file).unwrap();
}

/// A valid MCAP without any PX4 topic: readable, but nothing to replay.
fn log_without_attitude(path: &Path) {
    let mut writer = LogWriter::new(File::create(path).unwrap(), WriterOptions::default()).unwrap();
    writer
        .json(
            "/chatter",
            "Chatter",
            r#"{"type":"object"}"#,
            1_000,
            &serde_json::json!({"text": "hello"}),
        )
        .unwrap();
    writer.finish().unwrap();
}

struct Fixture {
    /// Removes the folder when the test ends.
    _guard: tempfile::TempDir,
    dir: PathBuf,
    weights: PathBuf,
    sim: PathBuf,
    empty: PathBuf,
    junk: PathBuf,
}

fn fixture(tag: &str) -> Fixture {
    let guard = temp_dir(tag);
    let dir = guard.path().to_path_buf();
    let weights = weights(&dir);
    let sim = dir.join("flight.mcap");
    sim_log(&sim, 11);
    let empty = dir.join("chatter.mcap");
    log_without_attitude(&empty);
    let junk = dir.join("notes.txt");
    std::fs::write(&junk, "these are not the logs you are looking for\n").unwrap();
    Fixture {
        _guard: guard,
        dir,
        weights,
        sim,
        empty,
        junk,
    }
}

fn s(path: &Path) -> &str {
    path.to_str().unwrap()
}

fn base_args(f: &Fixture) -> Vec<&str> {
    vec![
        "replay",
        "--weights",
        s(&f.weights),
        "--airframe",
        "sim/airframes/hexadecarotor.toml",
    ]
}

#[test]
fn summary_over_several_files_reports_each_and_exits_2_for_the_unreadable_one() {
    let f = fixture("summary");
    let mut args = base_args(&f);
    args.extend(["--summary", s(&f.sim), s(&f.junk), s(&f.empty)]);
    let out = rotorfdi(&args);
    let (stdout, stderr) = (text(&out.stdout), text(&out.stderr));
    assert_eq!(out.status.code(), Some(2), "{stdout}\n{stderr}");
    let rows: Vec<&str> = stdout.lines().collect();
    assert_eq!(
        rows.len(),
        2 + 3,
        "header, rule and one row per file:\n{stdout}"
    );
    assert!(
        rows[2].contains("flight.mcap") && rows[2].contains("| ok |"),
        "{}",
        rows[2]
    );
    assert!(
        rows[3].contains("notes.txt") && rows[3].contains("unreadable"),
        "{}",
        rows[3]
    );
    assert!(rows[4].contains("chatter.mcap") && rows[4].contains("unusable: no attitude"));
    // The unreadable file is named, with the reason, and the files after it were processed.
    assert!(
        stderr.contains("notes.txt") && stderr.contains("not a supported flight log"),
        "{stderr}"
    );
    assert!(stderr.contains("chatter.mcap: read, but cannot be replayed: no attitude"));
    // The sim log's fault marker with its residual jump is in its row.
    assert!(rows[2].contains('→'), "{}", rows[2]);
}

#[test]
fn a_log_of_another_airframe_is_refused_with_exit_2_unless_forced() {
    // A PX4 quadrotor's tlog (heartbeat MAV_TYPE 2) against 16-rotor weights.
    let f = fixture("refuse");
    let quad = root().join("fuzz/corpus/tlog/px4-mavlink2.tlog");
    let mut args = base_args(&f);
    args.extend([s(&quad), s(&f.sim)]);
    let out = rotorfdi(&args);
    let (stdout, stderr) = (text(&out.stdout), text(&out.stderr));
    assert_eq!(out.status.code(), Some(2), "{stdout}\n{stderr}");
    assert!(
        stderr.contains("px4-mavlink2.tlog: refused: the vehicle has 4 rotors (HEARTBEAT type 2")
            && stderr.contains("--force-airframe replays it anyway"),
        "{stderr}"
    );
    assert!(
        stdout.contains("refused: the vehicle has 4 rotors"),
        "{stdout}"
    );
    // The simulator's MCAP says nothing about its vehicle: replayed, with the assumption said.
    assert!(
        stdout.contains("airframe unknown: the log does not say"),
        "{stdout}"
    );
    args.push("--force-airframe");
    let out = rotorfdi(&args);
    let (stdout, stderr) = (text(&out.stdout), text(&out.stderr));
    assert_eq!(out.status.code(), Some(0), "{stdout}\n{stderr}");
    assert!(
        stdout.contains("airframe mismatch: the vehicle has 4 rotors"),
        "{stdout}"
    );
}

#[test]
fn an_airframe_without_a_shipped_set_names_the_sets_there_are() {
    // No --weights: the set comes from weights/<airframe name>/, and there is none for this one.
    let f = fixture("no-set");
    let renamed = std::fs::read_to_string(root().join("sim/airframes/quadx.toml"))
        .unwrap()
        .replace("name = \"quadx\"", "name = \"custom_quad\"");
    let airframe = f.dir.join("custom_quad.toml");
    std::fs::write(&airframe, renamed).unwrap();
    let out = rotorfdi(&["replay", "--airframe", s(&airframe), s(&f.sim)]);
    let stderr = text(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{stderr}");
    assert!(
        stderr.contains("no weights for airframe \"custom_quad\"")
            && stderr.contains("sets shipped: ")
            && stderr.contains("hexadecarotor")
            && stderr.contains("quadx"),
        "{stderr}"
    );
}

#[test]
fn unusable_files_are_reported_but_do_not_fail_the_run() {
    let f = fixture("exit0");
    let mut args = base_args(&f);
    args.extend([s(&f.sim), s(&f.empty)]);
    let out = rotorfdi(&args);
    let (stdout, stderr) = (text(&out.stdout), text(&out.stderr));
    assert_eq!(out.status.code(), Some(0), "{stdout}\n{stderr}");
    assert!(
        stdout.contains("== ") && stdout.contains("marker: fault event"),
        "{stdout}"
    );
    assert!(
        stdout.contains("cannot be replayed: no attitude"),
        "{stdout}"
    );
    // A missing file is unreadable too.
    let mut args = base_args(&f);
    let missing = f.dir.join("nope.ulg");
    args.push(s(&missing));
    let out = rotorfdi(&args);
    assert_eq!(out.status.code(), Some(2));
    assert!(text(&out.stderr).contains("nope.ulg"));
}

#[test]
fn json_lines_are_daemon_shaped_events_then_a_summary() {
    let f = fixture("json");
    let mut args = base_args(&f);
    args.extend(["--json", s(&f.sim), s(&f.junk)]);
    let out = rotorfdi(&args);
    assert_eq!(out.status.code(), Some(2));
    let lines: Vec<serde_json::Value> = text(&out.stdout)
        .lines()
        .map(|l| serde_json::from_str(l).unwrap())
        .collect();
    let kinds: Vec<&str> = lines.iter().map(|v| v["event"].as_str().unwrap()).collect();
    assert!(kinds.contains(&"ready"), "{kinds:?}");
    assert_eq!(kinds.iter().filter(|k| **k == "summary").count(), 2);
    let sim_summary = &lines[kinds.iter().position(|k| *k == "summary").unwrap()];
    assert_eq!(sim_summary["status"], "replayed");
    assert_eq!(sim_summary["format"], "MCAP");
    assert_eq!(sim_summary["markers"][0]["motor"], 8);
    let last = lines.last().unwrap();
    assert_eq!(last["status"], "unreadable");
    assert!(last["file"].as_str().unwrap().ends_with("notes.txt"));
    for v in &lines[..kinds.iter().position(|k| *k == "summary").unwrap()] {
        assert!(v["file"].as_str().unwrap().ends_with("flight.mcap"), "{v}");
        if v["event"] == "ready" {
            assert!(v["vehicle_time_s"].as_f64().unwrap() > 0.0);
        }
    }
}

#[test]
fn plot_writes_a_png_of_the_requested_size() {
    let f = fixture("plot");
    let png = f.dir.join("fig.png");
    let mut args = base_args(&f);
    args.extend(["--plot", s(&png), s(&f.sim)]);
    let out = rotorfdi(&args);
    assert_eq!(out.status.code(), Some(0), "{}", text(&out.stderr));
    let bytes = std::fs::read(&png).unwrap();
    assert!(bytes.starts_with(PNG_MAGIC));
    // IHDR: width and height, big-endian, right after the magic and the chunk header.
    let width = u32::from_be_bytes(bytes[16..20].try_into().unwrap());
    let height = u32::from_be_bytes(bytes[20..24].try_into().unwrap());
    assert_eq!((width, height), (1400, 1200));
    // Lines, text and four panels do not compress to nothing.
    assert!(bytes.len() > 30_000, "{} bytes", bytes.len());
}

#[test]
fn mcap_out_has_the_annotation_channels() {
    let f = fixture("mcap");
    let annotated = f.dir.join("annotated.mcap");
    let mut args = base_args(&f);
    args.extend(["--mcap-out", s(&annotated), "--json", s(&f.sim)]);
    let out = rotorfdi(&args);
    assert_eq!(out.status.code(), Some(0), "{}", text(&out.stderr));
    let summary: serde_json::Value =
        serde_json::from_str(text(&out.stdout).lines().last().unwrap()).unwrap();
    let steps = summary["counters"]["steps"].as_u64().unwrap();
    let bytes = std::fs::read(&annotated).unwrap();
    let mut counts = std::collections::BTreeMap::<String, u64>::new();
    let mut times = Vec::new();
    for message in mcap::MessageStream::new(&bytes).unwrap() {
        let message = message.unwrap();
        let channel = &message.channel;
        assert_eq!(channel.message_encoding, "json");
        let schema = channel.schema.as_ref().unwrap();
        assert_eq!(schema.encoding, "jsonschema");
        let value: serde_json::Value = serde_json::from_slice(&message.data).unwrap();
        if channel.topic == "/rotorfdi/replay/residual" {
            assert_eq!(
                value["timestamp_us"].as_u64().unwrap() * 1000,
                message.log_time
            );
            times.push(message.log_time);
        }
        *counts.entry(channel.topic.clone()).or_default() += 1;
    }
    assert_eq!(counts["/rotorfdi/replay/residual"], steps);
    assert_eq!(counts["/rotorfdi/replay/fdi"], steps);
    assert!(counts["/rotorfdi/replay/region"] > 0, "{counts:?}");
    assert!(counts["/rotorfdi/replay/events"] >= 1, "{counts:?}");
    assert!(
        times.windows(2).all(|w| w[0] < w[1]),
        "residual times must increase"
    );
    let locator_runs = summary["counters"]["locator_runs"].as_u64().unwrap();
    assert_eq!(
        counts.get("/rotorfdi/replay/locator").copied().unwrap_or(0),
        locator_runs
    );
}

fn run_demo(weights: &Path, out_dir: &Path) -> Output {
    rotorfdi(&["demo", "--weights", s(weights), "--out-dir", s(out_dir)])
}

fn check_demo_outputs(out: &Output, out_dir: &Path) {
    let stdout = text(&out.stdout);
    assert_eq!(
        out.status.code(),
        Some(0),
        "{stdout}\n{}",
        text(&out.stderr)
    );
    assert!(stdout.contains("fault injected: motor 8"), "{stdout}");
    assert!(stdout.contains("t =   20.000 s"), "{stdout}");
    let png = std::fs::read(out_dir.join("figure18.png")).unwrap();
    assert!(png.starts_with(PNG_MAGIC));
    for name in ["flight.mcap", "annotated.mcap"] {
        let bytes = std::fs::read(out_dir.join(name)).unwrap();
        assert!(bytes.starts_with(mcap::MAGIC), "{name}");
    }
}

#[test]
fn demo_runs_end_to_end_with_throwaway_models() {
    let dir = temp_dir("demo-throwaway");
    let dir = dir.path();
    let weights = weights(dir);
    let out_dir = dir.join("out");
    let out = run_demo(&weights, &out_dir);
    check_demo_outputs(&out, &out_dir);
}

#[test]
fn demo_runs_end_to_end_with_the_shipped_weights() {
    let Some(weights) = shipped_weights() else {
        return;
    };
    let out_dir = temp_dir("demo-shipped");
    let out_dir = out_dir.path();
    let out = run_demo(&weights, out_dir);
    check_demo_outputs(&out, out_dir);
    let stdout = text(&out.stdout);
    assert!(stdout.contains("motor 8 located (correct)"), "{stdout}");
}

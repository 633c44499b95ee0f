//! `rotorfdi replay` on hostile files: empty, truncated at every record boundary and inside
//! records, wrong magic, random bytes, an MCAP chunk claiming a huge length, duplicated
//! channels, a ULog with a broken format definition. Each must give a clear error naming the
//! file, the offset where the reader knows it, and the reason; exit status 2 when any file is
//! unreadable; never a panic; and every other file of the batch must still be processed.

use crate::replay_support;

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

use replay_support::*;
use rotorfdi_fuzz::frames::Framing;
use rotorfdi_fuzz::rng::Rng;
use rotorfdi_sim::{Airframe, Fault, Range, Scenario, SimOptions, Simulation};

const CHUNK_OPCODE: u8 = 0x06;
const CHANNEL_OPCODE: u8 = 0x04;
/// Opcode byte and u64 length before every MCAP record body.
const RECORD_FRAME_LEN: usize = 9;
/// Chunk body: start, end (u64 each), then the uncompressed size.
const UNCOMPRESSED_SIZE_AT: usize = 8 + 8;

fn replay(weights: &Path, extra: &[&str], files: &[PathBuf]) -> Output {
    let mut command = Command::new(env!("CARGO_BIN_EXE_rotorfdi"));
    command.current_dir(root()).args([
        "replay",
        "--weights",
        weights.to_str().unwrap(),
        "--airframe",
        "sim/airframes/hexadecarotor.toml",
    ]);
    command.args(extra).args(files);
    command.output().unwrap()
}

/// Exit 0 or 2, never a panic (101) or a signal (no code).
fn assert_clean_exit(out: &Output) -> i32 {
    let code = out.status.code();
    assert!(
        matches!(code, Some(0) | Some(2)),
        "exit {code:?}\n{}",
        text(&out.stderr)
    );
    assert!(
        !text(&out.stderr).contains("panicked"),
        "{}",
        text(&out.stderr)
    );
    code.unwrap_or_default()
}

/// A 4 s simulated hover on the reference airframe, motor 8 stopping at 2 s, as MCAP.
fn sim_mcap() -> Vec<u8> {
    let airframe = Airframe::from_file(&reference_airframe()).unwrap();
    let mut scenario = Scenario::from_file(&root().join("sim/scenarios/hover_low.toml")).unwrap();
    scenario.duration_s = Range::Fixed(4.0);
    let flight = Simulation::new(
        &airframe,
        &scenario,
        vec![Fault::stop(8, 2.0)],
        5,
        SimOptions::default(),
    )
    .unwrap()
    .run();
    let mut out = Vec::new();
    rotorfdi_sim::log::write_mcap(&flight, std::io::Cursor::new(&mut out)).unwrap();
    out
}

fn corpus_file(target: &str, name: &str) -> Vec<u8> {
    std::fs::read(root().join("fuzz/corpus").join(target).join(name)).unwrap()
}

/// Outer MCAP records as (offset, opcode, body length).
fn mcap_records(bytes: &[u8]) -> Vec<(usize, u8, usize)> {
    let mut records = Vec::new();
    let mut at = mcap::MAGIC.len();
    while at + RECORD_FRAME_LEN <= bytes.len() {
        let len = u64::from_le_bytes(bytes[at + 1..at + 9].try_into().unwrap()) as usize;
        records.push((at, bytes[at], len));
        at += RECORD_FRAME_LEN + len;
    }
    records
}

fn write(dir: &Path, name: &str, bytes: &[u8]) -> PathBuf {
    let path = dir.join(name);
    std::fs::write(&path, bytes).unwrap();
    path
}

fn weights(dir: &Path) -> PathBuf {
    let path = dir.join("weights");
    write_weights(&throwaway_rig(0.05, 0.05), &loose_config(), &path);
    path
}

/// The summary rows, one per file, in command-line order (header and rule dropped).
fn rows(stdout: &str) -> Vec<&str> {
    stdout.lines().skip(2).collect()
}

#[test]
fn hostile_files_in_one_batch_get_clear_errors_and_the_good_ones_are_still_replayed() {
    let dir = temp_dir("hostile-batch");
    let dir = dir.path();
    let weights = weights(dir);
    let sim = sim_mcap();
    let records = mcap_records(&sim);

    let mut wrong_magic = sim.clone();
    wrong_magic[4] = b'X';
    let random: Vec<u8> = {
        let mut rng = Rng::new(17);
        (0..4096).map(|_| rng.next_u64() as u8).collect()
    };
    let (chunk_at, _, _) = *records.iter().find(|r| r.1 == CHUNK_OPCODE).unwrap();
    let mut huge_chunk = sim.clone();
    huge_chunk[chunk_at + 1..chunk_at + 9].copy_from_slice(&(u64::MAX / 4).to_le_bytes());
    let mut huge_uncompressed = sim.clone();
    let size_at = chunk_at + RECORD_FRAME_LEN + UNCOMPRESSED_SIZE_AT;
    huge_uncompressed[size_at..size_at + 8].copy_from_slice(&(u64::MAX / 4).to_le_bytes());

    // An unchunked log, so its channel records sit at the top level: once with every channel
    // record repeated verbatim (allowed), once with a channel id redefined as another topic.
    let unchunked = corpus_file("mcap", "small-unchunked.mcap");
    let channels: Vec<_> = mcap_records(&unchunked)
        .into_iter()
        .filter(|r| r.1 == CHANNEL_OPCODE)
        .collect();
    assert!(!channels.is_empty());
    let mut repeated = unchunked.clone();
    for &(at, _, len) in channels.iter().rev() {
        let record = unchunked[at..at + RECORD_FRAME_LEN + len].to_vec();
        let end = at + RECORD_FRAME_LEN + len;
        repeated.splice(end..end, record);
    }
    let (at, _, len) = channels[0];
    let mut conflicting_record = unchunked[at..at + RECORD_FRAME_LEN + len].to_vec();
    let topic_at = conflicting_record
        .windows(b"/fmu/".len())
        .position(|w| w == b"/fmu/")
        .unwrap();
    conflicting_record[topic_at + 1] = b'X';
    let mut conflicting = unchunked.clone();
    let end = at + RECORD_FRAME_LEN + len;
    conflicting.splice(end..end, conflicting_record);

    let mut broken_format = corpus_file("ulog", "modern.ulg");
    let format_at = broken_format
        .windows(b"float[4] q;".len())
        .position(|w| w == b"float[4] q;")
        .unwrap();
    broken_format[format_at + 7] = b' ';

    let files = [
        write(dir, "good-sim.mcap", &sim),
        write(dir, "empty.mcap", &[]),
        write(dir, "wrong-magic.mcap", &wrong_magic),
        write(dir, "random.bin", &random),
        write(dir, "huge-chunk.mcap", &huge_chunk),
        write(dir, "huge-uncompressed.mcap", &huge_uncompressed),
        write(dir, "repeated-channels.mcap", &repeated),
        write(dir, "conflicting-channel.mcap", &conflicting),
        write(dir, "broken-format.ulg", &broken_format),
        write(dir, "good.tlog", &corpus_file("tlog", "px4-mavlink2.tlog")),
    ];
    // The tlog is a PX4 quadrotor's and the weights a 16-rotor's: forced, because this test is
    // about damaged files (the refusal has its own tests).
    let out = replay(&weights, &["--summary", "--force-airframe"], &files);
    let (stdout, stderr) = (text(&out.stdout), text(&out.stderr));
    assert_eq!(assert_clean_exit(&out), 2, "{stdout}\n{stderr}");
    let rows = rows(&stdout);
    assert_eq!(rows.len(), files.len(), "one row per file:\n{stdout}");
    for (row, file) in rows.iter().zip(&files) {
        assert!(row.contains(file.to_str().unwrap()), "{row}");
    }
    let status = |name: &str| {
        let i = files.iter().position(|f| f.ends_with(name)).unwrap();
        rows[i].rsplit(" | ").next().unwrap().trim_end_matches(" |")
    };
    // An unreadable file's reason is in its row and, with its path, on stderr.
    let unreadable = |name: &str, reasons: &[&str]| {
        let row_status = status(name);
        assert!(
            row_status.starts_with("unreadable: "),
            "{name}: {row_status}"
        );
        let path = dir.join(name);
        let line = stderr
            .lines()
            .find(|l| l.starts_with(&format!("error: {}: ", path.display())))
            .unwrap_or_else(|| panic!("no error line for {name}:\n{stderr}"));
        for reason in reasons {
            assert!(line.contains(reason), "{name}: {line}");
            assert!(row_status.contains(reason), "{name}: {row_status}");
        }
    };
    unreadable(
        "empty.mcap",
        &["not a supported flight log", "the file is empty"],
    );
    unreadable(
        "wrong-magic.mcap",
        &[
            "not a supported flight log",
            "it starts with [89, 4d, 43, 41, 58",
        ],
    );
    unreadable(
        "random.bin",
        &["not a supported flight log", "it starts with"],
    );
    unreadable("huge-chunk.mcap", &["MCAP read failed", "within the first"]);
    unreadable(
        "huge-uncompressed.mcap",
        &["MCAP read failed", "within the first"],
    );
    unreadable(
        "conflicting-channel.mcap",
        &["MCAP read failed", "within the first"],
    );

    assert_eq!(status("good-sim.mcap"), "ok", "{stdout}");
    assert!(status("good.tlog").starts_with("ok"), "{stdout}");
    assert!(
        status("repeated-channels.mcap").starts_with("ok"),
        "{stdout}"
    );
    // A broken format costs its topic, not the file: readable but unusable (exit 0 on its own),
    // with the warning giving the format message's offset.
    assert!(
        status("broken-format.ulg").starts_with("unusable: no attitude"),
        "{stdout}"
    );
    let broken = dir.join("broken-format.ulg");
    assert!(
        stderr.contains(&format!(
            "{}: note: format message at offset",
            broken.display()
        )),
        "{stderr}"
    );
    let out = replay(&weights, &["--summary", "--json"], &files[8..9]);
    assert_eq!(assert_clean_exit(&out), 0);
    let summary: serde_json::Value = serde_json::from_str(text(&out.stdout).trim()).unwrap();
    let warnings = summary["warnings"].to_string();
    assert!(
        warnings.contains("format message at offset") && warnings.contains("vehicle_attitude"),
        "{warnings}"
    );
}

/// Every cut of `bytes` at a record boundary and halfway into each record, as files.
fn truncations(
    dir: &Path,
    stem: &str,
    framing: Framing,
    bytes: &[u8],
) -> Vec<(PathBuf, usize, bool)> {
    let offsets: Vec<usize> = framing.boundaries(bytes).iter().map(|b| b.offset).collect();
    let mut cuts = Vec::new();
    for (i, &start) in offsets.iter().enumerate() {
        let end = offsets.get(i + 1).copied().unwrap_or(bytes.len());
        cuts.push((start, true));
        if end > start + 1 {
            cuts.push((start + (end - start) / 2, false));
        }
    }
    cuts.retain(|&(cut, _)| cut < bytes.len());
    cuts.into_iter()
        .map(|(cut, at_boundary)| {
            let path = write(dir, &format!("{stem}-cut-{cut:07}.bin"), &bytes[..cut]);
            (path, cut, at_boundary)
        })
        .collect()
}

#[test]
fn every_truncation_of_an_mcap_a_tlog_and_a_ulog_is_reported_without_a_panic() {
    let dir = temp_dir("hostile-cuts");
    let dir = dir.path();
    let weights = weights(dir);
    let sim = sim_mcap();
    let tlog = corpus_file("tlog", "px4-mavlink2.tlog");
    let ulog = corpus_file("ulog", "modern.ulg");
    let mcap_cuts = truncations(dir, "mcap", Framing::Mcap, &sim);
    let tlog_cuts = truncations(dir, "tlog", Framing::Tlog, &tlog);
    let ulog_cuts = truncations(dir, "ulog", Framing::Ulog, &ulog);
    assert!(mcap_cuts.len() > 10 && tlog_cuts.len() > 10 && ulog_cuts.len() > 10);
    let good = write(dir, "zz-good.mcap", &sim);
    let mut files: Vec<PathBuf> = [&mcap_cuts, &tlog_cuts, &ulog_cuts]
        .into_iter()
        .flatten()
        .map(|(path, _, _)| path.clone())
        .collect();
    files.push(good);

    let out = replay(&weights, &["--summary", "--json"], &files);
    let stderr = text(&out.stderr);
    assert_eq!(assert_clean_exit(&out), 2, "{stderr}");
    let summaries: Vec<serde_json::Value> = text(&out.stdout)
        .lines()
        .map(|l| serde_json::from_str(l).unwrap())
        .collect();
    assert_eq!(summaries.len(), files.len());
    for (summary, file) in summaries.iter().zip(&files) {
        assert_eq!(summary["file"], file.to_str().unwrap());
        if summary["status"] == "unreadable" {
            let error = summary["error"].as_str().unwrap();
            assert!(!error.is_empty());
            assert!(
                stderr.contains(&format!("error: {}: {error}", file.display())),
                "{}: {error}",
                file.display()
            );
        }
    }
    assert_eq!(summaries.last().unwrap()["status"], "replayed");

    // MCAP: a cut file (a recording whose writer stopped) replays what precedes the cut and
    // says it was cut; too short to hold the streams it is unreadable, with the reason.
    let mut mcap_replayed = 0;
    for ((_, cut, _), summary) in mcap_cuts.iter().zip(&summaries) {
        if *cut < mcap::MAGIC.len() {
            let error = summary["error"].as_str().unwrap_or_default();
            assert!(
                error.contains("not a supported flight log"),
                "cut {cut}: {summary}"
            );
        } else if summary["status"] != "unreadable" {
            mcap_replayed += 1;
            assert!(
                summary["warnings"].to_string().contains("truncated"),
                "cut {cut}: {summary}"
            );
        }
    }
    assert!(
        mcap_replayed > mcap_cuts.len() / 2,
        "{mcap_replayed} of {}",
        mcap_cuts.len()
    );
    // ULog: past the header, damage costs only what it covers; a cut inside a message is
    // reported with the message's offset.
    let ulog_summaries = &summaries[mcap_cuts.len() + tlog_cuts.len()..files.len() - 1];
    for ((_, cut, at_boundary), summary) in ulog_cuts.iter().zip(ulog_summaries) {
        if *cut < Framing::Ulog.boundaries(&ulog)[1].offset {
            assert_eq!(summary["status"], "unreadable", "cut {cut}: {summary}");
            continue;
        }
        assert_ne!(summary["status"], "unreadable", "cut {cut}: {summary}");
        if !at_boundary {
            let warnings = summary["warnings"].to_string();
            assert!(
                warnings.contains("truncated") && warnings.contains("at offset"),
                "cut {cut}: {warnings}"
            );
        }
    }
    // tlog: cuts inside a record are noted as a truncated log where the file is still a tlog.
    let tlog_summaries = &summaries[mcap_cuts.len()..mcap_cuts.len() + tlog_cuts.len()];
    for ((_, cut, at_boundary), summary) in tlog_cuts.iter().zip(tlog_summaries) {
        if summary["status"] != "unreadable" && !at_boundary {
            assert!(
                summary["warnings"].to_string().contains("truncated"),
                "cut {cut}: {summary}"
            );
        }
    }
}

//! What `scripts/install.sh` and `packaging/rotorfdi.service` promise: an installed binary
//! finds its weights and airframe under `<prefix>/share/rotorfdi` from any working directory,
//! and the unit file is one systemd accepts.

use std::path::Path;
use std::process::Command;

use crate::replay_support::{output_ok, root};

fn copy_dir(from: &Path, to: &Path) {
    std::fs::create_dir_all(to).unwrap();
    for entry in std::fs::read_dir(from).unwrap() {
        let entry = entry.unwrap();
        let target = to.join(entry.file_name());
        if entry.file_type().unwrap().is_dir() {
            copy_dir(&entry.path(), &target);
        } else {
            std::fs::copy(entry.path(), &target).unwrap();
        }
    }
}

#[test]
fn an_installed_binary_finds_its_weights_and_airframe_from_any_directory() {
    let prefix = tempfile::tempdir().unwrap();
    let bin = prefix.path().join("bin");
    std::fs::create_dir_all(&bin).unwrap();
    let installed = bin.join("rotorfdi");
    std::fs::copy(env!("CARGO_BIN_EXE_rotorfdi"), &installed).unwrap();
    let share = prefix.path().join("share/rotorfdi");
    copy_dir(&root().join("weights"), &share.join("weights"));
    copy_dir(&root().join("sim/airframes"), &share.join("sim/airframes"));

    let elsewhere = tempfile::tempdir().unwrap();
    let log = elsewhere.path().join("hover.mcap");
    output_ok(
        Command::new(env!("CARGO_BIN_EXE_rotorfdi"))
            .current_dir(root())
            .args([
                "sim",
                "--scenario",
                "sim/scenarios/hover_low.toml",
                "--seed",
                "4",
            ])
            .arg("--out")
            .arg(&log),
    );
    // The installed replay, from a folder with no weights or airframes in it.
    output_ok(
        Command::new(&installed)
            .current_dir(elsewhere.path())
            .args(["replay", "--summary"])
            .arg(&log),
    );

    // Nothing installed and nothing here: the error names the path it looked for.
    std::fs::remove_dir_all(&share).unwrap();
    let lost = Command::new(&installed)
        .current_dir(elsewhere.path())
        .arg("replay")
        .arg(&log)
        .output()
        .unwrap();
    assert_eq!(lost.status.code(), Some(2));
    let stderr = String::from_utf8_lossy(&lost.stderr);
    assert!(
        stderr.contains("sim/airframes/hexadecarotor.toml"),
        "{stderr}"
    );
}

#[test]
fn the_systemd_unit_verifies() {
    let Ok(probe) = Command::new("systemd-analyze").arg("--version").output() else {
        eprintln!("skipped: systemd-analyze is not installed");
        return;
    };
    assert!(probe.status.success());
    let unit = std::fs::read_to_string(root().join("packaging/rotorfdi.service")).unwrap();
    assert!(
        unit.contains("ExecStart=/usr/local/bin/rotorfdi run "),
        "{unit}"
    );
    // verify checks that ExecStart's program exists: point it at the binary under test.
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("rotorfdi.service");
    std::fs::write(
        &path,
        unit.replace("/usr/local/bin/rotorfdi", env!("CARGO_BIN_EXE_rotorfdi")),
    )
    .unwrap();
    let verify = output_ok(Command::new("systemd-analyze").arg("verify").arg(&path));
    let stderr = String::from_utf8_lossy(&verify.stderr);
    assert!(
        !stderr.contains(path.to_str().unwrap()),
        "warnings about the unit: {stderr}"
    );
}

#[test]
fn the_unit_runs_the_daemon_with_arguments_it_accepts() {
    let unit = std::fs::read_to_string(root().join("packaging/rotorfdi.service")).unwrap();
    let exec = unit
        .lines()
        .find_map(|line| line.strip_prefix("ExecStart=/usr/local/bin/rotorfdi "))
        .expect("an ExecStart line");
    output_ok(
        Command::new(env!("CARGO_BIN_EXE_rotorfdi"))
            .args(exec.split_whitespace())
            .arg("--help"),
    );
}

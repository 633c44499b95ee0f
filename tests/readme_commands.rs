//! Every command the README shows must work on a fresh clone. The commands themselves run for
//! minutes to hours (training, evaluation), so this checks what can go stale without anyone
//! noticing: each `rotorfdi …` / `cargo run --release -- …` line is parsed by the binary (every
//! flag and value, with `--help` appended so nothing runs), every script, bench, example and
//! repository path it names exists. The demo and the daemon run for real in other tests.

use std::path::Path;
use std::process::Command;

use crate::replay_support::root;

/// Shell lines of the README's `sh` blocks (continuations joined, comments dropped), then
/// inline code spans that are commands.
fn readme_commands(readme: &str) -> Vec<String> {
    let mut commands = Vec::new();
    let mut in_block = false;
    let mut pending = String::new();
    for line in readme.lines() {
        if line.starts_with("```") {
            in_block = line == "```sh";
            continue;
        }
        if !in_block {
            continue;
        }
        let code = line.split(" #").next().unwrap_or("").trim();
        if let Some(head) = code.strip_suffix('\\') {
            pending.push_str(head);
            pending.push(' ');
            continue;
        }
        pending.push_str(code);
        let command = std::mem::take(&mut pending).trim().to_owned();
        if !command.is_empty() && !command.starts_with('#') {
            commands.push(command);
        }
    }
    for span in readme.split('`').skip(1).step_by(2) {
        if span.starts_with("rotorfdi ")
            || span.starts_with("cargo ")
            || span.starts_with("scripts/")
        {
            commands.push(span.to_owned());
        }
    }
    commands
}

fn check(command: &str, binary: &Path) -> Result<(), String> {
    let words: Vec<&str> = command
        .split_whitespace()
        .skip_while(|w| w.contains('=') && !w.starts_with('-'))
        .collect();
    for word in &words {
        let repo_path = [
            "sim/",
            "weights",
            "scripts/",
            "packaging/",
            "benches/",
            "examples/",
        ]
        .iter()
        .any(|p| word.starts_with(p));
        if repo_path && !word.contains('*') && !root().join(word).exists() {
            return Err(format!("{word} does not exist"));
        }
    }
    let args: &[&str] = match words.as_slice() {
        ["rotorfdi", args @ ..] => args,
        ["cargo", "run", "--release", "--", args @ ..] => args,
        ["cargo", "run", "--release", "--example", name, ..] => {
            return exists(&format!("examples/{name}.rs"));
        }
        ["cargo", "bench", "--bench", name] => return exists(&format!("benches/{name}.rs")),
        ["cargo", "build", "--profile", profile, ..] => {
            let manifest = std::fs::read_to_string(root().join("Cargo.toml")).unwrap();
            return manifest
                .contains(&format!("[profile.{profile}]"))
                .then_some(())
                .ok_or(format!("no profile {profile} in Cargo.toml"));
        }
        [script, ..] if script.starts_with("scripts/") => return exists(script),
        _ => return Ok(()),
    };
    let output = Command::new(binary)
        .current_dir(root())
        .args(args)
        .arg("--help")
        .output()
        .map_err(|e| e.to_string())?;
    output
        .status
        .success()
        .then_some(())
        .ok_or_else(|| String::from_utf8_lossy(&output.stderr).into_owned())
}

fn exists(path: &str) -> Result<(), String> {
    root()
        .join(path)
        .exists()
        .then_some(())
        .ok_or(format!("{path} does not exist"))
}

#[test]
fn every_command_in_the_readme_parses_and_names_files_that_exist() {
    let readme = std::fs::read_to_string(root().join("README.md")).unwrap();
    let commands = readme_commands(&readme);
    assert!(commands.len() >= 15, "found only {commands:#?}");
    let binary = Path::new(env!("CARGO_BIN_EXE_rotorfdi"));
    let broken: Vec<String> = commands
        .iter()
        .filter_map(|c| check(c, binary).err().map(|e| format!("{c}\n    {e}")))
        .collect();
    assert!(
        broken.is_empty(),
        "README commands that fail:\n{}",
        broken.join("\n")
    );
}

#[test]
fn a_flag_the_binary_does_not_have_is_caught() {
    let binary = Path::new(env!("CARGO_BIN_EXE_rotorfdi"));
    assert!(check("rotorfdi replay --no-such-flag x.ulg", binary).is_err());
    assert!(check("scripts/no_such_script.sh", binary).is_err());
    assert!(check("rotorfdi replay sim/no/such.toml", binary).is_err());
}

#[test]
fn the_readme_stays_a_guide() {
    let readme = std::fs::read_to_string(root().join("README.md")).unwrap();
    let lines = readme.lines().count();
    assert!(
        lines <= 250,
        "README.md is {lines} lines; records belong in docs/"
    );
}

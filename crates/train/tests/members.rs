//! `rotorfdi-train --member K`: an ensemble member trained into the folder of an existing set,
//! end to end through the binary (the card merge lives there): the member's files sit beside
//! the first member's under the names the detector reads, the card lists them with
//! `member_of`, and the first run's settings stay the card's own.

use std::path::{Path, PathBuf};
use std::process::Command;

use rotorfdi_lstm::Model;

fn repository() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../..")
}

fn train(out: &Path, extra: &[&str]) -> std::process::Output {
    let root = repository();
    Command::new(env!("CARGO_BIN_EXE_rotorfdi-train"))
        .arg("--airframe")
        .arg(root.join("sim/airframes/octax.toml"))
        .arg("--scenarios")
        .arg(root.join("sim/scenarios/hover_low.toml"))
        .arg("--out")
        .arg(out)
        .arg("--quick")
        // What is checked is the folder and the card, not the models: one epoch of narrow
        // models on a few windows keeps the two runs to seconds in the unoptimised candle of
        // test builds (`--quick` alone took two minutes there).
        .args([
            "--epochs",
            "1",
            "--hidden-region",
            "8",
            "--hidden-locator",
            "8",
        ])
        .args(["--region-windows", "60", "60", "--locator-windows", "30"])
        .args(extra)
        .output()
        .unwrap()
}

fn card(out: &Path) -> serde_json::Value {
    serde_json::from_str(&std::fs::read_to_string(out.join("model-card.json")).unwrap()).unwrap()
}

#[test]
fn a_member_run_adds_numbered_files_and_card_entries_beside_the_set() {
    let out = std::env::temp_dir().join(format!("rotorfdi-train-members-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&out);

    let refused = train(&out, &["--member", "2"]);
    assert!(!refused.status.success());
    let message = String::from_utf8_lossy(&refused.stderr);
    assert!(message.contains("--member needs --only"), "{message}");
    assert!(
        !out.join("model-card.json").exists(),
        "refused before any work"
    );

    let first = train(&out, &["--seed", "1"]);
    assert!(
        first.status.success(),
        "{}",
        String::from_utf8_lossy(&first.stderr)
    );
    let member = train(
        &out,
        &["--seed", "2", "--only", "locators", "--member", "2"],
    );
    assert!(
        member.status.success(),
        "{}",
        String::from_utf8_lossy(&member.stderr)
    );

    let card = card(&out);
    // The first run's settings stay; the member's are recorded on their own.
    assert_eq!(card["config"]["dataset"]["seed"], 1);
    let members = card["ensemble_members"].as_array().unwrap();
    assert_eq!(members.len(), 1);
    assert_eq!(members[0]["kind"], "locators");
    assert_eq!(members[0]["member"], 2);
    assert_eq!(members[0]["dataset_config"]["seed"], 2);
    assert!(
        members[0]["run"]["command"]
            .as_str()
            .unwrap()
            .contains("--member 2")
    );

    let models = card["models"].as_array().unwrap();
    let numbered: Vec<&serde_json::Value> = models
        .iter()
        .filter(|m| m.get("member_of").is_some())
        .collect();
    assert_eq!(
        numbered.len(),
        models.len() - 1 - numbered.len(),
        "one member per locator"
    );
    for entry in numbered {
        let file = entry["file"].as_str().unwrap();
        let first_file = entry["member_of"].as_str().unwrap();
        assert_eq!(file, first_file.replace(".safetensors", "-2.safetensors"));
        let (a, b) = (
            Model::from_file(&out.join(first_file)).unwrap(),
            Model::from_file(&out.join(file)).unwrap(),
        );
        // What the detector requires of a member: same role, classes, inputs and window.
        assert_eq!(a.meta().role, b.meta().role);
        assert_eq!(a.meta().class_targets, b.meta().class_targets);
        assert_eq!(a.meta().features, b.meta().features);
        assert_eq!(a.meta().window, b.meta().window);
        assert_ne!(a.weights(), b.weights(), "trained on another seed");
        let history = card["history"].as_array().unwrap();
        assert!(
            history.iter().any(|h| h[0] == file),
            "{file} has no history"
        );
    }
    std::fs::remove_dir_all(&out).ok();
}

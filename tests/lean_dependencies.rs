//! The binary that flies beside the autopilot must stay small enough to build on a companion
//! computer: regression guard on what it links. Training (candle, its kernels, zip and
//! tokenizers) belongs to `rotorfdi-train`'s `training` feature, which this package's normal
//! dependencies never enable.

use std::process::Command;

#[test]
fn the_detector_binary_does_not_link_the_training_stack() {
    let Ok(cargo) = std::env::var("CARGO") else {
        eprintln!("skipped: CARGO is not set (run through cargo test)");
        return;
    };
    let output = Command::new(cargo)
        .args(["tree", "-p", "rotorfdi", "-e", "normal", "--prefix", "none"])
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .output()
        .expect("cargo tree runs");
    assert!(
        output.status.success(),
        "cargo tree failed: {}",
        String::from_utf8_lossy(&output.stderr)
    );
    let tree = String::from_utf8_lossy(&output.stdout);
    let heavy: Vec<&str> = tree
        .lines()
        .filter(|line| {
            let name = line.split_whitespace().next().unwrap_or("");
            name.starts_with("candle")
                || name.starts_with("gemm")
                || name == "zip"
                || name == "tokenizers"
        })
        .collect();
    assert!(heavy.is_empty(), "the rotorfdi binary links {heavy:?}");
    assert!(
        tree.lines().any(|line| line.starts_with("rotorfdi-train ")),
        "{tree}"
    );
}

//! Inputs the fuzzer (`fuzz/`, target `scenario`/`airframe`) found to break the loaders or what
//! runs on a loaded file, one test per bug, named after it.

use std::path::Path;

use rotorfdi_sim::scenario::MAX_GUSTS_PER_MINUTE;
use rotorfdi_sim::{Airframe, Scenario, SimOptions, Simulation};

fn shipped(relative: &str) -> String {
    std::fs::read_to_string(
        Path::new(env!("CARGO_MANIFEST_DIR"))
            .join("../../sim")
            .join(relative),
    )
    .unwrap()
}

fn with_gust_rate(rate: &str) -> String {
    let text = shipped("scenarios/hover_low.toml");
    let line = text
        .lines()
        .find(|l| l.starts_with("gusts_per_minute"))
        .unwrap();
    text.replace(line, &format!("gusts_per_minute = {rate}"))
}

/// `gusts_per_minute = 1e300` passed validation, and setting up the flight then drew gust
/// arrivals until memory ran out (an abort, not a panic).
#[test]
fn unbounded_gust_rate_is_rejected_instead_of_exhausting_memory() {
    for rate in ["1e300", "[0.0, 1e300]", "inf"] {
        let error = Scenario::from_toml(&with_gust_rate(rate)).unwrap_err();
        assert!(
            error.to_string().contains("gusts_per_minute"),
            "{rate}: {error}"
        );
    }
    // The bound itself is allowed and a flight at it is set up normally.
    let scenario =
        Scenario::from_toml(&with_gust_rate(&format!("{MAX_GUSTS_PER_MINUTE:?}"))).unwrap();
    let airframe = Airframe::from_toml(&shipped("airframes/quadx.toml")).unwrap();
    Simulation::new(&airframe, &scenario, Vec::new(), 3, SimOptions::default()).unwrap();
}

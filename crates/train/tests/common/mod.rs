//! Shared fixtures: a real airframe from the repository and a short inline hover scenario.

#![allow(dead_code)]

use std::path::PathBuf;

use indicatif::ProgressBar;
use rotorfdi_sim::{Airframe, Scenario};
use rotorfdi_train::{BalanceTargets, DatasetConfig, FlightSet, generate_flights};

pub fn airframe(name: &str) -> Airframe {
    let path = PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("../../sim/airframes")
        .join(format!("{name}.toml"));
    Airframe::from_file(&path).unwrap()
}

pub fn hover(duration_s: f64) -> Scenario {
    Scenario::from_toml(&format!(
        "name=\"hover\"\nduration_s={duration_s:.1}\naltitude_m=10.0\n[trajectory]\nkind=\"hold\"\n"
    ))
    .unwrap()
}

pub fn orbit(duration_s: f64) -> Scenario {
    Scenario::from_toml(&format!(
        "name=\"orbit\"\nduration_s={duration_s:.1}\naltitude_m=[8.0, 12.0]\n[trajectory]\n\
         kind=\"orbit\"\nradius_m=[5.0, 10.0]\nspeed_m_s=[2.0, 4.0]\n"
    ))
    .unwrap()
}

/// `config`'s flights of the octo-X over a 12 s hover and orbit: the dataset tests' fixture.
pub fn flights(config: &DatasetConfig) -> FlightSet {
    let scenarios = [hover(12.0), orbit(12.0)];
    generate_flights(
        &airframe("octax"),
        &scenarios,
        config,
        &ProgressBar::hidden(),
    )
    .unwrap()
}

/// A few short flights per motor with small class targets: enough for every split to hold
/// every class, small enough for debug-mode tests.
pub fn tiny_config(seed: u64) -> DatasetConfig {
    DatasetConfig {
        seed,
        fault_free_flights: 3,
        faulty_flights_per_motor: 3,
        stride: 4,
        targets: BalanceTargets {
            region_no_fault: 60,
            region_per_region: 60,
            locator_per_motor: 30,
            locator_no_fault: 0,
        },
        ..DatasetConfig::default()
    }
}

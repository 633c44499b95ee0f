//! The non-learned baseline on clean hover failures: it must find every region (that is what
//! residual signs give), and it must never flag a clean fault-free hover.

use std::path::Path;

use rotorfdi::baseline::{Baseline, BaselineConfig};
use rotorfdi::feed::sim_samples;
use rotorfdi_residual::{
    MeasuredSample, PipelineConfig, PipelineEvent, SetpointSample, residuals_of,
};
use rotorfdi_sim::{
    Airframe, Effectiveness, Fault, Randomization, Scenario, SimOptions, Simulation,
};

fn airframe() -> Airframe {
    Airframe::from_file(
        &Path::new(env!("CARGO_MANIFEST_DIR")).join("sim/airframes/hexadecarotor.toml"),
    )
    .unwrap()
}

fn residual_events(motor: Option<usize>) -> Vec<PipelineEvent> {
    let mut scenario = Scenario::from_toml(
        "name = \"hover\"\nduration_s = 14.0\naltitude_m = 10.0\n[trajectory]\nkind = \"hold\"\n",
    )
    .unwrap();
    scenario.randomization = Randomization::none();
    let faults = motor.map(|m| vec![Fault::stop(m, 8.0)]).unwrap_or_default();
    let flight = Simulation::new(&airframe(), &scenario, faults, 1, SimOptions::default())
        .unwrap()
        .run();
    let (mut measured, mut setpoint): (Vec<MeasuredSample>, Vec<SetpointSample>) =
        (Vec::new(), Vec::new());
    for s in sim_samples(&flight) {
        match s {
            rotorfdi::feed::Sample::Measured(m) => measured.push(m),
            rotorfdi::feed::Sample::Setpoint(p) => setpoint.push(p),
            rotorfdi::feed::Sample::Commands(_) => {}
        }
    }
    residuals_of(&measured, &setpoint, PipelineConfig::default()).unwrap()
}

#[test]
fn baseline_finds_the_region_of_every_clean_hover_failure() {
    let b = Effectiveness::from_airframe(&airframe());
    let partition = b.partition();
    for motor in 1..=16 {
        let mut baseline = Baseline::new(&b, BaselineConfig::default());
        let decision = residual_events(Some(motor))
            .iter()
            .find_map(|e| baseline.update(e));
        let decision = decision.unwrap_or_else(|| panic!("motor {motor}: no decision"));
        assert_eq!(
            Some(decision.region),
            partition.region_of(motor).map(|r| r.number),
            "motor {motor}: {decision:?}"
        );
    }
}

#[test]
fn baseline_is_quiet_on_a_clean_hover() {
    let b = Effectiveness::from_airframe(&airframe());
    let mut baseline = Baseline::new(&b, BaselineConfig::default());
    assert!(
        residual_events(None)
            .iter()
            .all(|e| baseline.update(e).is_none())
    );
}

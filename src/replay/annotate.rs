//! The replay's view of a flight as an MCAP file of JSON channels on the vehicle clock, to be
//! opened in Foxglove beside the original log.

use std::io::{Seek, Write};

use rotorfdi_flightlog::{LogWriter, WriterOptions};
use rotorfdi_residual::Feature;
use serde_json::{Map, Value, json};

use super::ReplayError;
use super::engine::{Replay, StepRecord};
use super::events::ReplayEvent;
use crate::detector::DetectorStatus;

/// Topic of the residual features, one message per grid step.
pub const RESIDUAL_TOPIC: &str = "/rotorfdi/replay/residual";
/// Topic of the region model's probabilities, one message per region-model run.
pub const REGION_TOPIC: &str = "/rotorfdi/replay/region";
/// Topic of the locator's probabilities, one message per locator run.
pub const LOCATOR_TOPIC: &str = "/rotorfdi/replay/locator";
/// Topic of the detector state and fault flags, one message per grid step.
pub const FDI_TOPIC: &str = "/rotorfdi/replay/fdi";
/// Topic of the detector events (ready, region confirmed, fault detected, reset).
pub const EVENTS_TOPIC: &str = "/rotorfdi/replay/events";

const RESIDUAL_SCHEMA: &str = r#"{"title":"rotorfdi.Residual","type":"object","description":"Attitude residual setpoint minus measured on the 50 Hz grid: angles in rad (and deg), Euler-rate residuals in rad/s, and the setpoint's own Euler rates in rad/s","properties":{"timestamp_us":{"type":"integer"},"roll":{"type":"number"},"pitch":{"type":"number"},"yaw":{"type":"number"},"roll_rate":{"type":"number"},"pitch_rate":{"type":"number"},"yaw_rate":{"type":"number"},"roll_setpoint_rate":{"type":"number"},"pitch_setpoint_rate":{"type":"number"},"yaw_setpoint_rate":{"type":"number"},"roll_deg":{"type":"number"},"pitch_deg":{"type":"number"},"yaw_deg":{"type":"number"}}}"#;
const REGION_SCHEMA: &str = r#"{"title":"rotorfdi.RegionOutput","type":"object","description":"Region classifier output: probabilities in class order, by_label keyed by class label, top_region 0 for no fault","properties":{"timestamp_us":{"type":"integer"},"probabilities":{"type":"array","items":{"type":"number"}},"by_label":{"type":"object"},"top_class":{"type":"integer"},"top_region":{"type":"integer"},"top_probability":{"type":"number"}}}"#;
const LOCATOR_SCHEMA: &str = r#"{"title":"rotorfdi.LocatorOutput","type":"object","description":"Fault locator output of the confirmed region: probabilities in class order, motors[i] the motor of class i","properties":{"timestamp_us":{"type":"integer"},"region":{"type":"integer"},"probabilities":{"type":"array","items":{"type":"number"}},"motors":{"type":"array","items":{"type":"integer"}},"top_motor":{"type":"integer"},"top_probability":{"type":"number"}}}"#;
const FDI_SCHEMA: &str = r#"{"title":"rotorfdi.FdiState","type":"object","description":"Detector state after each step: status (no_data, ready, latched), region being located, fault flag mask (bit i-1 = motor i) and failed motors","properties":{"timestamp_us":{"type":"integer"},"status":{"type":"string"},"ready":{"type":"boolean"},"confirmed_region":{"type":["integer","null"]},"mask":{"type":"integer"},"failed_motors":{"type":"array","items":{"type":"integer"}}}}"#;
const EVENTS_SCHEMA: &str = r#"{"title":"rotorfdi.ReplayEvent","type":"object","description":"Detector event in the daemon's JSON shape, tagged by event","properties":{"event":{"type":"string"}}}"#;

/// Vehicle seconds to MCAP µs (negative or non-finite times, which the pipeline never
/// produces, go to 0 rather than wrapping).
fn micros(time_s: f64) -> u64 {
    let us = (time_s * 1e6).round();
    if us.is_finite() && us > 0.0 {
        us as u64
    } else {
        0
    }
}

fn status_name(status: DetectorStatus) -> &'static str {
    match status {
        DetectorStatus::NoData => "no_data",
        DetectorStatus::Ready => "ready",
        DetectorStatus::Latched => "latched",
    }
}

/// Finite probabilities as JSON numbers, the rest (never expected) as null.
fn numbers(values: &[f32]) -> Value {
    Value::Array(values.iter().map(|&p| json!(p)).collect())
}

fn failed_motors(mask: u64) -> Vec<u64> {
    (0..u64::BITS)
        .filter(|bit| mask & (1 << bit) != 0)
        .map(|bit| u64::from(bit) + 1)
        .collect()
}

/// Writes the replay as MCAP: residuals, region and locator probabilities, detector state and
/// events, each on its own JSON channel (with a JSON schema) at the step's vehicle time.
pub fn write_annotated<W: Write + Seek>(w: W, replay: &Replay) -> Result<W, ReplayError> {
    let mut writer = LogWriter::new(w, WriterOptions::default())?;
    let mut events = replay.events.iter().peekable();
    for step in &replay.trace.steps {
        write_step(&mut writer, replay, step)?;
        while let Some(event) = events.next_if(|e| e.vehicle_time_s() <= step.time_s) {
            write_event(&mut writer, event)?;
        }
    }
    for event in events {
        write_event(&mut writer, event)?;
    }
    Ok(writer.finish()?)
}

fn write_step<W: Write + Seek>(
    writer: &mut LogWriter<W>,
    replay: &Replay,
    step: &StepRecord,
) -> Result<(), ReplayError> {
    let time_us = micros(step.time_s);
    let mut residual = Map::new();
    residual.insert("timestamp_us".into(), json!(time_us));
    for feature in Feature::ALL {
        residual.insert(
            feature.name().into(),
            json!(step.features[feature.column()]),
        );
    }
    for feature in [Feature::Roll, Feature::Pitch, Feature::Yaw] {
        let degrees = f64::from(step.features[feature.column()]).to_degrees();
        residual.insert(format!("{}_deg", feature.name()), json!(degrees));
    }
    writer.json(
        RESIDUAL_TOPIC,
        "rotorfdi.Residual",
        RESIDUAL_SCHEMA,
        time_us,
        &Value::Object(residual),
    )?;
    if let Some(region) = &step.region {
        let probabilities = replay.trace.region_probabilities(region);
        let by_label: Map<String, Value> = replay
            .region_labels
            .iter()
            .zip(probabilities)
            .map(|(label, p)| (label.clone(), json!(p)))
            .collect();
        writer.json(
            REGION_TOPIC,
            "rotorfdi.RegionOutput",
            REGION_SCHEMA,
            time_us,
            &json!({
                "timestamp_us": time_us,
                "probabilities": numbers(probabilities),
                "by_label": by_label,
                "top_class": region.top_class,
                "top_region": region.top_target,
                "top_probability": region.probability,
            }),
        )?;
    }
    if let Some(locator) = &step.locator {
        let probabilities = replay.trace.locator_probabilities(locator);
        writer.json(
            LOCATOR_TOPIC,
            "rotorfdi.LocatorOutput",
            LOCATOR_SCHEMA,
            time_us,
            &json!({
                "timestamp_us": time_us,
                "region": locator.region,
                "probabilities": numbers(probabilities),
                "motors": replay.locator_motors(locator.region),
                "top_motor": locator.output.top_target,
                "top_probability": locator.output.probability,
            }),
        )?;
    }
    writer.json(
        FDI_TOPIC,
        "rotorfdi.FdiState",
        FDI_SCHEMA,
        time_us,
        &json!({
            "timestamp_us": time_us,
            "status": status_name(step.status),
            "ready": step.status != DetectorStatus::NoData,
            "confirmed_region": step.confirmed_region,
            "mask": step.mask,
            "failed_motors": failed_motors(step.mask),
        }),
    )?;
    Ok(())
}

fn write_event<W: Write + Seek>(
    writer: &mut LogWriter<W>,
    event: &ReplayEvent,
) -> Result<(), ReplayError> {
    let time_us = micros(event.vehicle_time_s());
    let value = serde_json::to_value(event).map_err(|e| ReplayError::Json(e.to_string()))?;
    writer.json(
        EVENTS_TOPIC,
        "rotorfdi.ReplayEvent",
        EVENTS_SCHEMA,
        time_us,
        &value,
    )?;
    Ok(())
}

//! The fuzz targets: each takes arbitrary bytes and drives one reader the way the product
//! does. A target passes an input when it returns, whatever it returns; a panic is a bug.

use rotorfdi_flightlog::schema::MsgDefinition;
use rotorfdi_flightlog::{
    ActuatorMotors, ActuatorOutputs, AttitudeSetpoint, FlightData, LogError, Px4Message,
    VehicleAngularVelocity, VehicleAttitude, VehicleAttitudeSetpoint,
    VehicleAttitudeSetpointUnversioned, VehicleAttitudeSetpointV0, VehicleRatesSetpoint, codec,
    read_flight, read_mcap, read_tlog, read_ulog,
};
use rotorfdi_lstm::Model;
use rotorfdi_sim::{Airframe, Effectiveness, Scenario, SimOptions, Simulation};

use crate::frames::Framing;

/// The reference airframe, for the scenario target (a scenario is only ever flown on one).
const REFERENCE_AIRFRAME: &str = include_str!("../../sim/airframes/hexadecarotor.toml");

/// Every fuzz target.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum Target {
    /// `read_tlog`, then `read_flight` (format detection) on the same bytes.
    Tlog,
    /// `read_mcap` (container, schema check, CDR decode of every PX4 channel), then
    /// `read_flight`.
    Mcap,
    /// The CDR decoders of each `px4_msgs` layout and the `ros2msg` schema parser, directly:
    /// the first byte picks which, the rest is the payload or schema text.
    Px4Msgs,
    /// `read_ulog`, then `read_flight`.
    Ulog,
    /// `Model::from_bytes` (safetensors weights), then one streaming step and one short window.
    Weights,
    /// `Airframe::from_toml`, then the effectiveness matrix and its partition, as replay does.
    Airframe,
    /// `Scenario::from_toml`, then setting up (not flying) a simulation on the reference
    /// airframe, which draws every randomized parameter.
    Scenario,
}

impl Target {
    /// Every target, in the order the runner goes through them.
    pub const ALL: [Target; 7] = [
        Self::Tlog,
        Self::Mcap,
        Self::Px4Msgs,
        Self::Ulog,
        Self::Weights,
        Self::Airframe,
        Self::Scenario,
    ];

    /// The name used on the command line and for `corpus/<name>/` and `crashes/<name>/`.
    pub fn name(self) -> &'static str {
        match self {
            Self::Tlog => "tlog",
            Self::Mcap => "mcap",
            Self::Px4Msgs => "px4_msgs",
            Self::Ulog => "ulog",
            Self::Weights => "weights",
            Self::Airframe => "airframe",
            Self::Scenario => "scenario",
        }
    }

    /// The target called `name`, if any.
    pub fn from_name(name: &str) -> Option<Target> {
        Self::ALL.into_iter().find(|t| t.name() == name)
    }

    /// How the target's inputs are framed.
    pub fn framing(self) -> Framing {
        match self {
            Self::Tlog => Framing::Tlog,
            Self::Mcap => Framing::Mcap,
            Self::Px4Msgs => Framing::Cdr,
            Self::Ulog => Framing::Ulog,
            Self::Weights => Framing::Safetensors,
            Self::Airframe | Self::Scenario => Framing::Lines,
        }
    }

    /// Tokens worth inserting: magics, keywords, and values that parsers get wrong.
    pub fn dictionary(self) -> &'static [&'static [u8]] {
        match self {
            Self::Tlog => &[b"\xFE", b"\xFD", b"\xFD\x00\x01", b"\x00\x00\x00\x00"],
            Self::Mcap => &[
                b"\x89MCAP0\r\n",
                b"px4_msgs/msg/VehicleAttitude",
                b"px4_msgs/msg/VehicleAttitudeSetpoint",
                b"ros2msg",
                b"cdr",
                b"json",
                b"zstd",
                b"lz4",
                b"\x00\x00\x00\x00",
            ],
            Self::Px4Msgs => &[
                b"\x00\x01\x00\x00",
                b"\x00\x00\x00\x00",
                b"uint64 timestamp\n",
                b"float32[4] q\n",
                b"uint8 MESSAGE_VERSION = 1\n",
                b"===\n",
                b"---\n",
                b"#",
            ],
            Self::Ulog => &[
                b"ULog\x01\x12\x35\x01",
                b"vehicle_attitude:uint64_t timestamp;",
                b"float[4] q;",
                b"uint8_t[7] _padding0;",
                b"vehicle_attitude_setpoint",
                b"rfly_ctrl_lxl",
                b";",
                b":",
                b"[",
                b"]",
            ],
            Self::Weights => &[
                b"{\"__metadata__\":{}}",
                b"\"dtype\":\"F32\"",
                b"\"dtype\":\"F64\"",
                b"\"shape\":[]",
                b"\"shape\":[4294967296,4294967296]",
                b"\"data_offsets\":[0,0]",
                b"\\\"window\\\":0",
                b"\\\"hidden\\\":[]",
            ],
            Self::Airframe | Self::Scenario => &[
                b"[[rotor]]\n",
                b" = ",
                b"nan",
                b"inf",
                b"-inf",
                b"1e308",
                b"-1",
                b"0",
                b"[]",
                b"[0.0, 0.0]",
                b"\"",
                b"true",
                b"{ lo = 1.0, hi = 0.0 }",
                b"18446744073709551615",
            ],
        }
    }

    /// Runs the target on one input and names what happened (`ok`, or the error class), so the
    /// engine can keep inputs that reach a new outcome. Never panics unless the code under
    /// test does.
    pub fn run(self, input: &[u8]) -> String {
        match self {
            Self::Tlog => flight_outcome(read_tlog(input), input),
            Self::Mcap => {
                let first = match read_mcap(input) {
                    Ok(log) => format!("ok {} topics", log.topics.len().min(4)),
                    Err(e) => error_class(&e),
                };
                format!("{first} / {}", flight_outcome(read_flight(input), &[]))
            }
            Self::Px4Msgs => px4_msgs(input),
            Self::Ulog => flight_outcome(read_ulog(input), input),
            Self::Weights => weights(input),
            Self::Airframe => airframe(input),
            Self::Scenario => scenario(input),
        }
    }
}

/// `read_flight` too, when `also` is given, so format detection sees every mutant.
fn flight_outcome(result: Result<FlightData, LogError>, also: &[u8]) -> String {
    let first = match result {
        Ok(flight) => format!(
            "ok{}{}",
            if flight.attitude.is_empty() {
                ""
            } else {
                " att"
            },
            if flight.setpoint.is_empty() {
                ""
            } else {
                " sp"
            }
        ),
        Err(e) => error_class(&e),
    };
    if also.is_empty() {
        first
    } else {
        let second = match read_flight(also) {
            Ok(_) => "ok".to_string(),
            Err(e) => error_class(&e),
        };
        format!("{first} / {second}")
    }
}

/// An error's message up to the first quoted part, without numbers, cut short: inputs that
/// differ only in offsets, counts or the quoted input text land in the same class.
fn error_class(error: &dyn std::error::Error) -> String {
    let text: String = error
        .to_string()
        .chars()
        .take_while(|c| !matches!(c, '`' | '"' | '\''))
        .filter(|c| !c.is_ascii_digit())
        .take(48)
        .collect();
    format!("err {text}")
}

fn px4_msgs(input: &[u8]) -> String {
    let Some((&selector, payload)) = input.split_first() else {
        return "empty".into();
    };
    fn outcome<T>(result: Result<T, codec::DecodeError>) -> String {
        match result {
            Ok(_) => "ok".into(),
            Err(e) => error_class(&e),
        }
    }
    match selector % 10 {
        0 => outcome(codec::decode::<VehicleAttitude>(payload)),
        1 => outcome(codec::decode::<VehicleAttitudeSetpoint>(payload).map(AttitudeSetpoint::from)),
        2 => {
            outcome(codec::decode::<VehicleAttitudeSetpointV0>(payload).map(AttitudeSetpoint::from))
        }
        3 => outcome(
            codec::decode::<VehicleAttitudeSetpointUnversioned>(payload)
                .map(AttitudeSetpoint::from),
        ),
        4 => outcome(codec::decode::<VehicleAngularVelocity>(payload)),
        5 => outcome(codec::decode::<VehicleRatesSetpoint>(payload)),
        6 => outcome(codec::decode::<ActuatorMotors>(payload)),
        7 => outcome(codec::decode::<ActuatorOutputs>(payload)),
        _ => {
            let text = String::from_utf8_lossy(payload);
            match MsgDefinition::parse(&text) {
                Ok(definition) => {
                    let _ = definition.field_summary();
                    let known = Px4Message::ALL.into_iter().find(|m| {
                        MsgDefinition::parse(m.schema_text())
                            .is_ok_and(|k| k.same_layout(&definition))
                    });
                    format!("schema ok {known:?}")
                }
                Err(e) => error_class(&e),
            }
        }
    }
}

/// Steps fed to the loaded model: enough to run the recurrence, few enough to stay fast.
const WINDOW_STEPS: usize = 3;

fn weights(input: &[u8]) -> String {
    let mut model = match Model::from_bytes(input) {
        Ok(model) => model,
        Err(e) => return error_class(&e),
    };
    let row = vec![0.0_f32; model.input_size()];
    let stepped = model.step_raw(&row).is_ok();
    let window = vec![0.0_f32; model.input_size() * WINDOW_STEPS];
    let classified = model.classify_raw_window(&window).is_ok();
    format!("ok step {stepped} window {classified}")
}

fn airframe(input: &[u8]) -> String {
    match Airframe::from_toml(&String::from_utf8_lossy(input)) {
        Ok(airframe) => {
            let partition = Effectiveness::from_airframe(&airframe).partition();
            format!("ok {} regions", partition.regions.len())
        }
        Err(e) => error_class(&e),
    }
}

fn scenario(input: &[u8]) -> String {
    let scenario = match Scenario::from_toml(&String::from_utf8_lossy(input)) {
        Ok(scenario) => scenario,
        Err(e) => return error_class(&e),
    };
    let Ok(airframe) = Airframe::from_toml(REFERENCE_AIRFRAME) else {
        return "reference airframe unreadable".into();
    };
    match Simulation::new(&airframe, &scenario, Vec::new(), 1, SimOptions::default()) {
        Ok(_) => "ok".into(),
        Err(e) => error_class(&e),
    }
}

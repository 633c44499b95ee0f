//! `PARAM_VALUE` and `HEARTBEAT`: what a tlog says about the vehicle's airframe.
//!
//! MAVLink carries every parameter as a `float`, and the two autopilots put integers into it
//! differently: PX4 copies the integer's bytes into the float (bytewise encoding, MAVLink's
//! `MAV_PROTOCOL_CAPABILITY_PARAM_ENCODE_BYTEWISE`), ArduPilot converts the value (C cast). The
//! vehicle's heartbeat names its autopilot, so that decides; read the other way, PX4's
//! `CA_ROTOR_COUNT = 8` would be 1.1e-44.

use std::collections::BTreeMap;

use mavlink::dialects::common::{MavAutopilot, MavParamType, PARAM_VALUE_DATA};

/// One parameter as sent: name, raw float, declared type.
pub(super) struct SentParameter {
    pub sender: (u8, u8),
    pub name: String,
    pub raw: f32,
    pub kind: MavParamType,
}

impl SentParameter {
    /// `None` for a name that is not text (a corrupt but CRC-valid frame is unlikely, but the
    /// name field is fixed-size bytes).
    pub fn from_message(sender: (u8, u8), message: &PARAM_VALUE_DATA) -> Option<Self> {
        let name = message.param_id.to_str().ok()?.trim_end_matches('\0');
        (!name.is_empty()).then(|| Self {
            sender,
            name: name.to_owned(),
            raw: message.param_value,
            kind: message.param_type,
        })
    }

    /// The value, decoded as `autopilot` encodes it.
    pub fn value(&self, autopilot: Option<MavAutopilot>) -> f64 {
        let bytewise = autopilot == Some(MavAutopilot::MAV_AUTOPILOT_PX4);
        if !bytewise {
            return f64::from(self.raw);
        }
        let bytes = self.raw.to_le_bytes();
        match self.kind {
            MavParamType::MAV_PARAM_TYPE_UINT8 => f64::from(bytes[0]),
            MavParamType::MAV_PARAM_TYPE_INT8 => f64::from(bytes[0] as i8),
            MavParamType::MAV_PARAM_TYPE_UINT16 => {
                f64::from(u16::from_le_bytes([bytes[0], bytes[1]]))
            }
            MavParamType::MAV_PARAM_TYPE_INT16 => {
                f64::from(i16::from_le_bytes([bytes[0], bytes[1]]))
            }
            MavParamType::MAV_PARAM_TYPE_UINT32 => f64::from(u32::from_le_bytes(bytes)),
            MavParamType::MAV_PARAM_TYPE_INT32 => f64::from(i32::from_le_bytes(bytes)),
            _ => f64::from(self.raw),
        }
    }
}

/// One `PARAM_VALUE` as name and value, the value decoded as `autopilot` encodes integers;
/// `None` when the name is not text. For live links (the daemon) as for logs.
pub fn decode_param_value(
    message: &PARAM_VALUE_DATA,
    autopilot: Option<MavAutopilot>,
) -> Option<(String, f64)> {
    let sent = SentParameter::from_message((0, 0), message)?;
    let value = sent.value(autopilot);
    Some((sent.name, value))
}

/// The first value of each parameter of the vehicle: the ones its autopilot component sent,
/// then those other components of its system sent (a companion computer or a router on the
/// vehicle relaying the autopilot's list, as in `GadzAero_ros2_DUAV_mav.tlog`, where
/// component 190 sent the whole list).
pub(super) fn vehicle_parameters(
    sent: &[SentParameter],
    vehicle: (u8, u8),
    autopilot: Option<MavAutopilot>,
) -> BTreeMap<String, f64> {
    let mut out = BTreeMap::new();
    let own = sent.iter().filter(|p| p.sender == vehicle);
    let relayed = sent
        .iter()
        .filter(|p| p.sender.0 == vehicle.0 && p.sender != vehicle);
    for parameter in own.chain(relayed) {
        out.entry(parameter.name.clone())
            .or_insert_with(|| parameter.value(autopilot));
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    fn sent(raw: f32, kind: MavParamType) -> SentParameter {
        SentParameter {
            sender: (1, 1),
            name: "CA_ROTOR_COUNT".into(),
            raw,
            kind,
        }
    }

    #[test]
    fn px4_integers_are_bytewise_and_ardupilot_integers_are_cast() {
        let px4 = sent(
            f32::from_le_bytes(8i32.to_le_bytes()),
            MavParamType::MAV_PARAM_TYPE_INT32,
        );
        assert_eq!(px4.value(Some(MavAutopilot::MAV_AUTOPILOT_PX4)), 8.0);
        let ardupilot = sent(8.0, MavParamType::MAV_PARAM_TYPE_INT8);
        assert_eq!(
            ardupilot.value(Some(MavAutopilot::MAV_AUTOPILOT_ARDUPILOTMEGA)),
            8.0
        );
        let real = sent(0.05, MavParamType::MAV_PARAM_TYPE_REAL32);
        assert_eq!(
            real.value(Some(MavAutopilot::MAV_AUTOPILOT_PX4)),
            f64::from(0.05f32)
        );
    }
}

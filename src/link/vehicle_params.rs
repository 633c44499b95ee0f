//! The simulated vehicle's parameters: the airframe as PX4's control allocation states it
//! (`CA_ROTOR_COUNT`, `CA_ROTORn_PX/PY/PZ/KM/CT`, `MAV_TYPE`), answered to
//! `PARAM_REQUEST_READ` the way PX4 answers (integers encoded bytewise), so the daemon's
//! airframe check meets the same questions and answers against the simulator as against a
//! PX4 vehicle.

use std::collections::BTreeMap;

use mavlink::dialects::common::{
    MavMessage, MavParamType, PARAM_REQUEST_READ_DATA, PARAM_VALUE_DATA,
};
use rotorfdi_sim::Airframe;
use rotorfdi_sim::import::px4::{self, Px4Value};

/// A parameter as PX4 sends it: the raw float and its declared type.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Value {
    raw: f32,
    kind: MavParamType,
}

/// The vehicle's parameter table, by name.
#[derive(Debug, Clone, Default, PartialEq)]
pub(super) struct VehicleParameters {
    table: BTreeMap<String, Value>,
}

impl VehicleParameters {
    /// `airframe`'s geometry as PX4 parameters, with `mav_type` (the heartbeat's type).
    pub(super) fn of_airframe(airframe: &Airframe, mav_type: u8) -> Self {
        let mut table = BTreeMap::new();
        let int = |v: i32| Value {
            raw: f32::from_le_bytes(v.to_le_bytes()),
            kind: MavParamType::MAV_PARAM_TYPE_INT32,
        };
        let real = |v: f32| Value {
            raw: v,
            kind: MavParamType::MAV_PARAM_TYPE_REAL32,
        };
        table.insert("MAV_TYPE".to_string(), int(i32::from(mav_type)));
        for (name, value) in px4::parameters(airframe) {
            let value = match value {
                Px4Value::Int(v) => int(v),
                Px4Value::Float(v) => real(v),
            };
            table.insert(name, value);
        }
        Self { table }
    }

    /// The `PARAM_VALUE` answering `request`, if it names a parameter we have (PX4 answers
    /// unknown names with nothing).
    pub(super) fn answer(&self, request: &PARAM_REQUEST_READ_DATA) -> Option<MavMessage> {
        let count = u16::try_from(self.table.len()).unwrap_or(u16::MAX);
        let (index, (name, value)) = if request.param_index >= 0 {
            let index = usize::try_from(request.param_index).ok()?;
            (index, self.table.iter().nth(index)?)
        } else {
            let name = request.param_id.to_str().ok()?.trim_end_matches('\0');
            let index = self.table.keys().position(|k| k == name)?;
            (index, self.table.get_key_value(name)?)
        };
        Some(MavMessage::PARAM_VALUE(PARAM_VALUE_DATA {
            param_value: value.raw,
            param_count: count,
            param_index: u16::try_from(index).unwrap_or(u16::MAX),
            param_id: name.as_str().into(),
            param_type: value.kind,
        }))
    }
}

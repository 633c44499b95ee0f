//! Consistency of the schema constants with the structs and with each other.

use super::*;
use crate::schema::MsgDefinition;

fn parse(text: &str) -> MsgDefinition {
    MsgDefinition::parse(text).unwrap()
}

#[test]
fn array_sizes_in_schemas_match_the_struct_constants() {
    let motors = parse(ACTUATOR_MOTORS_SCHEMA);
    assert_eq!(
        motors.constant("NUM_CONTROLS"),
        Some(ACTUATOR_MOTORS_NUM_CONTROLS.to_string().as_str())
    );
    assert!(motors.fields.iter().any(|f| f.name == "control"
        && f.type_name == format!("float32[{ACTUATOR_MOTORS_NUM_CONTROLS}]")));
    for text in [ACTUATOR_OUTPUTS_SCHEMA, ACTUATOR_OUTPUTS_NARROW_SCHEMA] {
        let outputs = parse(text);
        assert_eq!(
            outputs.constant("NUM_ACTUATOR_OUTPUTS"),
            Some(ACTUATOR_OUTPUTS_NUM_OUTPUTS.to_string().as_str())
        );
        assert!(outputs.fields.iter().any(|f| f.name == "output"
            && f.type_name == format!("float32[{ACTUATOR_OUTPUTS_NUM_OUTPUTS}]")));
    }
}

#[test]
fn setpoint_layouts_are_distinct_and_versioned_as_upstream() {
    let defs: Vec<MsgDefinition> = SetpointLayout::ALL
        .iter()
        .map(|l| parse(l.schema_text()))
        .collect();
    for (i, a) in defs.iter().enumerate() {
        for b in &defs[i + 1..] {
            assert!(!a.same_layout(b));
        }
    }
    assert_eq!(defs[0].constant("MESSAGE_VERSION"), None);
    assert!(defs[0].has_field("roll_body"));
    assert_eq!(defs[1].constant("MESSAGE_VERSION"), Some("0"));
    assert!(defs[1].has_field("reset_integral") && !defs[1].has_field("roll_body"));
    assert_eq!(defs[2].constant("MESSAGE_VERSION"), Some("1"));
    assert_eq!(defs[2].fields.len(), 4);
    // The writer's setpoint layout is the newest, and its topic carries the `_v1` suffix.
    assert_eq!(
        Px4Message::AttitudeSetpoint.schema_text(),
        SetpointLayout::MessageVersion1.schema_text()
    );
    assert!(Px4Message::AttitudeSetpoint.topic_suffix().ends_with("_v1"));
}

#[test]
fn schema_field_order_equals_struct_field_order() {
    // serde_json::to_string streams fields in declaration order, and the default values
    // hold no strings, so every other `"`-separated piece is a field name.
    fn names<T: Serialize + Default>() -> Vec<String> {
        let text = serde_json::to_string(&T::default()).unwrap();
        text.split('"')
            .skip(1)
            .step_by(2)
            .map(str::to_owned)
            .collect()
    }
    let cases: [(Vec<String>, &str); 9] = [
        (names::<VehicleAttitude>(), VEHICLE_ATTITUDE_SCHEMA),
        (
            names::<VehicleAttitudeSetpoint>(),
            VEHICLE_ATTITUDE_SETPOINT_SCHEMA,
        ),
        (
            names::<VehicleAttitudeSetpointV0>(),
            VEHICLE_ATTITUDE_SETPOINT_V0_SCHEMA,
        ),
        (
            names::<VehicleAttitudeSetpointUnversioned>(),
            VEHICLE_ATTITUDE_SETPOINT_UNVERSIONED_SCHEMA,
        ),
        (
            names::<VehicleAngularVelocity>(),
            VEHICLE_ANGULAR_VELOCITY_SCHEMA,
        ),
        (
            names::<VehicleRatesSetpoint>(),
            VEHICLE_RATES_SETPOINT_SCHEMA,
        ),
        (names::<ActuatorMotors>(), ACTUATOR_MOTORS_SCHEMA),
        (names::<ActuatorOutputs>(), ACTUATOR_OUTPUTS_SCHEMA),
        (
            names::<ActuatorOutputsNarrow>(),
            ACTUATOR_OUTPUTS_NARROW_SCHEMA,
        ),
    ];
    for (struct_names, schema) in cases {
        let schema_names: Vec<String> = parse(schema).fields.into_iter().map(|f| f.name).collect();
        assert_eq!(struct_names, schema_names, "{schema}");
    }
}

/// CDR body size of a flat definition of primitives and fixed arrays, computed from the
/// schema alone (alignment = primitive size, counted from the start of the body).
fn cdr_body_size(definition: &MsgDefinition) -> usize {
    let mut size = 0_usize;
    for field in &definition.fields {
        let (base, count) = match field.type_name.split_once('[') {
            Some((base, rest)) => (base, rest.trim_end_matches(']').parse::<usize>().unwrap()),
            None => (field.type_name.as_str(), 1),
        };
        let width = match base {
            "bool" | "uint8" | "int8" => 1,
            "uint16" | "int16" => 2,
            "uint32" | "int32" | "float32" => 4,
            "uint64" | "int64" | "float64" => 8,
            other => panic!("unexpected type {other}"),
        };
        size = size.next_multiple_of(width) + width * count;
    }
    size
}

#[test]
fn encoded_sizes_follow_from_the_schema_types() {
    let header = crate::codec::ENCAPSULATION_HEADER_LEN;
    let cases: [(usize, &str); 9] = [
        (
            crate::codec::encode(&VehicleAttitude::default())
                .unwrap()
                .len(),
            VEHICLE_ATTITUDE_SCHEMA,
        ),
        (
            crate::codec::encode(&VehicleAttitudeSetpoint::default())
                .unwrap()
                .len(),
            VEHICLE_ATTITUDE_SETPOINT_SCHEMA,
        ),
        (
            crate::codec::encode(&VehicleAttitudeSetpointV0::default())
                .unwrap()
                .len(),
            VEHICLE_ATTITUDE_SETPOINT_V0_SCHEMA,
        ),
        (
            crate::codec::encode(&VehicleAttitudeSetpointUnversioned::default())
                .unwrap()
                .len(),
            VEHICLE_ATTITUDE_SETPOINT_UNVERSIONED_SCHEMA,
        ),
        (
            crate::codec::encode(&VehicleAngularVelocity::default())
                .unwrap()
                .len(),
            VEHICLE_ANGULAR_VELOCITY_SCHEMA,
        ),
        (
            crate::codec::encode(&VehicleRatesSetpoint::default())
                .unwrap()
                .len(),
            VEHICLE_RATES_SETPOINT_SCHEMA,
        ),
        (
            crate::codec::encode(&ActuatorMotors::default())
                .unwrap()
                .len(),
            ACTUATOR_MOTORS_SCHEMA,
        ),
        (
            crate::codec::encode(&ActuatorOutputs::default())
                .unwrap()
                .len(),
            ACTUATOR_OUTPUTS_SCHEMA,
        ),
        (
            crate::codec::encode(&ActuatorOutputsNarrow::default())
                .unwrap()
                .len(),
            ACTUATOR_OUTPUTS_NARROW_SCHEMA,
        ),
    ];
    for (encoded, schema) in cases {
        assert_eq!(encoded, header + cdr_body_size(&parse(schema)), "{schema}");
    }
}

#[test]
fn schema_names_are_recognised_with_and_without_msg() {
    assert_eq!(
        Px4Message::from_schema_name("px4_msgs/msg/VehicleAttitude"),
        Some(Px4Message::Attitude)
    );
    assert_eq!(
        Px4Message::from_schema_name("px4_msgs/ActuatorOutputs"),
        Some(Px4Message::ActuatorOutputs)
    );
    for other in [
        "std_msgs/msg/String",
        "px4_msgs/srv/VehicleAttitude",
        "px4_msgs_old/msg/VehicleAttitude",
        "px4_msgs/msg/VehicleAttitude/extra",
        "px4_msgs",
        "",
    ] {
        assert_eq!(Px4Message::from_schema_name(other), None, "{other}");
    }
    for m in Px4Message::ALL {
        assert_eq!(Px4Message::from_schema_name(&m.schema_name()), Some(m));
    }
}

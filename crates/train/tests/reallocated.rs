//! Reallocated flights (`DatasetConfig::reallocated_share`): flights on a vehicle that has
//! already lost a rotor, for models that keep watching after the first decision.

use crate::common;
use common::flights;

use rotorfdi_residual::Feature;
use rotorfdi_train::DatasetConfig;

#[test]
fn a_reallocated_share_flies_that_share_on_a_vehicle_one_rotor_short_and_leaves_the_others_as_they_were()
 {
    let tiny = DatasetConfig {
        fault_free_flights: 8,
        ..common::tiny_config(12)
    };
    let plain = flights(&tiny);
    let config = DatasetConfig {
        reallocated_share: 0.5,
        ..tiny.clone()
    };
    config.validate().expect("a valid share");
    let (a, b) = (flights(&config), flights(&config));
    assert_eq!(
        a.flights, b.flights,
        "a reallocated run reproduces from its seed"
    );
    let reallocated: Vec<_> = a
        .flights
        .iter()
        .filter(|f| f.reallocated.is_some())
        .collect();
    assert!(
        !reallocated.is_empty() && reallocated.len() < a.flights.len(),
        "{} of {} flights reallocated",
        reallocated.len(),
        a.flights.len()
    );
    assert!(
        reallocated.iter().any(|f| f.fault.is_none())
            && reallocated.iter().any(|f| f.fault.is_some()),
        "reallocated flights both with and without a second failure"
    );
    for flight in &reallocated {
        let first = flight.reallocated.unwrap();
        assert!(first.kind.is_stop());
        if let Some(second) = flight.fault {
            assert_ne!(
                second.motor, first.motor,
                "the second failure is another rotor"
            );
            assert!(second.clock_time_s > flight.usable_from_s);
        }
        // No window sees the first stop's transient.
        assert!(flight.usable_from_s >= first.clock_time_s + 2.3 - 1e-6);
        // The autopilot drives the lost rotor to zero once it reallocates: the with-commands
        // models see the failed set in the commands.
        let column = Feature::Command((first.motor - 1) as u8).column();
        let spreads: Vec<f32> = flight
            .segments
            .iter()
            .flat_map(|s| s.times_s.iter().zip(&s.steps))
            .filter(|(t, _)| **t >= flight.usable_from_s)
            .filter(|(t, _)| flight.fault.is_none_or(|f| **t < f.clock_time_s))
            .map(|(_, step)| step[column])
            .collect();
        assert!(!spreads.is_empty());
        assert!(
            spreads.iter().all(|&s| s < -0.9),
            "motor {} commanded on the reallocated vehicle: spread up to {}",
            first.motor,
            spreads.iter().cloned().fold(f32::MIN, f32::max)
        );
    }
    // The flights it left alone are the plain run's own.
    for (r, p) in a.flights.iter().zip(&plain.flights) {
        if r.reallocated.is_none() {
            assert_eq!(r, p);
        }
    }
    let bad = DatasetConfig {
        reallocated_share: -0.1,
        ..common::tiny_config(12)
    };
    assert!(
        bad.validate()
            .unwrap_err()
            .to_string()
            .contains("reallocated_share")
    );
}

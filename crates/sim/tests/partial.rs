//! Partial failures: a loss of effectiveness as a step or a ramp, a cut propeller's shake, and
//! the drawn losses of a [`PartialFailureFamily`].

use crate::common;

use common::{airframe, clean_hover};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rotorfdi_sim::{Fault, FaultKind, PartialFailureFamily, SimOptions, Simulation};

#[test]
fn a_loss_of_effectiveness_parses_with_its_ramp_and_vibration() {
    let fault = Fault::parse("5@12.5:0.4:ramp=1.5:vibration=0.2").expect("parses");
    assert_eq!(fault.motor, 5);
    assert_eq!(fault.time_s, 12.5);
    assert_eq!(
        fault.kind,
        FaultKind::LossOfEffectiveness {
            remaining: 0.4,
            ramp_s: 1.5,
            vibration: 0.2
        }
    );
    let step = Fault::parse("5@12.5:0.4").expect("parses");
    assert_eq!(
        step.kind,
        FaultKind::LossOfEffectiveness {
            remaining: 0.4,
            ramp_s: 0.0,
            vibration: 0.0
        }
    );
    for bad in [
        "5@12:coast:ramp=1",
        "5@12:0.4:ramp=x",
        "5@12:0.4:ramp=-1",
        "5@12:0.4:vibration=2",
        "5@12:0.4:spin=3",
    ] {
        let error = Fault::parse(bad).expect_err(bad);
        assert!(error.contains(bad), "{bad}: {error}");
    }
}

#[test]
fn a_ramped_loss_passes_through_its_midpoint_and_a_cut_propeller_shakes_once_per_rev() {
    let ramp = Fault::parse("1@10:0.2:ramp=2").expect("parses");
    assert_eq!(ramp.effect(9.0, 0.0).effectiveness, 1.0);
    assert!((ramp.effect(11.0, 0.0).effectiveness - 0.6).abs() < 1e-12);
    assert!((ramp.effect(15.0, 0.0).effectiveness - 0.2).abs() < 1e-12);
    let cut = Fault::parse("1@10:0.5:vibration=0.2").expect("parses");
    let quarter = std::f64::consts::FRAC_PI_2;
    assert!((cut.effect(11.0, quarter).effectiveness - 0.6).abs() < 1e-12);
    assert!((cut.effect(11.0, -quarter).effectiveness - 0.4).abs() < 1e-12);
    assert_eq!(cut.effect(11.0, 0.0).command_scale, 1.0);
}

#[test]
fn drawn_partial_failures_stay_in_their_family_and_repeat_with_their_seed() {
    let family = PartialFailureFamily::default();
    let mut rng = ChaCha8Rng::seed_from_u64(3);
    let (mut ramps, mut shakes) = (0, 0);
    for _ in 0..400 {
        let FaultKind::LossOfEffectiveness {
            remaining,
            ramp_s,
            vibration,
        } = family.draw(&mut rng)
        else {
            panic!("a partial failure is a loss of effectiveness");
        };
        assert!((0.0..=0.8).contains(&remaining));
        assert!(ramp_s == 0.0 || (0.1..=2.0).contains(&ramp_s));
        assert!(vibration == 0.0 || (0.05..=0.3).contains(&vibration));
        ramps += usize::from(ramp_s > 0.0);
        shakes += usize::from(vibration > 0.0);
    }
    assert!((150..250).contains(&ramps), "{ramps} ramps of 400");
    assert!((80..160).contains(&shakes), "{shakes} shaking of 400");

    let fly = |seed| {
        let mut sim = Simulation::new(
            &airframe("octax"),
            &clean_hover(12.0),
            vec![],
            seed,
            SimOptions::default(),
        )
        .expect("valid flight");
        let fault = sim
            .inject_drawn_partial(3, 6.0, &family)
            .expect("motor 3 exists");
        (fault, sim.run())
    };
    let (a, flight_a) = fly(11);
    let (b, flight_b) = fly(11);
    assert_eq!(a, b);
    assert_eq!(flight_a.attitude, flight_b.attitude);
    assert_ne!(fly(12).0, a, "another seed draws another loss");
}

#[test]
fn a_half_thrust_rotor_is_compensated_by_its_own_command_rising() {
    // The controller knows nothing of the loss: its integrators raise the weak rotor's command
    // until the torques balance again, which is what the severity estimate reads.
    let flight = Simulation::new(
        &airframe("octax"),
        &clean_hover(14.0),
        vec![Fault::parse("2@6:0.5").expect("parses")],
        5,
        SimOptions::default(),
    )
    .expect("valid flight")
    .run();
    let mean_command = |from_s: f64, to_s: f64, motor: usize| {
        let span = flight.truth.timestamp_us(from_s)..flight.truth.timestamp_us(to_s);
        let samples: Vec<f64> = flight
            .motors
            .iter()
            .filter(|m| span.contains(&m.timestamp_us))
            .map(|m| m.commands[motor - 1])
            .collect();
        samples.iter().sum::<f64>() / samples.len() as f64
    };
    let before = mean_command(4.0, 6.0, 2);
    let after = mean_command(11.0, 14.0, 2);
    assert!(
        after > before * 1.15,
        "motor 2 command {before:.3} -> {after:.3}"
    );
}

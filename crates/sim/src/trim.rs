//! The trimmed hover a flight starts from.
//!
//! A flight starts in the air, so it must start the way a vehicle that has been hovering for a
//! while is: rotors at the speeds that hold it, and the controllers' integrators already holding
//! what the controller does not know about the vehicle. Domain randomization draws each rotor's
//! thrust coefficient (±10 %) and the mass apart from what the controller believes; the
//! mismatch is a steady torque (a few tenths of one rotor's moment) that the rate integrator
//! absorbs in flight. Started at zero, that integrator takes seconds to wind up, and for those
//! seconds the attitude residual holds a steady offset that looks like a partial rotor failure
//! — exactly when the detector's windows first fill. Two of the evaluation's false flags were
//! that artefact. On a real vehicle the integrators build up during the take-off, on the
//! ground and in the climb, before the vehicle hovers.
//!
//! [`trim_hover`] finds the thrust and torque demand whose allocation, through the vehicle's
//! *true* rotors, makes exactly its weight and no torque (Newton's method on the real
//! allocation and the real rotor model, so it stays right when either changes); the flight
//! then preloads the controllers with it.

use nalgebra::{Matrix4, Vector3, Vector4};

use crate::allocation::Allocator;
use crate::dynamics::{BodyState, Dynamics, VehicleParams};

/// The hover a flight starts from.
#[derive(Debug, Clone, PartialEq)]
pub struct HoverTrim {
    /// Collective thrust demand, N.
    pub thrust_n: f64,
    /// Torque demand, body FRD, N·m.
    pub torque_n_m: Vector3<f64>,
    /// Normalized rotor thrusts the allocator gives for that demand.
    pub thrusts: Vec<f64>,
}

/// Newton iterations; the allocation is linear away from saturation, so two already land.
const ITERATIONS: usize = 4;

/// The demand under which `params`' rotors hold `weight_n` with no torque, allocated by
/// `allocator` (which knows only the nominal vehicle). Where no demand does (a vehicle too
/// heavy for its rotors), the best Newton's method reached; the controllers sort out the rest.
pub fn trim_hover(
    allocator: &mut Allocator,
    params: &VehicleParams,
    body: BodyState,
    weight_n: f64,
) -> HoverTrim {
    let n = allocator.rotor_count();
    let mut thrusts = vec![0.0; n];
    let mut wrench_of = |demand: &Vector4<f64>, thrusts: &mut [f64]| {
        allocator.allocate([demand[0], demand[1], demand[2], demand[3]], thrusts);
        let speeds = thrusts
            .iter()
            .zip(&params.max_speed_rad_s)
            .map(|(u, w)| u.sqrt() * w)
            .collect();
        let w = Dynamics::new(params.clone(), body, speeds)
            .rotor_wrench(&vec![1.0; n], &nalgebra::Vector3::zeros());
        Vector4::new(-w.force.z - weight_n, w.torque.x, w.torque.y, w.torque.z)
    };
    let mut demand = Vector4::new(weight_n, 0.0, 0.0, 0.0);
    for _ in 0..ITERATIONS {
        let error = wrench_of(&demand, &mut thrusts);
        let mut jacobian = Matrix4::zeros();
        for axis in 0..4 {
            let h = if axis == 0 { 1e-3 * weight_n } else { 1e-3 };
            let mut probe = demand;
            probe[axis] += h;
            let column = (wrench_of(&probe, &mut thrusts) - error) / h;
            jacobian.set_column(axis, &column);
        }
        let Some(step) = jacobian.lu().solve(&error) else {
            break;
        };
        if !step.iter().all(|s| s.is_finite()) {
            break;
        }
        demand -= step;
    }
    wrench_of(&demand, &mut thrusts);
    HoverTrim {
        thrust_n: demand[0],
        torque_n_m: Vector3::new(demand[1], demand[2], demand[3]),
        thrusts,
    }
}

//! Telemetry in: attitude and setpoint samples to the monitor, the vehicle clock, and what the
//! monitor makes of them.

use mavlink::dialects::common::{
    ATTITUDE_DATA, ATTITUDE_QUATERNION_DATA, ATTITUDE_TARGET_DATA, AttitudeTargetTypemask,
};
use rotorfdi_residual::attitude::euler_to_quaternion;
use rotorfdi_residual::{Attitude, MeasuredSample, SetpointSample};
use serde::{Deserialize, Serialize};

use super::DaemonCore;
use crate::detector::MonitorEvent;
use crate::link::events::DaemonEvent;
use crate::link::health::{Flow, RateState};
use crate::link::protocol;

/// The attitude message the detector uses: the first one seen, kept, so a vehicle sending
/// both never mixes two estimators' timestamps in one stream.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum AttitudeSource {
    /// `ATTITUDE` (Euler angles and body rates).
    Euler,
    /// `ATTITUDE_QUATERNION`.
    Quaternion,
}

impl AttitudeSource {
    pub(super) fn message_id(self) -> u32 {
        match self {
            AttitudeSource::Euler => protocol::ATTITUDE_ID,
            AttitudeSource::Quaternion => protocol::ATTITUDE_QUATERNION_ID,
        }
    }

    pub(super) fn name(self) -> &'static str {
        match self {
            AttitudeSource::Euler => "ATTITUDE",
            AttitudeSource::Quaternion => "ATTITUDE_QUATERNION",
        }
    }
}

/// One input sample as it arrived, on the vehicle clock, for recording.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub enum VehicleInput {
    /// Estimated attitude.
    Attitude {
        /// Vehicle time, ms since boot.
        time_boot_ms: u32,
        /// Attitude quaternion `[w, x, y, z]`.
        q: [f64; 4],
        /// Body rates, rad/s.
        body_rates: [f64; 3],
    },
    /// Attitude setpoint.
    Setpoint {
        /// Vehicle time, ms since boot.
        time_boot_ms: u32,
        /// Setpoint quaternion `[w, x, y, z]`.
        q: [f64; 4],
        /// Body-rate setpoint, rad/s.
        body_rates: [f64; 3],
        /// Normalised thrust, 0..1.
        thrust: f64,
    },
}

impl DaemonCore {
    pub(super) fn use_attitude_source(&mut self, source: AttitudeSource) -> bool {
        match self.attitude_source {
            None => {
                self.attitude_source = Some(source);
                true
            }
            Some(current) if current == source => true,
            Some(_) => {
                self.counters.unused_attitude_messages += 1;
                false
            }
        }
    }

    pub(super) fn on_attitude_euler(&mut self, now: f64, a: &ATTITUDE_DATA) {
        if !self.use_attitude_source(AttitudeSource::Euler) {
            return;
        }
        let (roll, pitch, yaw) = (f64::from(a.roll), f64::from(a.pitch), f64::from(a.yaw));
        let body_rates = [a.rollspeed, a.pitchspeed, a.yawspeed].map(f64::from);
        self.on_measured(
            now,
            a.time_boot_ms,
            Attitude::Euler { roll, pitch, yaw },
            euler_to_quaternion(roll, pitch, yaw),
            body_rates,
        );
    }

    pub(super) fn on_attitude_quaternion(&mut self, now: f64, a: &ATTITUDE_QUATERNION_DATA) {
        if !self.use_attitude_source(AttitudeSource::Quaternion) {
            return;
        }
        let q = [a.q1, a.q2, a.q3, a.q4].map(f64::from);
        let body_rates = [a.rollspeed, a.pitchspeed, a.yawspeed].map(f64::from);
        self.on_measured(now, a.time_boot_ms, Attitude::Quaternion(q), q, body_rates);
    }

    pub(super) fn on_measured(
        &mut self,
        now: f64,
        time_boot_ms: u32,
        attitude: Attitude,
        q: [f64; 4],
        body_rates: [f64; 3],
    ) {
        self.vehicle_clock(now, time_boot_ms);
        self.counters.attitude_samples += 1;
        self.last_attitude_at = Some(now);
        self.attitude_rate.record(now);
        self.outbox.inputs.push(VehicleInput::Attitude {
            time_boot_ms,
            q,
            body_rates,
        });
        if self.identity.refused() {
            self.counters.withheld_samples += 1;
            return;
        }
        self.monitor.push_measured(&MeasuredSample {
            time_s: f64::from(time_boot_ms) / 1000.0,
            attitude,
            body_rates: Some(body_rates),
        });
        self.after_sample(now);
    }

    pub(super) fn on_target(&mut self, now: f64, t: &ATTITUDE_TARGET_DATA) {
        if t.type_mask
            .contains(AttitudeTargetTypemask::ATTITUDE_TARGET_TYPEMASK_ATTITUDE_IGNORE)
        {
            return;
        }
        self.vehicle_clock(now, t.time_boot_ms);
        let q = t.q.map(f64::from);
        self.counters.setpoint_samples += 1;
        self.last_setpoint_at = Some(now);
        self.setpoint_rate.record(now);
        self.outbox.inputs.push(VehicleInput::Setpoint {
            time_boot_ms: t.time_boot_ms,
            q,
            body_rates: [t.body_roll_rate, t.body_pitch_rate, t.body_yaw_rate].map(f64::from),
            thrust: f64::from(t.thrust),
        });
        if self.identity.refused() {
            self.counters.withheld_samples += 1;
            return;
        }
        self.monitor.push_setpoint(&SetpointSample {
            time_s: f64::from(t.time_boot_ms) / 1000.0,
            attitude: Attitude::Quaternion(q),
            thrust: Some(f64::from(t.thrust)),
        });
        self.after_sample(now);
    }

    /// Tracks the vehicle clock; a jump back by seconds is a reboot.
    pub(super) fn vehicle_clock(&mut self, now: f64, time_boot_ms: u32) {
        let threshold_ms = self.config.reboot_threshold_s * 1000.0;
        match self.latest_vehicle_ms {
            Some(latest) if f64::from(time_boot_ms) + threshold_ms < f64::from(latest) => {
                self.outbox.events.push(DaemonEvent::Reboot {
                    wall_time_s: now,
                    previous_vehicle_time_s: f64::from(latest) / 1000.0,
                    vehicle_time_s: f64::from(time_boot_ms) / 1000.0,
                });
                // A rebooted autopilot has forgotten its reallocation and starts a new flight:
                // start over completely, flags included.
                self.monitor.reset();
                self.outbox.events.push(DaemonEvent::Reset {
                    wall_time_s: now,
                    reason: "reboot".to_string(),
                    flags_cleared: true,
                });
                self.flow = Flow::Waiting;
                self.last_attitude_at = None;
                self.last_setpoint_at = None;
                self.attitude_rate.clear();
                self.setpoint_rate.clear();
                self.commands_rate.clear();
                self.output_source = None;
                self.outputs = super::outputs::OutputAssembly::new();
                self.rate_state = RateState::Unknown;
                self.latest_vehicle_ms = Some(time_boot_ms);
                self.request_intervals(now);
                // The frame may have been changed before the reboot: ask again.
                self.reask_airframe(now);
                self.publish_mask_if_changed(now);
            }
            Some(latest) => self.latest_vehicle_ms = Some(latest.max(time_boot_ms)),
            None => self.latest_vehicle_ms = Some(time_boot_ms),
        }
    }

    /// Flow bookkeeping and the monitor's events after one pushed sample.
    pub(super) fn after_sample(&mut self, now: f64) {
        let both_fresh =
            self.fresh(self.last_attitude_at, now) && self.fresh(self.last_setpoint_at, now);
        match self.flow {
            Flow::Waiting if both_fresh => self.flow = Flow::Flowing,
            Flow::Stale { since } if both_fresh => {
                self.flow = Flow::Flowing;
                self.outbox.events.push(DaemonEvent::Resumed {
                    wall_time_s: now,
                    outage_s: now - since,
                });
            }
            _ => {}
        }
        while let Some(event) = self.monitor.poll() {
            self.on_monitor_event(now, event);
        }
        self.rearm_if_due(now);
        self.publish_mask_if_changed(now);
    }

    /// Rearms the detector once `rearm_after_s` of vehicle time has passed since its decision.
    fn rearm_if_due(&mut self, now: f64) {
        let (Some(due), Some(ms)) = (self.rearm_at_s, self.latest_vehicle_ms) else {
            return;
        };
        let vehicle_time_s = f64::from(ms) / 1000.0;
        if vehicle_time_s < due {
            return;
        }
        self.rearm_at_s = None;
        self.monitor.rearm();
        self.outbox.events.push(DaemonEvent::Rearmed {
            wall_time_s: now,
            vehicle_time_s,
            mask: self.mask_bits(),
        });
    }

    pub(super) fn fresh(&self, last: Option<f64>, now: f64) -> bool {
        last.is_some_and(|t| now - t <= self.config.stale_after_s)
    }

    pub(super) fn on_monitor_event(&mut self, now: f64, event: MonitorEvent) {
        let wall_time_s = now;
        let event = match event {
            MonitorEvent::SegmentReset { reason, .. } => DaemonEvent::Reset {
                wall_time_s,
                reason: format!("{reason:?}"),
                flags_cleared: false,
            },
            MonitorEvent::Step(_) => return,
            MonitorEvent::Ready { time_s } => DaemonEvent::Ready {
                wall_time_s,
                vehicle_time_s: time_s,
            },
            MonitorEvent::InputsChanged { time_s, inputs } => DaemonEvent::InputsChanged {
                wall_time_s,
                vehicle_time_s: time_s,
                inputs,
            },
            MonitorEvent::RegionConfirmed {
                region,
                first_evidence_time_s,
                time_s,
            } => DaemonEvent::RegionConfirmed {
                wall_time_s,
                region,
                first_evidence_time_s,
                vehicle_time_s: time_s,
            },
            MonitorEvent::RegionReleased { region, time_s } => DaemonEvent::RegionReleased {
                wall_time_s,
                region,
                vehicle_time_s: time_s,
            },
            MonitorEvent::FaultDetected(decision) => {
                self.send(&protocol::statustext_fault(decision.motor, decision.region));
                self.rearm_at_s = self
                    .config
                    .rearm_after_s
                    .map(|after| decision.decision_time_s + after);
                DaemonEvent::FaultDetected {
                    wall_time_s,
                    region: decision.region,
                    region_name: decision.region_name,
                    motor: decision.motor,
                    mask: decision.mask.mask_bits(),
                    basis: decision.basis,
                    region_probabilities: decision.region_probabilities,
                    locator_probabilities: decision.locator_probabilities,
                    first_evidence_time_s: decision.first_evidence_time_s,
                    region_confirmed_time_s: decision.region_confirmed_time_s,
                    decision_time_s: decision.decision_time_s,
                }
            }
            MonitorEvent::SeverityEstimated(estimate) => {
                self.send(&protocol::statustext_severity(&estimate));
                if let Some(slot) = estimate
                    .motor
                    .checked_sub(1)
                    .and_then(|i| self.remaining.get_mut(i))
                {
                    *slot = Some(estimate.remaining);
                }
                self.publish_mask(wall_time_s);
                DaemonEvent::SeverityEstimated {
                    wall_time_s,
                    motor: estimate.motor,
                    remaining: estimate.remaining,
                    degraded: estimate.is_degraded(),
                    text: estimate.describe(),
                    decision_time_s: estimate.decision_time_s,
                    vehicle_time_s: estimate.time_s,
                }
            }
        };
        self.outbox.events.push(event);
    }
}

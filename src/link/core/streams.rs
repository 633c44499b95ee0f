//! The link's upkeep: asking for the streams, judging their rates and freshness, and the
//! periodic fault mask.

use mavlink::dialects::common::{COMMAND_ACK_DATA, MavCmd, MavResult};

use super::DaemonCore;
use super::samples::AttitudeSource;
use crate::detector::DetectorStatus;
use crate::link::events::DaemonEvent;
use crate::link::health::{Flow, RateState};
use crate::link::protocol;

/// A SET_MESSAGE_INTERVAL we are waiting to see acknowledged.
#[derive(Debug, Clone, Copy)]
pub(super) struct PendingAck {
    pub(super) command: MavCmd,
    pub(super) sent_at: f64,
}

/// Rates are judged this often (wall seconds).
pub(super) const JUDGE_PERIOD_S: f64 = 1.0;

/// How long an unanswered command is remembered.
pub(super) const ACK_TIMEOUT_S: f64 = 5.0;
/// Most commands awaiting an answer: a vehicle clock jumping back and forth (a reboot each
/// time) must not grow the list without bound.
const MAX_PENDING_ACKS: usize = 16;

impl DaemonCore {
    /// SET_MESSAGE_INTERVAL for the attitude message in use (ATTITUDE until one is seen) and
    /// ATTITUDE_TARGET, at the model grid rate.
    pub(super) fn request_intervals(&mut self, now: f64) {
        let Some(vehicle) = self.vehicle else {
            return;
        };
        let interval_us = (1e6 / self.monitor.detector().rate_hz()).round() as f32;
        let attitude = self
            .attitude_source
            .unwrap_or(AttitudeSource::Euler)
            .message_id();
        // The motor outputs too, when a model set or the severity estimate reads them.
        let outputs: &[u32] = if self.monitor.reads_commands() {
            &[
                protocol::ACTUATOR_OUTPUT_STATUS_ID,
                protocol::SERVO_OUTPUT_RAW_ID,
            ]
        } else {
            &[]
        };
        for &message_id in [attitude, protocol::ATTITUDE_TARGET_ID]
            .iter()
            .chain(outputs)
        {
            self.send(&protocol::set_message_interval(
                vehicle.system_id,
                vehicle.component_id,
                message_id,
                interval_us,
            ));
            if self.pending_acks.len() >= MAX_PENDING_ACKS {
                self.pending_acks.remove(0);
            }
            self.pending_acks.push(PendingAck {
                command: MavCmd::MAV_CMD_SET_MESSAGE_INTERVAL,
                sent_at: now,
            });
        }
        self.last_request_at = now;
        // Give the vehicle a full window at the new rate before judging it.
        self.judge_rates_at = now + self.config.rate_window_s;
    }

    pub(super) fn on_ack(&mut self, now: f64, ack: &COMMAND_ACK_DATA) {
        let Some(index) = self
            .pending_acks
            .iter()
            .position(|p| p.command == ack.command)
        else {
            return;
        };
        self.pending_acks.remove(index);
        self.outbox.events.push(DaemonEvent::CommandAck {
            wall_time_s: now,
            command: format!("{:?}", ack.command),
            result: format!("{:?}", ack.result),
            accepted: ack.result == MavResult::MAV_RESULT_ACCEPTED,
        });
    }

    pub(super) fn publish_mask_if_changed(&mut self, now: f64) {
        if self.vehicle.is_some() && self.published_mask != Some(self.mask_bits()) {
            self.publish_mask(now);
        }
    }

    pub(super) fn publish_mask(&mut self, now: f64) {
        let mask = self.mask_bits();
        let time_boot_ms = self.latest_vehicle_ms.unwrap_or(0);
        self.send(&protocol::fdi_mask(time_boot_ms, mask));
        for motor in 1..=self.remaining.len() {
            if mask & (1 << (motor - 1)) == 0 {
                self.remaining[motor - 1] = None;
            } else if let Some(left) = self.remaining[motor - 1] {
                self.send(&protocol::fdi_left(time_boot_ms, motor, left));
            }
        }
        self.published_mask = Some(mask);
        // A change goes out at once and restarts the period; otherwise keep the 1 Hz phase.
        self.next_mask_at = if now < self.next_mask_at {
            now + self.config.mask_every_s
        } else {
            next_period(self.next_mask_at, now, self.config.mask_every_s)
        };
    }

    pub(super) fn check_stale(&mut self, now: f64) {
        if self.flow != Flow::Flowing {
            return;
        }
        let mut streams = Vec::new();
        let mut oldest = now;
        for (name, last) in [
            ("attitude", self.last_attitude_at),
            ("setpoint", self.last_setpoint_at),
        ] {
            if !self.fresh(last, now) {
                streams.push(name.to_string());
                oldest = oldest.min(last.unwrap_or(now));
            }
        }
        if streams.is_empty() {
            return;
        }
        self.flow = Flow::Stale { since: oldest };
        self.outbox.events.push(DaemonEvent::Stale {
            wall_time_s: now,
            streams,
            age_s: now - oldest,
        });
        // Start the windows afresh, so nothing is decided on a window spanning the outage.
        // A latched detector keeps its flags (a telemetry gap does not repair a motor); its
        // windows restart anyway on the pipeline's own gap detection when data returns.
        if self.monitor.status() != DetectorStatus::Latched {
            self.monitor.reset();
            self.outbox.events.push(DaemonEvent::Reset {
                wall_time_s: now,
                reason: "stale".to_string(),
                flags_cleared: false,
            });
        }
    }

    pub(super) fn judge_rates(&mut self, now: f64) {
        let window = self.config.rate_window_s;
        let attitude_hz = self.attitude_rate.rate_hz(now, window);
        let setpoint_hz = self.setpoint_rate.rate_hz(now, window);
        let required_hz = self.config.min_rate_fraction * self.monitor.detector().rate_hz();
        // Judged again every second, or a full window after a new request.
        self.judge_rates_at = next_period(self.judge_rates_at, now, JUDGE_PERIOD_S);
        if attitude_hz >= required_hz && setpoint_hz >= required_hz {
            if self.rate_state != RateState::Ok {
                self.rate_state = RateState::Ok;
                self.outbox.events.push(DaemonEvent::StreamOk {
                    wall_time_s: now,
                    attitude_hz,
                    setpoint_hz,
                    attitude_message: self
                        .attitude_source
                        .unwrap_or(AttitudeSource::Euler)
                        .name()
                        .to_string(),
                    commands_hz: self
                        .monitor
                        .reads_commands()
                        .then(|| self.commands_rate.rate_hz(now, window)),
                    commands_message: self.output_source.map(|s| s.name().to_string()),
                });
            }
            return;
        }
        // Judgements come once a second on the ticks, so "5 s after" is met to within half
        // a judgement period rather than missed by a rounding error and delayed a second.
        let due =
            now - self.last_request_at >= self.config.rerequest_every_s - 0.5 * JUDGE_PERIOD_S;
        if self.rate_state != RateState::Low || due {
            self.rate_state = RateState::Low;
            self.outbox.events.push(DaemonEvent::RateLow {
                wall_time_s: now,
                attitude_hz,
                setpoint_hz,
                required_hz,
            });
            self.request_intervals(now);
        }
    }
}

/// The next deadline of a periodic timer: one period after the last, or after now if the
/// timer fell more than a period behind (a stalled caller must not cause a burst).
pub(super) fn next_period(last: f64, now: f64, period: f64) -> f64 {
    let next = last + period;
    if next <= now { now + period } else { next }
}

//! Is the vehicle on the link the airframe the weights were trained for?
//!
//! The heartbeat's `MAV_TYPE` says how many rotors it may have; its parameters say more. On
//! choosing the vehicle (and after a reboot) the daemon asks for the few that name the frame,
//! by name with `PARAM_REQUEST_READ`: PX4's `CA_ROTOR_COUNT` and, once the count is known,
//! each rotor's `CA_ROTORn_PX/PY/PZ/KM/CT`; ArduPilot's `FRAME_CLASS`, `FRAME_TYPE` and the
//! `SERVOn_FUNCTION` of as many outputs as the airframe has rotors. Every answer re-judges
//! the vehicle with the same [`rotorfdi_sim::import::check`] replay uses, strongest evidence
//! first, so a heartbeat's "octorotor" is overruled by the geometry when it arrives. The
//! thrust curve of the outputs (`THR_MDL_FAC`, `MOT_THST_EXPO`) is asked for too: the severity
//! estimate reads the outputs through it.
//!
//! While the verdict is a mismatch the monitor is fed nothing: no flag can come from it, the
//! mask stays empty (flags raised before the evidence arrived are cleared), and the operator
//! hears why once, in an `airframe` event and a `STATUSTEXT` warning. A silent vehicle (no
//! type, no answers) is judged unknown and watched as before; that is reported too.

use mavlink::dialects::common::{MavAutopilot, MavType, PARAM_VALUE_DATA};
use rotorfdi_flightlog::decode_param_value;
use rotorfdi_sim::import::{Parameters, Verdict, check, claim};

use super::DaemonCore;
use crate::link::events::DaemonEvent;
use crate::link::protocol;

/// Most `PARAM_REQUEST_READ`s a PX4 geometry takes (32 rotors × 5 parameters); a larger
/// `CA_ROTOR_COUNT` is not asked about rotor by rotor.
const MAX_ROTORS_ASKED: usize = 32;
/// Unanswered questions are asked again this often (a request or its answer may be lost on
/// UDP) ...
const REASK_EVERY_S: f64 = 5.0;
/// ... this many times; an autopilot without the parameter (PX4 before control allocation
/// has no `CA_ROTOR_COUNT`) never answers, and then the heartbeat's type is what is known.
const MAX_ASKS: u32 = 3;

/// What the daemon knows of the vehicle's airframe.
#[derive(Debug, Default)]
pub(super) struct Identity {
    parameters: Parameters,
    mav_type: Option<MavType>,
    autopilot: Option<MavAutopilot>,
    /// The PX4 rotor count whose per-rotor parameters were asked for.
    geometry_asked_for: Option<usize>,
    /// Every parameter asked for since the vehicle was chosen, in asking order.
    asked: Vec<String>,
    /// When the unanswered ones are asked again, and how many times they were asked.
    reask_at: f64,
    asks: u32,
    /// The last verdict reported; `None` before the first.
    reported: Option<Verdict>,
    /// Whether the mismatch warning went out (once per daemon run).
    warned: bool,
}

impl Identity {
    /// True while the vehicle is known not to be the weights' airframe.
    pub(super) fn refused(&self) -> bool {
        matches!(self.reported, Some(Verdict::Mismatch { .. }))
    }
}

/// PX4's and ArduPilot's thrust curve of their outputs (`u = (1 − e)·c + e·c²`).
const PX4_THRUST_CURVE: &str = crate::detector::THRUST_CURVE_PARAMETERS[0];
const ARDUPILOT_THRUST_CURVE: &str = crate::detector::THRUST_CURVE_PARAMETERS[1];

impl DaemonCore {
    /// The vehicle was chosen (or rebooted): note its heartbeat, ask for its frame parameters
    /// and judge on what is known.
    pub(super) fn ask_airframe(&mut self, now: f64, mav_type: MavType, autopilot: MavAutopilot) {
        if self.monitor.airframe().is_none() {
            return;
        }
        self.identity.mav_type = Some(mav_type);
        self.identity.autopilot = Some(autopilot);
        self.identity.geometry_asked_for = None;
        let rotors = self.monitor.flags().len();
        let mut names: Vec<String> = Vec::new();
        let px4 = autopilot == MavAutopilot::MAV_AUTOPILOT_PX4;
        let ardupilot = autopilot == MavAutopilot::MAV_AUTOPILOT_ARDUPILOTMEGA;
        if !ardupilot {
            names.extend(["CA_ROTOR_COUNT".into(), PX4_THRUST_CURVE.into()]);
        }
        if !px4 {
            names.extend([
                "FRAME_CLASS".into(),
                "FRAME_TYPE".into(),
                ARDUPILOT_THRUST_CURVE.into(),
            ]);
            names.extend((1..=rotors.min(32)).map(|n| format!("SERVO{n}_FUNCTION")));
        }
        self.identity.asked.clear();
        self.identity.asks = 1;
        self.identity.reask_at = now + REASK_EVERY_S;
        for name in &names {
            self.request_parameter(name);
        }
        self.judge_airframe(now);
    }

    /// From `tick`: asks again for what is still unanswered, at most [`MAX_ASKS`] times.
    pub(super) fn reask_unanswered(&mut self, now: f64) {
        if now < self.identity.reask_at || self.identity.asks >= MAX_ASKS {
            return;
        }
        self.identity.asks += 1;
        self.identity.reask_at = now + REASK_EVERY_S;
        let unanswered: Vec<String> = self
            .identity
            .asked
            .iter()
            .filter(|name| !self.identity.parameters.contains_key(*name))
            .cloned()
            .collect();
        for name in &unanswered {
            self.send_parameter_request(name);
        }
    }

    /// After a reboot: the same questions again (the answers overwrite the old ones).
    pub(super) fn reask_airframe(&mut self, now: f64) {
        if let (Some(mav_type), Some(autopilot)) = (self.identity.mav_type, self.identity.autopilot)
        {
            self.ask_airframe(now, mav_type, autopilot);
        }
    }

    fn request_parameter(&mut self, name: &str) {
        if !self.identity.asked.iter().any(|n| n == name) {
            self.identity.asked.push(name.to_string());
        }
        self.send_parameter_request(name);
    }

    fn send_parameter_request(&mut self, name: &str) {
        let Some(vehicle) = self.vehicle else { return };
        self.counters.parameter_requests += 1;
        self.send(&protocol::param_request_read(
            (vehicle.system_id, vehicle.component_id),
            name,
        ));
    }

    /// A `PARAM_VALUE` from the vehicle.
    pub(super) fn on_param_value(&mut self, now: f64, message: &PARAM_VALUE_DATA) {
        if self.monitor.airframe().is_none() {
            return;
        }
        let Some((name, value)) = decode_param_value(message, self.identity.autopilot) else {
            return;
        };
        self.identity.parameters.insert(name.clone(), value);
        // The vehicle's own thrust curve wins over the airframe file's: the severity estimate
        // reads the outputs through it.
        if let Some(expo) = crate::detector::thrust_curve_of([(&name, &value)]) {
            self.monitor.set_thrust_expo(expo);
        }
        if name == "CA_ROTOR_COUNT" && value >= 1.0 && value <= MAX_ROTORS_ASKED as f64 {
            let count = value as usize;
            if self.identity.geometry_asked_for != Some(count) {
                self.identity.geometry_asked_for = Some(count);
                // New questions: they get their own retries.
                self.identity.asks = 1;
                self.identity.reask_at = now + REASK_EVERY_S;
                for n in 0..count {
                    for field in rotorfdi_sim::import::px4::ROTOR_FIELDS {
                        self.request_parameter(&format!("CA_ROTOR{n}_{field}"));
                    }
                }
            }
        }
        self.judge_airframe(now);
    }

    /// Compares what is known with the weights' airframe; reports a changed verdict, and on a
    /// mismatch clears any flag and warns the operator once.
    fn judge_airframe(&mut self, now: f64) {
        let Some(airframe) = self.monitor.airframe() else {
            return;
        };
        let verdict = check(
            airframe,
            &claim(
                &self.identity.parameters,
                self.identity.mav_type.map(|t| t as u8),
            ),
        );
        if self.identity.reported.as_ref() == Some(&verdict) {
            return;
        }
        let name = airframe.name.clone();
        let (kind, detail) = match &verdict {
            Verdict::Match { evidence } => ("match", evidence.clone()),
            Verdict::Mismatch { reason } => ("mismatch", reason.clone()),
            Verdict::Unknown => (
                "unknown",
                format!("the vehicle has not said which airframe it is; taken to be {name}"),
            ),
        };
        let mismatch = matches!(verdict, Verdict::Mismatch { .. });
        self.identity.reported = Some(verdict);
        self.outbox.events.push(DaemonEvent::Airframe {
            wall_time_s: now,
            verdict: kind.to_string(),
            detail,
            flagging: !mismatch,
        });
        if !mismatch {
            return;
        }
        if !self.identity.warned {
            self.identity.warned = true;
            self.send(&protocol::statustext_airframe_mismatch(&name));
        }
        if self.monitor.flags().mask_bits() != 0 {
            self.outbox.events.push(DaemonEvent::Reset {
                wall_time_s: now,
                reason: "airframe mismatch".to_string(),
                flags_cleared: true,
            });
        }
        self.monitor.reset();
        self.publish_mask_if_changed(now);
    }
}

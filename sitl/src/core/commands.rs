//! The SITL core's commands and mission messages: COMMAND_LONG / COMMAND_INT for a target
//! (answered to the sender as PX4 or ArduPilot would, with the message a request asks for),
//! the fence and mission servers' messages, the set-currents (MISSION_SET_CURRENT,
//! MAV_CMD_DO_SET_MISSION_CURRENT), the parameter messages, the fence breach judge (shapes and the
//! stack's altitude and distance limits around home), the EKF origin announced once set,
//! STATUSTEXTs, and which vehicles a message concerns. The answers themselves are the
//! personality's ([`crate::stack::Personality::answer`]).
//! Part of `core`: imports as the core does.

use mavlink::Message;
use mavlink::dialects::common::{MavCmd, MavFrame, MavMessage, MavResult, MavSeverity};

use super::{Core, Out, Target};
use crate::codec::{ItemIn, Wire, command_ack_raw};
use crate::fence::switch::{ALT_MAX, CIRCLE, FenceParams};
use crate::stack::{Outcome, Reply, SetCurrent, Stack, ardupilot};
use crate::telemetry;
use crate::vehicle::Event;

impl Core {
    /// A parameter message (PARAM_REQUEST_READ, PARAM_REQUEST_LIST, PARAM_SET) for the vehicles
    /// it targets: the value to the sender, or after a change to every peer.
    pub(super) fn param(&mut self, msg: &MavMessage, sender: Target) {
        for i in self.autopilots_addressed(msg) {
            let Some((values, to_all)) = self.params[i].handle(msg) else {
                continue;
            };
            let dest = if to_all { Target::All } else { sender };
            let sysid = self.vehicles[i].sysid;
            for msg in values {
                let msg = msg.into();
                self.out.push(Out { dest, sysid, msg });
            }
        }
    }

    /// Vehicle `i`'s fence parameters, as ArduPilot's switch reads them.
    pub(super) fn fence_params(&self, i: usize) -> FenceParams {
        FenceParams::from_values(&|name| self.params[i].get(name))
    }

    /// The altitude and distance limits in force for vehicle `i`: PX4's parameters; for
    /// ArduPilot those its run-time switch has on (`AC_Fence::get_enabled_fences`), judged by
    /// the same rule as the parameters (`FENCE_ALT_MAX` with `ALT_MAX`, `FENCE_RADIUS` with
    /// `CIRCLE`).
    fn limits(&self, i: usize) -> (Option<f64>, Option<f64>) {
        if self.personality.stack() != Stack::ArduPilot {
            return self.params[i].limits();
        }
        let items = !self.fences[i].fence().is_empty();
        let on = self.switches[i].enabled_fences(self.fence_params(i), items);
        let value = |name: &str| match name {
            "FENCE_ENABLE" => f64::from(u8::from(on & (ALT_MAX | CIRCLE) != 0)),
            "FENCE_AUTOENABLE" => 0.0,
            "FENCE_TYPE" => f64::from(on),
            other => self.params[i].get(other),
        };
        self.personality.fence_limits(&value)
    }

    /// Vehicle `i`'s fence switch follows its parameters (`AC_Fence::update`).
    pub(super) fn follow_fence_params(&mut self, i: usize) {
        let fp = self.fence_params(i);
        self.switches[i].follow(fp);
    }

    /// SYS_STATUS (with ArduPilot's geofence bits from its switch) and, only while that
    /// switch has a fence on, FENCE_STATUS (`GCS_MAVLINK::send_fence_status`).
    pub(super) fn fence_reports(&self, i: usize) -> Vec<MavMessage> {
        if self.personality.stack() != Stack::ArduPilot {
            return vec![telemetry::sys_status(None)];
        }
        let (sw, fp) = (self.switches[i], self.fence_params(i));
        let items = !self.fences[i].fence().is_empty();
        let bits = sw.sys_status(fp, items, self.breaching[i]);
        let mut out = vec![telemetry::sys_status(Some(bits))];
        if sw.enabled() {
            let (n, at) = (sw.breach_count, sw.breach_time);
            out.push(telemetry::fence_status(self.breaching[i], n, at));
        }
        out
    }

    /// ArduPilot's `MAV_CMD_DO_FENCE_ENABLE` (COMMAND_LONG or COMMAND_INT) for vehicle `i`:
    /// its run-time switch ([`crate::fence::switch::FenceSwitch::command`]).
    fn fence_enable(&mut self, i: usize, p: [f32; 7]) -> MavResult {
        let fp = self.fence_params(i);
        let items = !self.fences[i].fence().is_empty();
        self.switches[i].command(p[0], p[1], fp, items)
    }

    /// Whether vehicle `i` is in breach of its fence now: a shape, or its stack's altitude or
    /// distance limit around home (the EKF origin: the SITL's home). No failsafe follows: the
    /// fence action (PX4's GF_ACTION, ArduPilot's FENCE_ACTION) is not modelled. The shapes
    /// are judged whatever ArduPilot's switch says: the judge is the tests' referee.
    pub(super) fn breached(&self, i: usize) -> bool {
        self.breached_at(i, &self.vehicles[i].state.pos)
    }

    /// Whether point `p` (world) is outside vehicle `i`'s fence, as [`Core::breached`] judges.
    fn breached_at(&self, i: usize, p: &skylane_model::geometry::Vec3) -> bool {
        let p = *p;
        let home = self.earth.to_world(&skylane_model::geometry::Vec3::zeros());
        let (ceiling, radius) = self.limits(i);
        self.fences[i]
            .fence()
            .breached(&p, self.personality.stack())
            || ceiling.is_some_and(|c| p.z - home.z > c)
            || radius.is_some_and(|r| (p.x - home.x).hypot(p.y - home.y) > r)
    }

    /// A mission-protocol message, for the fence and mission servers of each vehicle it
    /// targets; MISSION_SET_CURRENT for its mission.
    pub(super) fn mission(
        &mut self,
        msg: &MavMessage,
        t: f64,
        sender: Target,
        requester: (u8, u8),
    ) {
        for i in self.autopilots_addressed(msg) {
            let earth = self.earth;
            #[allow(deprecated)] // MISSION_SET_CURRENT: both stacks still answer it
            if let MavMessage::MISSION_SET_CURRENT(d) = msg {
                let busy = self.fences[i].uploading() || self.missions[i].uploading();
                if busy && self.personality.stack() == Stack::Px4 {
                    // PX4 `handle_mission_set_current` outside MAVLINK_WPM_STATE_IDLE.
                    let sysid = self.vehicles[i].sysid;
                    let text = "WPM: IGN WP CURR CMD: Busy";
                    let msg = telemetry::statustext(MavSeverity::MAV_SEVERITY_CRITICAL, text);
                    let dest = Target::All;
                    self.out.push(Out {
                        dest,
                        sysid,
                        msg: msg.into(),
                    });
                    continue;
                }
                self.set_current(i, SetCurrent::Message(d.seq));
                continue;
            }
            self.fences[i].handle(msg, t, sender, requester, &earth, &mut self.replies);
            self.missions[i].handle(msg, t, sender, requester, &earth, &mut self.replies);
            let sysid = self.vehicles[i].sysid;
            for (dest, msg) in self.replies.drain(..) {
                self.out.push(Out { dest, sysid, msg });
            }
        }
    }

    /// A MISSION_ITEM_INT read by its wire layout (a command the dialect lacks), for the
    /// fence and mission servers of each vehicle it targets.
    pub(super) fn raw_mission_item(
        &mut self,
        it: &ItemIn,
        t: f64,
        sender: Target,
        requester: (u8, u8),
    ) {
        for i in self.targets(it.raw.target_system) {
            let earth = self.earth;
            self.fences[i].handle_item(it, t, sender, requester, &earth, &mut self.replies);
            self.missions[i].handle_item(it, t, sender, requester, &earth, &mut self.replies);
            let sysid = self.vehicles[i].sysid;
            for (dest, msg) in self.replies.drain(..) {
                self.out.push(Out { dest, sysid, msg });
            }
        }
    }

    /// A COMMAND_LONG or COMMAND_INT for `target` (system, component), answered to `sender`:
    /// params 1-7 (a COMMAND_INT's point in params 5-7, world) and a COMMAND_INT's frame.
    pub(super) fn command(
        &mut self,
        cmd: MavCmd,
        (p, frame): ([f32; 7], Option<MavFrame>),
        t: f64,
        target: (u8, u8),
        sender: Target,
        requester: (u8, u8),
    ) {
        let (target_system, target_component) = target;
        let hit = self.targets(target_system);
        if hit.is_empty() || (target_component != 0 && target_component != 1) {
            self.counters.other_targets += 1;
            return;
        }
        let known = self.earth.has_global_origin(t);
        for i in hit {
            self.counters.commands += 1;
            if cmd == MavCmd::MAV_CMD_DO_FENCE_ENABLE
                && self.personality.stack() == Stack::ArduPilot
            {
                let result = self.fence_enable(i, p);
                self.out.push(Out {
                    dest: sender,
                    sysid: self.vehicles[i].sysid,
                    msg: telemetry::command_ack(cmd, result, requester).into(),
                });
                continue;
            }
            if cmd == MavCmd::MAV_CMD_DO_SET_MISSION_CURRENT {
                let result = self.set_current(i, SetCurrent::Command(p[0], p[1]));
                self.out.push(Out {
                    dest: sender,
                    sysid: self.vehicles[i].sysid,
                    msg: telemetry::command_ack(cmd, result, requester).into(),
                });
                continue;
            }
            let refused = self.reposition_refusal(i, cmd, p, frame);
            let v = &mut self.vehicles[i];
            let mut o = match refused {
                Some(o) => o,
                None => self.personality.answer(v, cmd, p, t, known),
            };
            if o.reply == Some(Reply::Home) && !self.earth.gps() {
                // No GPS, no home: the stack's answer, and nothing sent.
                o.result = self.personality.without_gps().home_unknown;
            }
            let sysid = v.sysid;
            self.out.push(Out {
                dest: sender,
                sysid,
                msg: telemetry::command_ack(cmd, o.result, requester).into(),
            });
            if let Some(text) = o.text {
                let sev = if o.result == MavResult::MAV_RESULT_ACCEPTED {
                    MavSeverity::MAV_SEVERITY_INFO
                } else {
                    MavSeverity::MAV_SEVERITY_WARNING
                };
                self.out.push(Out {
                    dest: Target::All,
                    sysid,
                    msg: telemetry::statustext(sev, &text).into(),
                });
            }
            // Home and the EKF origin exist once the EKF has its origin.
            let origin = self.earth.ekf_origin().filter(|_| known);
            match (o.reply, origin) {
                (Some(Reply::Home), Some(home)) => self.out.push(Out {
                    dest: sender,
                    sysid,
                    msg: telemetry::home_position(&home).into(),
                }),
                (Some(Reply::Origin), Some(origin)) => self.out.push(Out {
                    dest: sender,
                    sysid,
                    msg: telemetry::gps_global_origin(&origin).into(),
                }),
                (Some(Reply::Version), _) => self.out.push(Out {
                    dest: sender,
                    sysid,
                    msg: telemetry::autopilot_version(sysid).into(),
                }),
                _ => {}
            }
        }
    }

    /// A set-current for vehicle `i`'s mission, answered as its stack does: MISSION_CURRENT
    /// to every peer and a STATUSTEXT as the stack sends them; the COMMAND_ACK result.
    fn set_current(&mut self, i: usize, req: SetCurrent) -> MavResult {
        let a = self.missions[i].store_mut().set_current(req);
        let sysid = self.vehicles[i].sysid;
        if let Some(seq) = a.report {
            let fence_id = self.fences[i].fence_id();
            let msg = self.missions[i].plan().mission_current_at(seq, fence_id);
            let dest = Target::All;
            self.out.push(Out {
                dest,
                sysid,
                msg: msg.into(),
            });
        }
        if let Some((sev, text)) = a.text {
            let msg = telemetry::statustext(sev, text).into();
            let dest = Target::All;
            self.out.push(Out { dest, sysid, msg });
        }
        a.result
    }

    /// ArduPlane's refusal of a `DO_REPOSITION` to vehicle `i` before its mode is looked at
    /// ([`ardupilot::reposition_refusal`]): its frame (`SIM_REPOS_FRAMES` 1: an older
    /// ArduPlane's `_INT` frames only) and its point against the fence. `None`: no refusal
    /// here (another stack, a copter, another command).
    fn reposition_refusal(
        &self,
        i: usize,
        cmd: MavCmd,
        p: [f32; 7],
        frame: Option<MavFrame>,
    ) -> Option<Outcome> {
        let v = &self.vehicles[i];
        let arduplane = self.personality.stack() == Stack::ArduPilot && v.fixed_wing.is_some();
        if cmd != MavCmd::MAV_CMD_DO_REPOSITION || !arduplane {
            return None;
        }
        let to = [p[4], p[5], p[6]].map(f64::from);
        let point = skylane_model::geometry::Vec3::new(to[0], to[1], to[2]);
        let old_frames = self.params[i].get(ardupilot::REPOSITION_FRAMES) == 1.0;
        let outside = to.iter().all(|c| c.is_finite()) && self.breached_at(i, &point);
        ardupilot::reposition_refusal(frame, old_frames, outside)
    }

    /// The EKF origin set late (`--ekf-origin-after`): told to every peer as it is set, as
    /// PX4 streams GPS_GLOBAL_ORIGIN on a change and ArduPilot's `AP_AHRS::set_home` sends
    /// it with HOME_POSITION.
    pub(super) fn tell_origin(&mut self, t: f64) {
        if self.origin_told || !self.earth.has_global_origin(t) {
            return;
        }
        self.origin_told = true;
        let Some(origin) = self.earth.ekf_origin() else {
            return;
        };
        for v in &self.vehicles {
            for msg in [
                telemetry::gps_global_origin(&origin),
                telemetry::home_position(&origin),
            ] {
                self.out.push(Out {
                    dest: Target::All,
                    sysid: v.sysid,
                    msg: msg.into(),
                });
            }
        }
    }

    /// A STATUSTEXT from each vehicle of `hit`.
    pub(super) fn say_to(&mut self, hit: &[usize], severity: MavSeverity, text: &str) {
        for &i in hit {
            let sysid = self.vehicles[i].sysid;
            self.out.push(Out {
                dest: Target::All,
                sysid,
                msg: telemetry::statustext(severity, text).into(),
            });
        }
    }

    /// The vehicles whose autopilot (component 1, or every component) a targeted message is
    /// for; none, counted in `other_targets`, if it is for another system or component.
    fn autopilots_addressed(&mut self, msg: &MavMessage) -> Vec<usize> {
        let component = msg.target_component_id().unwrap_or(0);
        let hit = self.targets(msg.target_system_id().unwrap_or(0));
        if hit.is_empty() || (component != 0 && component != 1) {
            self.counters.other_targets += 1;
            return Vec::new();
        }
        hit
    }

    /// Indices of the vehicles a message for `target` (0 = broadcast) concerns.
    pub(super) fn targets(&self, target: u8) -> Vec<usize> {
        self.vehicles
            .iter()
            .enumerate()
            .filter(|(_, v)| target == 0 || v.sysid == target)
            .map(|(i, _)| i)
            .collect()
    }
}

/// The STATUSTEXT a vehicle's event is told with.
pub(super) fn event_text(e: &Event) -> (MavSeverity, String) {
    let info = MavSeverity::MAV_SEVERITY_INFO;
    let critical = MavSeverity::MAV_SEVERITY_CRITICAL;
    match e {
        Event::OffboardLost => (
            MavSeverity::MAV_SEVERITY_WARNING,
            "Failsafe: offboard lost, switching to Hold".to_string(),
        ),
        Event::AutoDisarmed => (
            info,
            "Disarming motors: landed, no takeoff (DISARM_DELAY)".to_string(),
        ),
        Event::TakeoffDone => (info, "Takeoff complete".to_string()),
        // The SITL's own words: neither stack's text was read.
        Event::LandDisarmed => (info, "Landed: disarmed".to_string()),
        Event::Collision(Some(i), p) => (
            critical,
            format!(
                "collision: building {i} at {:.1},{:.1},{:.1}",
                p.x, p.y, p.z
            ),
        ),
        Event::Collision(None, p) => (
            critical,
            format!("collision: ground at {:.1},{:.1}", p.x, p.y),
        ),
        // The SITL's own words (see the personalities for what each stack signals).
        Event::PositionReset(d) => (
            MavSeverity::MAV_SEVERITY_WARNING,
            format!(
                "position estimate reset: stepped {:.1} m north, {:.1} m east",
                d.x, d.y
            ),
        ),
    }
}

/// ArduPilot's acknowledgement of a SET_MODE message (`GCS_MAVLINK::handle_set_mode`):
/// COMMAND_ACK with command 11 (`MAVLINK_MSG_ID_SET_MODE`, not a MAV_CMD; written by the wire
/// layout) where the SITL's DO_SET_MODE answer in `out` says DO_SET_MODE.
pub(super) fn ack_as_set_mode(out: &mut [Out]) {
    for o in out {
        if let Wire::Msg(MavMessage::COMMAND_ACK(d)) = &o.msg {
            if d.command == MavCmd::MAV_CMD_DO_SET_MODE {
                o.msg = command_ack_raw(11, d.result, (d.target_system, d.target_component));
            }
        }
    }
}

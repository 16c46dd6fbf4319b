//! The SITL's deterministic core: fixed-rate physics, inbound datagrams through the fault line
//! into the stack's personality ([`crate::stack`]: PX4 or ArduPilot), telemetry at PX4's
//! rates out through the fault line. No sockets and no clock: step k is at k/250 s
//! ([`crate::clock`]), so the same inputs at the same steps give the same trajectory.
//! Telemetry: LOCAL_POSITION_NED and ATTITUDE (a fixed-wing's bank and heading, a
//! multicopter's lean along its thrust) at 50 Hz, GLOBAL_POSITION_INT
//! at 10 Hz, HEARTBEAT, SYS_STATUS, EXTENDED_SYS_STATE and MISSION_CURRENT (as the stack fills
//! it) at 1 Hz. Each vehicle holds a geofence ([`crate::fence`]) and a mission, both served by
//! [`crate::mission`]; the core judges the fence's breaches as it judges collisions. Whatever
//! differs between stacks the core asks the [`Personality`]; it names no stack itself.
//!
//! May import every library module but `run` (the I/O shell above it).

use std::net::SocketAddr;

use mavlink::MavHeader;
use mavlink::dialects::common::{
    COMMAND_INT_DATA, COMMAND_LONG_DATA, MavCmd, MavFrame, MavMessage, MavSeverity,
};
use skylane_model::geometry::BoxIndex;

use crate::clock::PHYSICS_HZ;
use crate::codec::{Wire, decode_with_items, encode_wire};
use crate::config::{LinkMode, SitlConfig, VehicleModel};
use crate::earth::Earth;
use crate::faults::Faults;
use crate::fence::switch::FenceSwitch;
use crate::link::Inbound;
use crate::mission::{FenceServer, MissionServer};
use crate::params::Params;
use crate::stack::{Personality, SetpointRefusal};
use crate::telemetry;
use crate::vehicle::{Event, Setpoint, SimVehicle};

mod clearance;
mod commands;
mod counters;

pub use counters::Counters;

/// Where an outgoing datagram goes.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Target {
    /// Every peer of every link (telemetry, STATUSTEXT).
    All,
    /// One peer of one link (COMMAND_ACK and requested messages go to the sender).
    Peer(usize, SocketAddr),
}

/// A datagram to send.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Outgoing {
    /// Destination.
    pub target: Target,
    /// One MAVLink 2 frame.
    pub bytes: Vec<u8>,
}

struct Out {
    dest: Target,
    sysid: u8,
    msg: Wire,
}

/// The simulation without I/O.
pub struct Core {
    personality: &'static dyn Personality,
    vehicles: Vec<SimVehicle>,
    seqs: Vec<u8>,
    /// The raw buildings, indexed once: the judge looks up one cell, never every box.
    buildings: BoxIndex,
    earth: Earth,
    origin_told: bool,
    fences: Vec<FenceServer<Target>>,
    /// Each vehicle's mission (`mission_type` MISSION).
    missions: Vec<MissionServer<Target>>,
    params: Vec<Params>,
    /// Whether each vehicle is in breach of its fence now.
    breaching: Vec<bool>,
    /// Each vehicle's run-time fence switch (ArduPilot's; PX4 has none).
    switches: Vec<FenceSwitch>,
    replies: Vec<(Target, Wire)>,
    inbound: Faults<Inbound>,
    outbound: Faults<Outgoing>,
    counters: Counters,
    step: u64,
    due_in: Vec<Inbound>,
    decoded: Vec<(MavHeader, MavMessage)>,
    events: Vec<Event>,
    out: Vec<Out>,
}

impl Core {
    /// A core for `cfg` (vehicle i has system id `cfg.first_sysid + i`, saturating at 255).
    pub fn new(cfg: &SitlConfig) -> Self {
        let buildings = cfg.building_index();
        let personality = cfg.autopilot.personality();
        let vehicles: Vec<SimVehicle> = cfg
            .starts
            .iter()
            .enumerate()
            .map(|(i, s)| {
                let id = u8::try_from(usize::from(cfg.first_sysid) + i).unwrap_or(u8::MAX);
                let mut v = match cfg.model {
                    VehicleModel::DoubleIntegrator => SimVehicle::new(id, *s, cfg.profile),
                    VehicleModel::FixedWing(fw) => SimVehicle::new_fixed_wing(id, *s, fw),
                };
                personality.fit(&mut v, cfg.link_mode == LinkMode::Normal);
                v.vtol = cfg.vtol;
                v.set_air(cfg.air, cfg.seed ^ (u64::from(id) << 32));
                v
            })
            .collect();
        let fence = cfg.start_fence();
        let plane = matches!(cfg.model, VehicleModel::FixedWing(_));
        let params = cfg
            .start_params()
            .unwrap_or_else(|_| Params::new(cfg.autopilot, plane));
        Core {
            personality,
            params: vec![params; vehicles.len()],
            seqs: vec![0; vehicles.len()],
            fences: vehicles
                .iter()
                .map(|_| FenceServer::new(fence.clone(), personality.stack()))
                .collect(),
            missions: vehicles
                .iter()
                .map(|_| MissionServer::new(cfg.start_plan()))
                .collect(),
            breaching: vec![false; vehicles.len()],
            switches: vec![FenceSwitch::default(); vehicles.len()],
            replies: Vec::new(),
            vehicles,
            buildings,
            earth: cfg.earth(),
            origin_told: cfg.ekf_origin_after <= 0.0,
            inbound: Faults::new(cfg.faults, cfg.seed),
            outbound: Faults::new(cfg.faults, cfg.seed ^ 0x9e37_79b9),
            counters: Counters::default(),
            step: 0,
            due_in: Vec::new(),
            decoded: Vec::new(),
            events: Vec::new(),
            out: Vec::new(),
        }
    }

    /// Simulated time of the next step, seconds.
    pub fn time(&self) -> f64 {
        self.step as f64 / f64::from(PHYSICS_HZ)
    }

    /// Steps done.
    pub fn steps(&self) -> u64 {
        self.step
    }

    /// The vehicles.
    pub fn vehicles(&self) -> &[SimVehicle] {
        &self.vehicles
    }

    /// Counters so far.
    pub fn counters(&self) -> Counters {
        Counters {
            fault_drops: self.inbound.dropped + self.outbound.dropped,
            ..self.counters
        }
    }

    /// Offers a received datagram (it passes the inbound fault line).
    pub fn offer(&mut self, pkt: Inbound) {
        self.inbound.push(self.time(), pkt);
    }

    /// One physics step: handles due datagrams (calling `heard` with each sender), moves the
    /// vehicles, and appends the datagrams due to leave now to `sent`.
    pub fn step(&mut self, heard: &mut impl FnMut(usize, SocketAddr), sent: &mut Vec<Outgoing>) {
        let t = self.time();
        let dt = 1.0 / f64::from(PHYSICS_HZ);
        let step = self.step;
        self.inbound.drain_due(t, &mut self.due_in);
        let mut due = std::mem::take(&mut self.due_in);
        for pkt in due.drain(..) {
            heard(pkt.link, pkt.from);
            self.decoded.clear();
            let mut items = Vec::new();
            let s = decode_with_items(&pkt.bytes, &mut self.decoded, &mut items);
            self.counters.decode.decoded += s.decoded;
            self.counters.decode.mavlink1 += s.mavlink1;
            self.counters.decode.undecodable += s.undecodable;
            let msgs = std::mem::take(&mut self.decoded);
            for (h, msg) in msgs.iter().cloned() {
                let requester = (u8::try_from(h.system_id).unwrap_or(0), h.component_id);
                self.handle(msg, t, (pkt.link, pkt.from), requester);
            }
            self.decoded = msgs;
            for (h, it) in items {
                let requester = (u8::try_from(h.system_id).unwrap_or(0), h.component_id);
                self.raw_mission_item(&it, t, Target::Peer(pkt.link, pkt.from), requester);
            }
        }
        self.due_in = due;
        for i in 0..self.vehicles.len() {
            self.vehicles[i].step(t, dt, &self.buildings, &mut self.events);
            self.follow_fence_params(i);
            let breach = self.breached(i);
            let v = &self.vehicles[i];
            if breach && !self.breaching[i] {
                self.counters.fence_breaches += 1;
                self.switches[i].note_breach((t * 1000.0).round() as u32);
                self.out.push(Out {
                    dest: Target::All,
                    sysid: v.sysid,
                    msg: telemetry::statustext(
                        MavSeverity::MAV_SEVERITY_CRITICAL,
                        "Geofence breach",
                    )
                    .into(),
                });
            }
            self.breaching[i] = breach;
            self.fences[i].tick(t, &mut self.replies);
            self.missions[i].tick(t, &mut self.replies);
            for (dest, msg) in self.replies.drain(..) {
                self.out.push(Out {
                    dest,
                    sysid: v.sysid,
                    msg,
                });
            }
            for e in self.events.drain(..) {
                if matches!(e, Event::Collision(..)) {
                    self.counters.collisions += 1;
                }
                let (sev, text) = commands::event_text(&e);
                self.out.push(Out {
                    dest: Target::All,
                    sysid: v.sysid,
                    msg: telemetry::statustext(sev, &text).into(),
                });
            }
        }
        self.measure_clearance(step);
        self.tell_origin(t);
        let ms = (t * 1000.0).round() as u32;
        for (i, v) in self.vehicles.iter().enumerate() {
            let wire = |msg: Wire| Out {
                dest: Target::All,
                sysid: v.sysid,
                msg,
            };
            let all = |msg: MavMessage| wire(msg.into());
            let due = |every: Option<u64>| every.is_some_and(|n| step % n == 0);
            // No local position without an EKF origin (ArduPilot's `send_local_position`).
            if due(v.position_every) && self.earth.has_origin(t) {
                self.out
                    .push(all(telemetry::local_position(v, ms, &self.earth)));
            }
            if due(v.attitude_every) {
                self.out.push(all(telemetry::attitude(v, ms)));
            }
            // ArduPilot sends only HEARTBEAT on a port nobody asked streams of.
            let streams = self.personality.streams(v);
            if step % 50 == 0 && streams {
                self.out.push(all(telemetry::vfr_hud(v, &self.earth)));
                let usec = (t * 1e6) as u64;
                let wind = telemetry::wind(v, self.personality.autopilot(), usec);
                self.out.extend(wind.map(wire));
            }
            if due(v.extended_every) {
                self.out.push(all(telemetry::extended_sys_state(v)));
            }
            if due(v.estimator_every) {
                let (autopilot, usec) = (self.personality.autopilot(), (t * 1e6) as u64);
                let report = telemetry::estimator(v, autopilot, usec, &self.earth);
                self.out.extend(report.map(wire));
            }
            if step % 25 == 0 && streams {
                if self.earth.gps() {
                    self.out
                        .push(all(telemetry::global_position(v, ms, &self.earth)));
                } else if self.personality.without_gps().global_position_zeroed {
                    self.out
                        .push(all(telemetry::global_position_without_fix(v, ms)));
                }
            }
            if step % u64::from(PHYSICS_HZ) == 0 {
                let p = self.personality;
                self.out.push(all(telemetry::heartbeat(
                    v,
                    p.autopilot(),
                    p.custom_mode(v),
                )));
                if streams {
                    for m in self.fence_reports(i) {
                        self.out.push(all(m));
                    }
                    let fence_id = self.fences[i].fence_id();
                    let current = self.missions[i].plan().mission_current(fence_id);
                    self.out.push(all(current));
                }
            }
        }
        for o in self.out.drain(..) {
            let Some(i) = self.vehicles.iter().position(|v| v.sysid == o.sysid) else {
                continue;
            };
            let header = MavHeader {
                system_id: u32::from(o.sysid),
                component_id: 1,
                sequence: self.seqs[i],
            };
            self.seqs[i] = self.seqs[i].wrapping_add(1);
            self.outbound.push(
                t,
                Outgoing {
                    target: o.dest,
                    bytes: encode_wire(header, &o.msg),
                },
            );
        }
        self.outbound.drain_due(t, sent);
        self.step += 1;
    }

    fn handle(&mut self, msg: MavMessage, t: f64, from: (usize, SocketAddr), requester: (u8, u8)) {
        let sender = Target::Peer(from.0, from.1);
        match msg {
            MavMessage::SET_POSITION_TARGET_LOCAL_NED(d) => {
                let hit = self.targets(d.target_system);
                if hit.is_empty() {
                    self.counters.other_targets += 1;
                    return;
                }
                let p = self.personality;
                // A position setpoint is in the autopilot's local frame.
                let earth = self.earth;
                let in_world = |sp| match sp {
                    Setpoint::Position(p, v, a) => Setpoint::Position(earth.to_world(&p), v, a),
                    other => other,
                };
                match p.setpoint(&d).map(in_world) {
                    Ok(sp) if hit.iter().any(|&i| p.refuses(&self.vehicles[i], &sp)) => {
                        self.counters.setpoints_refused += 1;
                        if self.counters.setpoints_refused % 50 == 1 {
                            let text = "Offboard: fixed-wing needs a position setpoint";
                            self.say_to(&hit, MavSeverity::MAV_SEVERITY_WARNING, text);
                        }
                    }
                    Ok(sp) => {
                        self.counters.setpoints += 1;
                        let plane = |i: usize| self.vehicles[i].fixed_wing.as_ref();
                        if hit
                            .iter()
                            .any(|&i| plane(i).is_some_and(|p| p.asks_beyond(&sp)))
                        {
                            self.counters.airspeed_beyond += 1;
                        }
                        for i in hit {
                            self.vehicles[i].set_setpoint(sp, t);
                        }
                    }
                    Err(why) => {
                        self.counters.setpoints_refused += 1;
                        // Say why, at most once in 50 refusals.
                        if self.counters.setpoints_refused % 50 == 1 {
                            let text = match why {
                                SetpointRefusal::Frame(f) => {
                                    format!("Offboard: frame {} ignored, use LOCAL_NED", f as u32)
                                }
                                SetpointRefusal::Invalid => {
                                    "Offboard: invalid setpoint (NaN or absurd) ignored".into()
                                }
                                SetpointRefusal::Empty => {
                                    "Offboard: setpoint ignores every field".into()
                                }
                            };
                            self.say_to(&hit, MavSeverity::MAV_SEVERITY_WARNING, &text);
                        }
                    }
                }
            }
            MavMessage::COMMAND_LONG(COMMAND_LONG_DATA {
                command: cmd,
                target_system,
                target_component,
                param1,
                param2,
                param3,
                param4,
                param5,
                param6,
                param7,
                ..
            }) => {
                let p = [param1, param2, param3, param4, param5, param6, param7];
                self.command(
                    cmd,
                    (p, None),
                    t,
                    (target_system, target_component),
                    sender,
                    requester,
                );
            }
            MavMessage::COMMAND_INT(COMMAND_INT_DATA {
                command: cmd,
                target_system,
                target_component,
                param1,
                param2,
                param3,
                param4,
                x,
                y,
                z,
                frame,
                ..
            }) => {
                // x and y are integers (lat/lon): a reposition's point goes on in world
                // coordinates (AMSL in MAV_FRAME_GLOBAL, else above home, the EKF origin).
                let mut p = [param1, param2, param3, param4, 0.0, 0.0, z];
                if cmd == MavCmd::MAV_CMD_DO_REPOSITION {
                    let home = self.earth.ekf_origin().map_or(0.0, |o| o.alt);
                    #[allow(deprecated)] // GLOBAL_INT: still sent by ground stations
                    let alt = match frame {
                        MavFrame::MAV_FRAME_GLOBAL | MavFrame::MAV_FRAME_GLOBAL_INT => f64::from(z),
                        _ => home + f64::from(z),
                    };
                    let (lat, lon) = (f64::from(x) * 1e-7, f64::from(y) * 1e-7);
                    let world = self.earth.world_of(&telemetry::Home { lat, lon, alt });
                    let Some(w) = world else {
                        self.counters.setpoints_refused += 1;
                        return;
                    };
                    p[4..7].copy_from_slice(&[w.x as f32, w.y as f32, w.z as f32]);
                }
                self.command(
                    cmd,
                    (p, Some(frame)),
                    t,
                    (target_system, target_component),
                    sender,
                    requester,
                );
            }
            // SET_MODE is DO_SET_MODE as each stack reads it (PX4 acknowledges it as
            // DO_SET_MODE; ArduPilot `GCS_MAVLINK::handle_set_mode` as command 11, the
            // message's id).
            #[allow(deprecated)] // ground stations and pymavlink still send it
            MavMessage::SET_MODE(d) => {
                let p = self
                    .personality
                    .set_mode_params(d.base_mode.bits(), d.custom_mode);
                let target = (d.target_system, 0);
                let from = self.out.len();
                self.command(
                    MavCmd::MAV_CMD_DO_SET_MODE,
                    (p, None),
                    t,
                    target,
                    sender,
                    requester,
                );
                if self.personality.stack() == crate::stack::Stack::ArduPilot {
                    commands::ack_as_set_mode(&mut self.out[from..]);
                }
            }
            #[allow(deprecated)] // ArduPilot still serves it
            MavMessage::REQUEST_DATA_STREAM(d) => {
                for i in self.targets(d.target_system) {
                    let v = &mut self.vehicles[i];
                    let start = d.start_stop == 1;
                    let p = self.personality;
                    p.data_stream(v, d.req_stream_id, d.req_message_rate, start);
                }
            }
            MavMessage::MISSION_COUNT(_)
            | MavMessage::MISSION_ITEM_INT(_)
            | MavMessage::MISSION_REQUEST_LIST(_)
            | MavMessage::MISSION_REQUEST_INT(_)
            | MavMessage::MISSION_CLEAR_ALL(_)
            | MavMessage::MISSION_ACK(_) => self.mission(&msg, t, sender, requester),
            #[allow(deprecated)] // PX4 and ArduPilot still answer them
            MavMessage::MISSION_REQUEST(_) | MavMessage::MISSION_SET_CURRENT(_) => {
                self.mission(&msg, t, sender, requester)
            }
            MavMessage::PARAM_REQUEST_READ(_)
            | MavMessage::PARAM_REQUEST_LIST(_)
            | MavMessage::PARAM_SET(_) => self.param(&msg, sender),
            _ => {}
        }
    }
}

//! The messages the SITL sends, built from a vehicle's state as a healthy PX4 would fill them;
//! what differs between stacks (the heartbeat's autopilot and mode) comes in from the caller.
//!
//! May import: `earth`, `vehicle`. Never the personalities (`stack`), which may build on it.

use mavlink::dialects::common::*;
use skylane_model::fixed_wing::{G, angle_diff};
use skylane_model::geometry::Vec3;
use skylane_model::vehicle::ProfileKind;

use crate::codec::Wire;
use crate::earth::Earth;
use crate::vehicle::SimVehicle;

/// A place on the Earth (degrees, metres AMSL): the world's origin, home, the EKF origin.
pub type Home = skylane_model::geo::GeoPoint;

/// HEARTBEAT of `v` flying `autopilot` in `custom_mode`.
pub fn heartbeat(v: &SimVehicle, autopilot: MavAutopilot, custom_mode: u32) -> MavMessage {
    let mut base = MavModeFlag::MAV_MODE_FLAG_CUSTOM_MODE_ENABLED;
    if v.armed {
        base |= MavModeFlag::MAV_MODE_FLAG_SAFETY_ARMED;
    }
    let status = if v.crashed {
        MavState::MAV_STATE_EMERGENCY
    } else if v.armed {
        MavState::MAV_STATE_ACTIVE
    } else {
        MavState::MAV_STATE_STANDBY
    };
    MavMessage::HEARTBEAT(HEARTBEAT_DATA {
        custom_mode,
        mavtype: match (v.fixed_wing.is_some(), v.profile.kind) {
            // PX4's standard VTOL (`MAV_TYPE` 22).
            _ if v.vtol.is_some() => MavType::MAV_TYPE_VTOL_FIXEDROTOR,
            (true, _) | (_, ProfileKind::FixedWing) => MavType::MAV_TYPE_FIXED_WING,
            (false, ProfileKind::Multicopter) => MavType::MAV_TYPE_QUADROTOR,
        },
        autopilot,
        base_mode: base,
        system_status: status,
        mavlink_version: 3,
    })
}

/// LOCAL_POSITION_NED (NED: z = -height) of the estimate ([`SimVehicle::sensed`]) in the
/// autopilot's frame.
pub fn local_position(v: &SimVehicle, time_boot_ms: u32, earth: &Earth) -> MavMessage {
    let s = v.sensed();
    let p = earth.to_local(&s.pos);
    MavMessage::LOCAL_POSITION_NED(LOCAL_POSITION_NED_DATA {
        time_boot_ms,
        x: p.x as f32,
        y: p.y as f32,
        z: -p.z as f32,
        vx: s.vel.x as f32,
        vy: s.vel.y as f32,
        vz: -s.vel.z as f32,
    })
}

/// PX4's ODOMETRY of the estimate (`MavlinkStreamOdometry::send`: LOCAL_NED, the velocity in
/// the body frame, `reset_counter` the estimator's resets), for the double integrator (no
/// attitude: the body frame is the local one; `None` for a fixed-wing). Its `reset_counter`
/// counts the position steps `--glitch` made, as PX4's counts its EKF's resets.
pub fn odometry(v: &SimVehicle, time_usec: u64, earth: &Earth) -> Option<MavMessage> {
    if v.fixed_wing.is_some() {
        return None;
    }
    let s = v.sensed();
    let p = earth.to_local(&s.pos);
    Some(MavMessage::ODOMETRY(ODOMETRY_DATA {
        time_usec,
        x: p.x as f32,
        y: p.y as f32,
        z: -p.z as f32,
        q: [1.0, 0.0, 0.0, 0.0],
        vx: s.vel.x as f32,
        vy: s.vel.y as f32,
        vz: -s.vel.z as f32,
        frame_id: MavFrame::MAV_FRAME_LOCAL_NED,
        child_frame_id: MavFrame::MAV_FRAME_BODY_FRD,
        reset_counter: v.air.resets(),
        pose_covariance: pose_covariance(v.air.position_sigma()),
        estimator_type: MavEstimatorType::MAV_ESTIMATOR_TYPE_AUTOPILOT,
        ..ODOMETRY_DATA::default()
    }))
}

/// ArduPilot's EKF without GPS for this long (seconds) stops giving a horizontal position: its
/// `gpsRetryTimeNoTAS_ms` (7000, set in the EKF3 constructor, `AP_NavEKF3.cpp`), after which
/// `posTimeout` clears `horiz_pos_abs` and `horiz_pos_rel` (`NavEKF2_core::updateFilterStatus`,
/// EKF3's alike).
pub const ARDUPILOT_POS_TIMEOUT_S: f64 = 7.0;

/// The estimator's own report, for the double integrator (`None` for a fixed-wing): PX4's
/// ODOMETRY ([`odometry`]), or ArduPilot's EKF_STATUS_REPORT (193, not in the crate's common
/// dialect: by its wire layout) with the flags of a healthy GPS navigation (attitude,
/// velocities, horizontal position relative and absolute, vertical position, both predicted
/// positions), the horizontal positions and the predicted absolute one cleared after
/// [`ARDUPILOT_POS_TIMEOUT_S`] without GPS; its variances (innovation test ratios) 0.
pub fn estimator(
    v: &SimVehicle,
    autopilot: MavAutopilot,
    time_usec: u64,
    earth: &Earth,
) -> Option<Wire> {
    if autopilot != MavAutopilot::MAV_AUTOPILOT_ARDUPILOTMEGA {
        return odometry(v, time_usec, earth).map(Wire::Msg);
    }
    if v.fixed_wing.is_some() {
        return None;
    }
    // EKF_STATUS_FLAGS: ATTITUDE 1, VELOCITY_HORIZ 2, VELOCITY_VERT 4, POS_HORIZ_REL 8,
    // POS_HORIZ_ABS 16, POS_VERT_ABS 32, PRED_POS_HORIZ_REL 256, PRED_POS_HORIZ_ABS 512.
    let flags: u16 = if v.air.gps_lost_s() >= ARDUPILOT_POS_TIMEOUT_S {
        1 | 2 | 4 | 32 | 256
    } else {
        1 | 2 | 4 | 8 | 16 | 32 | 256 | 512
    };
    let mut payload: Vec<u8> = [0f32; 5].iter().flat_map(|f| f.to_le_bytes()).collect();
    payload.extend_from_slice(&flags.to_le_bytes());
    Some(Wire::Raw {
        id: 193,
        extra: 71,
        payload,
    })
}

/// ODOMETRY's pose covariance as PX4 fills it (`MavlinkStreamOdometry::send`): the position's
/// variances on the diagonal (entries 0, 6, 11 of the upper triangle), the rest NaN; `sigma`
/// is the horizontal standard deviation (the vertical is [`crate::air::VERTICAL_SHARE`] of it).
fn pose_covariance(sigma: f64) -> [f32; 21] {
    let mut c = [f32::NAN; 21];
    let var = (sigma * sigma) as f32;
    c[0] = var;
    c[6] = var;
    c[11] = ((sigma * crate::air::VERTICAL_SHARE).powi(2)) as f32;
    c
}

/// ATTITUDE: a fixed-wing's roll = bank, pitch 0, yaw = heading in (-pi, pi], and the body
/// rates of a level coordinated turn (`p = phi'`, `q = psi' sin phi`, `r = psi' cos phi`;
/// zero once crashed); the double integrator's ([`lean`]) leans along its thrust, yaw 0.
pub fn attitude(v: &SimVehicle, time_boot_ms: u32) -> MavMessage {
    let Some(plane) = v.fixed_wing.as_ref() else {
        let (roll, pitch) = lean(&v.thrust);
        return MavMessage::ATTITUDE(ATTITUDE_DATA {
            time_boot_ms,
            roll: roll as f32,
            pitch: pitch as f32,
            ..Default::default()
        });
    };
    let s = plane.state;
    let (roll_rate, turn) = if v.crashed {
        (0.0, 0.0)
    } else {
        (plane.roll_rate, plane.heading_rate())
    };
    MavMessage::ATTITUDE(ATTITUDE_DATA {
        time_boot_ms,
        roll: s.phi as f32,
        pitch: 0.0,
        yaw: angle_diff(s.psi, 0.0) as f32,
        rollspeed: roll_rate as f32,
        pitchspeed: (turn * s.phi.sin()) as f32,
        yawspeed: (turn * s.phi.cos()) as f32,
    })
}

/// Roll and pitch (radians, yaw 0: the body's x axis north) of a multicopter whose rotors'
/// thrust gives the acceleration `thrust` (m/s², z up) on top of holding its weight: the
/// body's z axis lies along the specific force `thrust + g`, so a push north pitches the nose
/// down and one east rolls right.
pub fn lean(thrust: &Vec3) -> (f64, f64) {
    let up = thrust.z + G;
    let total = thrust.x * thrust.x + thrust.y * thrust.y + up * up;
    if total <= 0.0 || !total.is_finite() {
        return (0.0, 0.0);
    }
    let roll = (thrust.y / total.sqrt()).clamp(-1.0, 1.0).asin();
    let pitch = (-thrust.x).atan2(up);
    (roll, pitch)
}

/// VFR_HUD: the airspeed (a fixed-wing's, or the speed through the air of the double
/// integrator), the ground speed and the climb of the estimate, the altitude above mean sea
/// level, the heading (a fixed-wing's; 0 for the double integrator) and no throttle figure.
pub fn vfr_hud(v: &SimVehicle, earth: &Earth) -> MavMessage {
    let s = v.sensed();
    let airspeed = match &v.fixed_wing {
        Some(p) => p.state.v,
        None => (v.state.vel - v.air.wind()).norm(),
    };
    let home = earth.ekf_origin().map_or(0.0, |o| o.alt);
    let alt = earth.global_of(&s.pos).map_or(home + s.pos.z, |g| g.alt);
    let heading = v
        .fixed_wing
        .as_ref()
        .map_or(0.0, |p| p.state.psi.to_degrees().rem_euclid(360.0));
    MavMessage::VFR_HUD(VFR_HUD_DATA {
        airspeed: airspeed as f32,
        groundspeed: s.vel.x.hypot(s.vel.y) as f32,
        alt: alt as f32,
        climb: s.vel.z as f32,
        heading: (heading.round() as i16) % 360,
        throttle: 0,
    })
}

/// The stack's wind estimate, for a fixed-wing (both stacks estimate the wind from the
/// airspeed; the double integrator sends none): PX4's WIND_COV (`MavlinkStreamWindCov::send`:
/// north and east, `wind_z` 0, `var_horiz` the sum of the two variances) or ArduPlane's WIND
/// (`GCS_MAVLINK_Plane::send_wind`: the bearing it blows from, degrees; the 3-D speed; the
/// vertical part, down). The SITL's estimate is the air's true velocity now.
pub fn wind(v: &SimVehicle, autopilot: MavAutopilot, time_usec: u64) -> Option<Wire> {
    v.fixed_wing.as_ref()?;
    let w = v.air.wind();
    let gust = v.air.config().gust_rms;
    if autopilot == MavAutopilot::MAV_AUTOPILOT_ARDUPILOTMEGA {
        // ArduPilot's WIND (168) is not in the crate's common dialect: by its wire layout.
        let from = (-w.y).atan2(-w.x).to_degrees() as f32;
        let fields = [from, w.norm() as f32, -w.z as f32];
        let payload = fields.iter().flat_map(|f| f.to_le_bytes()).collect();
        return Some(Wire::Raw {
            id: 168,
            extra: 1,
            payload,
        });
    }
    Some(Wire::Msg(MavMessage::WIND_COV(WIND_COV_DATA {
        time_usec,
        wind_x: w.x as f32,
        wind_y: w.y as f32,
        wind_z: 0.0,
        var_horiz: (2.0 * gust * gust) as f32,
        var_vert: 0.0,
        wind_alt: f32::NAN,
        horiz_accuracy: 0.0,
        vert_accuracy: 0.0,
    })))
}

/// GLOBAL_POSITION_INT of the estimate ([`SimVehicle::sensed`]); `relative_alt` above home (the EKF origin); `hdg` is a
/// fixed-wing's heading, unknown (`u16::MAX`) for the double integrator.
pub fn global_position(v: &SimVehicle, time_boot_ms: u32, earth: &Earth) -> MavMessage {
    let s = v.sensed();
    let home = earth.ekf_origin().map_or(0.0, |o| o.alt);
    let g = earth.global_of(&s.pos).unwrap_or(Home {
        lat: 0.0,
        lon: 0.0,
        alt: home + s.pos.z,
    });
    MavMessage::GLOBAL_POSITION_INT(GLOBAL_POSITION_INT_DATA {
        time_boot_ms,
        lat: (g.lat * 1e7).round() as i32,
        lon: (g.lon * 1e7).round() as i32,
        alt: (g.alt * 1000.0).round() as i32,
        relative_alt: ((g.alt - home) * 1000.0).round() as i32,
        vx: (s.vel.x * 100.0).round() as i16,
        vy: (s.vel.y * 100.0).round() as i16,
        vz: (-s.vel.z * 100.0).round() as i16,
        hdg: match &v.fixed_wing {
            Some(p) => (p.state.psi.to_degrees().rem_euclid(360.0) * 100.0).round() as u16 % 36000,
            None => u16::MAX,
        },
    })
}

/// GLOBAL_POSITION_INT of a vehicle without a global position, as ArduPilot sends it (its
/// never-set Location: latitude, longitude and altitudes 0; the velocity its EKF has).
pub fn global_position_without_fix(v: &SimVehicle, time_boot_ms: u32) -> MavMessage {
    let s = v.sensed();
    MavMessage::GLOBAL_POSITION_INT(GLOBAL_POSITION_INT_DATA {
        time_boot_ms,
        lat: 0,
        lon: 0,
        alt: 0,
        relative_alt: 0,
        vx: (s.vel.x * 100.0).round() as i16,
        vy: (s.vel.y * 100.0).round() as i16,
        vz: (-s.vel.z * 100.0).round() as i16,
        hdg: u16::MAX,
    })
}

/// SYS_STATUS with the sensor bits a healthy PX4 multicopter sets.
/// What SYS_STATUS says of the geofence (`MAV_SYS_STATUS_GEOFENCE` in each field).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct SysStatusFence {
    /// `onboard_control_sensors_present`.
    pub present: bool,
    /// `onboard_control_sensors_enabled`.
    pub enabled: bool,
    /// `onboard_control_sensors_health`.
    pub healthy: bool,
}

/// FENCE_STATUS, as ArduPilot's `GCS_MAVLINK::send_fence_status` fills it (`breached` now,
/// `count` and `time_ms` of the breaches; the SITL models no AC_Avoid: mitigation UNKNOWN).
pub fn fence_status(breached: bool, count: u16, time_ms: u32) -> MavMessage {
    MavMessage::FENCE_STATUS(FENCE_STATUS_DATA {
        breach_time: time_ms,
        breach_count: count,
        breach_status: u8::from(breached),
        breach_type: if breached {
            FenceBreach::FENCE_BREACH_BOUNDARY
        } else {
            FenceBreach::FENCE_BREACH_NONE
        },
        breach_mitigation: FenceMitigate::FENCE_MITIGATE_UNKNOWN,
    })
}

/// SYS_STATUS, with the geofence bits of a stack that publishes them (`None`: none set).
pub fn sys_status(geofence: Option<SysStatusFence>) -> MavMessage {
    let sensors = MavSysStatusSensor::MAV_SYS_STATUS_SENSOR_3D_GYRO
        | MavSysStatusSensor::MAV_SYS_STATUS_SENSOR_3D_ACCEL
        | MavSysStatusSensor::MAV_SYS_STATUS_SENSOR_3D_MAG
        | MavSysStatusSensor::MAV_SYS_STATUS_SENSOR_ABSOLUTE_PRESSURE
        | MavSysStatusSensor::MAV_SYS_STATUS_SENSOR_GPS
        | MavSysStatusSensor::MAV_SYS_STATUS_SENSOR_ANGULAR_RATE_CONTROL
        | MavSysStatusSensor::MAV_SYS_STATUS_SENSOR_ATTITUDE_STABILIZATION
        | MavSysStatusSensor::MAV_SYS_STATUS_SENSOR_YAW_POSITION
        | MavSysStatusSensor::MAV_SYS_STATUS_SENSOR_Z_ALTITUDE_CONTROL
        | MavSysStatusSensor::MAV_SYS_STATUS_SENSOR_XY_POSITION_CONTROL
        | MavSysStatusSensor::MAV_SYS_STATUS_SENSOR_MOTOR_OUTPUTS
        | MavSysStatusSensor::MAV_SYS_STATUS_AHRS
        | MavSysStatusSensor::MAV_SYS_STATUS_SENSOR_BATTERY
        | MavSysStatusSensor::MAV_SYS_STATUS_PREARM_CHECK;
    let fence = MavSysStatusSensor::MAV_SYS_STATUS_GEOFENCE;
    let bit = |on: bool| {
        if on {
            fence
        } else {
            MavSysStatusSensor::empty()
        }
    };
    let g = geofence.unwrap_or(SysStatusFence {
        present: false,
        enabled: false,
        healthy: false,
    });
    MavMessage::SYS_STATUS(SYS_STATUS_DATA {
        onboard_control_sensors_present: sensors | bit(g.present),
        onboard_control_sensors_enabled: sensors | bit(g.enabled),
        onboard_control_sensors_health: sensors | bit(g.healthy),
        load: 100,
        voltage_battery: 16_200,
        current_battery: 500,
        drop_rate_comm: 0,
        errors_comm: 0,
        errors_count1: 0,
        errors_count2: 0,
        errors_count3: 0,
        errors_count4: 0,
        battery_remaining: 90,
        ..Default::default()
    })
}

/// EXTENDED_SYS_STATE (landed state, LANDING in LAND; a VTOL's state, else UNDEFINED as PX4's
/// `MavlinkStreamExtendedSysState::send` leaves it for a vehicle that is not a VTOL).
pub fn extended_sys_state(v: &SimVehicle) -> MavMessage {
    MavMessage::EXTENDED_SYS_STATE(EXTENDED_SYS_STATE_DATA {
        vtol_state: v.vtol.unwrap_or(MavVtolState::MAV_VTOL_STATE_UNDEFINED),
        landed_state: if v.landed() || !v.armed && v.state.pos.z <= 0.05 {
            MavLandedState::MAV_LANDED_STATE_ON_GROUND
        } else if v.mode == crate::vehicle::Mode::Land {
            // Both stacks: LANDING while their land setpoint or mode runs in the air (PX4
            // `MavlinkStreamExtendedSysState`, ArduCopter `GCS_MAVLINK_Copter::landed_state`).
            MavLandedState::MAV_LANDED_STATE_LANDING
        } else {
            MavLandedState::MAV_LANDED_STATE_IN_AIR
        },
    })
}

/// HOME_POSITION (the local origin).
pub fn home_position(home: &Home) -> MavMessage {
    // Home is the EKF origin here: its local position is 0, 0, 0.
    MavMessage::HOME_POSITION(HOME_POSITION_DATA {
        latitude: (home.lat * 1e7).round() as i32,
        longitude: (home.lon * 1e7).round() as i32,
        altitude: (home.alt * 1000.0).round() as i32,
        x: 0.0,
        y: 0.0,
        z: 0.0,
        q: [1.0, 0.0, 0.0, 0.0],
        approach_x: 0.0,
        approach_y: 0.0,
        approach_z: 0.0,
        ..Default::default()
    })
}

/// GPS_GLOBAL_ORIGIN: the EKF origin.
pub fn gps_global_origin(origin: &Home) -> MavMessage {
    MavMessage::GPS_GLOBAL_ORIGIN(GPS_GLOBAL_ORIGIN_DATA {
        latitude: (origin.lat * 1e7).round() as i32,
        longitude: (origin.lon * 1e7).round() as i32,
        altitude: (origin.alt * 1000.0).round() as i32,
        ..Default::default()
    })
}

/// AUTOPILOT_VERSION with the capabilities an offboard peer checks.
pub fn autopilot_version(sysid: u8) -> MavMessage {
    MavMessage::AUTOPILOT_VERSION(AUTOPILOT_VERSION_DATA {
        capabilities: MavProtocolCapability::MAV_PROTOCOL_CAPABILITY_MAVLINK2
            | MavProtocolCapability::MAV_PROTOCOL_CAPABILITY_SET_POSITION_TARGET_LOCAL_NED
            | MavProtocolCapability::MAV_PROTOCOL_CAPABILITY_COMMAND_INT
            | MavProtocolCapability::MAV_PROTOCOL_CAPABILITY_MISSION_INT,
        uid: 0x5349_544c_0000_0000 | u64::from(sysid),
        flight_sw_version: 0x010f_0000,
        middleware_sw_version: 0,
        os_sw_version: 0,
        board_version: 0,
        flight_custom_version: [0; 8],
        middleware_custom_version: [0; 8],
        os_custom_version: [0; 8],
        vendor_id: 0,
        product_id: 0,
        ..Default::default()
    })
}

/// STATUSTEXT (text cut to the 50 bytes MAVLink carries).
pub fn statustext(severity: MavSeverity, text: &str) -> MavMessage {
    let mut bytes = [0u8; 50];
    for (b, c) in bytes.iter_mut().zip(text.bytes()) {
        *b = c;
    }
    MavMessage::STATUSTEXT(STATUSTEXT_DATA {
        severity,
        text: bytes.into(),
        ..Default::default()
    })
}

/// COMMAND_ACK to the `requester` (system, component).
pub fn command_ack(command: MavCmd, result: MavResult, requester: (u8, u8)) -> MavMessage {
    MavMessage::COMMAND_ACK(COMMAND_ACK_DATA {
        command,
        result,
        target_system: requester.0,
        target_component: requester.1,
        ..Default::default()
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_multicopter_leans_along_its_thrust() {
        assert_eq!(lean(&Vec3::zeros()), (0.0, 0.0));
        // North: nose down by atan(a / g); east: right wing down by the same.
        let (roll, pitch) = lean(&Vec3::new(2.0, 0.0, 0.0));
        assert!(roll.abs() < 1e-12 && (pitch + (2.0 / G).atan()).abs() < 1e-12);
        let (roll, pitch) = lean(&Vec3::new(0.0, 2.0, 0.0));
        assert!((roll - (2.0 / G).atan()).abs() < 1e-12 && pitch.abs() < 1e-12);
        // Free fall has no direction to lean: level.
        assert_eq!(lean(&Vec3::new(0.0, 0.0, -G)), (0.0, 0.0));
    }
}

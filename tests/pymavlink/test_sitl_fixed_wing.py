"""skylane-sitl --model fixed-wing driven by pymavlink: aircraft that fly from the start, loiter in
Hold, fly airspeed in wind (VFR_HUD), report ATTITUDE, refuse acceleration-only setpoints as PX4's fixed-wing does, and bank and
turn as a position/velocity stream with a cross-track acceleration asks."""

import math

from pymavlink import mavutil

from conftest import PX4_HOLD, PX4_OFFBOARD

M = mavutil.mavlink
G = 9.81


def of(sysid, cond=None):
    return lambda m: m.get_srcSystem() == sysid and (cond is None or cond(m))


def ground_speed(m):
    return math.hypot(m.vx, m.vy)


def test_two_fixed_wings_fly_loiter_and_report_attitude(sitl):
    s = sitl("--model", "fixed-wing", "--vehicles", "2", "--start", "0,0,60", "--heading", "90", "--time-scale", "2")
    for sysid in (1, 2):
        hb = s.recv("HEARTBEAT", cond=of(sysid))
        assert hb.type == M.MAV_TYPE_FIXED_WING and hb.autopilot == M.MAV_AUTOPILOT_PX4
        assert hb.base_mode & M.MAV_MODE_FLAG_SAFETY_ARMED  # airborne: armed from the start
        assert hb.custom_mode == PX4_HOLD
        a = s.recv("LOCAL_POSITION_NED", cond=of(sysid))
        if a.time_boot_ms < 500:  # --heading 90: east at first
            assert abs(math.atan2(a.vy, a.vx) - math.pi / 2) < 0.1, a
        b = s.recv("LOCAL_POSITION_NED", cond=of(sysid, lambda m: m.time_boot_ms >= a.time_boot_ms + 1000))
        for m in (a, b):
            assert abs(ground_speed(m) - 22.0) < 0.01 and m.z == -60.0 and m.vz == 0.0, m
        dt = (b.time_boot_ms - a.time_boot_ms) / 1000.0
        chord = math.hypot(b.x - a.x, b.y - a.y)
        assert 0.98 * 22.0 * dt < chord <= 22.0 * dt + 0.01  # a gentle arc of the loiter circle
        att = s.recv("ATTITUDE", cond=of(sysid, lambda m: m.time_boot_ms > 500))
        assert abs(att.roll - math.radians(15)) < 1e-3 and att.pitch == 0.0  # Hold: clockwise loiter
        same = s.recv("LOCAL_POSITION_NED", cond=of(sysid, lambda m: m.time_boot_ms >= att.time_boot_ms))
        turned = (same.time_boot_ms - att.time_boot_ms) / 1000.0 * G * math.tan(att.roll) / 22.0
        yaw = math.atan2(same.vy, same.vx) - turned
        assert abs(math.remainder(att.yaw - yaw, math.tau)) < 0.01, (att, same)
        assert s.recv("EXTENDED_SYS_STATE", cond=of(sysid)).landed_state == M.MAV_LANDED_STATE_IN_AIR
        assert s.recv("GLOBAL_POSITION_INT", cond=of(sysid)).relative_alt == 60000


def test_acceleration_only_setpoints_are_refused_and_offboard_denied(sitl):
    s = sitl("--model", "fixed-wing", "--start", "0,0,60", "--time-scale", "2")
    s.accel(0.0, 1.0, 0.0)
    text = s.recv("STATUSTEXT", cond=lambda m: "needs a position setpoint" in m.text)
    assert text.severity == M.MAV_SEVERITY_WARNING
    for _ in range(20):
        s.accel(0.0, 1.0, 0.0)
    ack = s.command(M.MAV_CMD_DO_SET_MODE, 1, 6, 0)
    assert ack.result == M.MAV_RESULT_DENIED  # no stream it would fly
    assert s.recv("HEARTBEAT").custom_mode == PX4_HOLD


def test_a_cross_track_acceleration_stream_banks_and_turns_at_g_tan_phi_over_v(sitl):
    s = sitl("--model", "fixed-wing", "--vehicles", "2", "--start", "0,0,60", "--time-scale", "2")
    phi = math.radians(20)
    a_c = G * math.tan(phi)  # toward the right wing

    def stream(seconds):
        """Streams the cross-track setpoint to vehicle 1 on each of its LOCAL_POSITION_NED for
        `seconds` of simulated time; returns its (ATTITUDE, LOCAL_POSITION_NED) seen."""
        att, pos = [], [s.recv("LOCAL_POSITION_NED", cond=of(1))]
        while pos[-1].time_boot_ms - pos[0].time_boot_ms < seconds * 1000:
            m = pos[-1]
            v = ground_speed(m)
            # On the line it flies now, curving at a_c: PX4 takes the acceleration as curvature.
            s.track((m.x, m.y, m.z), (m.vx, m.vy, 0.0), (-m.vy / v * a_c, m.vx / v * a_c, 0.0), target=1)
            m = s.recv(["LOCAL_POSITION_NED", "ATTITUDE"], cond=of(1))
            (att if m.get_type() == "ATTITUDE" else pos).append(m)
        return att, pos

    assert s.command(M.MAV_CMD_COMPONENT_ARM_DISARM, 1, target=1).result == M.MAV_RESULT_ACCEPTED
    stream(0.3)
    assert s.command(M.MAV_CMD_DO_SET_MODE, 1, 6, 0, target=1).result == M.MAV_RESULT_ACCEPTED
    assert s.recv("HEARTBEAT", cond=of(1)).custom_mode == PX4_OFFBOARD
    stream(2.0)  # the bank moves 5 degrees at 45 deg/s, then holds
    att, pos = stream(4.0)
    assert len(att) > 150, len(att)
    rolls = [math.degrees(m.roll) for m in att]
    # The line is the last sample's heading, 20 ms behind the turn: the heading law takes a little.
    assert all(abs(r - 20.0) < 0.5 for r in rolls), (min(rolls), max(rolls))
    speeds = [ground_speed(m) for m in pos]
    assert all(18.0 <= v <= 27.0 for v in speeds) and max(speeds) - min(speeds) < 1.0, speeds
    for m in att:
        rate = G * math.tan(m.roll) / 22.0
        assert abs(math.hypot(m.yawspeed, m.pitchspeed) - rate) < 0.03 * rate, m
    # The heading rate seen in the yaw samples is g tan(phi) / V.
    turn = sum(math.remainder(b.yaw - a.yaw, math.tau) for a, b in zip(att, att[1:]))
    dt = (att[-1].time_boot_ms - att[0].time_boot_ms) / 1000.0
    v = sum(speeds) / len(speeds)
    want = G * math.tan(math.radians(sum(rolls) / len(rolls))) / v
    assert abs(turn / dt - want) < 0.02 * want, (turn / dt, want)
    # Vehicle 2 was never told anything: it still loiters in Hold at 15 degrees.
    assert s.recv("HEARTBEAT", cond=of(2)).custom_mode == PX4_HOLD
    assert abs(s.recv("ATTITUDE", cond=of(2)).roll - math.radians(15)) < 1e-3
    # Setpoints stop: vehicle 1 drops to Hold and keeps flying.
    s.recv("STATUSTEXT", cond=of(1, lambda m: "offboard lost" in m.text), timeout=20)
    assert s.recv("HEARTBEAT", cond=of(1)).custom_mode == PX4_HOLD
    late = s.recv("LOCAL_POSITION_NED", cond=of(1))
    assert ground_speed(late) >= 18.0


def test_fixed_wing_record_adds_heading_and_bank(sitl, tmp_path):
    record = tmp_path / "truth.csv"
    s = sitl("--model", "fixed-wing", "--vehicles", "2", "--time-scale", "4", "--record", str(record),
             "--duration", "2")
    assert s.proc.wait(timeout=30) == 0
    rows = record.read_text().splitlines()
    assert rows[0] == "t,sysid,x,y,z,vx,vy,vz,ax,ay,az,mode,armed,crashed,heading,bank"
    cells = [r.split(",") for r in rows[1:]]
    assert {c[1] for c in cells} == {"1", "2"}
    assert all(float(c[4]) == 50.0 and c[11] == "hold" and c[12] == "1" for c in cells)  # default start height
    assert abs(float(cells[-1][15]) - math.radians(15)) < 1e-9


def test_in_wind_a_fixed_wing_flies_airspeed_and_vfr_hud_tells_it_from_ground_speed(sitl):
    # 10 m/s toward the east: round the Hold loiter the airspeed stays 22 m/s while the ground
    # speed runs from 12 (into the wind) to 32 (with it), and the circle drifts east.
    s = sitl("--model", "fixed-wing", "--start", "0,0,60", "--heading", "0", "--wind", "0,10",
             "--time-scale", "20")
    first = s.recv("LOCAL_POSITION_NED")
    airspeeds, ground, last = [], [], first
    while last.time_boot_ms - first.time_boot_ms < 60_000:  # more than a lap (52 s)
        m = s.recv(["VFR_HUD", "LOCAL_POSITION_NED"])
        if m.get_type() == "VFR_HUD":
            airspeeds.append(m.airspeed)
        else:
            ground.append(ground_speed(m))
            last = m
    assert airspeeds and all(abs(a - 22.0) < 0.01 for a in airspeeds), airspeeds[:5]
    assert min(ground) < 12.5 and max(ground) > 31.5, (min(ground), max(ground))
    assert last.y - first.y > 400.0, (first, last)  # 10 m/s for 60 s, less the circle's part

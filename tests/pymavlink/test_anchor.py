"""The world on the Earth, as on a real vehicle: the autopilot's EKF origin is 50 m north of the
world's origin and 3 m higher, and is set only 20 simulated seconds after start (until then
the SITL, like ArduPilot, sends no local position and answers no GPS_GLOBAL_ORIGIN). skylane
waits, asks, anchors the world and flies the random city without a collision; the same world
without an origin is flown with a warning at start. A ground station's global goals: a
DO_REPOSITION in MAV_FRAME_GLOBAL and a guided MISSION_ITEM_INT (current = 2) above home,
each flown to its latitude and longitude. The judges: the SITL's collision count, and the
vehicle's true position on the Earth (its GLOBAL_POSITION_INT), projected into the world by
this file's own reading of the world plane."""

import math
import subprocess
import time

from pymavlink import mavutil

from city import City, stop, wait_position
from conftest import ROOT, SITL, free_port

SKYLANE = ROOT / "target" / "release" / "skylane"
M = mavutil.mavlink
R = 6_371_008.8  # the world plane's sphere (import-geojson's)
ORIGIN = (47.397742, 8.545594, 488.0)
# 50 m north of the world origin, 3 m higher.
EKF = (ORIGIN[0] + math.degrees(50.0 / R), ORIGIN[1], ORIGIN[2] + 3.0)


def to_world(lat, lon, alt):
    """World (north, east, up) of a position on the Earth."""
    return (math.radians(lat - ORIGIN[0]) * R,
            math.radians(lon - ORIGIN[1]) * R * math.cos(math.radians(ORIGIN[0])),
            alt - ORIGIN[2])


def to_earth(x, y, z):
    """Latitude, longitude, altitude AMSL of world point (x, y, z)."""
    return (ORIGIN[0] + math.degrees(x / R),
            ORIGIN[1] + math.degrees(y / (R * math.cos(math.radians(ORIGIN[0])))),
            ORIGIN[2] + z)


def anchored(city):
    city.path.write_text(city.path.read_text() + f"origin: {{lat: {ORIGIN[0]}, lon: {ORIGIN[1]}, alt: {ORIGIN[2]}}}\n")


def start(tmp_path, world, goal=None):
    daemon_port, gcs_port, cmd_port = free_port(), free_port(), free_port()
    gcs = mavutil.mavlink_connection(f"udpin:127.0.0.1:{gcs_port}", source_system=250)
    sitl = subprocess.Popen(
        [str(SITL), "--world", str(world), "--start", "5,5,25", "--time-scale", "8",
         "--origin", ",".join(map(str, ORIGIN)), "--ekf-origin", ",".join(map(str, EKF)),
         "--ekf-origin-after", "20",
         "--mavlink", f"udpout:127.0.0.1:{daemon_port}", "--mavlink", f"udpout:127.0.0.1:{gcs_port}"],
        stderr=subprocess.PIPE, text=True)
    args = [str(SKYLANE), "run", "--world", str(world), "--mavlink", f"udpin:127.0.0.1:{daemon_port}",
            "--mavlink", f"udpin:127.0.0.1:{cmd_port}", "--auto-engage", "--time-scale", "8"]
    if goal is not None:
        args += ["--goal", ",".join(map(str, goal))]
    daemon = subprocess.Popen(args, stderr=subprocess.PIPE, text=True)
    return gcs, sitl, daemon, cmd_port


def fly_to(gcs, goal, wall_s=90):
    """Closest approach to world point `goal` seen in GLOBAL_POSITION_INT, stopping once
    within 1.5 m and slow."""
    closest, deadline = math.inf, time.monotonic() + wall_s
    while time.monotonic() < deadline:
        m = gcs.recv_match(type="GLOBAL_POSITION_INT", blocking=True, timeout=1)
        if m is None:
            continue
        p = to_world(m.lat * 1e-7, m.lon * 1e-7, m.alt * 1e-3)
        closest = min(closest, math.dist(p, goal))
        if closest < 1.5 and math.hypot(m.vx, m.vy, m.vz) < 30:  # cm/s
            break
    return closest


def test_an_ekf_origin_50_m_off_is_waited_for_anchored_and_flown_without_a_collision(tmp_path):
    city = City(tmp_path / "city.yaml", 4242)
    anchored(city)
    goal = city.free_near(1000.0, 1000.0, 35.0)
    gcs, sitl, daemon, _ = start(tmp_path, city.path, goal)
    try:
        closest = fly_to(gcs, goal, wall_s=120)
    finally:
        sitl_err = stop(daemon, sitl)
    journal = daemon.stderr.read()
    assert closest < 1.5, f"goal not reached on the Earth (closest {closest:.1f} m): {journal[-1500:]}"
    assert ", 0 collisions" in sitl_err, sitl_err[-500:]
    waited = journal.find("not flying yet")
    anchor = journal.find("world anchored")
    engaged = journal.find("engaged")
    assert 0 <= waited < anchor < engaged, journal[-2000:]
    # Where the world origin is in the EKF frame: 50 m south, 3 m down.
    line = journal[anchor - 200:anchor]
    assert "-50.0 m north" in line and "-3.0 m up" in line, line


def test_a_world_without_origin_against_an_offset_ekf_is_warned_at_start(tmp_path):
    city = City(tmp_path / "city.yaml", 4242)
    gcs, sitl, daemon, _ = start(tmp_path, city.path, city.free_near(1000.0, 1000.0, 35.0))
    try:
        # The EKF origin is set (local positions flow), then the daemon hears of it.
        assert wait_position(gcs, lambda m: True, 20) is not None
        time.sleep(3)
    finally:
        stop(daemon, sitl)
    journal = daemon.stderr.read()
    assert "has no `origin`" in journal, journal[-1500:]
    assert "the world has no origin: flown as the local frame" in journal, journal[-1500:]


def test_global_goals_from_a_gcs_fly_to_their_latitude_and_longitude(tmp_path):
    world = tmp_path / "towers.yaml"
    world.write_text(
        "buffer: 5.0\nobstacles:\n  - {name: t0, box: [150.0, -40.0, 0.0, 200.0, 40.0, 120.0]}\n"
        f"origin: {{lat: {ORIGIN[0]}, lon: {ORIGIN[1]}, alt: {ORIGIN[2]}}}\n")
    gcs, sitl, daemon, cmd_port = start(tmp_path, world)
    cmd = mavutil.mavlink_connection(f"udpout:127.0.0.1:{cmd_port}", source_system=255)
    try:
        # QGroundControl's "Go to location": DO_REPOSITION, MAV_FRAME_GLOBAL, altitude AMSL.
        first = (300.0, 10.0, 30.0)
        lat, lon, alt = to_earth(*first)
        ack = None
        for _ in range(60):  # until the daemon has anchored and answers ACCEPTED
            cmd.mav.command_int_send(1, 191, M.MAV_FRAME_GLOBAL, M.MAV_CMD_DO_REPOSITION, 0, 0,
                                     -1, 0, 0, 0, round(lat * 1e7), round(lon * 1e7), alt)
            ack = cmd.recv_match(type="COMMAND_ACK", blocking=True, timeout=0.5)
            if ack is not None and ack.result == M.MAV_RESULT_ACCEPTED:
                break
        assert ack is not None and ack.command == M.MAV_CMD_DO_REPOSITION, ack
        assert ack.result == M.MAV_RESULT_ACCEPTED, ack
        assert fly_to(gcs, first) < 1.5
        # Mission Planner's "Fly to here": MISSION_ITEM_INT, current = 2, altitude above home
        # (home is the EKF origin, 3 m above the world origin: 37 m up is world z 40).
        second = (60.0, -80.0, 40.0)
        lat, lon, _ = to_earth(*second)
        cmd.mav.mission_item_int_send(1, 191, 0, M.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT, M.MAV_CMD_NAV_WAYPOINT,
                                      2, 0, 0, 0, 0, 0, round(lat * 1e7), round(lon * 1e7), 37.0, 0)
        mack = cmd.recv_match(type="MISSION_ACK", blocking=True, timeout=5)
        assert mack is not None and mack.type == M.MAV_MISSION_ACCEPTED, mack
        assert fly_to(gcs, second) < 1.5
        # A goal inside the tower is DENIED with the reason; an unknown frame is named.
        lat, lon, alt = to_earth(175.0, 0.0, 50.0)
        cmd.mav.command_int_send(1, 191, M.MAV_FRAME_GLOBAL, M.MAV_CMD_DO_REPOSITION, 0, 0,
                                 -1, 0, 0, 0, round(lat * 1e7), round(lon * 1e7), alt)
        ack = cmd.recv_match(type="COMMAND_ACK", blocking=True, timeout=5)
        assert ack is not None and ack.result == M.MAV_RESULT_DENIED, ack
        cmd.mav.command_int_send(1, 191, M.MAV_FRAME_BODY_FRD, M.MAV_CMD_DO_REPOSITION, 0, 0,
                                 -1, 0, 0, 0, 0, 0, 0)
        ack = cmd.recv_match(type="COMMAND_ACK", blocking=True, timeout=5)
        unsupported_frame = 9  # MAV_RESULT_COMMAND_UNSUPPORTED_MAV_FRAME (newer than this pymavlink)
        assert ack is not None and ack.result == unsupported_frame, ack
    finally:
        sitl_err = stop(daemon, sitl)
    assert ", 0 collisions" in sitl_err, sitl_err[-500:]

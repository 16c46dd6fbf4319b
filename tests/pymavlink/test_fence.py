"""A geofence uploaded by a ground station to the autopilot, as on a real vehicle: a pymavlink
GCS uploads an exclusion polygon lying across the direct path to the SITL with the mission
protocol (mission_type FENCE). skylane downloads it from the autopilot, says so, DENIES a goal
inside it with the reason, and flies around it to a goal beyond. The judges: the SITL's own
collision and fence-breach counts, and this file's own point-in-polygon test of every true
position (GLOBAL_POSITION_INT) the GCS hears."""

import math
import subprocess
import time

from pymavlink import mavutil

from city import stop
from conftest import SITL, free_port
from test_anchor import EKF, ORIGIN, SKYLANE, to_earth, to_world

M = mavutil.mavlink
FENCE = 1  # MAV_MISSION_TYPE_FENCE
# A 100 m x 300 m block of sky across the line from the start to the goal (world x, y).
ZONE = [(250.0, -150.0), (350.0, -150.0), (350.0, 150.0), (250.0, 150.0)]
START, GOAL = (5.0, 5.0, 25.0), (600.0, 0.0, 30.0)


def inside(p, poly):
    """Even-odd point in polygon on the world plane."""
    x, y, hit = p[0], p[1], False
    for (ax, ay), (bx, by) in zip(poly, poly[1:] + poly[:1]):
        if (ay > y) != (by > y) and x < ax + (y - ay) / (by - ay) * (bx - ax):
            hit = not hit
    return hit


def upload_fence(gcs, zone):
    """The mission protocol's upload, as QGroundControl does it for a polygon fence: MISSION_COUNT
    again while no request comes (a datagram can be lost) or after the autopilot cancelled, each
    requested item sent, until the autopilot accepts."""
    deadline = time.monotonic() + 30
    gcs.mav.mission_count_send(1, 1, len(zone), FENCE)
    while time.monotonic() < deadline:
        msg = gcs.recv_match(type=["MISSION_REQUEST_INT", "MISSION_REQUEST", "MISSION_ACK"], blocking=True, timeout=1.5)
        if msg is None:
            # Nothing for 1.5 s while the autopilot asks again for a missing item every 250 ms
            # simulated: the count was lost, or it gave up (PX4 says so only in a STATUSTEXT).
            gcs.mav.mission_count_send(1, 1, len(zone), FENCE)
            continue
        assert msg.mission_type == FENCE, msg
        if msg.get_type() == "MISSION_ACK":
            if msg.type == M.MAV_MISSION_OPERATION_CANCELLED:
                # The autopilot gave up waiting for an item (our socket's backlog delayed it):
                # start the upload again, as a ground station retries a failed transfer.
                gcs.mav.mission_count_send(1, 1, len(zone), FENCE)
                continue
            assert msg.type == M.MAV_MISSION_ACCEPTED, msg
            return
        lat, lon, _ = to_earth(*zone[msg.seq], 0.0)
        gcs.mav.mission_item_int_send(1, 1, msg.seq, M.MAV_FRAME_GLOBAL, M.MAV_CMD_NAV_FENCE_POLYGON_VERTEX_EXCLUSION,
                                      0, 1, len(zone), 0, 0, 0, round(lat * 1e7), round(lon * 1e7), 0.0, FENCE)
    raise AssertionError("the fence upload was never acknowledged")


def reposition(cmd, p):
    lat, lon, alt = to_earth(*p)
    cmd.mav.command_int_send(1, 191, M.MAV_FRAME_GLOBAL, M.MAV_CMD_DO_REPOSITION, 0, 0,
                             -1, 0, 0, 0, round(lat * 1e7), round(lon * 1e7), alt)
    return cmd.recv_match(type="COMMAND_ACK", blocking=True, timeout=5)


def launch(world):
    """The SITL (EKF origin 50 m off) and skylane on `world`, a GCS on the SITL's second link and
    a command link to skylane, joined as one of skylane's peers (it tells its peers once)."""
    daemon_port, gcs_port, cmd_port = free_port(), free_port(), free_port()
    gcs = mavutil.mavlink_connection(f"udpin:127.0.0.1:{gcs_port}", source_system=255)
    sitl = subprocess.Popen(
        [str(SITL), "--world", str(world), "--start", ",".join(map(str, START)), "--time-scale", "8",
         "--ekf-origin", ",".join(map(str, EKF)),
         "--mavlink", f"udpout:127.0.0.1:{daemon_port}", "--mavlink", f"udpout:127.0.0.1:{gcs_port}"],
        stderr=subprocess.PIPE, text=True)
    daemon = subprocess.Popen(
        [str(SKYLANE), "run", "--world", str(world), "--mavlink", f"udpin:127.0.0.1:{daemon_port}",
         "--mavlink", f"udpin:127.0.0.1:{cmd_port}", "--auto-engage", "--time-scale", "8"],
        stderr=subprocess.PIPE, text=True)
    cmd = mavutil.mavlink_connection(f"udpout:127.0.0.1:{cmd_port}", source_system=255)
    return gcs, cmd, sitl, daemon


def join(gcs, cmd):
    """Waits for the SITL's heartbeat and for skylane to answer on the command link."""
    assert gcs.recv_match(type="HEARTBEAT", blocking=True, timeout=10) is not None
    deadline, peer = time.monotonic() + 10, None
    while time.monotonic() < deadline and peer is None:
        cmd.mav.heartbeat_send(M.MAV_TYPE_GCS, M.MAV_AUTOPILOT_INVALID, 0, 0, 0)
        peer = cmd.recv_match(type="HEARTBEAT", blocking=True, timeout=0.5)
    assert peer is not None, "skylane never answered on the command link"


def test_a_fence_uploaded_to_the_autopilot_is_flown_around_and_a_goal_in_it_denied(tmp_path):
    world = tmp_path / "open.yaml"
    world.write_text(f"buffer: 5.0\nobstacles: []\norigin: {{lat: {ORIGIN[0]}, lon: {ORIGIN[1]}, alt: {ORIGIN[2]}}}\n")
    gcs, cmd, sitl, daemon = launch(world)
    try:
        # Be one of skylane's peers before the fence exists (it tells its peers once).
        join(gcs, cmd)
        upload_fence(gcs, ZONE)
        # skylane tells its peers once it has the fence (the command link is one).
        deadline, told = time.monotonic() + 30, False
        while time.monotonic() < deadline and not told:
            cmd.mav.heartbeat_send(M.MAV_TYPE_GCS, M.MAV_AUTOPILOT_INVALID, 0, 0, 0)
            t = cmd.recv_match(type="STATUSTEXT", blocking=True, timeout=1)
            told = t is not None and "geofence 1 excl" in t.text
        assert told, "skylane never reported the fence"
        ack = reposition(cmd, (300.0, 0.0, 30.0))
        assert ack is not None and ack.result == M.MAV_RESULT_DENIED, ack
        ack = reposition(cmd, GOAL)
        assert ack is not None and ack.result == M.MAV_RESULT_ACCEPTED, ack
        closest, breached, deadline = math.inf, [], time.monotonic() + 90
        while time.monotonic() < deadline:
            m = gcs.recv_match(type="GLOBAL_POSITION_INT", blocking=True, timeout=1)
            if m is None:
                continue
            p = to_world(m.lat * 1e-7, m.lon * 1e-7, m.alt * 1e-3)
            if inside(p, ZONE):
                breached.append(p)
            closest = min(closest, math.dist(p, GOAL))
            if closest < 1.5 and math.hypot(m.vx, m.vy, m.vz) < 30:
                break
        assert not breached, breached[:3]
        assert closest < 1.5, f"goal not reached (closest {closest:.1f} m)"
    finally:
        sitl_err = stop(daemon, sitl)
    assert ", 0 collisions" in sitl_err, sitl_err[-500:]
    assert ", 0 fence breaches" in sitl_err, sitl_err[-500:]


# A wall 20 m thick, 400 m wide and 40 m tall across the way: the plan goes over it (buffered
# top 45 m) unless a ceiling keeps it lower.
WALL = (290.0, -200.0, 0.0, 310.0, 200.0, 40.0)
CEILING_ABOVE_HOME = 40.0
EKF_UP = EKF[2] - ORIGIN[2]  # home (the EKF origin) is 3 m above world z 0


def test_a_ceiling_set_by_a_gcs_is_flown_under_and_a_goal_above_it_denied(tmp_path):
    """PX4's GF_MAX_VER_DIST set by a ground station with PARAM_SET: the autopilot tells every
    peer the new value, skylane takes it as a ceiling 40 m above home (the EKF origin, world
    z 3), flies around the wall instead of over it and refuses a goal above the ceiling."""
    world = tmp_path / "wall.yaml"
    world.write_text(f"buffer: 5.0\nobstacles:\n  - [{', '.join(map(str, WALL))}]\n"
                     f"origin: {{lat: {ORIGIN[0]}, lon: {ORIGIN[1]}, alt: {ORIGIN[2]}}}\n")
    ceiling = EKF_UP + CEILING_ABOVE_HOME
    gcs, cmd, sitl, daemon = launch(world)
    try:
        join(gcs, cmd)
        # As a ground station does: PARAM_SET again until the autopilot's PARAM_VALUE comes
        # (a datagram can be lost; the parameter protocol retries).
        deadline, echo = time.monotonic() + 20, None
        while time.monotonic() < deadline and echo is None:
            gcs.mav.param_set_send(1, 1, b"GF_MAX_VER_DIST", CEILING_ABOVE_HOME, M.MAV_PARAM_TYPE_REAL32)
            end = time.monotonic() + 1.0
            while time.monotonic() < end and echo is None:
                m = gcs.recv_match(type="PARAM_VALUE", blocking=True, timeout=0.2)
                if m is not None and m.param_id == "GF_MAX_VER_DIST":
                    echo = m
        assert echo is not None, "the autopilot never echoed the PARAM_SET"
        assert echo.param_value == CEILING_ABOVE_HOME, echo
        deadline, told = time.monotonic() + 30, None
        while time.monotonic() < deadline and told is None:
            cmd.mav.heartbeat_send(M.MAV_TYPE_GCS, M.MAV_AUTOPILOT_INVALID, 0, 0, 0)
            t = cmd.recv_match(type="STATUSTEXT", blocking=True, timeout=1)
            told = t.text if t is not None and "ceil" in t.text else None
        assert told is not None, "skylane never reported the ceiling"
        assert f"ceil {ceiling:.0f}" in told, told
        ack = reposition(cmd, (600.0, 0.0, ceiling + 5.0))
        assert ack is not None and ack.result == M.MAV_RESULT_DENIED, ack
        ack = reposition(cmd, GOAL)
        assert ack is not None and ack.result == M.MAV_RESULT_ACCEPTED, ack
        closest, top, deadline = math.inf, 0.0, time.monotonic() + 120
        while time.monotonic() < deadline:
            m = gcs.recv_match(type="GLOBAL_POSITION_INT", blocking=True, timeout=1)
            if m is None:
                continue
            p = to_world(m.lat * 1e-7, m.lon * 1e-7, m.alt * 1e-3)
            top = max(top, p[2])
            closest = min(closest, math.dist(p, GOAL))
            if closest < 1.5 and math.hypot(m.vx, m.vy, m.vz) < 30:
                break
        assert closest < 1.5, f"goal not reached (closest {closest:.1f} m)"
        # Over the wall would be at least its buffered top, 45 m.
        assert top <= ceiling - 2.0, f"flew up to z {top:.1f} under a ceiling at {ceiling}"
    finally:
        sitl_err = stop(daemon, sitl)
    assert ", 0 collisions" in sitl_err, sitl_err[-500:]
    assert ", 0 fence breaches" in sitl_err, sitl_err[-500:]

"""skylane-sitl's geofence, driven by pymavlink as a ground station would: the mission protocol
with mission_type FENCE (upload, download, the fence id in MISSION_CURRENT), the breach judge in
the exit summary, and --fence FILE."""

import math
import subprocess

from pymavlink import mavutil

from conftest import SITL

M = mavutil.mavlink
FENCE = M.MAV_MISSION_TYPE_FENCE
LAT0, LON0 = 47.397742, 8.545594  # the SITL's default world origin
R_EARTH = 6371000.0


def e7(north, east):
    """lat, lon (degE7) of world point (north, east) metres, close enough for a square."""
    lat = LAT0 + math.degrees(north / R_EARTH)
    lon = LON0 + math.degrees(east / (R_EARTH * math.cos(math.radians(LAT0))))
    return round(lat * 1e7), round(lon * 1e7)


def square(x0, x1, y0, y1):
    return [e7(n, e) for n, e in [(x0, y0), (x1, y0), (x1, y1), (x0, y1)]]


def ext_u32(m, name, offset):
    """A MAVLink 2 extension field: decoded if this pymavlink knows it, else read off the wire
    (payload at byte 10 of an unsigned frame; trailing zeros are truncated)."""
    if hasattr(m, name):
        return getattr(m, name)
    payload = bytes(m.get_msgbuf()[10:-2]) + bytes(16)
    return int.from_bytes(payload[offset : offset + 4], "little")


def fence_id(m):
    return ext_u32(m, "fence_id", 10)  # MISSION_CURRENT: seq, total, state, mode, mission_id


def opaque_id(m):
    return ext_u32(m, "opaque_id", 4)  # MISSION_ACK and MISSION_COUNT: 4 one-byte fields first


def upload(s, vertices, cmd=M.MAV_CMD_NAV_FENCE_POLYGON_VERTEX_EXCLUSION):
    """Uploads one polygon; returns the MISSION_ACK."""
    s.mav.mav.mission_count_send(1, 1, len(vertices), FENCE)
    while True:
        m = s.recv(["MISSION_REQUEST_INT", "MISSION_ACK"], cond=lambda m: m.mission_type == FENCE)
        if m.get_type() == "MISSION_ACK":
            return m
        x, y = vertices[m.seq]
        s.mav.mav.mission_item_int_send(
            1, 1, m.seq, M.MAV_FRAME_GLOBAL, cmd, 0, 0, len(vertices), 0, 0, 0, x, y, 0, FENCE
        )


def download(s):
    s.mav.mav.mission_request_list_send(1, 1, FENCE)
    n = s.recv("MISSION_COUNT", cond=lambda m: m.mission_type == FENCE).count
    items = []
    for seq in range(n):
        s.mav.mav.mission_request_int_send(1, 1, seq, FENCE)
        items.append(s.recv("MISSION_ITEM_INT", cond=lambda m, k=seq: m.seq == k and m.mission_type == FENCE))
    s.mav.mav.mission_ack_send(1, 1, M.MAV_MISSION_ACCEPTED, FENCE)
    return items


def fly_north_through(s, past_x):
    """Accelerates north until past `past_x`; returns the STATUSTEXTs seen on the way."""
    s.arm_offboard()
    texts = []
    for _ in range(2000):
        s.accel(3.0, 0, 0)
        m = s.recv(["LOCAL_POSITION_NED", "STATUSTEXT"])
        if m.get_type() == "STATUSTEXT":
            texts.append((m.severity, m.text))
        elif m.x > past_x:
            return texts
    raise AssertionError(f"never past x = {past_x}")


def summary(s):
    s.proc.terminate()
    assert s.proc.wait(timeout=10) == 0
    return s.proc.stderr.read()


def test_a_gcs_uploads_a_fence_downloads_it_and_the_flight_through_it_is_one_breach(sitl):
    s = sitl("--start", "0,0,20", "--time-scale", "4")
    assert fence_id(s.recv("MISSION_CURRENT")) == 0
    vertices = square(30, 50, -10, 10)
    ack = upload(s, vertices)
    assert ack.type == M.MAV_MISSION_ACCEPTED, ack
    assert opaque_id(ack) != 0
    back = download(s)
    assert [(m.x, m.y) for m in back] == vertices
    assert {m.command for m in back} == {M.MAV_CMD_NAV_FENCE_POLYGON_VERTEX_EXCLUSION}
    assert {m.param1 for m in back} == {4.0}
    assert fence_id(s.recv("MISSION_CURRENT", cond=lambda m: fence_id(m) != 0)) == opaque_id(ack)
    # Flying through the square is one breach (entered once), and the vehicle flies on.
    texts = fly_north_through(s, 70.0)
    assert (M.MAV_SEVERITY_CRITICAL, "Geofence breach") in texts, texts
    assert sum(t == "Geofence breach" for _, t in texts) == 1, texts
    out = summary(s)
    assert ", 0 collisions, 1 fence breaches" in out, out


def test_a_bad_fence_upload_is_refused_and_count_0_clears(sitl):
    s = sitl("--time-scale", "4")
    ack = upload(s, square(30, 50, -10, 10)[:2])  # 2 vertices
    assert ack.type == M.MAV_MISSION_INVALID_PARAM1, ack
    assert download(s) == []
    assert upload(s, square(30, 50, -10, 10)).type == M.MAV_MISSION_ACCEPTED
    assert len(download(s)) == 4
    s.mav.mav.mission_count_send(1, 1, 0, FENCE)
    assert s.recv("MISSION_ACK", cond=lambda m: m.mission_type == FENCE).type == M.MAV_MISSION_ACCEPTED
    assert download(s) == []


def test_a_fence_file_is_held_from_the_start(sitl, tmp_path):
    lat, lon = e7(40, 0)
    path = tmp_path / "fence.yaml"
    path.write_text(f"exclusion_circles: [{{lat: {lat / 1e7}, lon: {lon / 1e7}, radius: 8}}]\n")
    s = sitl("--start", "0,0,20", "--time-scale", "4", "--fence", str(path))
    items = download(s)
    assert len(items) == 1 and items[0].command == M.MAV_CMD_NAV_FENCE_CIRCLE_EXCLUSION
    assert (items[0].x, items[0].y, items[0].param1) == (lat, lon, 8.0)
    texts = fly_north_through(s, 60.0)
    assert (M.MAV_SEVERITY_CRITICAL, "Geofence breach") in texts, texts
    out = summary(s)
    assert ", 0 collisions, 1 fence breaches" in out, out


def test_ardupilot_reports_no_fence_id(sitl):
    s = sitl("--autopilot", "ardupilot", "--time-scale", "4")
    # ArduPilot streams nothing until asked: ask for everything at 2 Hz.
    s.mav.mav.request_data_stream_send(1, 1, M.MAV_DATA_STREAM_ALL, 2, 1)
    ack = upload(s, square(30, 50, -10, 10))
    assert ack.type == M.MAV_MISSION_ACCEPTED and opaque_id(ack) == 0
    assert len(download(s)) == 4
    assert fence_id(s.recv("MISSION_CURRENT")) == 0


def test_a_bad_fence_file_is_refused_naming_file_and_item(tmp_path):
    path = tmp_path / "fence.yaml"
    path.write_text("exclusion_polygons: [[[47.39, 8.54], [47.39, 8.55]]]\n")
    r = subprocess.run([str(SITL), "--fence", str(path), "--duration", "1"], capture_output=True, text=True, timeout=20)
    assert r.returncode == 1, r
    assert str(path) in r.stderr and "exclusion_polygons[0] has 2 vertices" in r.stderr, r.stderr

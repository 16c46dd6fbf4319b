"""skylane-sitl's mission server and LAND, driven by pymavlink as a ground station would: a
mission built with mavwp is uploaded (mission_type MISSION) to each personality and downloads
back as that stack sends it (PX4 `format_mavlink_mission_item`: its int frames, `current` from
its current item; ArduPilot `mission_cmd_to_mavlink_int`: frames 0/3, RTL without a location,
autocontinue 1, item 0 home), a stray item is refused with MAV_MISSION_ERROR, MISSION_CURRENT
follows the mission (PX4's mission_id changes with a second upload), and MAV_CMD_NAV_LAND or
SET_MODE lands and disarms."""

import pytest
from pymavlink import mavutil, mavwp

from test_sitl_fence import e7, ext_u32, opaque_id

M = mavutil.mavlink
MISSION = M.MAV_MISSION_TYPE_MISSION
REL = M.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT
HOME = (473977420, 85455940, 488.0)  # the SITL's default origin, degE7 and metres AMSL


def mission_id(m):
    return ext_u32(m, "mission_id", 6)  # MISSION_CURRENT: seq, total, state, mode, mission_id


def loader(north):
    """Take-off, two waypoints `north` and 2 * `north` metres north, RTL: a QGC-style mission."""
    wp = mavwp.MAVWPLoader()
    items = [
        (M.MAV_CMD_NAV_TAKEOFF, REL, (0, 0), 15),
        (M.MAV_CMD_NAV_WAYPOINT, REL, (north, 0), 15),
        (M.MAV_CMD_NAV_WAYPOINT, REL, (2 * north, 10), 20),
        (M.MAV_CMD_NAV_RETURN_TO_LAUNCH, M.MAV_FRAME_MISSION, None, 0),
    ]
    for seq, (cmd, frame, at, z) in enumerate(items):
        x, y = e7(*at) if at else (0, 0)
        current = 1 if seq == 0 else 0
        wp.add(M.MAVLink_mission_item_int_message(1, 1, seq, frame, cmd, current, 1, 0, 0, 0, 0, x, y, z, MISSION))
    return wp


def upload(s, wp):
    s.mav.mav.mission_count_send(1, 1, wp.count(), MISSION)
    while True:
        m = s.recv(["MISSION_REQUEST_INT", "MISSION_ACK"], cond=lambda m: m.mission_type == MISSION)
        if m.get_type() == "MISSION_ACK":
            return m
        s.mav.mav.send(wp.wp(m.seq))


def download(s):
    s.mav.mav.mission_request_list_send(1, 1, MISSION)
    n = s.recv("MISSION_COUNT", cond=lambda m: m.mission_type == MISSION).count
    items = []
    for seq in range(n):
        s.mav.mav.mission_request_int_send(1, 1, seq, MISSION)
        items.append(s.recv("MISSION_ITEM_INT", cond=lambda m, k=seq: m.seq == k and m.mission_type == MISSION))
    s.mav.mav.mission_ack_send(1, 1, M.MAV_MISSION_ACCEPTED, MISSION)
    return items


def numbers(m):
    return (m.command, m.frame, m.x, m.y, round(m.z, 3), m.param1, m.param2, m.param3, m.param4)


def as_sent(stack, m):
    """Uploaded item `m` (params 0) as `stack` sends it back in a download."""
    if stack == "px4":  # GLOBAL_RELATIVE_ALT_INT and MISSION frames come back as they went
        return numbers(m)
    if m.command == M.MAV_CMD_NAV_RETURN_TO_LAUNCH:  # not `stored_in_location`: frame 0, no point
        return (m.command, M.MAV_FRAME_GLOBAL, 0, 0, 0.0, 0, 0, 0, 0)
    return (m.command, M.MAV_FRAME_GLOBAL_RELATIVE_ALT, m.x, m.y, round(m.z, 3), 0, 0, 0, 0)


def start(sitl, stack, *args):
    s = sitl("--autopilot", stack, "--time-scale", "8", *args)
    if stack == "ardupilot":  # streams only once asked (SRn_ rates 0)
        s.mav.mav.request_data_stream_send(1, 1, M.MAV_DATA_STREAM_ALL, 10, 1)
        # EXTENDED_SYS_STATE is in none of its groups: asked by interval (1 Hz).
        assert s.command(M.MAV_CMD_SET_MESSAGE_INTERVAL, 245, 1e6).result == M.MAV_RESULT_ACCEPTED
    return s


@pytest.mark.parametrize("stack", ["px4", "ardupilot"])
def test_a_gcs_uploads_a_mavwp_mission_downloads_it_back_and_sees_mission_current(sitl, stack):
    s = start(sitl, stack)
    wp = loader(60)
    ack = upload(s, wp)
    assert ack.type == M.MAV_MISSION_ACCEPTED
    back = download(s)
    assert len(back) == wp.count()
    first = 1 if stack == "ardupilot" else 0
    if stack == "ardupilot":
        home = back[0]
        assert (home.command, home.frame, home.x, home.y, home.z) == (M.MAV_CMD_NAV_WAYPOINT, 0, *HOME)
    for seq in range(first, wp.count()):
        assert numbers(back[seq]) == as_sent(stack, wp.wp(seq)), seq
    assert [m.autocontinue for m in back] == [1] * wp.count()
    # PX4: `current` marks its current item (item 0, uploaded as current); ArduPilot: never.
    assert [m.current for m in back] == ([1, 0, 0, 0] if stack == "px4" else [0] * wp.count())
    # An item with no upload in progress: MAV_MISSION_ERROR.
    s.mav.mav.send(M.MAVLink_mission_item_int_message(1, 1, 2, REL, M.MAV_CMD_NAV_WAYPOINT, 0, 1, 0, 0, 0, 0, 0, 0, 5, MISSION))
    stray = s.recv("MISSION_ACK", cond=lambda m: m.mission_type == MISSION)
    assert stray.type == M.MAV_MISSION_ERROR
    total = 4 if stack == "px4" else 3  # ArduPilot does not count home
    current = s.recv("MISSION_CURRENT", cond=lambda m: m.total == total)
    if stack == "px4":
        assert opaque_id(ack) != 0 and mission_id(current) == opaque_id(ack)
        second = upload(s, loader(80))
        assert opaque_id(second) not in (0, opaque_id(ack))
        s.recv("MISSION_CURRENT", cond=lambda m: mission_id(m) == opaque_id(second))
    else:
        assert opaque_id(ack) == 0 and mission_id(current) == 0
    ack = s.command(M.MAV_CMD_DO_SET_MISSION_CURRENT, 2)
    assert ack.result == M.MAV_RESULT_ACCEPTED
    s.recv("MISSION_CURRENT", cond=lambda m: m.seq == 2)


@pytest.mark.parametrize("stack", ["px4", "ardupilot"])
def test_nav_land_or_set_mode_lands_and_disarms(sitl, stack):
    s = start(sitl, stack, "--start", "0,0,8")
    assert s.command(M.MAV_CMD_COMPONENT_ARM_DISARM, 1).result == M.MAV_RESULT_ACCEPTED
    if stack == "px4":
        assert s.command(M.MAV_CMD_NAV_LAND).result == M.MAV_RESULT_ACCEPTED
        land = (4 << 16) | (6 << 24)
    else:
        s.mav.mav.set_mode_send(1, M.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED, 9)
        land = 9
    s.recv("HEARTBEAT", cond=lambda m: m.custom_mode == land)
    s.recv("EXTENDED_SYS_STATE", cond=lambda m: m.landed_state == M.MAV_LANDED_STATE_LANDING)
    s.recv("EXTENDED_SYS_STATE", timeout=20, cond=lambda m: m.landed_state == M.MAV_LANDED_STATE_ON_GROUND)
    s.recv("HEARTBEAT", timeout=10, cond=lambda m: not m.base_mode & M.MAV_MODE_FLAG_SAFETY_ARMED)
    assert any(text.startswith("Landed: disarmed") for _, text in s.texts), s.texts


PLAN = """{"fileType":"Plan","groundStation":"QGroundControl","version":1,
  "geoFence":{"circles":[],"polygons":[],"version":2},"rallyPoints":{"points":[],"version":2},
  "mission":{"version":2,"firmwareType":12,"vehicleType":2,"plannedHomePosition":[47.397742,8.545594,488],
    "items":[
      {"type":"SimpleItem","command":22,"frame":3,"autoContinue":true,"doJumpId":1,"params":[0,0,0,null,47.397742,8.545594,15]},
      {"type":"SimpleItem","command":16,"frame":3,"autoContinue":true,"doJumpId":2,"params":[0,0,0,null,47.3982,8.5456,20]},
      {"type":"SimpleItem","command":20,"frame":2,"autoContinue":true,"doJumpId":3,"params":[0,0,0,0,0,0,0]}
    ]}}"""


def test_a_mission_file_given_at_the_start_is_served(sitl, tmp_path):
    path = tmp_path / "start.plan"
    path.write_text(PLAN)
    s = start(sitl, "px4", "--mission", str(path))
    back = download(s)
    assert [m.command for m in back] == [22, 16, 20]
    # The file's frame 3 comes back as PX4 reports it in int mode: GLOBAL_RELATIVE_ALT_INT.
    assert (back[1].x, back[1].y, back[1].frame) == (473982000, 85456000, REL)
    s.recv("MISSION_CURRENT", cond=lambda m: m.total == 3 and mission_id(m) != 0)

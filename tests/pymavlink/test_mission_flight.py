"""skylane flies the autopilot's own mission, on PX4 and on ArduCopter (from the ground): a
pymavlink ground station uploads a QGC-style mission to the SITL (take-off, four waypoints in
GLOBAL_RELATIVE_ALT_INT whose straight legs cross buildings, RTL; ArduPilot's item 0 is home),
then `skylane run --mission autopilot --auto-engage` downloads it and flies every item in order
around the buildings: each waypoint passed within 2 m, MISSION_ITEM_REACHED for each, home
reached, the stack's LAND (landed, disarmed), 0 collisions. A second flight is paused by the
pilot (Hold / LOITER) and resumed at the same item by selecting OFFBOARD / GUIDED again. A
mission with a waypoint inside a building is refused at download with the item number and
nothing is flown."""

import math
import subprocess
import time

import pytest
from pymavlink import mavutil

from city import stop
from conftest import ARDU_GUIDED, ARDU_LOITER, PX4_HOLD, PX4_OFFBOARD, ROOT, SITL, free_port
from test_sitl_fence import e7

SKYLANE = ROOT / "target" / "release" / "skylane"
M = mavutil.mavlink
MISSION = M.MAV_MISSION_TYPE_MISSION
REL = M.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT
SCALE = "12"

# Four towers, each across one straight leg (taller than the flight: flown around).
WORLD = """buffer: 2.0
obstacles:
  - [18, -8, 0, 26, 8, 40]
  - [34, 18, 0, 50, 26, 40]
  - [18, 42, 0, 26, 58, 40]
  - [-8, 34, 0, 8, 40, 40]
"""
ALT = 8.0
WAYPOINTS = [(45.0, 0.0), (45.0, 45.0), (0.0, 50.0), (0.0, 25.0)]
STACKS = {
    "px4": ((1, 4, 3), PX4_HOLD, (1, 6, 0), PX4_OFFBOARD),
    "ardupilot": ((1, ARDU_LOITER, 0), ARDU_LOITER, (1, ARDU_GUIDED, 0), ARDU_GUIDED),
}


def item(seq, cmd, frame, at, z):
    x, y = e7(*at) if at else (0, 0)
    return M.MAVLink_mission_item_int_message(1, 1, seq, frame, cmd, 0, 1, 0, 0, 0, 0, x, y, z, MISSION)


def mission(stack, waypoints):
    """Take-off, the waypoints, RTL; on ArduPilot after a home item 0 (as QGC and Mission
    Planner upload it)."""
    items = [(M.MAV_CMD_NAV_TAKEOFF, REL, None, ALT)]
    items += [(M.MAV_CMD_NAV_WAYPOINT, REL, w, ALT) for w in waypoints]
    items += [(M.MAV_CMD_NAV_RETURN_TO_LAUNCH, M.MAV_FRAME_MISSION, None, 0)]
    if stack == "ardupilot":
        items.insert(0, (M.MAV_CMD_NAV_WAYPOINT, M.MAV_FRAME_GLOBAL, (0.0, 0.0), 488.0))
    return [item(seq, *it) for seq, it in enumerate(items)]


def upload(gcs, items):
    gcs.mav.mission_count_send(1, 1, len(items), MISSION)
    deadline = time.monotonic() + 10
    while time.monotonic() < deadline:
        m = gcs.recv_match(type=["MISSION_REQUEST_INT", "MISSION_REQUEST", "MISSION_ACK"], blocking=True, timeout=0.5)
        if m is None or m.mission_type != MISSION:
            continue
        if m.get_type() == "MISSION_ACK":
            assert m.type == M.MAV_MISSION_ACCEPTED, m
            return
        gcs.mav.send(items[m.seq])
    raise AssertionError("upload not acknowledged")


class Flight:
    """The SITL (with a GCS beside it) and the daemon, and what both say."""

    def __init__(self, tmp_path, stack):
        world = tmp_path / "world.yaml"
        world.write_text(WORLD)
        daemon_port, self.cmd_port, gcs_port = free_port(), free_port(), free_port()
        self.gcs = mavutil.mavlink_connection(f"udpin:127.0.0.1:{gcs_port}", source_system=255)
        self.cmd = mavutil.mavlink_connection(f"udpout:127.0.0.1:{self.cmd_port}", source_system=255,
                                              source_component=190)
        self.sitl = subprocess.Popen(
            [str(SITL), "--world", str(world), "--start", "0,0,0", "--time-scale", SCALE, "--autopilot", stack,
             "--mavlink", f"udpout:127.0.0.1:{daemon_port}", "--mavlink", f"udpout:127.0.0.1:{gcs_port}"],
            stderr=subprocess.PIPE, text=True)
        self.gcs.wait_heartbeat(timeout=10)
        if stack == "ardupilot":  # streams only once asked (SRn_ rates 0)
            self.gcs.mav.request_data_stream_send(1, 1, M.MAV_DATA_STREAM_ALL, 10, 1)
        self.world, self.daemon_port, self.tmp = world, daemon_port, tmp_path
        self.positions, self.reached, self.texts, self.modes, self.armed = [], [], [], [], []
        self.daemon = None

    def run_daemon(self):
        self.log = self.tmp / "skylane.log"
        self.daemon = subprocess.Popen(
            [str(SKYLANE), "run", "--world", str(self.world), "--mavlink", f"udpin:127.0.0.1:{self.daemon_port}",
             "--mavlink", f"udpin:127.0.0.1:{self.cmd_port}", "--mission", "autopilot", "--auto-engage",
             "--time-scale", SCALE],
            stderr=self.log.open("w"))
        # Known to the daemon before the mission starts: a udpin link learns its peer from
        # its first datagram, and what it said before (the take-off's MISSION_ITEM_REACHED,
        # a second in at x12) would reach nobody.
        deadline = time.monotonic() + 10
        while time.monotonic() < deadline:
            self.cmd.mav.heartbeat_send(M.MAV_TYPE_GCS, M.MAV_AUTOPILOT_INVALID, 0, 0, 0)
            m = self.cmd.recv_match(blocking=True, timeout=0.1)
            if m is not None and m.get_srcComponent() == 191:
                self.note(self.cmd, m)
                return
        raise AssertionError("the daemon never answered on the ground-station link")

    def pump(self, until, wall_s):
        """Reads both links until `until(self)` or `wall_s` wall seconds; True if it held."""
        deadline = time.monotonic() + wall_s
        beat = 0.0
        while time.monotonic() < deadline:
            if time.monotonic() - beat > 1.0:
                beat = time.monotonic()
                self.cmd.mav.heartbeat_send(M.MAV_TYPE_GCS, M.MAV_AUTOPILOT_INVALID, 0, 0, 0)
            got = False
            for link in (self.gcs, self.cmd):
                m = link.recv_match(blocking=False)
                while m is not None:
                    got = True
                    self.note(link, m)
                    m = link.recv_match(blocking=False)
            if until(self):
                return True
            if not got:
                time.sleep(0.005)
        return False

    def note(self, link, m):
        kind = m.get_type()
        if link is self.gcs and m.get_srcSystem() == 1:
            if kind == "LOCAL_POSITION_NED":
                self.positions.append((m.x, m.y, -m.z))
            elif kind == "HEARTBEAT":
                self.modes.append(m.custom_mode)
                self.armed.append(bool(m.base_mode & M.MAV_MODE_FLAG_SAFETY_ARMED))
        if link is self.cmd and m.get_srcComponent() == 191:
            if kind == "MISSION_ITEM_REACHED":
                if not self.reached or self.reached[-1] != m.seq:
                    self.reached.append(m.seq)
            elif kind == "STATUSTEXT":
                self.texts.append(m.text)

    def set_mode(self, params, shown, wall_s=10):
        deadline = time.monotonic() + wall_s
        while not (self.modes and self.modes[-1] == shown):
            assert time.monotonic() < deadline, f"mode {shown} not taken"
            self.gcs.mav.command_long_send(1, 1, M.MAV_CMD_DO_SET_MODE, 0, *params, 0, 0, 0, 0)
            self.pump(lambda f: False, 0.3)

    def landed(self):
        return len(self.armed) > 3 and any(self.armed) and not any(self.armed[-2:])

    def close(self):
        if self.daemon is None:
            self.sitl.terminate()
            return self.sitl.communicate(timeout=5)[1]
        return stop(self.daemon, self.sitl)


def nearest(positions, p):
    return min(math.dist(q, p) for q in positions)


def check_flown(f, stack, err):
    journal = f.log.read_text()
    assert ", 0 collisions" in err, err[-500:]
    first = 1 if stack == "ardupilot" else 0
    seqs = list(range(first, first + 6))
    assert f.reached == seqs, (f.reached, f.texts, journal[-2000:])
    for w in WAYPOINTS:
        assert nearest(f.positions, (*w, ALT)) < 2.0, (w, nearest(f.positions, (*w, ALT)))
    assert nearest(f.positions, (0.0, 0.0, ALT + 7.0)) < 2.0, "home (RTL at RTL_ALT 15 m) not reached"
    assert "mission 6 items: 4 waypoints flown by skylane, 1 take-off, 1 RTL" in journal, journal[-3000:]
    assert "skylane: waypoint 3/4 reached" in f.texts, f.texts
    assert "commanding the autopilot's LAND" in journal
    return journal


@pytest.mark.parametrize("stack", STACKS)
def test_the_autopilots_mission_is_flown_item_by_item_around_the_buildings_then_lands(tmp_path, stack):
    t0 = time.monotonic()
    f = Flight(tmp_path, stack)
    try:
        upload(f.gcs, mission(stack, WAYPOINTS))
        f.run_daemon()
        assert f.pump(lambda f: f.landed(), 90), (f.reached, f.texts[-10:])
    finally:
        err = f.close()
    check_flown(f, stack, err)
    print(f"\n{stack}: mission flown in {time.monotonic() - t0:.1f} wall s")


@pytest.mark.parametrize("stack", STACKS)
def test_a_pilots_hold_pauses_the_mission_and_selecting_the_mode_again_resumes_the_same_item(tmp_path, stack):
    pilot, shown, back, control = STACKS[stack]
    t0 = time.monotonic()
    f = Flight(tmp_path, stack)
    first = 1 if stack == "ardupilot" else 0
    try:
        upload(f.gcs, mission(stack, WAYPOINTS))
        f.run_daemon()
        # On the way to the second waypoint (item first + 2): the pilot holds.
        assert f.pump(lambda f: first + 1 in f.reached, 60), (f.reached, f.texts[-10:])
        f.set_mode(pilot, shown)
        paused_at = len(f.reached)
        f.pump(lambda f: False, 1.5)
        assert len(f.reached) == paused_at, f"items done while paused: {f.reached}"
        f.set_mode(back, control)
        assert f.pump(lambda f: f.landed(), 90), (f.reached, f.texts[-10:])
    finally:
        err = f.close()
    journal = check_flown(f, stack, err)
    assert f"mission paused at item {first + 2}" in journal, journal[-3000:]
    assert f"mission resumed at item {first + 2}" in journal, journal[-3000:]
    print(f"\n{stack}: paused and resumed in {time.monotonic() - t0:.1f} wall s")


@pytest.mark.parametrize("stack", STACKS)
def test_a_mission_with_a_waypoint_inside_a_building_is_refused_at_download_and_nothing_flies(tmp_path, stack):
    t0 = time.monotonic()
    f = Flight(tmp_path, stack)
    inside = [WAYPOINTS[0], (42.0, 22.0), *WAYPOINTS[2:]]  # in the second tower
    bad = (1 if stack == "ardupilot" else 0) + 2
    try:
        upload(f.gcs, mission(stack, inside))
        f.run_daemon()
        # Said at the refusal, then by the waits reporter every 10 s.
        said = (f"skylane: mission refused: item {bad} in a building", f"item {bad} refused")
        assert f.pump(lambda f: any(s in t for t in f.texts for s in said), 20), f.texts
        f.pump(lambda f: False, 1.0)
    finally:
        err = f.close()
    journal = f.log.read_text()
    assert f"mission refused: item {bad} waypoint" in journal, journal[-2000:]
    assert not any(f.armed), "armed"
    assert max(p[2] for p in f.positions) < 0.5, "it flew"
    assert not f.reached
    print(f"\n{stack}: refused in {time.monotonic() - t0:.1f} wall s")

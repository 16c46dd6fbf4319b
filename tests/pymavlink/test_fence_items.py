"""Fence items skylane could once not read (issue 25 item 1), served by an ArduPilot-personality
SITL from `--fence FILE` as current ArduPilot serves them: a home circle (5005,
MAV_CMD_NAV_FENCE_HOME_CIRCLE_INCLUSION: param1 the radius, x = y = 0) which the `mavlink`
crate's dialects lack, and an item of a command no dialect has (the SITL's `unknown_items`, a
test aid). An ArduCopter on the ground; skylane with `--auto-engage` and a goal beyond an
exclusion polygon lying across the way. The judges: the vehicle's true positions as a ground
station on the SITL's second link hears them (GLOBAL_POSITION_INT, projected by test_anchor's
reading of the world plane), its HEARTBEATs (armed? GUIDED?), and the STATUSTEXTs skylane sends
its peers on a command link."""

import math
import os
import subprocess
import threading
import time
from datetime import datetime

from pymavlink import mavutil

from city import stop
from conftest import ARDU_GUIDED, SITL, free_port
from test_anchor import ORIGIN, SKYLANE, to_earth, to_world
from test_fence import inside, join, reposition

M = mavutil.mavlink
SCALE = 8  # simulated seconds per wall second, both processes
# An exclusion block across the line from the start to the goal, inside a home circle.
ZONE = [(90.0, -80.0), (130.0, -80.0), (130.0, 80.0), (90.0, 80.0)]
RADIUS = 250.0  # the home circle's, around home (the world's origin: no --ekf-origin)
START, GOAL = (0.0, 0.0, 0.0), (200.0, 0.0, 20.0)
SAY_EVERY_S = 10.0  # daemon/fence/mod.rs: simulated seconds between "holding" texts


class Journal:
    """The daemon's journal (its stderr), read as it comes by a thread, so that a test can wait
    for a line instead of sleeping."""

    def __init__(self, daemon):
        self.lines, self.cond = [], threading.Condition()
        self.thread = threading.Thread(target=self._read, args=(daemon.stderr,), daemon=True)
        self.thread.start()

    def _read(self, f):
        for line in f:
            with self.cond:
                self.lines.append(line)
                self.cond.notify_all()

    def wait_for(self, text, seconds):
        """Waits (at most `seconds`) for a line containing `text`; whether one came."""
        deadline = time.monotonic() + seconds
        with self.cond:
            while not any(text in line for line in self.lines):
                left = deadline - time.monotonic()
                if left <= 0:
                    return False
                self.cond.wait(left)
        return True

    def text(self):
        """Everything, once the daemon has exited (its stderr closed)."""
        self.thread.join(timeout=10)
        with self.cond:
            return "".join(self.lines)

    def simulated_times(self, text):
        """The daemon's simulated time (s) of each line containing `text`: its timestamp (the
        daemon's wall clock, RFC 3339) times SCALE, which is the daemon's own clock
        (`Clock::now`), not the test's reading of when the line arrived."""
        with self.cond:
            stamps = [line.split()[0] for line in self.lines if text in line]
        return [datetime.fromisoformat(s).timestamp() * SCALE for s in stamps]


def fence_file(path, unknown):
    """The SITL's fence: the polygon, the home circle and, if `unknown`, an item of command 5999."""
    corners = ", ".join(f"[{lat:.7f}, {lon:.7f}]" for lat, lon, _ in (to_earth(x, y, 0.0) for x, y in ZONE))
    text = f"exclusion_polygons: [[{corners}]]\nhome_circle: {{radius: {RADIUS}}}\n"
    if unknown:
        text += "unknown_items: [{command: 5999}]\n"
    path.write_text(text)
    return path


def launch(tmp_path, unknown, policy=None):
    world = tmp_path / "open.yaml"
    world.write_text(f"buffer: 5.0\nobstacles: []\norigin: {{lat: {ORIGIN[0]}, lon: {ORIGIN[1]}, alt: {ORIGIN[2]}}}\n")
    fence = fence_file(tmp_path / "fence.yaml", unknown)
    daemon_port, gcs_port, cmd_port = free_port(), free_port(), free_port()
    gcs = mavutil.mavlink_connection(f"udpin:127.0.0.1:{gcs_port}", source_system=255)
    sitl = subprocess.Popen(
        [str(SITL), "--world", str(world), "--start", ",".join(map(str, START)), "--time-scale", str(SCALE),
         "--autopilot", "ardupilot", "--fence", str(fence),
         "--mavlink", f"udpout:127.0.0.1:{daemon_port}", "--mavlink", f"udpout:127.0.0.1:{gcs_port}"],
        stderr=subprocess.PIPE, text=True)
    argv = [str(SKYLANE), "run", "--world", str(world), "--mavlink", f"udpin:127.0.0.1:{daemon_port}",
            "--mavlink", f"udpin:127.0.0.1:{cmd_port}", "--goal", ",".join(map(str, GOAL)),
            "--auto-engage", "--time-scale", str(SCALE)]
    if policy is not None:
        cfg = tmp_path / "skylane.yaml"
        cfg.write_text(f"mavlink:\n  fence: {policy}\n")
        argv += ["--config", str(cfg)]
    daemon = subprocess.Popen(argv, stderr=subprocess.PIPE, text=True, env={**os.environ, "RUST_LOG": "info"})
    daemon.journal = Journal(daemon)
    cmd = mavutil.mavlink_connection(f"udpout:127.0.0.1:{cmd_port}", source_system=255)
    return gcs, cmd, sitl, daemon


def fly(gcs, cmd):
    """Flies until at the goal (or 60 s): every true position, whether GUIDED and armed was
    seen, and skylane's texts on the command link."""
    track, engaged, texts = [], False, []
    closest, deadline, beat = math.inf, time.monotonic() + 60, 0.0
    while time.monotonic() < deadline:
        if time.monotonic() - beat > 0.5:
            beat = time.monotonic()
            cmd.mav.heartbeat_send(M.MAV_TYPE_GCS, M.MAV_AUTOPILOT_INVALID, 0, 0, 0)
        t = cmd.recv_match(type="STATUSTEXT", blocking=False)
        if t is not None:
            texts.append(t.text)
        m = gcs.recv_match(type=["GLOBAL_POSITION_INT", "HEARTBEAT"], blocking=True, timeout=0.2)
        if m is None:
            continue
        if m.get_type() == "HEARTBEAT":
            engaged |= m.get_srcSystem() == 1 and m.custom_mode == ARDU_GUIDED and bool(m.base_mode & 128)
            continue
        p = to_world(m.lat * 1e-7, m.lon * 1e-7, m.alt * 1e-3)
        track.append(p)
        closest = min(closest, math.dist(p, GOAL))
        if closest < 1.5 and math.hypot(m.vx, m.vy, m.vz) < 30:
            break
    return track, engaged, texts, closest


def judge_flight(track, engaged, texts, closest):
    assert engaged, "skylane never engaged GUIDED and armed"
    assert not [p for p in track if inside(p, ZONE)], "flew through the exclusion polygon"
    # Home is the world's origin here (the SITL's EKF origin defaults to it).
    outside = [p for p in track if math.hypot(p[0], p[1]) > RADIUS]
    assert not outside, f"left the home circle: {outside[:3]}"
    assert closest < 1.5, f"goal not reached (closest {closest:.1f} m)"


def test_a_home_circle_and_an_exclusion_polygon_are_both_read_and_flown(tmp_path):
    gcs, cmd, sitl, daemon = launch(tmp_path, unknown=False)
    try:
        join(gcs, cmd)
        judge_flight(*fly(gcs, cmd))
    finally:
        sitl_err = stop(daemon, sitl)
    journal = daemon.journal.text()
    assert "geofence from the autopilot: 1 exclusion and 1 inclusion zones" in journal, journal[-800:]
    assert ", 0 collisions" in sitl_err, sitl_err[-500:]
    assert ", 0 fence breaches" in sitl_err, sitl_err[-500:]


def test_a_fence_item_of_an_unknown_command_holds_and_says_why_every_10_s(tmp_path):
    gcs, cmd, sitl, daemon = launch(tmp_path, unknown=True)
    try:
        join(gcs, cmd)
        said, armed, modes = [], False, set()
        # Three "holding" texts are 20 s simulated; the deadline is generous (a busy machine).
        deadline, beat = time.monotonic() + 30, 0.0
        while time.monotonic() < deadline and len(said) < 3:
            if time.monotonic() - beat > 0.5:
                beat = time.monotonic()
                cmd.mav.heartbeat_send(M.MAV_TYPE_GCS, M.MAV_AUTOPILOT_INVALID, 0, 0, 0)
            t = cmd.recv_match(type="STATUSTEXT", blocking=False)
            # Before home is heard the reason may be another ("geofence unreadable: ... home
            # is not known yet"); the one judged is the item's.
            if t is not None and t.text.startswith("skylane: holding, fence item"):
                said.append((t.text, t.severity))
            m = gcs.recv_match(type="HEARTBEAT", blocking=True, timeout=0.1)
            if m is not None and m.get_srcSystem() == 1:
                armed |= bool(m.base_mode & 128)
                modes.add(m.custom_mode)
        assert len(said) >= 3, f"said why {len(said)} times: {said}"
        # 50 characters: "skylane: holding, fence item 5 (command 5999) not "
        assert "fence item 5 (command 5999)" in said[0][0], said[0]
        assert all(s[1] == M.MAV_SEVERITY_CRITICAL for s in said), said
        # Every 10 s by the daemon's clock (its journal's times, simulated): never more often,
        # and not skipped (a generous upper bound: the journal's times are the daemon's own).
        times = daemon.journal.simulated_times("not flying: fence item 5 (command 5999)")
        assert len(times) >= 3, times
        gaps = [b - a for a, b in zip(times, times[1:])]
        assert all(SAY_EVERY_S - 0.5 <= g < 3 * SAY_EVERY_S for g in gaps), (gaps, SAY_EVERY_S)
        assert not armed, "the vehicle was armed"
        assert ARDU_GUIDED not in modes, f"the vehicle was switched to GUIDED: {modes}"
    finally:
        sitl_err = stop(daemon, sitl)
    journal = daemon.journal.text()
    assert "not flying: fence item 5 (command 5999) not understood" in journal, journal[-800:]
    assert "engaged:" not in journal, journal[-800:]
    assert ", 0 collisions" in sitl_err, sitl_err[-500:]


def test_with_ignore_unknown_the_zones_read_are_flown(tmp_path):
    gcs, cmd, sitl, daemon = launch(tmp_path, unknown=True, policy="ignore_unknown")
    try:
        join(gcs, cmd)
        judge_flight(*fly(gcs, cmd))
    finally:
        sitl_err = stop(daemon, sitl)
    journal = daemon.journal.text()
    assert "geofence from the autopilot: 1 exclusion and 1 inclusion zones" in journal, journal[-800:]
    assert ", 0 collisions" in sitl_err, sitl_err[-500:]
    assert ", 0 fence breaches" in sitl_err, sitl_err[-500:]


def goal_answer(cmd, p, want, seconds=15):
    """DO_REPOSITION `p` to skylane every 0.5 s until it is answered `want` (or `seconds`
    pass); the last answer."""
    deadline, ack = time.monotonic() + seconds, None
    while time.monotonic() < deadline:
        ack = reposition(cmd, p)
        if ack is not None and ack.result == want:
            return ack
        time.sleep(0.5)
    return ack


def fence_enable(gcs, on):
    """MAV_CMD_DO_FENCE_ENABLE from the ground station to the autopilot, until acknowledged."""
    for _ in range(10):
        gcs.mav.command_long_send(1, 1, M.MAV_CMD_DO_FENCE_ENABLE, 0, 1 if on else 0, 0, 0, 0, 0, 0, 0)
        ack = gcs.recv_match(type="COMMAND_ACK", blocking=True, timeout=1,
                             condition=f"COMMAND_ACK.command=={M.MAV_CMD_DO_FENCE_ENABLE}")
        if ack is not None:
            return ack
    raise AssertionError("DO_FENCE_ENABLE never acknowledged")


def test_a_fence_enabled_at_run_time_applies_its_radius_and_disabled_drops_it(tmp_path):
    """ArduPilot's FENCE_ENABLE stays 0; a ground station switches the fence on with
    MAV_CMD_DO_FENCE_ENABLE (as an RC switch would). A goal 400 m out, beyond the default
    FENCE_RADIUS 300, is ACCEPTED before, DENIED once the autopilot publishes the fence as on
    (SYS_STATUS), and ACCEPTED again after it is switched off."""
    world = tmp_path / "open.yaml"
    world.write_text(f"buffer: 5.0\nobstacles: []\norigin: {{lat: {ORIGIN[0]}, lon: {ORIGIN[1]}, alt: {ORIGIN[2]}}}\n")
    daemon_port, gcs_port, cmd_port = free_port(), free_port(), free_port()
    gcs = mavutil.mavlink_connection(f"udpin:127.0.0.1:{gcs_port}", source_system=255)
    sitl = subprocess.Popen(
        [str(SITL), "--world", str(world), "--start", "0,0,0", "--time-scale", str(SCALE), "--autopilot", "ardupilot",
         "--mavlink", f"udpout:127.0.0.1:{daemon_port}", "--mavlink", f"udpout:127.0.0.1:{gcs_port}"],
        stderr=subprocess.PIPE, text=True)
    daemon = subprocess.Popen(
        [str(SKYLANE), "run", "--world", str(world), "--mavlink", f"udpin:127.0.0.1:{daemon_port}",
         "--mavlink", f"udpin:127.0.0.1:{cmd_port}", "--time-scale", str(SCALE)],
        stderr=subprocess.PIPE, text=True, env={**os.environ, "RUST_LOG": "info"})
    journal = Journal(daemon)
    cmd = mavutil.mavlink_connection(f"udpout:127.0.0.1:{cmd_port}", source_system=255)
    far = (400.0, 0.0, 20.0)
    try:
        join(gcs, cmd)
        # Before the fence parameters are read, an ACCEPTED would prove nothing.
        assert journal.wait_for("geofence limits read: ceiling none", 60), journal.lines[-10:]
        ack = goal_answer(cmd, far, M.MAV_RESULT_ACCEPTED)
        assert ack is not None and ack.result == M.MAV_RESULT_ACCEPTED, ack
        assert fence_enable(gcs, True).result == M.MAV_RESULT_ACCEPTED
        ack = goal_answer(cmd, far, M.MAV_RESULT_DENIED)
        assert ack is not None and ack.result == M.MAV_RESULT_DENIED, ack
        assert fence_enable(gcs, False).result == M.MAV_RESULT_ACCEPTED
        ack = goal_answer(cmd, far, M.MAV_RESULT_ACCEPTED)
        assert ack is not None and ack.result == M.MAV_RESULT_ACCEPTED, ack
    finally:
        stop(daemon, sitl)

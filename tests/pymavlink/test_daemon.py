"""skylane run from the outside: a pymavlink peer plays a minimal PX4 (heartbeat and
LOCAL_POSITION_NED from system 1, component 1) and a ground station."""

import math
import signal
import subprocess
import threading
import time

from pymavlink import mavutil

from conftest import ROOT, free_port

M = mavutil.mavlink
SKYLANE = ROOT / "target" / "release" / "skylane"


class Autopilot:
    """Sends PX4-like telemetry at 50 Hz from a thread; `paused` stops it, `position` sets it."""

    def __init__(self, port, period=0.02):
        self.mav = mavutil.mavlink_connection(f"udpout:127.0.0.1:{port}", source_system=1, source_component=1)
        self.position = (0.0, 0.0, -30.0)
        self.period = period
        self.sent = 0
        self.intervals = {}  # SET_MESSAGE_INTERVAL asked of it: message id -> microseconds
        self.paused = False
        self.running = True
        self.thread = threading.Thread(target=self.loop, daemon=True)
        self.thread.start()

    def loop(self):
        k = 0
        while self.running:
            if not self.paused:
                x, y, z = self.position
                self.mav.mav.local_position_ned_send(int(k * self.period * 1000), x, y, z, 0, 0, 0)
                self.sent += 1
                if k % max(1, round(1 / self.period)) == 0:
                    self.mav.mav.heartbeat_send(M.MAV_TYPE_QUADROTOR, M.MAV_AUTOPILOT_PX4, M.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED, (4 << 16) | (3 << 24), M.MAV_STATE_STANDBY)
            k += 1
            time.sleep(self.period)

    def setpoints(self, seconds):
        """Setpoints received in `seconds` of wall time, with their arrival times (the message
        intervals asked for on the way are kept in `intervals`)."""
        got = []
        end = time.monotonic() + seconds
        while time.monotonic() < end:
            m = self.mav.recv_match(type=["SET_POSITION_TARGET_LOCAL_NED", "COMMAND_LONG"], blocking=True, timeout=0.1)
            if m is not None and m.get_type() == "COMMAND_LONG":
                if m.command == M.MAV_CMD_SET_MESSAGE_INTERVAL:
                    self.intervals[int(m.param1)] = m.param2
            elif m is not None:
                got.append((time.monotonic(), m))
        return got


def test_daemon_as_seen_by_an_autopilot_and_a_ground_station():
    port = free_port()
    proc = subprocess.Popen(
        [str(SKYLANE), "run", "--world", str(ROOT / "config/worlds/single.yaml"), "--mavlink", f"udpin:127.0.0.1:{port}", "--goal", "600,0,30"],
        stderr=subprocess.PIPE,
        text=True,
    )
    ap = Autopilot(port)
    started = time.monotonic()
    try:
        # Setpoints stream (20 Hz nominal; >= 10 Hz asked, so a loaded machine passes),
        # acceleration-only, local NED, for us.
        ap.setpoints(2.0)
        got = ap.setpoints(3.0)
        assert len(got) >= 30, len(got)
        for _, m in got:
            assert m.type_mask == 3135 and m.coordinate_frame == M.MAV_FRAME_LOCAL_NED
            assert (m.target_system, m.target_component) == (1, 1)
            assert all(math.isfinite(v) for v in (m.afx, m.afy, m.afz))
            assert math.sqrt(m.afx**2 + m.afy**2 + m.afz**2) <= 5.0 + 1e-6

        # Telemetry stops: so do the setpoints, within 1.5 s (0.5 s stale limit, and slack for
        # a loaded machine); they resume when it returns.
        ap.paused = True
        stopped_at = time.monotonic()
        got = ap.setpoints(2.0)
        last = max((t for t, _ in got), default=stopped_at)
        assert last - stopped_at <= 1.5, last - stopped_at
        ap.paused = False
        assert len(ap.setpoints(1.5)) >= 10

        # Garbage, NaN and absurd positions, an impostor: still running, still finite.
        ap.mav.write(b"\xfd\xff garbage " * 30)
        impostor = mavutil.mavlink_connection(f"udpout:127.0.0.1:{port}", source_system=7, source_component=1)
        for _ in range(25):
            ap.mav.mav.local_position_ned_send(0, float("nan"), 0, 0, 0, 0, 0)
            ap.mav.mav.local_position_ned_send(0, 1e12, 0, -30, 0, 0, 0)
            impostor.mav.local_position_ned_send(0, 300, 0, -10, 50, 0, 0)
            time.sleep(0.01)
        got = ap.setpoints(1.5)
        assert len(got) >= 10 and proc.poll() is None
        assert all(math.isfinite(v) for _, m in got for v in (m.afx, m.afy, m.afz))

        # A ground station sends a new goal: ACCEPTED; one inside a building: DENIED.
        gcs = mavutil.mavlink_connection(f"udpout:127.0.0.1:{port}", source_system=255, source_component=190)
        gcs.mav.heartbeat_send(M.MAV_TYPE_GCS, M.MAV_AUTOPILOT_INVALID, 0, 0, M.MAV_STATE_ACTIVE)
        gcs.mav.command_int_send(1, 191, M.MAV_FRAME_LOCAL_NED, M.MAV_CMD_NAV_WAYPOINT, 0, 0, 0, 0, 0, 0, 500 * 10000, 0, -30)
        ack = gcs.recv_match(type="COMMAND_ACK", blocking=True, timeout=5)
        assert ack is not None and ack.command == M.MAV_CMD_NAV_WAYPOINT and ack.result == M.MAV_RESULT_ACCEPTED
        gcs.mav.command_int_send(1, 191, M.MAV_FRAME_LOCAL_NED, M.MAV_CMD_NAV_WAYPOINT, 0, 0, 0, 0, 0, 0, 300 * 10000, 0, -30)
        ack = gcs.recv_match(type="COMMAND_ACK", blocking=True, timeout=5)
        assert ack is not None and ack.result == M.MAV_RESULT_DENIED
        # A surveillance target for a goto mission, in either command form: UNSUPPORTED.
        gcs.mav.command_int_send(1, 191, M.MAV_FRAME_LOCAL_NED, M.MAV_CMD_DO_SET_ROI_LOCATION, 0, 0, 0, 0, 0, 0,
                                 100 * 10000, 0, 0)
        gcs.mav.command_long_send(1, 191, M.MAV_CMD_DO_SET_ROI_NONE, 0, 0, 0, 0, 0, 0, 0, 0)
        roi = [gcs.recv_match(type="COMMAND_ACK", blocking=True, timeout=5) for _ in range(2)]
        assert [(a.command, a.result) for a in roi if a is not None] == [
            (M.MAV_CMD_DO_SET_ROI_LOCATION, M.MAV_RESULT_UNSUPPORTED),
            (M.MAV_CMD_DO_SET_ROI_NONE, M.MAV_RESULT_UNSUPPORTED)], roi

        # It sends no ODOMETRY: skylane asked for it at 2 Hz (and LOCAL_POSITION_NED at 50 Hz),
        # and 10 s on says the estimate's accuracy is not judged.
        ap.setpoints(max(0.0, 12.0 - (time.monotonic() - started)))
        assert ap.intervals.get(331) == 500_000 and ap.intervals.get(32) == 20_000, ap.intervals

        # SIGTERM: exit code 0 within 3 s.
        proc.send_signal(signal.SIGTERM)
        assert proc.wait(timeout=3) == 0
        journal = proc.stderr.read()
        assert "the autopilot sends no estimator report" in journal, journal[-2000:]
    finally:
        ap.running = False
        if proc.poll() is None:
            proc.kill()


def test_setpoints_follow_the_telemetry_not_a_timer_of_their_own():
    """At 12.5 Hz of telemetry and control.rate_hz 20, a loop on its own timer would send
    20 setpoints a second, most on an old position; skylane ticks on each new position, so it
    sends one per position (a count, not a timing: a slow machine delays both alike)."""
    port = free_port()
    proc = subprocess.Popen(
        [str(SKYLANE), "run", "--world", str(ROOT / "config/worlds/single.yaml"), "--mavlink", f"udpin:127.0.0.1:{port}", "--goal", "600,0,30"],
        stderr=subprocess.PIPE,
        text=True,
    )
    ap = Autopilot(port, period=0.08)
    try:
        ap.setpoints(2.0)
        before = ap.sent
        got = ap.setpoints(4.0)
        positions = ap.sent - before
        assert positions >= 20, positions
        assert 0.8 * positions <= len(got) <= positions + 2, (len(got), positions)
    finally:
        ap.running = False
        proc.send_signal(signal.SIGTERM)
        proc.wait(timeout=10)

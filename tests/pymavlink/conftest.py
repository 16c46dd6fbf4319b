"""Fixtures for driving the real skylane-sitl binary over UDP on 127.0.0.1 with pymavlink."""

import os
import socket
import subprocess
import time
from pathlib import Path

os.environ["MAVLINK20"] = "1"  # pymavlink speaks MAVLink 1 unless told otherwise

import pytest  # noqa: E402
from pymavlink import mavutil  # noqa: E402

ROOT = Path(__file__).resolve().parents[2]
SITL = ROOT / "target" / "release" / "skylane-sitl"
PX4_OFFBOARD = 6 << 16
PX4_HOLD = (4 << 16) | (3 << 24)
ACCEL_MASK = 3135
TRACK_MASK = 3072  # position, velocity and acceleration
ARDU_GUIDED, ARDU_LOITER = 4, 5


# Tests that judge wall-clock rates run alone, after the rest (tests/run: `-m "not serial"` on
# several pytest-xdist workers, then `-m serial`): every other test waits on its lockstep clocks
# (simulated seconds at a time scale), not on the CPU, and the whole suite keeps a fraction of one
# core busy. (file, test function) pairs; a parametrised test is serial in every variant.
SERIAL = {
    # >= 30 setpoints in 3 wall s; the stream stops within 1.5 wall s of the telemetry.
    ("test_daemon.py", "test_daemon_as_seen_by_an_autopilot_and_a_ground_station"),
    # One setpoint per position of a 12.5 Hz wall-clock telemetry thread.
    ("test_daemon.py", "test_setpoints_follow_the_telemetry_not_a_timer_of_their_own"),
    # A 1 m/s² burst timed by our wall clock against MAVSDK's 20 Hz stream: 0.5 s of slack.
    ("test_mavsdk.py", "test_mavsdk_discovers_arms_and_flies_offboard"),
    # Closed loops through this process: each setpoint answers the newest position, so a
    # starved test process flies on stale ones (roll within 0.5 degrees; MAVProxy relaying
    # every message in Python within the flight's 120 wall s). Both failed once on 4 workers
    # with the machine otherwise loaded.
    ("test_sitl_fixed_wing.py", "test_a_cross_track_acceleration_stream_banks_and_turns_at_g_tan_phi_over_v"),
    ("test_mavproxy.py", "test_flight_through_mavproxy"),
}


def pytest_configure(config):
    config.addinivalue_line("markers", "serial: judges wall-clock rates; run without other tests")


def pytest_collection_modifyitems(items):
    for item in items:
        if (item.path.name, getattr(item, "originalname", item.name)) in SERIAL:
            item.add_marker(pytest.mark.serial)


def free_port():
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


class Sitl:
    """A running skylane-sitl and a pymavlink GCS/companion connection to it."""

    def __init__(self, tmp_path, *args, world=None):
        self.port = free_port()
        self.args = [str(SITL), "--mavlink", f"udpout:127.0.0.1:{self.port}", *args]
        if world is not None:
            path = tmp_path / "world.yaml"
            path.write_text(world)
            self.args += ["--world", str(path)]
        self.mav = mavutil.mavlink_connection(f"udpin:127.0.0.1:{self.port}", source_system=245, source_component=191)
        self.proc = subprocess.Popen(self.args, stderr=subprocess.PIPE, text=True)
        self.texts = []

    def recv(self, kind, timeout=10.0, cond=None):
        """The next message of `kind` (a name or a list of names) that satisfies `cond`."""
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            m = self.mav.recv_match(blocking=True, timeout=0.5)
            if m is None:
                assert self.proc.poll() is None, f"skylane-sitl exited: {self.proc.stderr.read()}"
                continue
            if m.get_type() == "STATUSTEXT":
                self.texts.append((m.severity, m.text))
            kinds = kind if isinstance(kind, list) else [kind]
            if m.get_type() in kinds and (cond is None or cond(m)):
                return m
        raise AssertionError(f"no {kind} within {timeout} s")

    def target(self):
        self.recv("HEARTBEAT")  # also makes pymavlink learn the SITL's address
        return 1, 1

    def command(self, cmd, *params, target=1):
        p = list(params) + [0] * (7 - len(params))
        self.mav.mav.command_long_send(target, 1, cmd, 0, *p)
        return self.recv("COMMAND_ACK", cond=lambda m: m.command == cmd)

    def accel(self, ax, ay, az_down, target=1, frame=mavutil.mavlink.MAV_FRAME_LOCAL_NED, mask=ACCEL_MASK):
        self.mav.mav.set_position_target_local_ned_send(0, target, 1, frame, mask, 0, 0, 0, 0, 0, 0, ax, ay, az_down, 0, 0)

    def track(self, pos, vel, acc, target=1):
        """A position/velocity/acceleration setpoint (NED), as PX4's fixed-wing needs."""
        self.mav.mav.set_position_target_local_ned_send(
            0, target, 1, mavutil.mavlink.MAV_FRAME_LOCAL_NED, TRACK_MASK, *pos, *vel, *acc, 0, 0
        )

    def stream(self, seconds, ax=0.0, ay=0.0, az=0.0):
        """Sends an acceleration setpoint on every LOCAL_POSITION_NED for `seconds` of
        simulated time; returns the last LOCAL_POSITION_NED."""
        first = self.recv("LOCAL_POSITION_NED")
        last = first
        while last.time_boot_ms - first.time_boot_ms < seconds * 1000:
            self.accel(ax, ay, az)
            last = self.recv("LOCAL_POSITION_NED")
        return last

    def arm_offboard(self):
        assert self.command(mavutil.mavlink.MAV_CMD_COMPONENT_ARM_DISARM, 1).result == 0
        self.stream(0.3)
        ack = self.command(mavutil.mavlink.MAV_CMD_DO_SET_MODE, 1, 6, 0)
        assert ack.result == mavutil.mavlink.MAV_RESULT_ACCEPTED

    def close(self):
        if self.proc.poll() is None:
            self.proc.terminate()
            try:
                self.proc.wait(timeout=5)
            except subprocess.TimeoutExpired:
                self.proc.kill()
        self.mav.close()


@pytest.fixture
def sitl(tmp_path):
    made = []

    def start(*args, world=None):
        s = Sitl(tmp_path, *args, world=world)
        made.append(s)
        s.target()
        return s

    yield start
    for s in made:
        s.close()

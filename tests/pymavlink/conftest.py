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

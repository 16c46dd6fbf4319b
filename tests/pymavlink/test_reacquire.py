"""A link that disappears and comes back from a new source port (a router restart) is
re-acquired: the SITL talks to the daemon through a relay; mid-flight the relay goes silent
for 1.5 s and comes back on a fresh socket. The autopilot's offboard-loss failsafe holds
meanwhile, and skylane does not reverse it (an override); the daemon streams again on the new
port, so when the pilot selects OFFBOARD again the flight resumes and arrives without a
collision."""

import math
import select
import socket
import subprocess
import threading
import time

from pymavlink import mavutil

from conftest import PX4_HOLD, PX4_OFFBOARD, ROOT, SITL, free_port
from city import City, stop, wait_position

SKYLANE = ROOT / "target" / "release" / "skylane"


class Relay:
    """SITL -> relay port -> (upstream socket) -> daemon, and the daemon's answers back."""

    def __init__(self, listen_port, daemon_port):
        self.down = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.down.bind(("127.0.0.1", listen_port))
        self.daemon = ("127.0.0.1", daemon_port)
        self.up = self._fresh()
        self.ports = [self.up.getsockname()[1]]
        self.silent = False
        self.stop = False
        self.sitl = None
        threading.Thread(target=self._run, daemon=True).start()

    @staticmethod
    def _fresh():
        s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        s.bind(("127.0.0.1", 0))
        return s

    def restart(self, gap_s):
        self.silent = True
        time.sleep(gap_s)
        old, self.up = self.up, self._fresh()
        old.close()
        self.ports.append(self.up.getsockname()[1])
        self.silent = False

    def _run(self):
        while not self.stop:
            up = self.up
            try:
                ready, _, _ = select.select([self.down, up], [], [], 0.1)
            except (OSError, ValueError):
                continue
            for s in ready:
                try:
                    data, addr = s.recvfrom(65536)
                except OSError:
                    continue
                if self.silent:
                    continue
                if s is self.down:
                    self.sitl = addr
                    try:
                        up.sendto(data, self.daemon)
                    except OSError:
                        pass
                elif self.sitl is not None:
                    self.down.sendto(data, self.sitl)


def wait_mode(gcs, mode, wall_s):
    """True once a HEARTBEAT of system 1 shows `mode` within `wall_s` wall seconds."""
    deadline = time.monotonic() + wall_s
    while time.monotonic() < deadline:
        m = gcs.recv_match(type="HEARTBEAT", blocking=True, timeout=0.5)
        if m is not None and m.get_srcSystem() == 1 and m.custom_mode == mode:
            return True
    return False


def test_a_link_that_comes_back_from_a_new_port_is_reacquired(tmp_path):
    city = City(tmp_path / "city.yaml", 17)
    world = city.path
    start, goal = city.free_near(5.0, 5.0, 25.0), city.free_near(1000.0, 1000.0, 35.0)
    relay_port, daemon_port, gcs_port = free_port(), free_port(), free_port()
    relay = Relay(relay_port, daemon_port)
    gcs = mavutil.mavlink_connection(f"udpin:127.0.0.1:{gcs_port}", source_system=255)
    sitl = subprocess.Popen(
        [str(SITL), "--world", str(world), "--start", ",".join(map(str, start)), "--time-scale", "8",
         "--mavlink", f"udpout:127.0.0.1:{relay_port}", "--mavlink", f"udpout:127.0.0.1:{gcs_port}"],
        stderr=subprocess.PIPE, text=True)
    daemon = subprocess.Popen(
        [str(SKYLANE), "run", "--world", str(world), "--mavlink", f"udpin:127.0.0.1:{daemon_port}",
         "--goal", ",".join(map(str, goal)), "--auto-engage", "--time-scale", "8"],
        stderr=subprocess.DEVNULL)
    try:
        leg = math.dist(start, goal)
        assert wait_position(gcs, lambda m: math.dist((m.x, m.y, -m.z), start) > leg / 3, 60), "no progress"
        relay.restart(1.5)
        assert wait_mode(gcs, PX4_HOLD, 30), "the offboard-loss failsafe did not hold"
        # The pilot hands control back: OFFBOARD works only on the daemon's live stream.
        deadline = time.monotonic() + 30
        while not wait_mode(gcs, PX4_OFFBOARD, 1):
            assert time.monotonic() < deadline, "OFFBOARD refused: no stream on the new port"
            gcs.mav.command_long_send(1, 1, mavutil.mavlink.MAV_CMD_DO_SET_MODE, 0, 1, 6, 0, 0, 0, 0, 0)
        end = wait_position(gcs, lambda m: math.dist((m.x, m.y, -m.z), goal) < 1.0
                        and math.sqrt(m.vx**2 + m.vy**2 + m.vz**2) < 0.3, 90)
        assert end is not None, "the flight did not resume on the new source port"
        assert len(set(relay.ports)) == 2
    finally:
        relay.stop = True
        sitl_err = stop(daemon, sitl)
    assert ", 0 collisions" in sitl_err, sitl_err[-500:]

"""A random city for flight tests: written by `skylane random-city`, its raw boxes and buffer
read back, and free points near a corner (clear of every buffered building by 5 m); and the
flights' common steps: send a goal until it is answered, wait for a position, stop the
processes and read the SITL's exit summary."""

import math
import subprocess
import time
from pathlib import Path

from pymavlink import mavutil

SKYLANE = Path(__file__).resolve().parents[2] / "target" / "release" / "skylane"


def boxes(path):
    rows = []
    for line in path.read_text().splitlines():
        line = line.strip()
        if line.startswith("- ["):
            rows.append([float(v) for v in line[3:-1].split(",")])
    return rows


def distance(p, b):
    return math.sqrt(sum(max(b[k] - p[k], 0.0, p[k] - b[k + 3]) ** 2 for k in range(3)))


class City:
    """`skylane random-city --seed SEED --buildings N` written to `path`."""

    def __init__(self, path, seed, buildings=30):
        subprocess.run([str(SKYLANE), "random-city", "--seed", str(seed), "--buildings", str(buildings),
                        "--out", str(path)], check=True)
        self.path = path
        self.raw = boxes(path)
        self.buffer = float(path.read_text().split("buffer:")[1].split()[0])

    def free_near(self, x, y, z):
        for dx in range(0, 400, 20):
            for dy in range(0, 400, 20):
                p = (x - dx, y - dy, z)
                if all(distance(p, b) > self.buffer + 5.0 for b in self.raw):
                    return p
        raise AssertionError("no free point")


def messages(conn, wall_s):
    """The messages `conn` hears within `wall_s` wall seconds, as they come."""
    deadline = time.monotonic() + wall_s
    while time.monotonic() < deadline:
        m = conn.recv_match(blocking=True, timeout=1)
        if m is not None:
            yield m


def wait_position(gcs, pred, wall_s):
    """The first LOCAL_POSITION_NED the GCS hears within `wall_s` wall seconds that satisfies
    `pred`, or None."""
    deadline = time.monotonic() + wall_s
    while time.monotonic() < deadline:
        m = gcs.recv_match(type="LOCAL_POSITION_NED", blocking=True, timeout=1)
        if m is not None and pred(m):
            return m
    return None


def send_goal(cmd, goal, tries):
    """Sends COMMAND_INT NAV_WAYPOINT (local NED) to the daemon until it answers, at most
    `tries` times half a second apart; the ACK's result, or None."""
    M = mavutil.mavlink
    for _ in range(tries):
        cmd.mav.command_int_send(1, 191, M.MAV_FRAME_LOCAL_NED, M.MAV_CMD_NAV_WAYPOINT, 0, 0, 0, 0, 0, 0,
                                 int(goal[0] * 1e4), int(goal[1] * 1e4), -goal[2])
        ack = cmd.recv_match(type="COMMAND_ACK", blocking=True, timeout=0.5)
        if ack is not None and ack.command == M.MAV_CMD_NAV_WAYPOINT:
            return ack.result
    return None


def stop(daemon, sitl, timeout=5):
    """Terminates the daemon and the SITL; the SITL's exit summary (its stderr)."""
    daemon.terminate()
    sitl.terminate()
    daemon.wait(timeout=timeout)
    return sitl.communicate(timeout=timeout)[1]

"""The flight with MAVProxy in the middle, as companion computers are wired in the field:
SITL -> MAVProxy (master) -> outputs to the daemon and to a ground station. The daemon hears the
autopilot through the router and its setpoints reach the SITL through it."""

import math
import subprocess
import time
from pathlib import Path

from pymavlink import mavutil

from conftest import ROOT, SITL, free_port

SKYLANE = ROOT / "target" / "release" / "skylane"
MAVPROXY = ROOT / "target" / "pyenv" / "bin" / "mavproxy.py"


def test_flight_through_mavproxy(tmp_path):
    world = ROOT / "config/worlds/single.yaml"
    master, to_daemon, to_gcs = free_port(), free_port(), free_port()
    gcs = mavutil.mavlink_connection(f"udpin:127.0.0.1:{to_gcs}", source_system=255)
    procs = [
        subprocess.Popen(
            [str(MAVPROXY), f"--master=udpin:127.0.0.1:{master}", f"--out=udpout:127.0.0.1:{to_daemon}",
             f"--out=udpout:127.0.0.1:{to_gcs}", "--daemon", "--non-interactive", "--nowait",
             f"--state-basedir={tmp_path}", "--default-modules=link"],
            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, cwd=tmp_path,
        ),
        subprocess.Popen(
            [str(SITL), "--world", str(world), "--start", "0,0,30", "--time-scale", "4", "--mavlink", f"udpout:127.0.0.1:{master}"],
            stderr=subprocess.DEVNULL,
        ),
        subprocess.Popen(
            [str(SKYLANE), "run", "--world", str(world), "--mavlink", f"udpin:127.0.0.1:{to_daemon}",
             "--goal", "600,0,30", "--auto-engage", "--time-scale", "4"],
            stderr=subprocess.DEVNULL,
        ),
    ]
    try:
        closest, offboard, collisions = float("inf"), False, []
        deadline = time.monotonic() + 120
        while time.monotonic() < deadline and closest >= 1.0:
            m = gcs.recv_match(blocking=True, timeout=1)
            if m is None:
                continue
            if m.get_type() == "LOCAL_POSITION_NED" and m.get_srcSystem() == 1:
                closest = min(closest, math.dist((m.x, m.y, -m.z), (600.0, 0.0, 30.0)))
            elif m.get_type() == "HEARTBEAT" and m.get_srcSystem() == 1:
                offboard |= m.custom_mode == 6 << 16
            elif m.get_type() == "STATUSTEXT" and "collision" in m.text:
                collisions.append(m.text)
        assert offboard, "OFFBOARD never engaged through the router"
        assert closest < 1.0, f"goal not reached through the router (closest {closest:.1f} m)"
        assert not collisions, collisions
    finally:
        for p in procs:
            p.terminate()
        for p in procs:
            try:
                p.wait(timeout=5)
            except subprocess.TimeoutExpired:
                p.kill()

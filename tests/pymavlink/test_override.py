"""The pilot's word is final: mid-flight a ground station switches the SITL (a PX4) to Hold, as
a pilot's mode switch would. skylane says so, sends no mode or arm command from then on (its own
tlog, every frame it sent, is the judge), and engages again only when a new goal arrives; the
flight then arrives without a collision."""

import math
import subprocess
import time

from pymavlink import mavutil

from city import City, send_goal, stop, wait_position
from conftest import PX4_HOLD, ROOT, SITL, free_port

SKYLANE = ROOT / "target" / "release" / "skylane"
M = mavutil.mavlink


def heartbeats(gcs, wall_s):
    """The custom modes of system 1's heartbeats heard within `wall_s` wall seconds."""
    modes, deadline = [], time.monotonic() + wall_s
    while time.monotonic() < deadline:
        m = gcs.recv_match(type="HEARTBEAT", blocking=True, timeout=0.5)
        if m is not None and m.get_srcSystem() == 1:
            modes.append(m.custom_mode)
    return modes


def our_commands(tlog):
    """(wall time, command) of every COMMAND_LONG skylane (component 191) sent, from its tlog."""
    log = mavutil.mavlink_connection(str(tlog))
    sent = []
    while True:
        m = log.recv_match(type="COMMAND_LONG")
        if m is None:
            return sent
        if m.get_srcComponent() == 191:
            sent.append((m._timestamp, m.command))


def test_a_pilots_mode_switch_is_never_reversed_and_a_new_goal_engages_again(tmp_path):
    city = City(tmp_path / "city.yaml", 23)
    start, goal = city.free_near(5.0, 5.0, 25.0), city.free_near(900.0, 900.0, 35.0)
    daemon_port, cmd_port, gcs_port = free_port(), free_port(), free_port()
    tlog = tmp_path / "flight.tlog"
    gcs = mavutil.mavlink_connection(f"udpin:127.0.0.1:{gcs_port}", source_system=255)
    cmd = mavutil.mavlink_connection(f"udpout:127.0.0.1:{cmd_port}", source_system=255, source_component=190)
    sitl = subprocess.Popen(
        [str(SITL), "--world", str(city.path), "--start", ",".join(map(str, start)), "--time-scale", "8",
         "--mavlink", f"udpout:127.0.0.1:{daemon_port}", "--mavlink", f"udpout:127.0.0.1:{gcs_port}"],
        stderr=subprocess.PIPE, text=True)
    log = tmp_path / "skylane.log"
    daemon = subprocess.Popen(
        [str(SKYLANE), "run", "--world", str(city.path), "--mavlink", f"udpin:127.0.0.1:{daemon_port}",
         "--mavlink", f"udpin:127.0.0.1:{cmd_port}", "--goal", ",".join(map(str, goal)), "--auto-engage",
         "--time-scale", "8", "--tlog", str(tlog)],
        stderr=log.open("w"))
    try:
        leg = math.dist(start, goal)
        assert wait_position(gcs, lambda m: math.dist((m.x, m.y, -m.z), start) > leg / 4, 60), "no progress"
        # The pilot switches to Hold (AUTO / LOITER).
        deadline = time.monotonic() + 10
        while PX4_HOLD not in heartbeats(gcs, 0.5):
            assert time.monotonic() < deadline, "the SITL did not take Hold"
            gcs.mav.command_long_send(1, 1, M.MAV_CMD_DO_SET_MODE, 0, 1, 4, 3, 0, 0, 0, 0)
        overridden_at = time.time()
        # 24 simulated seconds: skylane's engage backoff would have retried several times.
        modes = heartbeats(gcs, 3.0)
        assert modes and all(m == PX4_HOLD for m in modes), f"Hold was reversed: {modes}"
        goal_at = time.time()
        assert send_goal(cmd, goal, 20) == M.MAV_RESULT_ACCEPTED
        arrived = wait_position(gcs, lambda m: math.dist((m.x, m.y, -m.z), goal) < 1.0
                                and math.sqrt(m.vx**2 + m.vy**2 + m.vz**2) < 0.3, 120)
        assert arrived is not None, "the new goal did not engage again"
    finally:
        sitl_err = stop(daemon, sitl)
    assert ", 0 collisions" in sitl_err, sitl_err[-500:]
    journal = log.read_text()
    assert "override: mode HOLD" not in journal  # names the change, from OFFBOARD
    assert "override: mode OFFBOARD -> HOLD" in journal, journal[-2000:]
    engage = {M.MAV_CMD_DO_SET_MODE, M.MAV_CMD_COMPONENT_ARM_DISARM}
    sent = [(t, c) for t, c in our_commands(tlog) if c in engage]
    during = [c for t, c in sent if overridden_at < t < goal_at]
    assert not during, f"mode or arm commands during the override: {during}"
    assert any(t > goal_at for t, _ in sent), "no engage command after the new goal"

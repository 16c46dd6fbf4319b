"""The pilot's word is final, on PX4 and on ArduCopter: mid-flight a ground station switches the
SITL to Hold (PX4) or LOITER (ArduCopter, which took off from the ground), as a pilot's mode
switch would. skylane says so, sends no mode or arm command from then on (its own tlog, every
frame it sent, is the judge), and engages again only when a new goal arrives; the flight then
arrives without a collision. At the goal the ground station disarms it: never answered with an
arm."""

import math
import subprocess
import time

import pytest
from pymavlink import mavutil

from city import City, send_goal, stop, wait_position
from conftest import ARDU_LOITER, PX4_HOLD, ROOT, SITL, free_port

SKYLANE = ROOT / "target" / "release" / "skylane"
M = mavutil.mavlink


def heartbeats(gcs, wall_s, armed=False):
    """The custom modes (or, with `armed`, the armed flags) of system 1's heartbeats heard
    within `wall_s` wall seconds."""
    seen, deadline = [], time.monotonic() + wall_s
    while time.monotonic() < deadline:
        m = gcs.recv_match(type="HEARTBEAT", blocking=True, timeout=0.5)
        if m is not None and m.get_srcSystem() == 1:
            seen.append(bool(m.base_mode & M.MAV_MODE_FLAG_SAFETY_ARMED) if armed else m.custom_mode)
    return seen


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


# Per stack: the SITL's flag, the start height, the pilot's DO_SET_MODE params 1-3, the heartbeat
# mode it shows, and the journal's words.
STACKS = {
    "px4": (25.0, (1, 4, 3), PX4_HOLD, "override: mode OFFBOARD -> HOLD"),
    "ardupilot": (0.0, (1, ARDU_LOITER, 0), ARDU_LOITER, "override: mode GUIDED -> LOITER"),
}


@pytest.mark.parametrize("stack", STACKS)
def test_a_pilots_mode_switch_is_never_reversed_and_a_new_goal_engages_again(tmp_path, stack):
    height, pilot_mode, hold, said = STACKS[stack]
    city = City(tmp_path / "city.yaml", 23)
    start, goal = city.free_near(5.0, 5.0, height), city.free_near(900.0, 900.0, 35.0)
    daemon_port, cmd_port, gcs_port = free_port(), free_port(), free_port()
    tlog = tmp_path / "flight.tlog"
    gcs = mavutil.mavlink_connection(f"udpin:127.0.0.1:{gcs_port}", source_system=255)
    cmd = mavutil.mavlink_connection(f"udpout:127.0.0.1:{cmd_port}", source_system=255, source_component=190)
    sitl = subprocess.Popen(
        [str(SITL), "--world", str(city.path), "--start", ",".join(map(str, start)), "--time-scale", "8",
         "--autopilot", stack,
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
        # The pilot switches to Hold (PX4 AUTO / LOITER) or LOITER (ArduCopter).
        deadline = time.monotonic() + 10
        while hold not in heartbeats(gcs, 0.5):
            assert time.monotonic() < deadline, "the SITL did not take Hold"
            gcs.mav.command_long_send(1, 1, M.MAV_CMD_DO_SET_MODE, 0, *pilot_mode, 0, 0, 0, 0)
        overridden_at = time.time()
        # 24 simulated seconds: skylane's engage backoff would have retried several times.
        modes = heartbeats(gcs, 3.0)
        assert modes and all(m == hold for m in modes), f"Hold was reversed: {modes}"
        goal_at = time.time()
        assert send_goal(cmd, goal, 20) == M.MAV_RESULT_ACCEPTED
        arrived = wait_position(gcs, lambda m: math.dist((m.x, m.y, -m.z), goal) < 1.0
                                and math.sqrt(m.vx**2 + m.vy**2 + m.vz**2) < 0.3, 120)
        assert arrived is not None, "the new goal did not engage again"
        # At the goal the ground station disarms it (forced: it hovers).
        disarm_at = time.time()
        gcs.mav.command_long_send(1, 1, M.MAV_CMD_COMPONENT_ARM_DISARM, 0, 0, 21196, 0, 0, 0, 0, 0)
        armed = heartbeats(gcs, 4.0, armed=True)  # 32 simulated seconds
    finally:
        sitl_err = stop(daemon, sitl)
    assert ", 0 collisions" in sitl_err, sitl_err[-500:]
    journal = log.read_text()
    assert said in journal, journal[-2000:]
    assert "disarmed by someone else" in journal or "override: disarmed" in journal, journal[-2000:]
    assert False in armed, f"never disarmed: {armed}"
    assert not any(armed[armed.index(False):]), f"armed again after the disarm: {armed}"
    engage = {M.MAV_CMD_DO_SET_MODE, M.MAV_CMD_COMPONENT_ARM_DISARM}
    sent = [(t, c) for t, c in our_commands(tlog) if c in engage]
    during = [c for t, c in sent if overridden_at < t < goal_at]
    assert not during, f"mode or arm commands during the override: {during}"
    assert any(t > goal_at for t, _ in sent), "no engage command after the new goal"
    rearmed = [c for t, c in sent if t > disarm_at and c == M.MAV_CMD_COMPONENT_ARM_DISARM]
    assert not rearmed, f"a disarm was answered with an arm: {rearmed}"

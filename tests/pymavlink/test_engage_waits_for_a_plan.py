"""Issue 25, item 3: `skylane run --auto-engage` with no goal on the PX4 SITL sent OFFBOARD and
the arm with nothing to fly (the motors spun until the autopilot disarmed it, and skylane then
latched a pilot override). Now: no arm and no mode command until a goal is accepted and
planned, then engaged and arrived. Judged from the daemon's own tlog (every frame it sent,
timestamped) and the SITL's heartbeats on a ground station's link."""

import math
import signal
import subprocess
import time

from pymavlink import mavutil

from city import send_goal
from conftest import PX4_OFFBOARD, ROOT, SITL, free_port

SKYLANE = ROOT / "target" / "release" / "skylane"
M = mavutil.mavlink
START, GOAL = (20.0, 20.0, 40.0), (200.0, 140.0, 50.0)
ENGAGE = (M.MAV_CMD_DO_SET_MODE, M.MAV_CMD_COMPONENT_ARM_DISARM, M.MAV_CMD_NAV_TAKEOFF)


def test_auto_engage_sends_no_arm_or_mode_until_a_goal_is_accepted_and_planned(tmp_path):
    world = ROOT / "config" / "worlds" / "city.yaml"
    tlog = tmp_path / "flight.tlog"
    daemon_port, gcs_port, cmd_port = free_port(), free_port(), free_port()
    gcs = mavutil.mavlink_connection(f"udpin:127.0.0.1:{gcs_port}", source_system=255)
    cmd = mavutil.mavlink_connection(f"udpout:127.0.0.1:{cmd_port}", source_system=255, source_component=190)
    sitl = subprocess.Popen(
        [str(SITL), "--world", str(world), "--start", ",".join(map(str, START)), "--time-scale", "8",
         "--mavlink", f"udpout:127.0.0.1:{daemon_port}", "--mavlink", f"udpout:127.0.0.1:{gcs_port}"],
        stderr=subprocess.DEVNULL,
    )
    daemon = subprocess.Popen(
        [str(SKYLANE), "run", "--world", str(world), "--mavlink", f"udpin:127.0.0.1:{daemon_port}",
         "--mavlink", f"udpin:127.0.0.1:{cmd_port}", "--auto-engage", "--time-scale", "8",
         "--tlog", str(tlog)],
        stderr=subprocess.PIPE, text=True,
    )
    try:
        # No goal: 5 s of wall clock (40 s simulated, far past the 1 s of streaming after which
        # engaging used to start): never armed, never OFFBOARD.
        deadline, beats = time.monotonic() + 5, 0
        while time.monotonic() < deadline:
            m = gcs.recv_match(type="HEARTBEAT", blocking=True, timeout=0.5)
            assert daemon.poll() is None, daemon.stderr.read()
            if m is not None and m.get_srcSystem() == 1:
                beats += 1
                assert not m.base_mode & M.MAV_MODE_FLAG_SAFETY_ARMED, "armed without a goal"
                assert m.custom_mode != PX4_OFFBOARD, "OFFBOARD without a goal"
        assert beats > 0, "no heartbeat from the SITL"

        sent_goal = time.time()
        assert send_goal(cmd, GOAL, 40) == M.MAV_RESULT_ACCEPTED
        engaged, arrived = False, False
        deadline = time.monotonic() + 60
        while time.monotonic() < deadline and not arrived:
            m = gcs.recv_match(type=["HEARTBEAT", "LOCAL_POSITION_NED"], blocking=True, timeout=1)
            if m is None:
                continue
            if m.get_type() == "HEARTBEAT" and m.get_srcSystem() == 1:
                engaged |= m.custom_mode == PX4_OFFBOARD and bool(m.base_mode & M.MAV_MODE_FLAG_SAFETY_ARMED)
            elif m.get_type() == "LOCAL_POSITION_NED":
                arrived = math.dist((m.x, m.y, -m.z), GOAL) < 1.0 and math.hypot(m.vx, m.vy, m.vz) < 0.3
        assert engaged, "never armed in OFFBOARD after the goal"
        assert arrived, "goal not reached"
        daemon.send_signal(signal.SIGTERM)  # the shutdown path flushes the log
        assert daemon.wait(timeout=10) == 0, daemon.stderr.read()
    finally:
        if daemon.poll() is None:
            daemon.kill()
        sitl.terminate()
        sitl.wait(timeout=5)
        gcs.close()
        cmd.close()

    # Every mode, arm or take-off command the daemon sent left after the goal was sent.
    log = mavutil.mavlink_connection(str(tlog))
    commands = []
    while (m := log.recv_match(type="COMMAND_LONG")) is not None:
        if m.command in ENGAGE:
            commands.append((m._timestamp, m.command))
    assert commands, "no engage command in the tlog"
    early = [c for c in commands if c[0] < sent_goal]
    assert not early, f"sent before the goal ({sent_goal}): {early}"
    assert {M.MAV_CMD_DO_SET_MODE, M.MAV_CMD_COMPONENT_ARM_DISARM} <= {c[1] for c in commands}, commands

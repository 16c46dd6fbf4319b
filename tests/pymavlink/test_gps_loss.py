"""GPS lost mid-flight (issue 28, the estimator's uncertainty): a SITL with `--gps-loss 20,20`
dead-reckons from simulated second 20 for 20 s, as each stack reports it: as a PX4 its
ODOMETRY's pose covariance carries a horizontal deviation growing 0.5 m/s, as an ArduPilot its
EKF_STATUS_REPORT drops the horizontal position flags after 7 s. skylane says so (a WARNING
STATUSTEXT on the command link, a journal line), holds, and once the estimate is good again
(and after its step back onto GPS) flies on to the goal, with no collision. The judges: the
vehicle's LOCAL_POSITION_NED as a ground station hears it, skylane's texts, its journal and the
SITL's exit summary."""

import os
import subprocess

import pytest
from pymavlink import mavutil

from city import stop
from conftest import SITL, free_port
from test_anchor import SKYLANE
from test_fence import join
from test_fence_items import Journal
from test_no_gps import watch

SCALE = 8  # simulated seconds per wall second, both processes
GOAL = (300.0, 0.0, 10.0)
SAID = {"px4": "skylane: position uncertain", "ardupilot": "skylane: EKF has no position"}


def launch(tmp_path, autopilot, start):
    world = tmp_path / "open.yaml"
    world.write_text("buffer: 15.0\nobstacles: []\n")
    daemon_port, gcs_port, cmd_port = free_port(), free_port(), free_port()
    gcs = mavutil.mavlink_connection(f"udpin:127.0.0.1:{gcs_port}", source_system=255)
    sitl = subprocess.Popen(
        [str(SITL), "--world", str(world), "--start", ",".join(map(str, start)), "--time-scale", str(SCALE),
         "--autopilot", autopilot, "--gps-loss", "20,20",
         "--mavlink", f"udpout:127.0.0.1:{daemon_port}", "--mavlink", f"udpout:127.0.0.1:{gcs_port}"],
        stderr=subprocess.PIPE, text=True)
    argv = [str(SKYLANE), "run", "--world", str(world), "--mavlink", f"udpin:127.0.0.1:{daemon_port}",
            "--mavlink", f"udpin:127.0.0.1:{cmd_port}", "--goal", ",".join(map(str, GOAL)),
            "--auto-engage", "--time-scale", str(SCALE)]
    daemon = subprocess.Popen(argv, stderr=subprocess.PIPE, text=True, env={**os.environ, "RUST_LOG": "info"})
    daemon.journal = Journal(daemon)
    cmd = mavutil.mavlink_connection(f"udpout:127.0.0.1:{cmd_port}", source_system=255)
    return gcs, cmd, sitl, daemon


@pytest.mark.parametrize("autopilot,start", [("px4", (0.0, 0.0, 10.0)), ("ardupilot", (0.0, 0.0, 0.0))])
def test_without_gps_skylane_says_so_holds_and_then_arrives(tmp_path, autopilot, start):
    gcs, cmd, sitl, daemon = launch(tmp_path, autopilot, start)
    try:
        join(gcs, cmd)
        engaged, closest, texts = watch(gcs, cmd, autopilot, 60, until_arrived=True, goal=GOAL)
    finally:
        sitl_err = stop(daemon, sitl)
    journal = daemon.journal.text()
    assert engaged, f"never engaged: {journal[-1500:]}"
    assert any(t.startswith(SAID[autopilot]) for t in texts), texts
    assert "the position estimate is uncertain" in journal, journal[-2000:]
    assert "flying on after 5 s of it" in journal, journal[-2000:]
    assert closest < 1.5, f"goal not reached (closest {closest:.1f} m): {journal[-1500:]}"
    assert ", 0 collisions" in sitl_err, sitl_err[-500:]
    print(f"{autopilot} with GPS lost 20 s: said {[t for t in texts if t.startswith(SAID[autopilot])]}")

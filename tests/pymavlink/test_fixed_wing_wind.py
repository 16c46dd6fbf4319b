"""A fixed-wing goto in a 12 m/s headwind and tailwind, as a PX4: `skylane-sitl --model
fixed-wing --wind ...` (airspeed 18-27 m/s, the ground track airspeed plus wind, the estimate
sent as PX4 sends it, WIND_COV) and `skylane run` with the same airframe's limits. skylane's
speed limits are airspeed limits relative to the autopilot's wind: into the wind it flies
slower over the ground, with it faster, and never asks for an airspeed the airframe lacks. The
judges: the SITL's count of setpoints asking an airspeed beyond the airframe and its collision
count, the daemon's solver fallbacks, the GCS's VFR_HUD airspeeds and the pass by the goal."""

import math
import re
import subprocess
import time

import pytest
from pymavlink import mavutil

from city import distance, stop
from conftest import PX4_OFFBOARD, ROOT, SITL, free_port

SKYLANE = ROOT / "target" / "release" / "skylane"
TOWERS = [[500.0, -60.0, 0.0, 560.0, 60.0, 200.0], [1000.0, 40.0, 0.0, 1060.0, 200.0, 200.0]]
START, GOAL = (0.0, 0.0, 60.0), (1500.0, 0.0, 60.0)
# The SITL plane's airframe (skylane_model::fixed_wing::FwLimits), told to skylane.
V_MIN, V_MAX, CRUISE = 18.0, 27.0, 22.0
# The flight is north: a wind toward the south is a headwind.
WINDS = {"headwind": "-12,0", "tailwind": "12,0"}


@pytest.mark.parametrize("air", WINDS)
def test_a_fixed_wing_flies_airspeed_in_a_12_mps_wind_and_arrives(tmp_path, air):
    world = tmp_path / "towers.yaml"
    world.write_text("buffer: 5.0\nobstacles:\n" + "".join(f"  - {{name: t{i}, box: {b}}}\n" for i, b in enumerate(TOWERS)))
    config = tmp_path / "skylane.yaml"
    config.write_text(f"vehicle:\n  profile: fixed-wing\n  v_min: {V_MIN}\n  v_max: {V_MAX}\n  cruise: {CRUISE}\n")
    daemon_port, gcs_port = free_port(), free_port()
    gcs = mavutil.mavlink_connection(f"udpin:127.0.0.1:{gcs_port}", source_system=255)
    sitl = subprocess.Popen(
        [str(SITL), "--model", "fixed-wing", "--world", str(world), "--start", ",".join(map(str, START)),
         "--heading", "0", "--time-scale", "10", "--autopilot", "px4", "--wind", WINDS[air],
         "--mavlink", f"udpout:127.0.0.1:{daemon_port}", "--mavlink", f"udpout:127.0.0.1:{gcs_port}"],
        stderr=subprocess.PIPE, text=True)
    daemon = subprocess.Popen(
        [str(SKYLANE), "run", "--config", str(config), "--world", str(world),
         "--mavlink", f"udpin:127.0.0.1:{daemon_port}", "--goal", ",".join(map(str, GOAL)),
         "--auto-engage", "--time-scale", "10"],
        stderr=subprocess.PIPE, text=True)
    try:
        clearance, closest, offboard = math.inf, math.inf, False
        airspeeds, ground, wind_heard = [], [], False
        deadline = time.monotonic() + 120
        while time.monotonic() < deadline and closest >= 10.0:
            m = gcs.recv_match(blocking=True, timeout=1)
            if m is None:
                continue
            kind = m.get_type()
            if kind == "LOCAL_POSITION_NED":
                p = (m.x, m.y, -m.z)
                clearance = min(clearance, min(distance(p, b) for b in TOWERS))
                closest = min(closest, math.dist(p, GOAL))
            elif kind == "HEARTBEAT" and m.get_srcSystem() == 1:
                offboard |= m.custom_mode == PX4_OFFBOARD
            elif kind == "VFR_HUD" and offboard:
                airspeeds.append(m.airspeed)
                ground.append(m.groundspeed)
            elif kind == "WIND_COV":
                wind_heard |= abs(math.hypot(m.wind_x, m.wind_y) - 12.0) < 0.01
        assert offboard, "never engaged OFFBOARD"
        assert wind_heard, "no WIND_COV of the 12 m/s wind"
        assert closest < 10.0, f"did not pass by the goal (closest {closest:.1f} m)"
        assert clearance > 0.0, clearance
    finally:
        daemon.terminate()
        daemon_err = daemon.communicate(timeout=5)[1]
        sitl_err = stop(daemon, sitl)
    assert ", 0 collisions" in sitl_err, sitl_err[-600:]
    assert ", 0 setpoints asking a fixed-wing for an airspeed beyond its airframe" in sitl_err, sitl_err[-600:]
    assert " (0 refused)" in sitl_err, sitl_err[-600:]
    fallbacks = re.search(r"solver_fallbacks: (\d+)", daemon_err)
    assert fallbacks and fallbacks.group(1) == "0", daemon_err[-1500:]
    assert V_MIN - 0.5 <= min(airspeeds) and max(airspeeds) <= V_MAX + 0.5, (min(airspeeds), max(airspeeds))
    # The wind shows in the ground speed: slower into it, faster with it.
    mean_ground = sum(ground) / len(ground)
    if air == "headwind":
        assert mean_ground < V_MIN, mean_ground
    else:
        assert mean_ground > V_MAX, mean_ground
    print(f"{air}: airspeed {min(airspeeds):.1f}-{max(airspeeds):.1f} m/s, ground speed mean {mean_ground:.1f} m/s, "
          f"closest to goal {closest:.1f} m, clearance {clearance:.1f} m, fallbacks 0")

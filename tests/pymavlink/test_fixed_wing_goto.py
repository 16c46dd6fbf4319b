"""A fixed-wing goto as a ground station sees it, on PX4 and on ArduPlane:
`skylane-sitl --model fixed-wing` and `skylane run --profile fixed-wing --auto-engage` past two
towers. As a PX4 the SITL, like FixedwingPositionControl, flies no velocity- or
acceleration-only setpoint; as an ArduPlane it flies only to the point of a DO_REPOSITION in
latitude and longitude (and circles it), sends no telemetry until asked, and takes
SET_POSITION_TARGET_LOCAL_NED for nothing. The judges: the SITL's own collision and
refused-setpoint counts, and the GCS's reading of its telemetry (OFFBOARD or GUIDED, clearance
from the raw towers, the pass by the goal)."""

import math
import subprocess
import time

import pytest
from pymavlink import mavutil

from city import distance, stop
from conftest import PX4_OFFBOARD, ROOT, SITL, free_port

ARDU_PLANE_GUIDED = 15

SKYLANE = ROOT / "target" / "release" / "skylane"
TOWERS = [[500.0, -60.0, 0.0, 560.0, 60.0, 200.0], [1000.0, 40.0, 0.0, 1060.0, 200.0, 200.0]]
START, GOAL = (0.0, 0.0, 60.0), (1500.0, 0.0, 60.0)


# Per stack: the mode it flies skylane's trajectory in, and how near the goal it passes (a PX4
# flies the line through it; ArduPlane chases a carrot 4 s ahead and cuts inside the loiter).
STACKS = {"px4": (PX4_OFFBOARD, 10.0), "ardupilot": (ARDU_PLANE_GUIDED, 30.0)}


@pytest.mark.parametrize("stack", STACKS)
def test_a_fixed_wing_flies_past_towers_to_its_goal(tmp_path, stack):
    engaged_mode, near = STACKS[stack]
    world = tmp_path / "towers.yaml"
    world.write_text("buffer: 5.0\nobstacles:\n" + "".join(f"  - {{name: t{i}, box: {b}}}\n" for i, b in enumerate(TOWERS)))
    daemon_port, gcs_port = free_port(), free_port()
    gcs = mavutil.mavlink_connection(f"udpin:127.0.0.1:{gcs_port}", source_system=255)
    sitl = subprocess.Popen(
        [str(SITL), "--model", "fixed-wing", "--world", str(world), "--start", ",".join(map(str, START)),
         "--heading", "0", "--time-scale", "5", "--autopilot", stack,
         "--mavlink", f"udpout:127.0.0.1:{daemon_port}", "--mavlink", f"udpout:127.0.0.1:{gcs_port}"],
        stderr=subprocess.PIPE, text=True)
    daemon = subprocess.Popen(
        [str(SKYLANE), "run", "--profile", "fixed-wing", "--world", str(world),
         "--mavlink", f"udpin:127.0.0.1:{daemon_port}", "--goal", ",".join(map(str, GOAL)),
         "--auto-engage", "--time-scale", "5"],
        stderr=subprocess.PIPE, text=True)
    try:
        clearance, closest, offboard = math.inf, math.inf, False
        deadline = time.monotonic() + 90
        while time.monotonic() < deadline and closest >= near:
            m = gcs.recv_match(blocking=True, timeout=1)
            if m is None:
                continue
            if m.get_type() == "LOCAL_POSITION_NED":
                p = (m.x, m.y, -m.z)
                clearance = min(clearance, min(distance(p, b) for b in TOWERS))
                closest = min(closest, math.dist(p, GOAL))
            elif m.get_type() == "HEARTBEAT" and m.get_srcSystem() == 1:
                offboard |= m.custom_mode == engaged_mode
        assert offboard, "never engaged OFFBOARD / GUIDED"
        assert closest < near, f"did not pass by the goal (closest {closest:.1f} m)"
        assert clearance > 0.0, clearance
    finally:
        sitl_err = stop(daemon, sitl)
    assert ", 0 collisions" in sitl_err, sitl_err[-500:]
    # PX4: every setpoint a position one; ArduPlane: none at all (it flies only DO_REPOSITION).
    want = " (0 refused)" if stack == "px4" else " 0 setpoints (0 refused)"
    assert want in sitl_err, sitl_err[-500:]

"""ArduPlane's carrots and its fence, as on a real vehicle: the ArduPilot-personality SITL holds
an inclusion square whose north edge is 250 m past the goal and, like current ArduPlane
(`handle_command_int_do_reposition`, `check_destination_within_fence`), DENIES a DO_REPOSITION
outside it. skylane reads the fence from the autopilot and never sends a carrot whose loiter
circle (ArduPlane circles a guided point at WP_LOITER_RAD, and no tighter than the airframe
turns: skylane's margin is 199 m for the fixed-wing profile) or straight line leaves it (its
carrot runs at least 120 m ahead of the plan, into the margin as the goal nears): it flies the
plan's own point instead and says so once. The judges: skylane's journal (the carrot kept
back, no DO_REPOSITION refused), the GCS's reading of the plane's position (GUIDED, the pass by
the goal, never outside the square) and the SITL's own fence-breach count."""

import math
import subprocess
import time

from pymavlink import mavutil

from city import stop
from conftest import ROOT, SITL, free_port

ARDU_PLANE_GUIDED = 15
SKYLANE = ROOT / "target" / "release" / "skylane"
LAT0, LON0 = 47.397742, 8.545594  # the SITL's default world origin
R_EARTH = 6371000.0
START, GOAL = (0.0, 0.0, 60.0), (600.0, 0.0, 60.0)
# The north edge 250 m past the goal: a plane circling the goal (the plan's point as it ends)
# stays inside by skylane's carrot margin (max(WP_LOITER_RAD 60 m, the profile's 184 m turn at
# cruise) + 15 m = 199 m); the carrot, 4 s and at least 120 m ahead of the plan, comes within
# that margin of the edge in the last seconds before the goal, and is kept back.
SOUTH, NORTH, HALF_WIDTH = -300.0, 850.0, 400.0


def latlon(north, east):
    lat = LAT0 + math.degrees(north / R_EARTH)
    lon = LON0 + math.degrees(east / (R_EARTH * math.cos(math.radians(LAT0))))
    return [round(lat, 7), round(lon, 7)]


def test_arduplane_carrots_stay_inside_its_fence_and_none_is_denied(tmp_path):
    world = tmp_path / "open.yaml"
    world.write_text("buffer: 5.0\nobstacles: []\n")
    fence = tmp_path / "fence.yaml"
    corners = [latlon(n, e) for n, e in
               [(SOUTH, -HALF_WIDTH), (NORTH, -HALF_WIDTH), (NORTH, HALF_WIDTH), (SOUTH, HALF_WIDTH)]]
    fence.write_text(f"inclusion_polygons: [{corners}]\n")
    daemon_port, gcs_port = free_port(), free_port()
    gcs = mavutil.mavlink_connection(f"udpin:127.0.0.1:{gcs_port}", source_system=255)
    sitl = subprocess.Popen(
        [str(SITL), "--model", "fixed-wing", "--world", str(world), "--start", ",".join(map(str, START)),
         "--heading", "0", "--time-scale", "5", "--autopilot", "ardupilot", "--fence", str(fence),
         "--mavlink", f"udpout:127.0.0.1:{daemon_port}", "--mavlink", f"udpout:127.0.0.1:{gcs_port}"],
        stderr=subprocess.PIPE, text=True)
    daemon = subprocess.Popen(
        [str(SKYLANE), "run", "--profile", "fixed-wing", "--world", str(world),
         "--mavlink", f"udpin:127.0.0.1:{daemon_port}", "--goal", ",".join(map(str, GOAL)),
         "--auto-engage", "--time-scale", "5"],
        stderr=subprocess.PIPE, text=True)
    try:
        closest, guided, north_most = math.inf, False, -math.inf
        deadline = time.monotonic() + 40
        # Until it passes by the goal (then it would circle it, out over the edge).
        while time.monotonic() < deadline and closest >= 30.0:
            m = gcs.recv_match(blocking=True, timeout=1)
            if m is None:
                continue
            if m.get_type() == "LOCAL_POSITION_NED":
                closest = min(closest, math.dist((m.x, m.y, -m.z), GOAL))
                north_most = max(north_most, m.x)
            elif m.get_type() == "HEARTBEAT" and m.get_srcSystem() == 1:
                guided |= m.custom_mode == ARDU_PLANE_GUIDED
        assert guided, "never engaged GUIDED"
        assert closest < 30.0, f"did not pass by the goal (closest {closest:.1f} m)"
        assert north_most < NORTH, f"left the fence: {north_most:.1f} m north"
    finally:
        sitl_err = stop(daemon, sitl)
        journal = daemon.stderr.read()
    assert ", 0 collisions, 0 fence breaches" in sitl_err, sitl_err[-500:]
    assert "was not sent (ArduPlane would deny it)" in journal, journal[-2000:]
    # Said once per burst, not once per carrot (five a second).
    bursts = journal.count("of the edge of the geofence's inclusion zone 1 (the loiter circle) was not sent")
    assert 1 <= bursts <= journal.count("carrots inside the geofence again") + 1, journal[-2000:]
    assert "refused MAV_CMD_DO_REPOSITION" not in journal, journal[-2000:]

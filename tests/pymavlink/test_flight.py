"""A whole flight as a ground station sees it: skylane-sitl and `skylane run --auto-engage` on
loopback, a random city neither was written for, and a pymavlink GCS on the SITL's second link
judging clearance from the SITL's own telemetry; once on a clean link and once through 20 %
loss, 50 ms latency, 5 % duplicates and 5 % reordering, where the SITL's own collision count
(printed at exit) is the judge as well, since telemetry is lost too. And once as an ArduCopter
on the ground, sending no telemetry until asked: skylane requests the streams, selects GUIDED,
arms, commands the take-off and flies the city once it is up."""

import math
import subprocess

from pymavlink import mavutil

from city import City, distance, messages, stop
from conftest import ROOT, SITL, free_port

SKYLANE = ROOT / "target" / "release" / "skylane"
SEED = __import__("os").environ.get("SKYLANE_FLIGHT_SEED", "4242")


IMPAIRED = ["--loss", "0.2", "--latency-ms", "50", "--duplicate", "0.05", "--reorder", "0.05"]


def test_a_gcs_watches_the_daemon_fly_a_random_city_without_a_collision(tmp_path):
    fly(tmp_path, [])


def test_an_impaired_link_still_arrives_without_a_collision(tmp_path):
    fly(tmp_path, IMPAIRED)


def test_an_arducopter_takes_off_from_the_ground_and_flies_a_random_city(tmp_path):
    climb = fly(tmp_path, [], stack="ardupilot")
    # GUIDED flies no setpoint on the ground: only the commanded take-off lifts it, straight up.
    assert climb >= 2.0, climb


def fly(tmp_path, faults, stack="px4"):
    city = City(tmp_path / "city.yaml", SEED)
    world, raw = city.path, city.raw
    height = 0.0 if stack == "ardupilot" else 25.0
    start, goal = city.free_near(5.0, 5.0, height), city.free_near(1000.0, 1000.0, 35.0)
    engaged_mode = 4 if stack == "ardupilot" else 6 << 16  # GUIDED, OFFBOARD
    daemon_port, gcs_port = free_port(), free_port()
    gcs = mavutil.mavlink_connection(f"udpin:127.0.0.1:{gcs_port}", source_system=255)
    sitl = subprocess.Popen(
        [str(SITL), "--world", str(world), "--start", ",".join(map(str, start)), "--time-scale", "8",
         "--autopilot", stack,
         "--mavlink", f"udpout:127.0.0.1:{daemon_port}", "--mavlink", f"udpout:127.0.0.1:{gcs_port}"]
        + faults,
        stderr=subprocess.PIPE, text=True,
    )
    daemon = subprocess.Popen(
        [str(SKYLANE), "run", "--world", str(world), "--mavlink", f"udpin:127.0.0.1:{daemon_port}",
         "--goal", ",".join(map(str, goal)), "--auto-engage", "--time-scale", "8"],
        stderr=subprocess.PIPE, text=True,
    )
    try:
        clearance, closest, texts, offboard = float("inf"), float("inf"), [], False
        climb = 0.0  # the height reached straight above the start
        for m in messages(gcs, 120):
            kind = m.get_type()
            if kind == "LOCAL_POSITION_NED":
                p = (m.x, m.y, -m.z)
                if math.hypot(p[0] - start[0], p[1] - start[1]) < 0.5:
                    climb = max(climb, p[2] - start[2])
                clearance = min(clearance, min(distance(p, b) for b in raw))
                to_goal = math.dist(p, goal)
                closest = min(closest, to_goal)
                if to_goal < 1.0 and math.sqrt(m.vx**2 + m.vy**2 + m.vz**2) < 0.3:
                    break
            elif kind == "HEARTBEAT" and m.get_srcSystem() == 1:
                offboard |= m.custom_mode == engaged_mode and bool(m.base_mode & 128)
            elif kind == "STATUSTEXT":
                texts.append(m.text)
        assert offboard, "the daemon never engaged OFFBOARD / GUIDED"
        assert closest < 1.0, f"goal not reached (closest {closest:.1f} m)"
        assert not [t for t in texts if "collision" in t], texts
        assert clearance > 0.0, clearance
    finally:
        sitl_err = stop(daemon, sitl)
    assert ", 0 collisions" in sitl_err, sitl_err[-500:]
    if faults:
        assert " 0 dropped by fault injection" not in sitl_err, sitl_err[-500:]
    return climb

"""Weather as a ground station sees it. Air beyond the airframe: skylane-sitl blowing 14 m/s
straight against the default city flight (drag 0.3/s: 4.2 m/s² of the multicopter's 5 at rest)
and `skylane run --auto-engage` over UDP; a pymavlink GCS on the SITL's second link and on the
daemon's ground-station link hears the daemon's WARNING STATUSTEXT saying it has no headway
within 10 s of OFFBOARD, and the vehicle holds near where it was said instead of crawling on.
Gusts stronger than the airframe's margin (5 m/s rms on 9 m/s, lag 0.6 s): the vehicle is
pushed more than half its buffer off its path while making headway (first within 2 s of
engaging, while the disturbance estimate, which starts there, settles), and the ground
station hears the WARNING with the air's push. An ArduCopter taking off in GUIDED in a steady
crosswind leans against it; skylane reads the push from its ATTITUDE (which ArduPilot sends
only when asked) and takes over with it. And VFR_HUD's airspeed from a multicopter holding
still in wind."""

import math
import re
import subprocess

from pymavlink import mavutil

from city import messages, stop
from conftest import PX4_OFFBOARD, ROOT, SITL, free_port
from test_fence import join
from test_no_gps import launch_with, watch

SKYLANE = ROOT / "target" / "release" / "skylane"
WORLD = ROOT / "config" / "worlds" / "city.yaml"
START, GOAL = (20.0, 20.0, 40.0), (1980.0, 1980.0, 60.0)
# Toward the south-west at 14 m/s: straight against a flight to the north-east.
WIND = f"{-14 / math.sqrt(2):.3f},{-14 / math.sqrt(2):.3f}"
OPEN_GOAL = (300.0, 0.0, 10.0)


def fly(weather):
    """skylane-sitl in `weather` (its flags) over the default city and `skylane run
    --auto-engage` to the far corner, both at x8; a ground station hears the SITL's second link
    and the daemon's ground-station link: (gcs, sitl, daemon)."""
    daemon_port, gcs_port = free_port(), free_port()
    gcs = mavutil.mavlink_connection(f"udpin:127.0.0.1:{gcs_port}", source_system=255)
    point = lambda p: ",".join(map(str, p))
    sitl = subprocess.Popen(
        [str(SITL), "--world", str(WORLD), "--start", point(START), "--time-scale", "8",
         "--mavlink", f"udpout:127.0.0.1:{daemon_port}", "--mavlink", f"udpout:127.0.0.1:{gcs_port}",
         *weather],
        stderr=subprocess.PIPE, text=True)
    daemon = subprocess.Popen(
        [str(SKYLANE), "run", "--world", str(WORLD), "--mavlink", f"udpin:127.0.0.1:{daemon_port}",
         "--mavlink", f"udpout:127.0.0.1:{gcs_port}", "--goal", point(GOAL), "--auto-engage", "--time-scale", "8"],
        stderr=subprocess.PIPE, text=True)
    return gcs, sitl, daemon


def test_a_headwind_beyond_the_airframe_is_said_within_10_s_and_the_vehicle_holds():
    gcs, sitl, daemon = fly(["--wind", WIND, "--drag", "0.3"])
    try:
        engaged_at = said_at = held_at = None
        text, stray, now = None, 0.0, 0.0
        for m in messages(gcs, 60):
            kind = m.get_type()
            if kind == "LOCAL_POSITION_NED" and m.get_srcSystem() == 1:
                now = m.time_boot_ms / 1000.0
                p = (m.x, m.y, -m.z)
                if said_at is not None:
                    held_at = held_at or p
                    stray = max(stray, math.dist(p, held_at))
                    if now - said_at >= 20.0:
                        break
            elif kind == "HEARTBEAT" and m.get_srcSystem() == 1 and engaged_at is None:
                if m.custom_mode == PX4_OFFBOARD and m.base_mode & 128:
                    engaged_at = now
            elif kind == "STATUSTEXT" and "no headway" in m.text and said_at is None:
                said_at, text = now, m
        assert engaged_at is not None, "never engaged"
        assert said_at is not None, "no headway never said"
        assert text.severity == mavutil.mavlink.MAV_SEVERITY_WARNING, text
        assert "air" in text.text and "from" in text.text, text.text
        assert said_at - engaged_at <= 10.0, (engaged_at, said_at)
        assert now - said_at >= 20.0, "the hold was not watched for 20 s"
        # 0.8 m/s² of authority left against the push: it holds, it does not crawl on.
        assert stray < 10.0, stray
    finally:
        sitl_err = stop(daemon, sitl)
    assert ", 0 collisions" in sitl_err, sitl_err[-500:]


def test_pushed_beyond_its_margin_in_gusts_the_vehicle_says_so_with_the_air():
    gcs, sitl, daemon = fly(["--wind", "0,9", "--gust", "5", "--lag", "0.6", "--drag", "0.3", "--seed", "2"])
    try:
        text, engaged, now = None, False, 0.0
        for m in messages(gcs, 60):
            kind = m.get_type()
            if kind == "LOCAL_POSITION_NED" and m.get_srcSystem() == 1:
                now = m.time_boot_ms / 1000.0
                if now > 120.0:
                    break
            elif kind == "HEARTBEAT" and m.get_srcSystem() == 1:
                engaged = engaged or (m.custom_mode == PX4_OFFBOARD and m.base_mode & 128 != 0)
            elif kind == "STATUSTEXT" and "off path" in m.text:
                text = m
                break
        assert engaged, "never engaged"
        assert text is not None, f"not said in {now:.0f} s"
        assert text.severity == mavutil.mavlink.MAV_SEVERITY_WARNING, text
        assert "air" in text.text and "from" in text.text, text.text
    finally:
        sitl_err = stop(daemon, sitl)
    assert ", 0 collisions" in sitl_err, sitl_err[-500:]


def test_an_arducopter_taking_off_in_a_crosswind_is_taken_over_with_the_push_its_lean_shows(tmp_path):
    # 9 m/s toward the east, drag 0.3/s: 2.7 m/s² from the west (270°) on a vehicle at rest.
    world = tmp_path / "open.yaml"
    world.write_text("buffer: 15.0\nobstacles: []\n")
    flags = ["--wind", "0,9", "--drag", "0.3"]
    gcs, cmd, sitl, daemon = launch_with(world, "ardupilot", (0.0, 0.0, 0.0), flags, OPEN_GOAL)
    try:
        join(gcs, cmd)
        engaged, closest, _ = watch(gcs, cmd, "ardupilot", 60, until_arrived=True, goal=OPEN_GOAL)
    finally:
        sitl_err = stop(daemon, sitl)
    journal = daemon.journal.text()
    assert engaged, f"never engaged: {journal[-1500:]}"
    said = re.search(r"taking over from the autopilot's own control with the air pushes "
                     r"([0-9.]+) m/s² from ([0-9]+)°", journal)
    assert said, journal[-2000:]
    push, bearing = float(said.group(1)), float(said.group(2))
    # Still converging at the end of a 4 s climb, and the drift downwind eases the drag.
    assert abs(push - 2.7) < 0.5 and abs(bearing - 270.0) < 10.0, said.group(0)
    assert closest < 1.5, f"goal not reached (closest {closest:.1f} m): {journal[-1500:]}"
    assert ", 0 collisions" in sitl_err, sitl_err[-500:]
    print(f"ArduCopter in a 9 m/s crosswind: {said.group(0)}")


def test_a_multicopter_holding_in_wind_reports_the_wind_as_its_airspeed(sitl):
    s = sitl("--start", "0,0,30", "--wind", "6,0", "--drag", "0.2", "--time-scale", "10")
    # PX4's hold brakes against the drag: after a few seconds still over the ground.
    first = s.recv("LOCAL_POSITION_NED")
    s.recv("LOCAL_POSITION_NED", cond=lambda m: m.time_boot_ms > first.time_boot_ms + 20_000)
    hud = s.recv("VFR_HUD")
    assert hud.groundspeed < 0.5 and abs(hud.airspeed - 6.0) < 0.5, hud

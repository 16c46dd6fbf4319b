"""Indoors, without GPS (issue 26 item 3): a SITL with `--no-gps` (local positions only; no
GPS_GLOBAL_ORIGIN even on request, no HOME_POSITION, GLOBAL_POSITION_INT as each stack sends it
without a fix) holding a geofence it cannot place. A world without `origin`: after
`mavlink.origin_wait_s` skylane flies the local frame, says why the autopilot's geofence is not
used, engages (`--auto-engage`) and arrives, for each personality. A world with an `origin`:
skylane does not engage and says it waits for the EKF origin every 10 s, judged on the daemon's
own journal clock (its timestamps times the time scale, as test_fence_items does). The judges:
the vehicle's LOCAL_POSITION_NED as a ground station on the SITL's second link hears it (the
world is the local frame: no --ekf-origin), its HEARTBEATs, the daemon's journal and the
SITL's collision count."""

import math
import os
import subprocess
import time

from pymavlink import mavutil

from city import stop
from conftest import ARDU_GUIDED, PX4_OFFBOARD, SITL, free_port
from test_anchor import ORIGIN, SKYLANE, to_earth
from test_fence import join
from test_fence_items import Journal

M = mavutil.mavlink
SCALE = 8  # simulated seconds per wall second, both processes
SAY_EVERY_S = 10.0  # daemon/waits.rs
# An exclusion block off to the side of the short flight: it holds latitudes and longitudes.
ZONE = [(-80.0, 60.0), (-60.0, 60.0), (-60.0, 80.0), (-80.0, 80.0)]
GOAL = (40.0, 0.0, 10.0)


def launch(tmp_path, autopilot, start, with_origin):
    world = tmp_path / "open.yaml"
    text = "buffer: 5.0\nobstacles: []\n"
    if with_origin:
        text += f"origin: {{lat: {ORIGIN[0]}, lon: {ORIGIN[1]}, alt: {ORIGIN[2]}}}\n"
    world.write_text(text)
    corners = ", ".join(f"[{lat:.7f}, {lon:.7f}]" for lat, lon, _ in (to_earth(x, y, 0.0) for x, y in ZONE))
    fence = tmp_path / "fence.yaml"
    fence.write_text(f"exclusion_polygons: [[{corners}]]\n")
    flags = ["--no-gps", "--fence", str(fence), "--origin", ",".join(map(str, ORIGIN))]
    return launch_with(world, autopilot, start, flags, GOAL)


def launch_with(world, autopilot, start, sitl_flags, goal):
    """A SITL as `autopilot` at `start` with `sitl_flags` and skylane flying to `goal` in
    `world` (`--auto-engage`, journal read as it comes), both at SCALE, a ground station on
    the SITL's second link and a command link to skylane: (gcs, cmd, sitl, daemon)."""
    daemon_port, gcs_port, cmd_port = free_port(), free_port(), free_port()
    gcs = mavutil.mavlink_connection(f"udpin:127.0.0.1:{gcs_port}", source_system=255)
    sitl = subprocess.Popen(
        [str(SITL), "--world", str(world), "--start", ",".join(map(str, start)), "--time-scale", str(SCALE),
         "--autopilot", autopilot, *sitl_flags,
         "--mavlink", f"udpout:127.0.0.1:{daemon_port}", "--mavlink", f"udpout:127.0.0.1:{gcs_port}"],
        stderr=subprocess.PIPE, text=True)
    argv = [str(SKYLANE), "run", "--world", str(world), "--mavlink", f"udpin:127.0.0.1:{daemon_port}",
            "--mavlink", f"udpin:127.0.0.1:{cmd_port}", "--goal", ",".join(map(str, goal)),
            "--auto-engage", "--time-scale", str(SCALE)]
    daemon = subprocess.Popen(argv, stderr=subprocess.PIPE, text=True, env={**os.environ, "RUST_LOG": "info"})
    daemon.journal = Journal(daemon)
    cmd = mavutil.mavlink_connection(f"udpout:127.0.0.1:{cmd_port}", source_system=255)
    return gcs, cmd, sitl, daemon


def control_mode(autopilot):
    return PX4_OFFBOARD if autopilot == "px4" else ARDU_GUIDED


def watch(gcs, cmd, autopilot, wall_s, until_arrived, goal=GOAL):
    """Listens for `wall_s` (or until at `goal`): whether engaged (armed in the control mode)
    was seen, the closest LOCAL_POSITION_NED to the goal, skylane's texts on the command link."""
    engaged, closest, texts = False, math.inf, []
    deadline, beat = time.monotonic() + wall_s, 0.0
    while time.monotonic() < deadline:
        if time.monotonic() - beat > 0.5:
            beat = time.monotonic()
            cmd.mav.heartbeat_send(M.MAV_TYPE_GCS, M.MAV_AUTOPILOT_INVALID, 0, 0, 0)
        t = cmd.recv_match(type="STATUSTEXT", blocking=False)
        while t is not None:
            texts.append(t.text)
            t = cmd.recv_match(type="STATUSTEXT", blocking=False)
        m = gcs.recv_match(type=["LOCAL_POSITION_NED", "HEARTBEAT"], blocking=True, timeout=0.2)
        if m is None:
            continue
        if m.get_type() == "HEARTBEAT":
            if m.get_srcSystem() == 1:
                engaged |= m.custom_mode == control_mode(autopilot) and bool(m.base_mode & 128)
            continue
        p = (m.x, m.y, -m.z)
        closest = min(closest, math.dist(p, goal))
        if until_arrived and closest < 1.5 and math.hypot(m.vx, m.vy, m.vz) < 0.3:
            break
    return engaged, closest, texts


def fly_without_origin(tmp_path, autopilot, start):
    began = time.monotonic()
    gcs, cmd, sitl, daemon = launch(tmp_path, autopilot, start, with_origin=False)
    try:
        join(gcs, cmd)
        engaged, closest, texts = watch(gcs, cmd, autopilot, 60, until_arrived=True)
    finally:
        sitl_err = stop(daemon, sitl)
    journal = daemon.journal.text()
    assert engaged, f"never engaged: {journal[-1500:]}"
    assert closest < 1.5, f"goal not reached (closest {closest:.1f} m): {journal[-1500:]}"
    assert "no EKF origin from the autopilot after mavlink.origin_wait_s" in journal, journal[-1500:]
    assert "geofence not used: the autopilot's fence (" in journal, journal[-1500:]
    assert "skylane: no GPS, geofence not used" in texts, texts
    assert "waiting for the autopilot's EKF origin" in journal, journal[-1500:]
    assert ", 0 collisions" in sitl_err, sitl_err[-500:]
    print(f"{autopilot} without GPS, world without origin: {time.monotonic() - began:.1f} s wall")


def test_px4_without_gps_in_a_world_without_origin_flies_the_local_frame(tmp_path):
    fly_without_origin(tmp_path, "px4", (0.0, 0.0, 10.0))


def test_arducopter_without_gps_from_the_ground_flies_the_local_frame(tmp_path):
    fly_without_origin(tmp_path, "ardupilot", (0.0, 0.0, 0.0))


def test_a_world_with_an_origin_waits_for_the_ekf_origin_and_says_so_every_10_s(tmp_path):
    began = time.monotonic()
    gcs, cmd, sitl, daemon = launch(tmp_path, "px4", (0.0, 0.0, 10.0), with_origin=True)
    line = "for the autopilot's EKF origin (GPS_GLOBAL_ORIGIN)"
    try:
        join(gcs, cmd)
        # Three sayings are 20 s simulated (2.5 s wall); the deadline is generous.
        deadline, times = time.monotonic() + 30, []
        while time.monotonic() < deadline and len(times) < 3:
            engaged, _, texts = watch(gcs, cmd, "px4", 1.0, until_arrived=False)
            assert not engaged, "engaged without the EKF origin"
            times = daemon.journal.simulated_times(line)
    finally:
        stop(daemon, sitl)
    journal = daemon.journal.text()
    assert len(times) >= 3, f"said {len(times)} times: {journal[-1500:]}"
    gaps = [b - a for a, b in zip(times, times[1:])]
    assert all(SAY_EVERY_S - 0.5 <= g < 2 * SAY_EVERY_S for g in gaps), gaps
    assert "not flying yet" in journal, journal[-1500:]
    assert "engaged:" not in journal, journal[-1500:]
    assert "no EKF origin from the autopilot after" not in journal, "a world with an origin never flies without one"
    print(f"px4 without GPS, world with origin: {time.monotonic() - began:.1f} s wall")

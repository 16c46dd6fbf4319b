"""A surveil mission as a ground station sees it: two `skylane-sitl --model fixed-wing` aircraft
(system ids 11 and 12, each its own process, the paper's default start) and one
`skylane run --config` with `mission.kind: surveil` on loopback. The target comes from the config
first, then moves with COMMAND_INT MAV_CMD_DO_SET_ROI_LOCATION. The test judges from its own
reading of each SITL's LOCAL_POSITION_NED and ATTITUDE, with the camera model of
tests/surveil_judge.py (boresight (0, cos 30°, sin 30°) in the body frame, in view within 20°):
coverage after each approach, separation, and that both aircraft flew on the daemon's
setpoints (OFFBOARD). Once as PX4 fixed-wings (position and velocity setpoints), once as
ArduPlanes (GUIDED, DO_REPOSITION carrots in latitude and longitude)."""

import math
import subprocess
import sys
import time

import pytest
from pymavlink import mavutil

from conftest import PX4_HOLD, PX4_OFFBOARD, ROOT, SITL, free_port

sys.path.insert(0, str(ROOT / "tests"))
from surveil_judge import HALF_FOV, view_angle  # noqa: E402

M = mavutil.mavlink
SKYLANE = ROOT / "target" / "release" / "skylane"
SCALE = 5  # simulated seconds per wall second, daemon and SITLs alike
FLEET = (11, 12)
FIRST, MOVED = (0.0, 0.0), (400.0, 300.0)
APPROACH_S, WATCH_S = 60.0, 50.0  # simulated seconds: fly in, then judge
MIN_COVERAGE = 0.75  # the orbiter keeps it in view nearly all the time once there
# The orbiter (the fleet's first) flies a circle of 150-210 m around the target; the optimised
# UAV is pulled back beyond 500 m (a soft leash) and may still be on its way back.
NEAR_M = {FLEET[0]: 350.0, FLEET[1]: 800.0}


def surveil_config(tmp_path, ports, target):
    """A surveil mission's config for FLEET, listening on `ports`, the target at `target`."""
    links = ", ".join(f"udpin:127.0.0.1:{p}" for p in ports)
    config = tmp_path / "surveil.yaml"
    config.write_text(
        f"""mission:
  kind: surveil
  auto_engage: true
mavlink:
  links: [{links}]
control:
  time_scale: {SCALE}
surveil:
  fleet: [{FLEET[0]}, {FLEET[1]}]
  target: [{target[0]}, {target[1]}]
"""
    )
    return config


def fleet_sitls(stack, daemon_port, gcs_port, extra=(), logs=None):
    """FLEET's SITLs at the paper's start (UAV i at -800, -300 + 600 i, heading north), as
    `stack`, with `extra` flags; their stderr into `logs/sitl-SYSID.log` (else dropped)."""
    procs = []
    for i, sysid in enumerate(FLEET):
        err = (logs / f"sitl-{sysid}.log").open("w") if logs else subprocess.DEVNULL
        procs.append(subprocess.Popen(
            [str(SITL), "--model", "fixed-wing", "--sysid", str(sysid), "--start", f"-800,{-300 + 600 * i},100",
             "--heading", "0", "--speed", "22", "--time-scale", str(SCALE), "--autopilot", stack, *extra,
             "--mavlink", f"udpout:127.0.0.1:{daemon_port}", "--mavlink", f"udpout:127.0.0.1:{gcs_port}"],
            stderr=err,
        ))
    return procs


class Fleet:
    """The newest LOCAL_POSITION_NED and ATTITUDE of each aircraft, as the GCS reads them."""

    def __init__(self, gcs):
        self.gcs, self.pos, self.att, self.modes = gcs, {}, {}, {s: [] for s in FLEET}
        self.min_sep, self.t = math.inf, 0.0

    def pump(self, seconds, on_sample=None):
        """Reads for `seconds` of simulated time (vehicle 11's clock); calls `on_sample(t)`
        on each position report of vehicle 11 once both aircraft have been seen."""
        end = self.t + seconds
        deadline = time.monotonic() + seconds / SCALE * 3 + 10
        while self.t < end:
            assert time.monotonic() < deadline, f"telemetry stopped at t={self.t:.1f}"
            m = self.gcs.recv_match(blocking=True, timeout=1)
            if m is None:
                continue
            sysid, kind = m.get_srcSystem(), m.get_type()
            if sysid not in FLEET:
                continue
            if kind == "HEARTBEAT":
                self.modes[sysid].append((self.t, m.custom_mode))
            elif kind == "ATTITUDE":
                self.att[sysid] = m
            elif kind == "LOCAL_POSITION_NED":
                self.pos[sysid] = m
                if len(self.pos) == 2:
                    a, b = (self.pos[s] for s in FLEET)
                    d = math.hypot(a.x - b.x, a.y - b.y)
                    if d < self.min_sep:
                        self.min_sep, self.min_sep_t = d, self.t
                if sysid == FLEET[0]:
                    self.t = m.time_boot_ms / 1000.0
                    if on_sample and len(self.pos) == 2 and len(self.att) == 2:
                        on_sample(self.t)

    def sees(self, target):
        """True when at least one aircraft has the ground target in its camera."""
        for s in FLEET:
            p, a = self.pos[s], self.att[s]
            if view_angle((p.x, p.y, -p.z), a.yaw, a.roll, (target[0], target[1], 0.0)) <= HALF_FOV:
                return True
        return False

    def coverage(self, target, seconds):
        seen = []
        self.pump(seconds, lambda t: seen.append(self.sees(target)))
        assert len(seen) > 20 * seconds, len(seen)  # 50 Hz telemetry, some lost at most
        return sum(seen) / len(seen)

    def share_in(self, mode, sysid, since, until):
        modes = [m for t, m in self.modes[sysid] if since <= t <= until]
        assert len(modes) > 10, (sysid, modes)
        return sum(m == mode for m in modes) / len(modes)


# Per stack: the mode skylane flies in, the mode once it stops (PX4's offboard failsafe takes
# Hold; ArduPlane has no GUIDED timeout and circles the last carrot in GUIDED).
STACKS = {"px4": (PX4_OFFBOARD, PX4_HOLD), "ardupilot": (15, 15)}


@pytest.mark.parametrize("stack", STACKS)
def test_two_fixed_wings_keep_a_moving_roi_in_view(tmp_path, stack):
    flying, stopped = STACKS[stack]
    daemon_port, cmd_port, gcs_port = free_port(), free_port(), free_port()
    config = surveil_config(tmp_path, [daemon_port, cmd_port], FIRST)
    gcs = mavutil.mavlink_connection(f"udpin:127.0.0.1:{gcs_port}", source_system=255)
    cmd = mavutil.mavlink_connection(f"udpout:127.0.0.1:{cmd_port}", source_system=255, source_component=190)
    log = tmp_path / "skylane.log"
    procs = [subprocess.Popen([str(SKYLANE), "run", "--config", str(config)], stderr=log.open("w"))]
    procs += fleet_sitls(stack, daemon_port, gcs_port)
    try:
        fleet = Fleet(gcs)
        fleet.pump(APPROACH_S)
        first = fleet.coverage(FIRST, WATCH_S)
        assert first >= MIN_COVERAGE, f"first target in view {first:.2f} of the time"

        # Move the target: a frame skylane does not read is refused, a latitude and longitude
        # thousands of kilometres away denied, one nearby accepted.
        cmd.mav.heartbeat_send(M.MAV_TYPE_GCS, M.MAV_AUTOPILOT_INVALID, 0, 0, 0)

        texts = []

        def roi(frame, x, y, command=M.MAV_CMD_DO_SET_ROI_LOCATION):
            cmd.mav.command_int_send(1, 191, frame, command, 0, 0, 0, 0, 0, 0, int(x * 1e4), int(y * 1e4), 0.0)
            return roi_ack(command)

        def roi_ack(command):
            deadline = time.monotonic() + 5
            while time.monotonic() < deadline:
                m = cmd.recv_match(type=["COMMAND_ACK", "STATUSTEXT"], blocking=True, timeout=0.5)
                if m is not None and m.get_type() == "STATUSTEXT":
                    texts.append(m.text)
                elif m is not None and m.command == command:
                    return m.result
            raise AssertionError(f"no COMMAND_ACK for {command}")

        unsupported_frame = 9  # MAV_RESULT_COMMAND_UNSUPPORTED_MAV_FRAME (newer than this pymavlink)
        assert roi(M.MAV_FRAME_BODY_FRD, 47.4e-3, 8.5e-3) == unsupported_frame
        assert roi(M.MAV_FRAME_GLOBAL_INT, 47.4e-3, 8.5e-3) == M.MAV_RESULT_DENIED
        # COMMAND_LONG's params 5-6 are latitude and longitude (the SITL's origin, PX4 SITL's
        # Zurich): 400 m north and 300 m east of it is the moved target.
        lat0, lon0, r = 47.397742, 8.545594, 6_371_000.0
        lat = lat0 + math.degrees(MOVED[0] / r)
        lon = lon0 + math.degrees(MOVED[1] / (r * math.cos(math.radians(lat0))))
        cmd.mav.command_long_send(1, 191, M.MAV_CMD_DO_SET_ROI_LOCATION, 0, 0, 0, 0, 0, lat, lon, 0)
        assert roi_ack(M.MAV_CMD_DO_SET_ROI_LOCATION) == M.MAV_RESULT_ACCEPTED
        moved_at = fleet.t
        fleet.pump(APPROACH_S)
        moved = fleet.coverage(MOVED, WATCH_S)
        assert moved >= MIN_COVERAGE, f"moved target in view {moved:.2f} of the time"
        for s in FLEET:
            p = fleet.pos[s]
            assert math.hypot(p.x - MOVED[0], p.y - MOVED[1]) < NEAR_M[s], (s, p.x, p.y)

        # No target: the daemon stops the setpoints, says so, and the autopilots loiter (PX4 in
        # Hold, ArduPlane in GUIDED round the last carrot).
        assert roi(M.MAV_FRAME_LOCAL_NED, 0, 0, M.MAV_CMD_DO_SET_ROI_NONE) == M.MAV_RESULT_ACCEPTED
        for _ in range(10):  # up to 20 simulated seconds for both to fall back to Hold
            fleet.pump(2.0)
            if all(fleet.modes[s] and fleet.modes[s][-1][1] == stopped for s in FLEET):
                break
        deadline = time.monotonic() + 5
        while not any("no surveil target" in t for t in texts) and time.monotonic() < deadline:
            m = cmd.recv_match(type="STATUSTEXT", blocking=True, timeout=0.5)
            if m is not None:
                texts.append(m.text)
        # Placed by the stack's own projection (ArduPilot's radius is 0.1 % longer): within 2 m.
        new = [t.split("New surveil target ")[1] for t in texts if "New surveil target " in t]
        assert new and math.dist(map(float, new[-1].split(",")), MOVED) <= 2.0, texts
        assert any("no surveil target" in t for t in texts), texts
        for s in FLEET:
            assert fleet.modes[s][-1][1] == stopped, (s, fleet.modes[s][-3:])

        assert fleet.min_sep >= 30.0, f"aircraft came {fleet.min_sep:.1f} m apart"
        for s in FLEET:  # PX4 stays in OFFBOARD only on a stream of setpoints addressed to it
            share = fleet.share_in(flying, s, since=20.0, until=moved_at + APPROACH_S + WATCH_S)
            assert share >= 0.95, f"vehicle {s} in OFFBOARD / GUIDED {share:.2f} of the time"
        assert procs[0].poll() is None, log.read_text()
        print(log.read_text())
        print(f"coverage {first:.3f} then {moved:.3f} (moved at t={moved_at:.0f} s), "
              f"min separation {fleet.min_sep:.1f} m at t={fleet.min_sep_t:.0f}")
    finally:
        for p in procs:
            p.terminate()
        for p in procs:
            try:
                p.wait(timeout=5)
            except subprocess.TimeoutExpired:
                p.kill()
        gcs.close()
        cmd.close()

"""`skylane run --tlog` on a short SITL flight: pymavlink's mavlogdump.py reads the log
(heartbeats, the SITL's LOCAL_POSITION_NED, the daemon's acceleration setpoints, with
monotone wall-clock timestamps), and `skylane report` summarises and plots it within the
airframe's limits."""

import json
import math
import re
import signal
import subprocess
import sys
import time
from pathlib import Path

from pymavlink import mavutil

from conftest import ACCEL_MASK, ROOT, SITL, free_port

SKYLANE = ROOT / "target" / "release" / "skylane"
MAVLOGDUMP = Path(sys.executable).parent / "mavlogdump.py"
START, GOAL = (20.0, 20.0, 40.0), (200.0, 140.0, 50.0)


def fly(tmp_path, tlog):
    """Flies START to GOAL in config/worlds/city.yaml with the daemon logging to `tlog`;
    returns once the GCS sees the vehicle settle at the goal (or after 60 s)."""
    world = ROOT / "config" / "worlds" / "city.yaml"
    daemon_port, gcs_port = free_port(), free_port()
    gcs = mavutil.mavlink_connection(f"udpin:127.0.0.1:{gcs_port}", source_system=255)
    sitl = subprocess.Popen(
        [str(SITL), "--world", str(world), "--start", ",".join(map(str, START)), "--time-scale", "8",
         "--mavlink", f"udpout:127.0.0.1:{daemon_port}", "--mavlink", f"udpout:127.0.0.1:{gcs_port}"],
        stderr=subprocess.DEVNULL,
    )
    daemon = subprocess.Popen(
        [str(SKYLANE), "run", "--world", str(world), "--mavlink", f"udpin:127.0.0.1:{daemon_port}",
         "--goal", ",".join(map(str, GOAL)), "--auto-engage", "--time-scale", "8", "--tlog", str(tlog)],
        stderr=subprocess.PIPE, text=True,
    )
    try:
        deadline = time.monotonic() + 60
        while time.monotonic() < deadline:
            m = gcs.recv_match(type="LOCAL_POSITION_NED", blocking=True, timeout=1)
            assert daemon.poll() is None, daemon.stderr.read()
            if m is not None and math.dist((m.x, m.y, -m.z), GOAL) < 1.0 and math.hypot(m.vx, m.vy, m.vz) < 0.3:
                break
        daemon.send_signal(signal.SIGTERM)  # the shutdown path flushes the log
        assert daemon.wait(timeout=10) == 0, daemon.stderr.read()
    finally:
        if daemon.poll() is None:
            daemon.kill()
        sitl.terminate()
        sitl.wait(timeout=5)
        gcs.close()


def test_the_daemons_tlog_is_read_by_mavlogdump_and_reported_within_limits(tmp_path):
    tlog = tmp_path / "flight.tlog"
    began = time.time()
    fly(tmp_path, tlog)
    ended = time.time()

    dump = subprocess.run([sys.executable, str(MAVLOGDUMP), "--format", "json", str(tlog)],
                          capture_output=True, text=True, check=True)
    rows = [json.loads(line) for line in dump.stdout.splitlines() if line.startswith("{")]
    kinds = {r["meta"]["type"] for r in rows}
    assert {"HEARTBEAT", "LOCAL_POSITION_NED", "SET_POSITION_TARGET_LOCAL_NED"} <= kinds, kinds
    stamps = [r["meta"]["timestamp"] for r in rows]
    assert all(a <= b for a, b in zip(stamps, stamps[1:])), "timestamps run back"
    assert began - 1 <= stamps[0] and stamps[-1] <= ended + 1, (began, stamps[0], stamps[-1], ended)
    setpoints = [r["data"] for r in rows if r["meta"]["type"] == "SET_POSITION_TARGET_LOCAL_NED"]
    assert all(s["type_mask"] == ACCEL_MASK and s["target_system"] == 1 for s in setpoints)
    sidecar = [json.loads(line) for line in (tmp_path / "flight.tlog.plan.jsonl").read_text().splitlines()]
    assert sidecar[0]["kind"] == "header" and sidecar[0]["goal"] == list(GOAL)
    assert any(line["kind"] == "plan" for line in sidecar[1:])

    svg, out = tmp_path / "flight.svg", tmp_path / "flight.json"
    report = subprocess.run([str(SKYLANE), "report", str(tlog), "--svg", str(svg), "--json", str(out)],
                            capture_output=True, text=True, check=True)
    assert "max |a| setpoint" in report.stdout, report.stdout
    assert svg.stat().st_size > 10_000 and svg.read_text().lstrip().startswith("<svg")
    s = json.loads(out.read_text())["summary"]
    assert s["frames_in"] > 0 and s["frames_out"] > 0 and s["positions"] > 0 and s["setpoints"] > 0
    assert s["read"]["corrupt"] == 0 and s["read"]["truncated_bytes"] == 0, s["read"]
    assert 0 < s["max_speed"] <= s["v_max"] + 0.5, s
    assert 0 < s["max_accel"] <= s["a_max"] + 1e-3, s
    assert s["final_distance_to_goal"] < 1.0, s
    seconds = float(re.search(r"duration: ([0-9.]+) s", report.stdout).group(1))
    assert abs(seconds - (stamps[-1] - stamps[0])) < 0.2, report.stdout

    # A log cut mid-record and with garbage inside is still read, and what was skipped is said.
    data = tlog.read_bytes()
    broken = tmp_path / "broken.tlog"
    broken.write_bytes(data[: len(data) // 2] + b"\x00" * 50 + data[len(data) // 2: -7])
    report = subprocess.run([str(SKYLANE), "report", str(broken), "--svg", str(tmp_path / "b.svg"), "--json", str(out)],
                            capture_output=True, text=True, check=True)
    r = json.loads(out.read_text())["summary"]["read"]
    assert r["corrupt"] >= 1 and r["truncated_bytes"] > 0 and r["records"] >= len(rows) - 3, r


def dump_kinds(tlog):
    """The message types mavlogdump.py reads from `tlog`."""
    dump = subprocess.run([sys.executable, str(MAVLOGDUMP), "--format", "json", str(tlog)],
                          capture_output=True, text=True, check=True)
    return {json.loads(line)["meta"]["type"] for line in dump.stdout.splitlines() if line.startswith("{")}


def test_a_second_run_with_the_same_tlog_keeps_the_first_flights_log(tmp_path):
    """Issue 25 item 4: `run --tlog` (or `log.tlog` and a restart) never truncates an
    earlier log; the second flight logs to `flight.1.tlog` beside it."""
    tlog = tmp_path / "flight.tlog"
    fly(tmp_path, tlog)
    first = tlog.read_bytes()
    fly(tmp_path, tlog)
    second = tmp_path / "flight.1.tlog"
    assert tlog.read_bytes() == first, "the first flight's log was changed"
    assert second.exists() and (tmp_path / "flight.1.tlog.plan.jsonl").exists()
    for log in (tlog, second):
        kinds = dump_kinds(log)
        assert {"HEARTBEAT", "LOCAL_POSITION_NED", "SET_POSITION_TARGET_LOCAL_NED"} <= kinds, (log, kinds)

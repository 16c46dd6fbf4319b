"""Issue 27: the daemon and the SITL both carry a 32,000-building street-grid city (written
here, in the shape of `skylane_model::world::street_grid`: ~100 m blocks between 15-30 m
streets, 2 x 3 lots a block, heights 8-120 m, buffer 5 m), and the daemon flies a goal a few
blocks away through the streets below the roofs: a plan is made, the vehicle arrives, the SITL
counts 0 collisions, and the daemon's peak RSS (VmHWM) stays within 150 MB. Timing is printed,
never asserted: the first plan's time from the journal, the SITL's physics-rate slips.

Also a script: `python test_big_city.py OUT.yaml [BUILDINGS]` writes the city, and
`python test_big_city.py --fly [TIME_SCALE] [BX,BY | corner]` flies it once, BX and BY blocks
on from the middle or corner to corner (`BIG_CITY_BINS=DIR`: DIR's binaries), and prints the
figures."""

import math
import os
import random
import re
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from pymavlink import mavutil

from city import send_goal, stop
from conftest import ROOT, SITL, free_port

SKYLANE = ROOT / "target" / "release" / "skylane"
BUFFER = 5.0
STREETS = (15.0, 20.0, 30.0)


def street_grid(buildings, seed=1):
    """(text, xs, ys): the world YAML of about `buildings` buildings, and the blocks' spans
    along x and along y (the streets are the gaps between them)."""
    rng = random.Random(seed)
    n = max(1, math.ceil(math.sqrt(math.ceil(buildings / 6) / 0.96)))

    def edges():
        at, out = 0.0, []
        for _ in range(n):
            side = rng.uniform(80.0, 120.0)
            out.append((at, at + side))
            at += side + rng.choice(STREETS)
        return out

    def cuts(lo, hi, parts):
        w = [rng.uniform(0.6, 1.4) for _ in range(parts)]
        out, at = [lo], lo
        for x in w:
            at += (hi - lo) * x / sum(w)
            out.append(at)
        out[parts] = hi
        return out

    xs, ys = edges(), edges()
    rows = []
    for x0, x1 in xs:
        for y0, y1 in ys:
            cx, cy = cuts(x0, x1, 2), cuts(y0, y1, 3)
            for i in range(2):
                for j in range(3):
                    if rng.random() < 0.04:
                        continue
                    s = [rng.uniform(0.0, 4.0) for _ in range(4)]
                    h = 8.0 + 112.0 * rng.random() ** 3
                    rows.append(f"  - [{cx[i] + s[0]:.2f}, {cy[j] + s[1]:.2f}, 0, "
                                f"{cx[i + 1] - s[2]:.2f}, {cy[j + 1] - s[3]:.2f}, {h:.1f}]\n")
    text = f"# street grid, {len(rows)} buildings\nbuffer: {BUFFER}\nobstacles:\n" + "".join(rows)
    return text, xs, ys


def crossing(xs, ys, i, j, z):
    """The middle of the crossing after block column i and block row j, at height z."""
    return ((xs[i][1] + xs[i + 1][0]) / 2, (ys[j][1] + ys[j + 1][0]) / 2, z)


def vm_hwm_kb(pid):
    for line in Path(f"/proc/{pid}/status").read_text().splitlines():
        if line.startswith("VmHWM:"):
            return int(line.split()[1])
    raise AssertionError("no VmHWM")


def cpu_s(pid):
    """User plus system CPU seconds of process `pid` so far."""
    fields = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")


def fly(tmp, time_scale=8, blocks=(3, 2), buildings=32000, wall_s=60, bins=(SITL, SKYLANE)):
    """Flies the city once with the (SITL, daemon) binaries `bins`; a dict of what was seen."""
    text, xs, ys = street_grid(buildings)
    world = Path(tmp) / "big.yaml"
    world.write_text(text)
    # Start over a crossing near the middle, the goal a few blocks on, both at 30 m: below
    # most of the towers, so the plan goes round them.
    i, j = len(xs) // 2, len(ys) // 2
    if blocks is None:  # corner to corner
        i, j, blocks = 0, 0, (len(xs) - 2, len(ys) - 2)
    start = crossing(xs, ys, i, j, 30.0)
    goal = crossing(xs, ys, i + blocks[0], j + blocks[1], 30.0)
    daemon_port, gcs_port, cmd_port = free_port(), free_port(), free_port()
    gcs = mavutil.mavlink_connection(f"udpin:127.0.0.1:{gcs_port}", source_system=255)
    cmd = mavutil.mavlink_connection(f"udpout:127.0.0.1:{cmd_port}", source_system=255)
    began = time.monotonic()
    sitl = subprocess.Popen(
        [str(bins[0]), "--world", str(world), "--start", ",".join(map(str, start)),
         "--time-scale", str(time_scale),
         "--mavlink", f"udpout:127.0.0.1:{daemon_port}", "--mavlink", f"udpout:127.0.0.1:{gcs_port}"],
        stderr=subprocess.PIPE, text=True,
    )
    daemon = subprocess.Popen(
        [str(bins[1]), "run", "--world", str(world), "--mavlink", f"udpin:127.0.0.1:{daemon_port}",
         "--mavlink", f"udpin:127.0.0.1:{cmd_port}", "--auto-engage", "--time-scale", str(time_scale)],
        stderr=subprocess.PIPE, text=True,
    )
    seen = {"start": start, "goal": goal, "closest": float("inf"), "texts": []}
    try:
        ack = send_goal(cmd, goal, tries=40)
        seen["ack"] = ack
        deadline = time.monotonic() + (wall_s if ack == mavutil.mavlink.MAV_RESULT_ACCEPTED else 0)
        while time.monotonic() < deadline:
            m = gcs.recv_match(blocking=True, timeout=1)
            if m is None:
                continue
            if m.get_type() == "LOCAL_POSITION_NED":
                d = math.dist((m.x, m.y, -m.z), goal)
                seen["closest"] = min(seen["closest"], d)
                if d < 1.0 and math.sqrt(m.vx**2 + m.vy**2 + m.vz**2) < 0.3:
                    break
            elif m.get_type() == "STATUSTEXT":
                seen["texts"].append(m.text)
        seen["vm_hwm_kb"] = vm_hwm_kb(daemon.pid)
        seen["sitl_vm_hwm_kb"] = vm_hwm_kb(sitl.pid)
        seen["sitl_cpu_s"] = cpu_s(sitl.pid)
    finally:
        seen["sitl_err"] = stop(daemon, sitl)
        seen["journal"] = daemon.stderr.read()
        gcs.close()
        cmd.close()
    seen["wall_s"] = time.monotonic() - began
    plans = re.findall(r"plan made: .* in (\d+) ms", seen["journal"])
    seen["plan_ms"] = [int(p) for p in plans]
    slips = re.search(r"(\d+) physics-rate slips", seen["sitl_err"])
    seen["slips"] = int(slips.group(1)) if slips else None
    collisions = re.search(r"(\d+) collisions", seen["sitl_err"])
    seen["collisions"] = int(collisions.group(1)) if collisions else None
    loaded = re.search(r"world '.*?': (\d+) buildings.*", seen["journal"])
    seen["loaded"] = loaded.group(0) if loaded else None
    return seen


def report(seen):
    print(f"\nbig city: goal {seen['goal']} from {seen['start']}, ack {seen.get('ack')}; "
          f"plans {seen['plan_ms']} ms (first after the goal: "
          f"{seen['plan_ms'][0] if seen['plan_ms'] else None}); daemon VmHWM "
          f"{seen.get('vm_hwm_kb', 0) / 1024:.1f} MB, SITL VmHWM {seen.get('sitl_vm_hwm_kb', 0) / 1024:.1f} MB; "
          f"SITL slips {seen['slips']}, collisions {seen['collisions']}; closest {seen['closest']:.2f} m; "
          f"SITL CPU {seen.get('sitl_cpu_s', 0):.2f} s; wall {seen['wall_s']:.1f} s")


def test_the_daemon_flies_a_32000_building_city_the_sitl_also_holds(tmp_path):
    seen = fly(tmp_path)
    report(seen)
    assert seen["ack"] == mavutil.mavlink.MAV_RESULT_ACCEPTED, seen["journal"][-2000:]
    assert seen["plan_ms"], seen["journal"][-2000:]
    assert seen["closest"] < 1.0, f"goal not reached (closest {seen['closest']:.1f} m)"
    assert not [t for t in seen["texts"] if "collision" in t], seen["texts"]
    assert seen["collisions"] == 0, seen["sitl_err"][-500:]
    assert seen["vm_hwm_kb"] <= 150 * 1024, f"daemon VmHWM {seen['vm_hwm_kb']} kB"
    # The slips are reported (their number is timing: printed, not asserted).
    assert seen["slips"] is not None, seen["sitl_err"][-500:]


if __name__ == "__main__":
    if sys.argv[1:2] == ["--fly"]:
        scale = float(sys.argv[2]) if len(sys.argv) > 2 else 1
        blocks = sys.argv[3] if len(sys.argv) > 3 else "3,2"
        blocks = None if blocks == "corner" else tuple(int(b) for b in blocks.split(","))
        # BIG_CITY_BINS=DIR flies DIR's skylane-sitl and skylane (e.g. a build to compare).
        d = os.environ.get("BIG_CITY_BINS")
        bins = (Path(d) / "skylane-sitl", Path(d) / "skylane") if d else (SITL, SKYLANE)
        with tempfile.TemporaryDirectory() as d:
            report(fly(d, time_scale=scale, blocks=blocks, wall_s=1200, bins=bins))
    else:
        Path(sys.argv[1]).write_text(street_grid(int(sys.argv[2]) if len(sys.argv) > 2 else 32000)[0])

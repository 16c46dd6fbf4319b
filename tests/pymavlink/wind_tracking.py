"""Tracking in wind, as a script (not collected by pytest): skylane-sitl with weather flags and
`skylane run` over UDP fly the default city flight (config/worlds/city.yaml, 20,20,40 to
1980,1980,60) once per disturbance-estimate bandwidth, in the same run, and the SITL's own
ground truth (`--record`) is measured against the planned path (`skylane plan`).

    target/pyenv/bin/python tests/pymavlink/wind_tracking.py 0,1.5 -- --wind 8,0 --drag 0.2

prints one line per bandwidth: arrived, mean and worst distance from the path (metres), the
SITL's collision count. The flags after `--` go to skylane-sitl as they are."""

import csv
import json
import math
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from conftest import ROOT, SITL, free_port

SKYLANE = ROOT / "target" / "release" / "skylane"
WORLD = ROOT / "config" / "worlds" / "city.yaml"
START, GOAL = (20.0, 20.0, 40.0), (1980.0, 1980.0, 60.0)
SCALE = 8


def off_path(p, path):
    """Distance from p to the polyline `path`."""
    best = math.inf
    for a, b in zip(path, path[1:]):
        ab = [b[i] - a[i] for i in range(3)]
        ap = [p[i] - a[i] for i in range(3)]
        n = sum(c * c for c in ab)
        t = 0.0 if n == 0 else max(0.0, min(1.0, sum(ab[i] * ap[i] for i in range(3)) / n))
        best = min(best, math.dist(p, [a[i] + t * ab[i] for i in range(3)]))
    return best


def track(record):
    """The recorded true positions (a row still being written is skipped)."""
    out = []
    with open(record, newline="") as f:
        for r in csv.DictReader(f):
            try:
                out.append((float(r["x"]), float(r["y"]), float(r["z"])))
            except (TypeError, ValueError, KeyError):
                continue
    return out


def fly(bandwidth, weather, wall_s=150):
    """One flight at `bandwidth` in `weather` (skylane-sitl flags): the figures."""
    work = Path(tempfile.mkdtemp(prefix="skylane-wind-"))
    config = work / "skylane.yaml"
    config.write_text(f"mpc:\n  disturbance_bandwidth: {bandwidth}\n")
    point = lambda p: ",".join(map(str, p))
    plan = subprocess.run(
        [str(SKYLANE), "plan", "--world", str(WORLD), "--from", point(START), "--to", point(GOAL),
         "--json"], capture_output=True, text=True, check=True)
    path = json.loads(plan.stdout)["path"]
    record, port = work / "truth.csv", free_port()
    sitl = subprocess.Popen(
        [str(SITL), "--world", str(WORLD), "--start", point(START), "--time-scale", str(SCALE),
         "--mavlink", f"udpout:127.0.0.1:{port}", "--record", str(record)] + weather,
        stderr=subprocess.PIPE, text=True)
    daemon = subprocess.Popen(
        [str(SKYLANE), "run", "--config", str(config), "--world", str(WORLD), "--mavlink",
         f"udpin:127.0.0.1:{port}", "--goal", point(GOAL), "--auto-engage",
         "--time-scale", str(SCALE)], stderr=subprocess.PIPE, text=True)
    arrived, deadline = False, time.monotonic() + wall_s
    try:
        while time.monotonic() < deadline and daemon.poll() is None and sitl.poll() is None:
            time.sleep(2)
            try:
                flown = track(record)
            except (OSError, ValueError, KeyError):
                continue
            if flown and math.dist(flown[-1], GOAL) < 1.5:
                arrived = True
                break
    finally:
        for p in (daemon, sitl):
            p.terminate()
        summary = sitl.communicate(timeout=30)[1]
        daemon.communicate(timeout=30)
    flown = track(record)[::25]
    errors = [off_path(p, path) for p in flown]
    collisions = [w for line in summary.splitlines() if "collisions" in line
                  for w in line.split(",") if "collisions" in w]
    return {"bandwidth": bandwidth, "arrived": arrived,
            "mean_m": round(sum(errors) / len(errors), 3), "worst_m": round(max(errors), 2),
            "sitl": collisions[-1].strip() if collisions else "no summary"}


def main(argv):
    if not argv or argv[0].startswith("-"):
        sys.exit(__doc__)
    weather = argv[argv.index("--") + 1:] if "--" in argv else []
    for bandwidth in argv[0].split(","):
        print(json.dumps(fly(float(bandwidth), weather)), flush=True)


if __name__ == "__main__":
    main(sys.argv[1:])

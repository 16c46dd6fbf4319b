"""`skylane plan --out` and `--mission` read back by the tools operators use: a `.plan` by
MAVSDK's `mission_raw.import_qgroundcontrol_mission` (its plugins need a discovered system,
so a skylane-sitl is started), a `.waypoints` by pymavlink's `mavwp.MAVWPLoader`, both with
the same waypoints; a QGroundControl plan whose straight legs cross buildings comes back from
`plan --mission` with every straight leg clear of the raw buildings by the buffer, as judged
here by a segment-box distance of our own (not the planner's code), and the operator's
non-navigation items in their original order. No flight: about 2 s."""

import json
import math
import subprocess

import pytest
from pymavlink import mavwp

from conftest import ROOT, SITL, free_port

SKYLANE = ROOT / "target" / "release" / "skylane"
R = 6_371_008.8  # the world plane's sphere (model/src/geo/equirect.rs)
LAT0, LON0, ALT0 = 47.397742, 8.545594, 488.0
BUFFER = 20.0
BUILDINGS = [  # config/worlds/paper.yaml
    [150, 100, 0, 300, 300, 140],
    [400, 350, 0, 550, 560, 260],
    [600, 150, 0, 760, 330, 110],
    [680, 620, 0, 850, 820, 190],
]


def world(tmp_path):
    text = (ROOT / "config" / "worlds" / "paper.yaml").read_text()
    path = tmp_path / "paper_geo.yaml"
    path.write_text(text + f"\norigin: {{lat: {LAT0}, lon: {LON0}, alt: {ALT0}}}\n")
    return path


def skylane(*args):
    out = subprocess.run([str(SKYLANE), *map(str, args)], capture_output=True, text=True, timeout=60)
    assert out.returncode == 0, out.stderr
    return out.stdout


def to_world(lat, lon):
    x = math.radians(lat - LAT0) * R
    y = math.radians(lon - LON0) * R * math.cos(math.radians(LAT0))
    return x, y


def to_latlon(x, y):
    return LAT0 + math.degrees(x / R), LON0 + math.degrees(y / (R * math.cos(math.radians(LAT0))))


def box_distance(p, b):
    d = [max(b[k] - p[k], 0.0, p[k] - b[k + 3]) for k in range(3)]
    return math.sqrt(sum(c * c for c in d))


def segment_box_distance(a, b, box):
    """min over t of |a + t (b - a) - box|: convex in t, so bisect on the sign of its slope."""
    f = lambda t: box_distance([a[k] + t * (b[k] - a[k]) for k in range(3)], box)
    lo, hi, h = 0.0, 1.0, 1e-9
    for _ in range(100):
        mid = (lo + hi) / 2
        if f(min(mid + h, 1.0)) < f(max(mid - h, 0.0)):
            lo = mid
        else:
            hi = mid
    return min(f(0.0), f(1.0), f((lo + hi) / 2))


def legs(items, home=(0.0, 0.0)):
    """The straight legs flown, as MISSION_ITEM_INT carries the points (1e-7 degrees), in world
    metres (relative altitudes above the ground at home), as PX4 and ArduPilot fly them: a
    take-off climbs over home; waypoints and loiters (16, 17, 19) at their points; a landing
    (21) flies level over its spot at the height flown, then descends; RTL (20) over home at
    the height flown but at least 15 m (ArduCopter's RTL_ALT); ROI and DO items are not flown
    to. DO_JUMP legs are not listed."""
    pts, z = [], None
    for it in items:
        lat, lon, alt = it["params"][4:7]
        cmd = it["command"]
        placed = it["frame"] in (3, 6) and lat is not None and (lat, lon) != (0, 0)
        xy = to_world(round(lat * 1e7) / 1e7, round(lon * 1e7) / 1e7) if placed else None
        if cmd == 22:
            p = (*home, alt)
        elif cmd in (16, 17, 19) and placed:
            p = (*xy, alt)
        elif cmd == 21 and placed:
            p = (*xy, z if z is not None else alt + 15)
        elif cmd == 20:
            p = (*home, max(z if z is not None else 0.0, 15.0))
        else:
            continue
        z = p[2]
        pts.append(p)
    return list(zip(pts, pts[1:]))


def clearance(leg):
    return min(segment_box_distance(leg[0], leg[1], b) for b in BUILDINGS)


def test_a_plan_and_a_waypoints_file_read_back_in_mavsdk_and_mavwp_with_the_same_waypoints(tmp_path):
    mavsdk = pytest.importorskip("mavsdk")
    from mavsdk.plugins.mission_raw import MissionRaw

    w = world(tmp_path)
    plan, wpl = tmp_path / "path.plan", tmp_path / "path.waypoints"
    path = json.loads(skylane("plan", "--world", w, "--from", "0,0,60", "--to", "1000,1000,100", "--json", "--out", plan))["path"]
    skylane("plan", "--world", w, "--from", "0,0,60", "--to", "1000,1000,100", "--out", wpl)

    loader = mavwp.MAVWPLoader()
    assert loader.load(str(wpl)) == len(path) + 1, "line 0 is home"
    home = loader.wp(0)
    assert (round(home.x, 6), round(home.y, 6), home.z) == (LAT0, LON0, ALT0)
    from_wpl = [(w.x, w.y, w.z) for w in (loader.wp(i) for i in range(1, loader.count()))]
    assert all(loader.wp(i).command == 16 and loader.wp(i).frame == 3 for i in range(1, loader.count()))

    port = free_port()
    proc = subprocess.Popen([str(SITL), "--start", "0,0,0", "--mavlink", f"udpout:127.0.0.1:{port}"], stderr=subprocess.PIPE, text=True)
    try:
        sdk = mavsdk.Mavsdk(mavsdk.Configuration.create_with_component_type(mavsdk.ComponentType.GROUND_STATION))
        sdk.add_any_connection(f"udpin://127.0.0.1:{port}")
        system = sdk.first_autopilot(15.0)
        assert system is not None, "MAVSDK did not discover the SITL"
        imported = MissionRaw(system).import_qgroundcontrol_mission(str(plan))
    finally:
        proc.terminate()
        proc.wait(timeout=5)
    items = imported.mission_items
    assert [(i.command, i.frame, i.autocontinue) for i in items] == [(16, 3, 1)] * len(path)
    from_plan = [(i.x / 1e7, i.y / 1e7, i.z) for i in items]
    assert len(from_plan) == len(from_wpl) == len(path)
    for (la, lo, z), (lb, lob, zb), p in zip(from_plan, from_wpl, path):
        assert abs(la - lb) < 1.5e-7 and abs(lo - lob) < 1.5e-7 and abs(z - zb) < 1e-3, (la, lo, lb, lob)
        x, y = to_world(la, lo)
        assert math.hypot(x - p[0], y - p[1]) < 0.05 and abs(z - p[2]) < 1e-3, (x, y, p)


def operator_plan(tmp_path):
    def wp(cmd, x, y, z):
        lat, lon = to_latlon(x, y)
        return {"type": "SimpleItem", "command": cmd, "frame": 3, "autoContinue": True, "params": [0, 0, 0, None, lat, lon, z]}

    def do(cmd, *p):
        return {"type": "SimpleItem", "command": cmd, "frame": 2, "autoContinue": True, "params": list(p) + [0] * (7 - len(p))}

    items = [
        wp(22, 0, 0, 30),
        wp(16, 20, 20, 60),
        do(178, 1, 8, -1),  # DO_CHANGE_SPEED
        wp(16, 1000, 1000, 100),  # across A, B, C or D
        do(206, 25, 0, 1),  # DO_SET_CAM_TRIGG_DIST
        wp(16, 450, 0, 80),
        do(206, 0, 0, 1),
        wp(16, 100, 200, 50),  # back through A
        do(20),  # RTL
    ]
    plan = {"fileType": "Plan", "version": 1, "groundStation": "QGroundControl",
            "mission": {"version": 2, "firmwareType": 12, "vehicleType": 2, "cruiseSpeed": 15, "hoverSpeed": 5,
                        "plannedHomePosition": [LAT0, LON0, ALT0], "items": items},
            "geoFence": {"version": 2, "polygons": [], "circles": []},
            "rallyPoints": {"version": 2, "points": []}}
    path = tmp_path / "operator.plan"
    path.write_text(json.dumps(plan))
    return path, items


def test_plan_mission_writes_a_plan_whose_every_straight_leg_clears_the_raw_buildings(tmp_path):
    w = world(tmp_path)
    src, items = operator_plan(tmp_path)
    crossing = [leg for leg in legs(items) if clearance(leg) < BUFFER]
    assert len(crossing) >= 2, "the operator's own legs cross buildings"
    out = tmp_path / "safe.plan"
    skylane("plan", "--world", w, "--mission", src, "--out", out)
    written = json.loads(out.read_text())["mission"]["items"]
    worst = min(clearance(leg) for leg in legs(written))
    assert worst >= BUFFER, worst
    ours = [(it["command"], it["params"]) for it in items]
    kept = [(it["command"], it["params"]) for it in written if (it["command"], it["params"]) in ours]
    assert kept == ours, "every operator item kept, in order"
    added = [it for it in written if (it["command"], it["params"]) not in ours]
    assert added and all(it["command"] == 16 and it["frame"] == 3 for it in added)
    # The waypoints file of the same mission reads back in mavwp with the same legs.
    wpl = tmp_path / "safe.waypoints"
    skylane("plan", "--world", w, "--mission", src, "--out", wpl)
    loader = mavwp.MAVWPLoader()
    loader.load(str(wpl))
    assert [loader.wp(i).command for i in range(1, loader.count())] == [it["command"] for it in written]

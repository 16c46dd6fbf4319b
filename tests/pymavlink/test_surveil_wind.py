"""The surveil mission live in wind: two `skylane-sitl --model fixed-wing` PX4s in an 8 m/s
wind (their ground tracks airspeed plus wind, their estimate sent as WIND_COV) and one
`skylane run` with `mission.kind: surveil`, the target at the origin. skylane plans the fleet in
the air mass from the vehicles' own wind estimate and flies the rollout carried back onto the
ground. The judge: the GCS's own reading of each SITL's position and attitude through the
camera model of tests/surveil_judge.py, after the approach. Flown with the wind toward the
north (the fleet's heading at the start) and toward the south (a headwind all the approach, in
which the orbit law chases the target at full speed until its camera has it). In 9 m/s no orbit
keeps the fixed camera on the target once a lap, and skylane says so."""

import subprocess

import pytest

from pymavlink import mavutil

from conftest import PX4_OFFBOARD, ROOT, free_port
from test_surveil_flight import APPROACH_S, FLEET, MIN_COVERAGE, WATCH_S, Fleet, fleet_sitls, surveil_config

SKYLANE = ROOT / "target" / "release" / "skylane"


def launch(tmp_path, wind):
    """`skylane run` flying the surveil mission (target at the origin) and two PX4
    fixed-wing SITLs in `wind`: (gcs, the daemon's journal file, the processes)."""
    daemon_port, gcs_port = free_port(), free_port()
    config = surveil_config(tmp_path, [daemon_port], (0.0, 0.0))
    gcs = mavutil.mavlink_connection(f"udpin:127.0.0.1:{gcs_port}", source_system=255)
    log = tmp_path / "skylane.log"
    procs = [subprocess.Popen([str(SKYLANE), "run", "--config", str(config)], stderr=log.open("w"))]
    procs += fleet_sitls("px4", daemon_port, gcs_port, ["--wind", wind], logs=tmp_path)
    return gcs, log, procs


def stop(procs):
    """Terminates the processes and waits for them."""
    for p in procs:
        p.terminate()
    for p in procs:
        p.wait(timeout=10)


@pytest.mark.parametrize("wind", ["8,0", "-8,0"])
def test_two_fixed_wings_keep_the_target_in_view_in_an_8_mps_wind(tmp_path, wind):
    gcs, log, procs = launch(tmp_path, wind)
    try:
        fleet = Fleet(gcs)
        fleet.pump(APPROACH_S)
        coverage = fleet.coverage((0.0, 0.0), WATCH_S)
        print(f"wind {wind}: target in view {coverage:.2f} of the time after the approach")
        assert coverage >= MIN_COVERAGE, f"target in view {coverage:.2f} of the time"
        for sysid in FLEET:
            assert fleet.share_in(PX4_OFFBOARD, sysid, APPROACH_S, APPROACH_S + WATCH_S) > 0.9
    finally:
        stop(procs)
    for sysid in FLEET:
        text = (tmp_path / f"sitl-{sysid}.log").read_text()
        assert ", 0 collisions" in text, text[-600:]
        assert ", 0 setpoints asking a fixed-wing for an airspeed beyond its airframe" in text, text[-600:]
    assert "more than an orbit can keep" not in log.read_text(), "8 m/s is within what it keeps"


def test_a_wind_beyond_what_an_orbit_keeps_in_view_is_said(tmp_path):
    gcs, log, procs = launch(tmp_path, "9,0")
    try:
        Fleet(gcs).pump(20.0)
    finally:
        stop(procs)
    journal = log.read_text()
    said = [line for line in journal.splitlines() if "more than an orbit can keep" in line]
    assert len(said) == 1, journal[-2000:]
    assert "wind of 9.0 m/s" in said[0] and "WARN" in said[0], said[0]

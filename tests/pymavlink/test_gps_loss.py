"""GPS lost mid-flight (issue 28, the estimator's uncertainty): a SITL with `--gps-loss 20,20`
dead-reckons from simulated second 20 for 20 s, as each stack reports it: as a PX4 its
ODOMETRY's pose covariance carries a horizontal deviation growing 0.5 m/s, as an ArduPilot its
EKF_STATUS_REPORT drops the horizontal position flags after 7 s. Neither report comes unasked
on an ArduPilot port or a PX4 link in Normal mode: skylane asks for it (SET_MESSAGE_INTERVAL),
or it would never see the loss. skylane says so (a WARNING
STATUSTEXT on the command link, a journal line), holds, and once the estimate is good again
(and after its step back onto GPS) flies on to the goal, with no collision. The judges: the
vehicle's LOCAL_POSITION_NED as a ground station hears it, skylane's texts, its journal and the
SITL's exit summary."""

import pytest

from city import stop
from test_fence import join
from test_no_gps import launch_with, watch

GOAL = (300.0, 0.0, 10.0)
SAID = {"px4": "skylane: position uncertain", "ardupilot": "skylane: EKF has no position"}


def launch(tmp_path, autopilot, start, flags):
    world = tmp_path / "open.yaml"
    world.write_text("buffer: 15.0\nobstacles: []\n")
    return launch_with(world, autopilot, start, ["--gps-loss", "20,20", *flags], GOAL)


@pytest.mark.parametrize("autopilot,start,flags", [
    ("px4", (0.0, 0.0, 10.0), []),
    ("px4", (0.0, 0.0, 10.0), ["--link-mode", "normal"]),
    ("ardupilot", (0.0, 0.0, 0.0), []),
])
def test_without_gps_skylane_says_so_holds_and_then_arrives(tmp_path, autopilot, start, flags):
    gcs, cmd, sitl, daemon = launch(tmp_path, autopilot, start, flags)
    try:
        join(gcs, cmd)
        engaged, closest, texts = watch(gcs, cmd, autopilot, 60, until_arrived=True, goal=GOAL)
    finally:
        sitl_err = stop(daemon, sitl)
    journal = daemon.journal.text()
    assert engaged, f"never engaged: {journal[-1500:]}"
    assert any(t.startswith(SAID[autopilot]) for t in texts), texts
    # Still air: never off its path (an ArduCopter's own take-off climbs to it first).
    assert not any("off path" in t for t in texts), texts
    assert "the position estimate is uncertain" in journal, journal[-2000:]
    assert "flying on after 5 s of it" in journal, journal[-2000:]
    assert closest < 1.5, f"goal not reached (closest {closest:.1f} m): {journal[-1500:]}"
    assert ", 0 collisions" in sitl_err, sitl_err[-500:]
    print(f"{autopilot} {flags} with GPS lost 20 s: said {[t for t in texts if t.startswith(SAID[autopilot])]}")

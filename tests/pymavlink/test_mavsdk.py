"""skylane-sitl against MAVSDK (the MAVLink project's own SDK, native binding from PyPI), as
against PX4: discovery, telemetry, arm, offboard start with acceleration setpoints, offboard
stop into Hold. A pymavlink listener on a second link measures in simulated time."""

import subprocess
import time

import pytest

from conftest import SITL, free_port

mavsdk = pytest.importorskip("mavsdk")
from mavsdk import ComponentType, Configuration, Mavsdk  # noqa: E402
from mavsdk.plugins.action import Action  # noqa: E402
from mavsdk.plugins.offboard import AccelerationNed, Offboard  # noqa: E402
from mavsdk.plugins.telemetry import FlightMode, Telemetry  # noqa: E402
from pymavlink import mavutil  # noqa: E402


def test_mavsdk_discovers_arms_and_flies_offboard():
    sdk_port, probe_port = free_port(), free_port()
    probe = mavutil.mavlink_connection(f"udpin:127.0.0.1:{probe_port}", source_system=246)
    proc = subprocess.Popen(
        [str(SITL), "--start", "0,0,30", "--mavlink", f"udpout:127.0.0.1:{sdk_port}", "--mavlink", f"udpout:127.0.0.1:{probe_port}"],
        stderr=subprocess.PIPE,
        text=True,
    )
    try:
        sdk = Mavsdk(Configuration.create_with_component_type(ComponentType.COMPANION_COMPUTER))
        sdk.add_any_connection(f"udpin://127.0.0.1:{sdk_port}")
        system = sdk.first_autopilot(15.0)
        assert system is not None, "MAVSDK did not discover the SITL"
        telemetry, action, offboard = Telemetry(system), Action(system), Offboard(system)
        deadline = time.monotonic() + 10
        pv = telemetry.position_velocity_ned()
        while pv.position.down_m != pv.position.down_m and time.monotonic() < deadline:  # NaN until the first message
            time.sleep(0.1)
            pv = telemetry.position_velocity_ned()
        assert abs(pv.position.down_m + 30.0) < 0.01

        action.arm()
        deadline = time.monotonic() + 10
        while not telemetry.armed() and time.monotonic() < deadline:
            time.sleep(0.1)
        assert telemetry.armed()

        offboard.set_acceleration_ned(AccelerationNed(0.0, 0.0, 0.0))
        offboard.start()
        assert telemetry.flight_mode() == FlightMode.OFFBOARD or _wait_mode(telemetry, FlightMode.OFFBOARD)
        v0 = _vx(probe)
        offboard.set_acceleration_ned(AccelerationNed(1.0, 0.0, 0.0))
        t0 = _time(probe)
        while _time(probe) - t0 < 2000:
            time.sleep(0.01)
        offboard.set_acceleration_ned(AccelerationNed(0.0, 0.0, 0.0))
        time.sleep(0.2)
        dv = _vx(probe) - v0
        # The burst's ends follow our wall clock and MAVSDK's 20 Hz stream: 0.5 s of slack.
        assert abs(dv - 2.0) <= 0.5, dv

        offboard.stop()
        assert _wait_mode(telemetry, FlightMode.HOLD)
        stopped = probe.recv_match(
            type="LOCAL_POSITION_NED", blocking=True, timeout=30, condition="abs(LOCAL_POSITION_NED.vx) < 0.1"
        )
        assert stopped is not None
    finally:
        proc.terminate()
        proc.wait(timeout=5)


def _wait_mode(telemetry, mode, timeout=10):
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if telemetry.flight_mode() == mode:
            return True
        time.sleep(0.1)
    return False


def _latest(probe):
    m = probe.recv_match(type="LOCAL_POSITION_NED", blocking=True, timeout=5)
    while True:
        n = probe.recv_match(type="LOCAL_POSITION_NED", blocking=False)
        if n is None:
            return m
        m = n


def _vx(probe):
    return _latest(probe).vx


def _time(probe):
    return _latest(probe).time_boot_ms


def test_mavsdk_flies_the_sitl_as_an_arducopter():
    """`--autopilot ardupilot`: MAVSDK sees an ArduPilot copter on the ground in LOITER (its
    Hold), gets telemetry once it asks for the stream (none is sent unasked), arms, takes off
    (GUIDED, then MAV_CMD_NAV_TAKEOFF) and changes flight mode to BRAKE (MAVSDK v4's Hold)."""
    sdk_port = free_port()
    proc = subprocess.Popen(
        [str(SITL), "--autopilot", "ardupilot", "--start", "0,0,0", "--time-scale", "2",
         "--mavlink", f"udpout:127.0.0.1:{sdk_port}"],
        stderr=subprocess.PIPE,
        text=True,
    )
    try:
        sdk = Mavsdk(Configuration.create_with_component_type(ComponentType.COMPANION_COMPUTER))
        sdk.add_any_connection(f"udpin://127.0.0.1:{sdk_port}")
        system = sdk.first_autopilot(15.0)
        assert system is not None, "MAVSDK did not discover the SITL"
        telemetry, action = Telemetry(system), Action(system)
        time.sleep(1.0)
        assert telemetry.position_velocity_ned().position.down_m != 0.0, "telemetry before any request"
        telemetry.set_rate_position_velocity_ned(20.0)  # SET_MESSAGE_INTERVAL, as on ArduPilot
        deadline = time.monotonic() + 10
        pv = telemetry.position_velocity_ned()
        while pv.position.down_m != pv.position.down_m and time.monotonic() < deadline:
            time.sleep(0.1)
            pv = telemetry.position_velocity_ned()
        assert pv.position.down_m == 0.0, "no telemetry: the stream request was not served"
        assert _wait_mode(telemetry, FlightMode.HOLD)  # LOITER at the start

        action.arm()
        deadline = time.monotonic() + 10
        while not telemetry.armed() and time.monotonic() < deadline:
            time.sleep(0.1)
        assert telemetry.armed()
        action.set_takeoff_altitude(5.0)
        action.takeoff()  # GUIDED, then MAV_CMD_NAV_TAKEOFF
        deadline = time.monotonic() + 20
        while telemetry.position_velocity_ned().position.down_m > -4.5 and time.monotonic() < deadline:
            time.sleep(0.1)
        assert telemetry.position_velocity_ned().position.down_m <= -4.5, "did not take off"
        action.hold()
        assert _wait_mode(telemetry, FlightMode.HOLD)
    finally:
        proc.terminate()
        proc.wait(timeout=5)

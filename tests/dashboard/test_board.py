"""The dashboard's core without the bus: what the page is told, how old it is and when it is
stale; the e-stop's commands, which the gateway's own checks accept; the field map's binary form."""
from __future__ import annotations

import json
import struct

import pytest

from schemas import keys
from schemas.messages import (PRIORITY_ESTOP, CameraFrame, FieldMap, Heartbeat, Pitch, Referee, RobotStatus,
                              StrategyStatus)
from services.arduino_gateway.core import check_command
from services.dashboard.board import Board
from services.dashboard.estop import LEASE_MS, REFRESH_S, EStops
from services.dashboard.server import encode_map
from tests.strategy.worlds import world

NS = "venus/pitch0"


def test_each_input_is_shown_with_its_age_and_goes_stale_after_five_of_its_periods():
    b = Board(NS)
    assert b.snapshot(0.0)["world"] is None and b.snapshot(0.0)["gateways"] == {}
    b.on_world(world(ball=(0.3, 0.2), ghosts=("blue-pink",)), 10.0)
    b.on_robot_status(RobotStatus(stamp_ns=1, robot="yellow-green", link_up=True, source_in_control="teleop",
                                  control_reason="highest live priority 50", rtt_s=0.0021, acks=7,
                                  motor_powers=[10, -10, 10, -10, 0, 0], ball_sensor=True), "yellow-green", 10.0)
    b.on_strategy(StrategyStatus(stamp_ns=1, robot="yellow-green", state="FREE_BALL_YOURS", potential=-3.21,
                                 action="fetch the ball", target_x=0.3, target_y=0.2), "yellow-green", 10.0)
    s = b.snapshot(10.1)
    w = s["world"]
    assert not w["stale"] and w["age_s"] == pytest.approx(0.1) and w["seq"] == 1
    assert w["ball"] == {"x": 0.3, "y": 0.2, "vx": 0.0, "vy": 0.0, "visible": True, "imaginary": False}
    ghost = next(r for r in w["robots"] if r["id"] == "blue-pink")
    assert ghost["ghost"] and len(w["robots"]) == 4
    g = s["gateways"]["yellow-green"]
    assert (g["source_in_control"], g["rtt_ms"], g["acks"], g["ball_sensor"], g["motor_powers"][:2]) == \
        ("teleop", 2.1, 7, True, [10, -10])
    st = s["strategies"]["yellow-green"]
    assert (st["state"], st["potential"], st["target"], st["stale"]) == ("FREE_BALL_YOURS", -3.21, [0.3, 0.2], False)
    # world at 30 Hz: stale after 5 / 30 s; a gateway's or a strategy's status at 10 Hz: after 0.5 s
    s = b.snapshot(10.2)
    assert s["world"]["stale"] and not s["gateways"]["yellow-green"]["stale"]
    s = b.snapshot(10.6)
    assert s["gateways"]["yellow-green"]["stale"] and s["strategies"]["yellow-green"]["stale"]
    assert s["gateways"]["yellow-green"]["age_s"] == pytest.approx(0.6)
    # and live again with the next one
    b.on_robot_status(RobotStatus(stamp_ns=2, robot="yellow-green"), "yellow-green", 10.7)
    assert not b.snapshot(10.8)["gateways"]["yellow-green"]["stale"]
    json.dumps(b.snapshot(10.8))  # all of it JSON


def test_services_are_alive_by_their_token_with_their_heartbeats_counters():
    b = Board(NS)
    key = keys.alive_key(NS, "arduino_gateway", "yellow-green")
    b.on_alive(key, True, 1.0)
    b.on_heartbeat(Heartbeat(stamp_ns=1, service="arduino_gateway", instance="yellow-green", host="pc", pid=42,
                             uptime_s=12.34, counters={"robot_cmd.received": 30, "robot_status.sent": 10,
                                                       "heartbeat.sent": 3, "received": 30, "dropped": 2,
                                                       "errors": 1}), "lab", 1.5)
    (row,) = b.snapshot(2.0)["services"]
    assert (row["service"], row["instance"], row["team"], row["alive"], row["since_s"]) == \
        ("arduino_gateway", "yellow-green", "lab", True, 1.0)
    hb = row["heartbeat"]
    assert (hb["received"], hb["sent"], hb["dropped"], hb["errors"], hb["pid"], hb["uptime_s"], hb["stale"]) == \
        (30, 13, 2, 1, 42, 12.3, False)
    b.on_alive(key, False, 3.0)  # the process ended: its token went
    (row,) = b.snapshot(4.0)["services"]
    assert row["alive"] is False and row["since_s"] == 1.0
    assert b.snapshot(7.0)["services"][0]["heartbeat"]["stale"]  # 5.5 s without a heartbeat (1 Hz)


def test_the_pitch_is_the_referees_and_the_feed_is_kept_as_it_came():
    b = Board(NS)
    assert b.snapshot(0.0)["pitch"]["half_length"] == pytest.approx(1.3705)
    b.on_referee(Referee(stamp_ns=1, phase="play", score_yellow=2, remaining_s=321.0,
                         pitch=Pitch(length_m=3.0, width_m=2.0, goal_width_m=0.6)), 0.0)
    s = b.snapshot(0.05)
    assert s["pitch"]["half_length"] == 1.5 and s["pitch"]["goal_half"] == 0.3
    assert (s["referee"]["phase"], s["referee"]["score_yellow"], s["referee"]["remaining_s"]) == ("play", 2, 321.0)
    assert b.feed_jpeg() is None
    b.on_feed(CameraFrame(stamp_ns=1, width_px=640, height_px=480, data=b"\xff\xd8jpeg"), 0.0)
    assert b.feed_jpeg() == (1, b"\xff\xd8jpeg") and b.snapshot(0.0)["feed"]["size"] == [640, 480]


def test_the_estop_sends_stop_at_estop_priority_again_and_again_and_the_gateway_takes_it():
    e = EStops("dashboard-estop-pc-1", ("yellow-green", "blue-pink"))
    first = e.engage("yellow-green", 0.0, 1)
    assert (first.stop, first.priority, first.lease_ms, first.source) == (True, PRIORITY_ESTOP, LEASE_MS,
                                                                           "dashboard-estop-pc-1")
    assert check_command(first) is None  # the gateway's own checks
    assert e.due(REFRESH_S / 2, 2) == []
    (robot, again), = e.due(REFRESH_S, 3)
    assert robot == "yellow-green" and again.stop and again.seq > first.seq and LEASE_MS > 3 * REFRESH_S * 1000
    assert e.view(1.0)["yellow-green"]["engaged"] and "blue-pink" not in e.view(1.0)
    release = e.release("yellow-green", 1.0, 4)
    assert release.release and not release.stop and release.priority == PRIORITY_ESTOP
    assert check_command(release) is None
    assert e.release("yellow-green", 1.1, 5) is None and e.due(5.0, 6) == [] and e.view(5.0) == {}
    with pytest.raises(ValueError, match="robot must be one of"):
        e.engage("red-green", 0.0, 1)


def test_a_field_map_goes_to_the_page_as_a_header_and_float32_cells():
    msg = FieldMap(stamp_ns=5, robot="yellow-green", state="FREE_BALL_YOURS", x0=-1.0, y0=-0.5, resolution=0.5,
                   rows=2, cols=3, potential=[0.1, 1, 2, 3, 4, -5.5], force_x=[1.0] * 6, force_y=[-2.0] * 6)
    data = encode_map(msg)
    assert data[:1] == b"M"
    (n,) = struct.unpack("<I", data[1:5])
    header = json.loads(data[5:5 + n])
    assert header == {"robot": "yellow-green", "state": "FREE_BALL_YOURS", "valid": True, "stamp_ns": 5, "x0": -1.0,
                      "y0": -0.5, "resolution": 0.5, "rows": 2, "cols": 3}
    assert (5 + n) % 4 == 0 and len(data) == 5 + n + 3 * 6 * 4
    cells = struct.unpack("<18f", data[5 + n:])
    assert cells[:6] == pytest.approx(msg.potential) and cells[6:12] == (1.0,) * 6 and cells[12:] == (-2.0,) * 6
    empty = encode_map(FieldMap(stamp_ns=5, valid=False, robot="blue-pink", state="CHASE"))
    (n,) = struct.unpack("<I", empty[1:5])
    assert len(empty) == 5 + n and json.loads(empty[5:])["state"] == "CHASE"

"""One filled-in sample of every message type, with every field away from its default."""
from __future__ import annotations

from schemas import messages as m

SAMPLES: dict[type, m.Message] = {
    m.CameraFrame: m.CameraFrame(stamp_ns=11, camera_id="cam1", seq=7, width_px=4, height_px=2,
                                 encoding="bgr8", data=bytes(range(24))),
    m.WorldState: m.WorldState(stamp_ns=12, frame_seq=3, camera_id="cam1", latency_ns=900_000, undistorted=False,
                               ball=m.Ball(x=0.1, y=-0.2, vx=1.5, vy=-0.5, visible=True, px=320.5, py=240.25),
                               robots=[m.Robot(team=t, marker=k, x=0.3 * i, y=-0.1 * i, heading=0.5 * i, vx=0.1,
                                               vy=0.2, omega=-1.0, visible=i != 2, ghost=i == 3, px=10.0 * i,
                                               py=20.0 * i)
                                       for i, (t, k) in enumerate([("yellow", "green"), ("yellow", "pink"),
                                                                   ("blue", "green"), ("blue", "pink")])]),
    m.GroundTruth: m.GroundTruth(stamp_ns=13, sim_time_s=12.5, ball=m.Ball(x=1.0, visible=True),
                                 robots=[m.Robot(team="blue", marker="pink", x=0.5)], grabbing=["blue-pink"]),
    m.MotionCommand: m.MotionCommand(stamp_ns=14, source="teleop", priority=m.PRIORITY_TELEOP, lease_ms=200, seq=9,
                                     stop=False, direction=1.25, speed=0.4, turn_rate=-0.5, grabber="open",
                                     kick="clockwise", move_cm=-12.5, rotate_deg=90.0, query_ball=True,
                                     release=True),
    m.RobotStatus: m.RobotStatus(stamp_ns=15, robot="yellow-green", link_up=True, port="/dev/ttyACM1",
                                 firmware="venus", line_check="crc8", rtt_s=0.0021, acks=100, retries=3, timeouts=2,
                                 checksum_errors=1, reconnects=1, motor_powers=[10, -20, 30, -40, 100, 0],
                                 ball_sensor=True, ball_sensor_stamp_ns=14, source_in_control="teleop",
                                 control_reason="highest live lease", rejected_commands=4,
                                 refused={"undecodable": 1, "missing_field": 2, "invalid": 1, "stale": 0,
                                          "lower_priority": 7},
                                 saturated=True, command_scale=0.75, released={"strategy": 41}),
    m.StrategyStatus: m.StrategyStatus(stamp_ns=16, robot="blue-green", state="FREE_BALL_YOURS", potential=-4.5,
                                       action="grab", target_x=0.2, target_y=0.3),
    m.FieldMap: m.FieldMap(stamp_ns=17, robot="blue-green", state="ATTACK_GOAL", x0=-1.5, y0=-1.0, resolution=0.5,
                           rows=2, cols=3, potential=[1.0, 2.0, 3.0, 4.0, 5.0, 6.0],
                           force_x=[0.1] * 6, force_y=[-0.1] * 6),
    m.VisionControl: m.VisionControl(stamp_ns=18, undistort=False,
                                     thresholds={"red": [m.HsvRange(low=(0, 208, 47), high=(5, 255, 255)),
                                                         m.HsvRange(low=(175, 211, 30), high=(180, 255, 255))]},
                                     min_area_px={"red": 12}, auto_calibrate=True,
                                     geometry_px={"pitch": [(38, 23), (613, 18), (605, 454), (54, 457)]}),
    m.Referee: m.Referee(stamp_ns=19, phase="play", score_yellow=2, score_blue=1, match_time_s=65.0,
                         remaining_s=235.0, kickoff_team="blue", last_goal_team="yellow",
                         yellow_attacks="left", blue_attacks="right",
                         pitch=m.Pitch(length_m=2.741, width_m=2.07, goal_width_m=0.54, goal_depth_m=0.1,
                                       defence_depth_m=0.786, defence_width_m=1.208)),
    m.Heartbeat: m.Heartbeat(stamp_ns=20, service="vision", instance="cam-pc-1", host="cam-pc", pid=1234,
                             uptime_s=3.5, counters={"received": 10, "dropped": 1, "errors": 0}),
    m.SimControl: m.SimControl(stamp_ns=21, action="place_robot", robot="blue-pink", team="blue", x=0.5, y=-0.25,
                               heading=1.5, vx=0.1, vy=-0.2),
}


def sample_of(msg_type: type) -> m.Message:
    """The sample for a type; a type added later without a sample gets its defaults."""
    return SAMPLES.get(msg_type) or msg_type(stamp_ns=1)

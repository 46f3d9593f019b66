# The drive of one robot: what the gateway turns speeds into powers with (MotionCommand.speed in
# m/s, turn_rate in rad/s) and what the simulator's robot model is built from. One file per robot:
# venus/robots/<robot id>.yaml (e.g. yellow-green.yaml) if it exists, else this one. Every key is
# optional; missing keys keep the values below (venus/drive.py holds the same).
#
# The figures: the course's robots (four NXT motors on 48 mm omni wheels at the corners of a
# 17 cm square, 2:1 gearing up to the wheels). Measure a real robot's top speed by driving it
# at power 100 straight ahead (robot speed = 1.414 x wheel speed) and its dead band as the
# largest power at which a wheel does not turn.

wheel_radius_m: 0.024             # omni wheel radius [m]
wheel_base_m: 0.085               # robot centre to each wheel's contact point [m]
wheel_angles_deg: [-135, 135, 45, -45]   # where motors 0..3 sit, anticlockwise from the front [deg]
                                  # (0 back-right, 1 back-left, 2 front-left, 3 front-right); each
                                  # wheel rolls along the tangent, positive power anticlockwise
max_wheel_speed_mps: 0.70         # wheel surface speed at power 100, fresh battery [m/s]
dead_band_pct: 5.0                # below this |power| a motor does not turn [%]
encoder_counts_per_rev: 180       # encoder counts per wheel turn (360 a motor turn, 2:1 gear)

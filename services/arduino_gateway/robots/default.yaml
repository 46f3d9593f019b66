# Calibration of one robot for the Arduino gateway. Copy to <robot id>.yaml (e.g.
# yellow-green.yaml) and measure: the gateway loads robots/<robot>.yaml if it exists, else this
# file, or the file given with --calibration. Every key is optional; missing keys keep the
# defaults shown here (the gateway's Calibration class holds the same values).

# Velocity commands (MotionCommand.speed in m/s, .turn_rate in rad/s) are mixed through the
# robot's drive description (venus/robots/<robot>.yaml: wheel geometry, top speed, dead band).
refresh_s: 0.08           # a running V is sent again this often, and while any motor runs a line
                          # goes at least this often (the firmware's watchdog)
watchdog_ms: 200          # the board's watchdog, set at each handshake (W): with nothing from the
                          # gateway for this long, every motion stops (V, M, R, jobs); 0 keeps
                          # the firmware's default (250 ms in CRC mode, 1500 ms in the original
                          # format). Motors stop within 300 ms of the last line whatever dies.

# Primitive moves (the Milestone Venus calibration): encoder units = per * amount + offset,
# fitted from measured points (forward/back N cm, rotate N degrees). Left out, the units per cm
# and per degree come from the drive description's geometry (venus/robots/<robot>.yaml: 8.44
# and 1.77 for the default robot). The offsets take off the run-on after the stop (the firmware
# polls the encoders every 5 ms, then the motors brake): measured on the simulated default robot
# at these powers, 4.5 cm of a forward move and 13 degrees of a rotation; measure your robot's.
# units_per_cm: 8.44
units_offset_cm: -38.0
# units_per_deg: 1.77
units_offset_deg: -23.5
move_power: 80            # power of the four wheels for forward/back moves
rotate_power: 60          # power of the four wheels for rotations

# Grabber (motor 4, no encoder: timed)
grabber_open_power: 100
grabber_close_power: -100
grabber_ms: 600

# Spin kick: open the grabber, then (next line) spin this many encoder units; the ball's speed and
# direction in MotionCommand.kick (schemas/messages.py KICK_*) are those of these values
kick_spin_units: 200
kick_spin_power: 100

# Light sensor (ball in the grabber)
ball_threshold: 100       # A threshold: D (ball) when the reading is above it
ball_poll_hz: 5.0         # 0: only on request (MotionCommand.query_ball)

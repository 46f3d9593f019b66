# Calibration of the simulated robots (services/sim) for the Arduino gateway, measured in the
# headless simulator through the gateway's own core (tests/strategy/test_calibration.py checks
# it): use it with `--calibration services/arduino_gateway/robots/sim.yaml` on gateways that
# drive simulated robots. Same keys as default.yaml, which documents them.

max_speed_mps: 0.6
max_turn_rps: 4.0
refresh_s: 0.15
watchdog_ms: 400

# fitted over 20..320 units with the default motor model (tests/strategy/test_calibration.py)
units_per_cm: 8.2
units_offset_cm: -18.6
units_per_deg: 1.69
units_offset_deg: -9.3
move_power: 65
rotate_power: 50

grabber_open_power: 100
grabber_close_power: -100
grabber_ms: 600

kick_spin_units: 200
kick_spin_power: 100

ball_threshold: 100
ball_poll_hz: 5.0

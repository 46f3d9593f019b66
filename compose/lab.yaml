# The real lab: a camera PC beside the pitch that owns the camera and the robots' radio sticks,
# and a team laptop for the rest. Start each machine's role with its own bus flags, e.g.
#   camera PC:  venus launch compose/lab.yaml --role camera-pc --connect tcp/127.0.0.1:7447
#   laptop:     venus launch compose/lab.yaml --role laptop --connect tcp/CAMERA_PC:7447
# and drive a robot by hand from the laptop with `python -m services.teleop --robot ROBOT
# --connect tcp/CAMERA_PC:7447`. For a shared lab, give the router compose/zenoh/router-lab.json5
# (credentials, per-team access control) and every process --user/--password-file.
roles:
  camera-pc:
    - name: router
      module: services.router
      args: [--listen, "tcp/0.0.0.0:7447"]
      delay_s: 0.5
    - name: vision
      module: services.vision
      args: [--source, "camera:0", --pitch, "0", --calibration, services/vision/tuned, --auto, --feed-hz, "10", --raw-hz, "5"]
      session: true
    # one gateway per robot on this pitch: each radio stick found again by its USB id when replugged
    - name: gateway-yellow-green
      module: services.arduino_gateway
      args: [--robot, yellow-green, --port, "/dev/ttyACM*"]
      session: true
  laptop:
    # the calibration page on the live frames vision republishes (vision needs --raw-hz for that)
    - name: calibration-page
      module: services.vision.calibrate
      args: [--source, zenoh, --http, "127.0.0.1:8765"]
      session: true

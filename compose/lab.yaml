# The real lab: a camera PC beside the pitch that owns the camera and the robots' radio sticks,
# and laptops for the rest. The router runs the shared lab's config
# (compose/zenoh/router-lab.json5): every process logs in, and a team reads and writes only its
# own keys (venus/<pitch>/team/<colour>/**) and the shared ones. Start each machine's role with
# its own login, e.g.
#   camera PC:  venus launch compose/lab.yaml --role camera-pc --connect tcp/127.0.0.1:7447 \
#                 --user camera --password-file ~/.venus/camera
#   laptop:     venus launch compose/lab.yaml --role laptop --connect tcp/CAMERA_PC:7447 \
#                 --user operator --password-file ~/.venus/operator
# and drive a robot by hand from a team's laptop with `python -m services.teleop --robot ROBOT
# --mode client --connect tcp/CAMERA_PC:7447 --user yellow --password-file ~/.venus/yellow`.
#
# Mode: every session is a Zenoh CLIENT of the router (the launcher gives `--mode client` to each
# entry with `session: true`). Peers would open links to each other that bypass the router's
# credentials and access control (and that the lab router's peers cannot authenticate: no data
# flowed peer to peer); as clients, everything passes the router and its checks.
bus:
  mode: client
roles:
  camera-pc:
    - name: router
      module: services.router
      priority: frame
      args: [--listen, "tcp/0.0.0.0:7447", --config, compose/zenoh/router-lab.json5]
      delay_s: 0.5
    - name: vision
      module: services.vision
      priority: frame
      args: [--source, "camera:0", --pitch, "0", --calibration, services/vision/tuned, --auto, --feed-hz, "10", --raw-hz, "5"]
      session: true
    # one gateway per robot on this pitch: each radio stick found again by its USB id when replugged
    - name: gateway-yellow-green
      module: services.arduino_gateway
      priority: frame
      args: [--robot, yellow-green, --port, "/dev/ttyACM*"]
      session: true
  # the lab operator's laptop (user `operator`: the only one besides the camera PC who may send
  # vision/control and sim/control): the calibration page on the live frames vision republishes
  laptop:
    - name: calibration-page
      module: services.vision.calibrate
      priority: background
      args: [--source, zenoh, --http, "127.0.0.1:8765"]
      session: true

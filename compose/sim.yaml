# One laptop, no camera, no robot: the router and the simulator (four robots, each running its
# own firmware behind a pty, a 30 Hz camera, the referee). `venus launch compose/sim.yaml`.
# Every entry with `session: true` gets the launcher's bus flags (--connect, --namespace ...).
# Each robot's serial port is a pty behind /tmp/venus-sim/<namespace with - for />/<robot>,
# published on sim/board/<robot>; each gateway runs with `--port sim`, opens the path published
# for its robot as it would /dev/ttyACM0 and follows it when it changes (a restarted simulator),
# so this file works in any namespace. Vision reads the frames from camera/cam0/frame.
roles:
  laptop:
    - name: router
      module: services.router
      priority: frame
      args: [--listen, "tcp/127.0.0.1:${VENUS_ROUTER_PORT:-7447}"]   # scripts/run.sh: one router per deployment
      delay_s: 0.5
    - name: sim
      module: services.sim
      priority: frame
      args: [--start]            # add --fast-firmware (--speed N) for the host build
      session: true
      delay_s: 1.0
    - name: gateway-yellow-green
      module: services.arduino_gateway
      priority: frame
      args: [--robot, yellow-green, --port, sim]
      session: true
    - name: gateway-yellow-pink
      module: services.arduino_gateway
      priority: frame
      args: [--robot, yellow-pink, --port, sim]
      session: true
    - name: gateway-blue-green
      module: services.arduino_gateway
      priority: frame
      args: [--robot, blue-green, --port, sim]
      session: true
    - name: gateway-blue-pink
      module: services.arduino_gateway
      priority: frame
      args: [--robot, blue-pink, --port, sim]
      session: true
    - name: vision
      module: services.vision
      priority: frame
      args: [--source, zenoh, --pitch, "0"]
      session: true

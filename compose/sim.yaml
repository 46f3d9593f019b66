# One laptop, no camera, no robot: the router and the simulator (four robots, each running its
# own firmware behind a pty, a 30 Hz camera, the referee). `venus launch compose/sim.yaml`.
# Every entry with `session: true` gets the launcher's bus flags (--connect, --namespace ...).
# Each robot's serial port is /tmp/venus-sim/<namespace with - for />/<robot>, also published
# on sim/board/<robot>; each gateway opens that path as it would /dev/ttyACM0 (the paths below
# are for the default namespace venus/pitch0). Vision reads the frames from camera/cam0/frame.
roles:
  laptop:
    - name: router
      module: services.router
      args: [--listen, "tcp/127.0.0.1:7447"]
      delay_s: 0.5
    - name: sim
      module: services.sim
      args: [--start]            # add --fast-firmware (--speed N) for the host build
      session: true
      delay_s: 1.0
    - name: gateway-yellow-green
      module: services.arduino_gateway
      args: [--robot, yellow-green, --port, /tmp/venus-sim/venus-pitch0/yellow-green]
      session: true
    - name: gateway-yellow-pink
      module: services.arduino_gateway
      args: [--robot, yellow-pink, --port, /tmp/venus-sim/venus-pitch0/yellow-pink]
      session: true
    - name: gateway-blue-green
      module: services.arduino_gateway
      args: [--robot, blue-green, --port, /tmp/venus-sim/venus-pitch0/blue-green]
      session: true
    - name: gateway-blue-pink
      module: services.arduino_gateway
      args: [--robot, blue-pink, --port, /tmp/venus-sim/venus-pitch0/blue-pink]
      session: true
    - name: vision
      module: services.vision
      args: [--source, zenoh, --pitch, "0"]
      session: true

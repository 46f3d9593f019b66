# A simulated match on one laptop: the router, the simulator (four robots, each running its own
# firmware behind a pty), one gateway per robot, vision on
# the simulator's camera, and four strategy instances: ours and our team mate (yellow, the state
# machine of the specification's 3.4) against two chasers (blue), the field maps, and the
# dashboard on http://127.0.0.1:8080/. `make run` runs it (scripts/run.sh: the router's and the
# dashboard's ports per deployment, VENUS_ROUTER_PORT and VENUS_DASHBOARD_PORT), or
# `venus launch compose/match.yaml`, then e.g. `venus topic echo strategy/yellow-green/status`.
roles:
  laptop:
    - name: router
      module: services.router
      priority: frame
      args: [--listen, "tcp/127.0.0.1:${VENUS_ROUTER_PORT:-7447}"]
      delay_s: 0.5
    - name: sim
      module: services.sim
      priority: frame
      # a 10-minute match from the start (VENUS_MATCH_S=120 make run: a shorter one); the boards
      # run the AVR image in simavr, at real time (--fast-firmware --speed N: the host build, faster)
      args: [--start, --match-s, "${VENUS_MATCH_S:-600}"]
      session: true
      delay_s: 1.0
    - {name: gateway-yellow-green, priority: frame, module: services.arduino_gateway, session: true,
       args: [--robot, yellow-green, --port, sim]}
    - {name: gateway-yellow-pink, priority: frame, module: services.arduino_gateway, session: true,
       args: [--robot, yellow-pink, --port, sim]}
    - {name: gateway-blue-green, priority: frame, module: services.arduino_gateway, session: true,
       args: [--robot, blue-green, --port, sim]}
    - {name: gateway-blue-pink, priority: frame, module: services.arduino_gateway, session: true,
       args: [--robot, blue-pink, --port, sim]}
    - name: vision
      module: services.vision
      priority: frame
      args: [--source, zenoh, --pitch, "0"]
      session: true
    - {name: strategy-yellow-green, priority: frame, module: services.strategy, session: true, args: [--robot, yellow-green]}
    - {name: strategy-yellow-pink, priority: frame, module: services.strategy, session: true, args: [--robot, yellow-pink]}
    - {name: strategy-blue-green, priority: frame, module: services.strategy, session: true,
       args: [--robot, blue-green, --behaviour, chaser]}
    - {name: strategy-blue-pink, priority: frame, module: services.strategy, session: true,
       args: [--robot, blue-pink, --behaviour, chaser]}
    - {name: fieldmap, priority: background, module: services.fieldmap, session: true}
    - {name: dashboard, priority: background, module: services.dashboard, session: true,
       args: [--port, "${VENUS_DASHBOARD_PORT:-8080}"]}   # scripts/run.sh: one port per deployment

# The lab's match across machines, the simulator standing in for the camera and the robots: one
# lab router (compose/zenoh/router-lab.json5: every process logs in; a team reads and writes only
# its own subtree, venus/<pitch>/team/<colour>/**, and reads the shared keys), the camera PC
# beside the pitch, and one laptop per team, each team's whole deployment (its strategies, its
# field maps, its dashboard) under its own login. Start each machine's role, e.g.
#   camera PC:    venus launch compose/lab-sim.yaml --role camera-pc --connect tcp/127.0.0.1:7447 \
#                   --user camera --password-file ~/.venus/camera
#   yellow's PC:  venus launch compose/lab-sim.yaml --role yellow --connect tcp/CAMERA_PC:7447 \
#                   --user yellow --password-file ~/.venus/yellow
#   blue's PC:    venus launch compose/lab-sim.yaml --role blue --connect tcp/CAMERA_PC:7447 \
#                   --user blue --password-file ~/.venus/blue
# and open a team's dashboard on its laptop (http://127.0.0.1:8080/): it shows the world, the
# referee and that team's robots, strategies and field maps, nothing of the other team's.
# With the real camera and robots, compose/lab.yaml's camera-pc role takes this one's place.
#
# Every session is a Zenoh client of the router (compose/lab.yaml says why). Each launcher
# restarts a process of its machine that dies or hangs (its heartbeat stops: venus launch).
# tests/match/test_lab.py runs the three machines in network namespaces joined by veth pairs.
bus:
  mode: client
roles:
  camera-pc:
    - name: router
      module: services.router
      priority: frame
      args: [--listen, "tcp/${VENUS_ROUTER_HOST:-0.0.0.0}:${VENUS_ROUTER_PORT:-7447}",
             --config, compose/zenoh/router-lab.json5]
      delay_s: 0.5
    - name: sim
      module: services.sim
      priority: frame
      args: [--start, --match-s, "${VENUS_MATCH_S:-600}"]   # four boards, the AVR image in simavr
      session: true
      delay_s: 1.0
    - {name: gateway-yellow-green, priority: frame, module: services.arduino_gateway, session: true,
       args: [--robot, yellow-green, --port, sim, --status-hz, "${VENUS_STATUS_HZ:-10}"]}
    - {name: gateway-yellow-pink, priority: frame, module: services.arduino_gateway, session: true,
       args: [--robot, yellow-pink, --port, sim, --status-hz, "${VENUS_STATUS_HZ:-10}"]}
    - {name: gateway-blue-green, priority: frame, module: services.arduino_gateway, session: true,
       args: [--robot, blue-green, --port, sim, --status-hz, "${VENUS_STATUS_HZ:-10}"]}
    - {name: gateway-blue-pink, priority: frame, module: services.arduino_gateway, session: true,
       args: [--robot, blue-pink, --port, sim, --status-hz, "${VENUS_STATUS_HZ:-10}"]}
    - name: vision
      module: services.vision
      priority: frame
      args: [--source, zenoh, --pitch, "0"]
      session: true
  # team yellow's laptop (user yellow): our pair, the state machine of the specification's 3.4
  yellow:
    - {name: strategy-yellow-green, priority: frame, module: services.strategy, session: true, args: [--robot, yellow-green]}
    - {name: strategy-yellow-pink, priority: frame, module: services.strategy, session: true, args: [--robot, yellow-pink]}
    - {name: fieldmap, priority: background, module: services.fieldmap, session: true}
    - {name: dashboard, priority: background, module: services.dashboard, session: true, args: [--port, "${VENUS_DASHBOARD_PORT:-8080}"]}
  # team blue's laptop (user blue): here two chasers; a team runs its own strategies in their place
  blue:
    - {name: strategy-blue-green, priority: frame, module: services.strategy, session: true,
       args: [--robot, blue-green, --behaviour, chaser]}
    - {name: strategy-blue-pink, priority: frame, module: services.strategy, session: true,
       args: [--robot, blue-pink, --behaviour, chaser]}
    - {name: fieldmap, priority: background, module: services.fieldmap, session: true}
    - {name: dashboard, priority: background, module: services.dashboard, session: true, args: [--port, "${VENUS_DASHBOARD_PORT:-8080}"]}

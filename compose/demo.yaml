# The main job until the simulator lands: one machine with the router and a demo publisher.
# `venus launch compose/demo.yaml`; every entry with `session: true` gets the launcher's bus flags.
roles:
  laptop:
    - name: router
      module: services.router
      args: [--listen, "tcp/127.0.0.1:7447"]
      delay_s: 0.5
    - name: demo
      module: venus
      args: [demo]
      session: true

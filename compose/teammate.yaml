# The simulated match of compose/match.yaml with another group's strategy as our teammate:
# yellow-pink is driven by examples/teammate/keeper.py, a goalkeeper written only against
# schemas/json/ and the key layout, with plain zenoh and msgpack (examples/teammate/README.md).
# Everything else is match.yaml's. `venus launch compose/teammate.yaml`, or
# `make run ARGS="--compose compose/teammate.yaml"`.
extends: match.yaml
roles:
  laptop:
    - name: strategy-yellow-pink
      script: examples/teammate/keeper.py
      priority: frame
      args: [--robot, yellow-pink]
      session: true

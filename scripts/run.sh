#!/usr/bin/env bash
# The main job: one machine's worth of Venus on this laptop (compose/sim.yaml: the router, the
# simulator with its four simavr boards, one gateway per robot, vision), then teleop on our
# robot in this terminal. The services' output goes to out/run.log. Leaving teleop (Ctrl-C or
# Ctrl-D) stops everything.
set -euo pipefail
cd "$(dirname "$0")/.."
VENUS=.venv/bin/venus
COMPOSE=${VENUS_COMPOSE:-compose/sim.yaml}
ROBOT=${VENUS_ROBOT:-yellow-green}
mkdir -p out

$VENUS launch "$COMPOSE" >out/run.log 2>&1 &
launcher=$!
stop() { kill -INT "$launcher" 2>/dev/null || true; wait "$launcher" 2>/dev/null || true; }
trap stop EXIT
trap 'exit 130' INT TERM

echo "venus: starting $COMPOSE (services' output: out/run.log) ..."
if ! $VENUS topic echo "robot/$ROBOT/status" --field link_up --once --timeout 60 >/dev/null; then
  echo "venus: no status from $ROBOT's gateway after 60 s; see out/run.log" >&2
  exit 1
fi
echo "venus: $ROBOT's link is up. In another terminal: .venv/bin/venus topic echo world"
if [ -t 0 ] && [ -t 1 ]; then
  .venv/bin/python -m services.teleop --robot "$ROBOT"
else
  echo "venus: no terminal for teleop; showing the world state's rate instead (Ctrl-C stops)"
  $VENUS topic hz world
fi

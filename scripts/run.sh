#!/usr/bin/env bash
# The main job: one machine's worth of Venus. Until the simulator lands this is the router and a
# demo publisher, with `venus topic hz world` in the foreground; Ctrl-C stops everything.
set -euo pipefail
cd "$(dirname "$0")/.."
VENUS=.venv/bin/venus
COMPOSE=${VENUS_COMPOSE:-compose/demo.yaml}

$VENUS launch "$COMPOSE" &
launcher=$!
trap 'kill -INT $launcher 2>/dev/null; wait $launcher 2>/dev/null' EXIT INT TERM
sleep 2
echo "venus: $COMPOSE is running. Watching the world state's rate (Ctrl-C to stop):"
$VENUS topic hz world

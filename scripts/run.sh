#!/usr/bin/env bash
# The main job: one machine's worth of Venus on this laptop (compose/sim.yaml: the router, the
# simulator with its four simavr boards, one gateway per robot, vision), then teleop on our
# robot in this terminal. Leaving teleop (Ctrl-C or Ctrl-D) stops everything, with status 0.
#
#   scripts/run.sh [--namespace NS] [--port PORT]      (make run ARGS="--namespace venus/pitch1")
#
# Several deployments share a machine, one per namespace (default $VENUS_NAMESPACE, else
# venus/pitch0), each with its own router port (7447 for venus/pitch0, else one derived from the
# namespace, or --port) and its own files, owned by its run:
#   /tmp/venus-run/<ns with - for />/   the run's lock and pid (a second run in the same
#                                       namespace says so in one line and leaves it alone)
#   /tmp/venus-sim/<ns ...>/            the simulated robots' serial ports (the simulator's)
#   out/<ns ...>/run.log                the services' output
set -euo pipefail
cd "$(dirname "$0")/.."
VENUS=.venv/bin/venus
PY=.venv/bin/python
COMPOSE=${VENUS_COMPOSE:-compose/sim.yaml}
ROBOT=${VENUS_ROBOT:-yellow-green}
NS=${VENUS_NAMESPACE:-venus/pitch0}
PORT=

while [ $# -gt 0 ]; do
  case "$1" in
    --namespace) NS=${2:?--namespace needs a value}; shift 2 ;;
    --namespace=*) NS=${1#*=}; shift ;;
    --port) PORT=${2:?--port needs a value}; shift 2 ;;
    --port=*) PORT=${1#*=}; shift ;;
    -h|--help) sed -n '2,15p' "$0" | sed 's/^# \{0,1\}//'; exit 0 ;;
    *) echo "venus: unknown option $1 (see scripts/run.sh --help)" >&2; exit 2 ;;
  esac
done
NS=$($PY -c 'import sys; from schemas.keys import check_namespace as c
try: print(c(sys.argv[1]))
except ValueError as e: sys.exit(f"venus: {e}")' "$NS")
SLUG=${NS//\//-}
if [ -z "$PORT" ]; then
  PORT=$($PY -c 'import sys, zlib; ns = sys.argv[1]
print(7447 if ns == "venus/pitch0" else 7448 + zlib.crc32(ns.encode()) % 2000)' "$NS")
fi

# One run per namespace on this machine: the lock is held by this script (and its children)
# until it exits, however it exits.
RUN_DIR=/tmp/venus-run/$SLUG
mkdir -p "$RUN_DIR"
exec 9>>"$RUN_DIR/lock"
if ! flock -n 9; then
  echo "venus: already running in namespace $NS (pid $(cat "$RUN_DIR/pid" 2>/dev/null || echo '?')); leave it, or run another beside it with --namespace"
  exit 0
fi
echo $$ >"$RUN_DIR/pid"
if ! $PY -c 'import socket, sys
s = socket.socket(); s.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
s.bind(("127.0.0.1", int(sys.argv[1])))' "$PORT" 2>/dev/null; then
  echo "venus: port $PORT is in use by another program; choose one with --port" >&2
  exit 1
fi

LOG_DIR=out/$SLUG
mkdir -p "$LOG_DIR"
LOG=$LOG_DIR/run.log
BUS=(--connect "tcp/127.0.0.1:$PORT" --namespace "$NS")
export VENUS_ROUTER_PORT=$PORT VENUS_NAMESPACE=$NS

# Ctrl-C reaches this script only while teleop is not running (teleop reads it as a key); either
# way it leaves quietly. The terminal does not turn Ctrl-C into a signal during start-up: it is
# read as a key below, so neither make nor the services see an interrupt.
tty_state=
launcher=
quit() {
  set +e
  trap - EXIT INT TERM HUP
  [ -n "$tty_state" ] && stty "$tty_state" 2>/dev/null
  [ -n "${shown:-}" ] && kill "$shown" 2>/dev/null
  [ -n "${waiter:-}" ] && kill "$waiter" 2>/dev/null
  if [ -n "$launcher" ]; then
    kill -TERM "$launcher" 2>/dev/null || true  # (TERM: it kills a launcher still starting up, before its handler)
    wait "$launcher" 2>/dev/null || true
    echo "venus: stopped (namespace $NS)"
  fi
  rm -f "$RUN_DIR/pid"
  exit "${1:-0}"
}
trap 'quit $?' EXIT
trap 'quit 0' INT TERM HUP

interactive=
if [ -t 0 ] && [ -t 1 ]; then
  interactive=1
  tty_state=$(stty -g)
  stty -isig -icanon -echo min 0 time 2  # a read returns a key, or nothing after 0.2 s
fi

$VENUS launch "$COMPOSE" "${BUS[@]}" >"$LOG" 2>&1 &
launcher=$!
echo "venus: starting $COMPOSE in namespace $NS, router tcp/127.0.0.1:$PORT (output: $LOG; Ctrl-C stops)"

$VENUS topic echo "robot/$ROBOT/status" --field link_up --once --timeout 90 "${BUS[@]}" >/dev/null 2>&1 &
waiter=$!
while kill -0 "$waiter" 2>/dev/null; do
  if [ -n "$interactive" ]; then
    # (not bash's `read -n`: it turns signals on again while it waits)
    key=$(dd bs=1 count=1 2>/dev/null | od -An -tx1 | tr -d ' \n')
    case "$key" in 03|04) quit 0 ;; esac  # Ctrl-C, Ctrl-D
  else
    sleep 0.2
  fi
  kill -0 "$launcher" 2>/dev/null || { echo "venus: the launcher stopped; see $LOG" >&2; quit 1; }
done
if ! wait "$waiter"; then
  echo "venus: no status from $ROBOT's gateway after 90 s; see $LOG" >&2
  quit 1
fi
hint="$VENUS topic echo world"
if [ "$NS" != venus/pitch0 ] || [ "$PORT" != 7447 ]; then hint="$hint ${BUS[*]}"; fi
echo "venus: $ROBOT's link is up. In another terminal: $hint"
if [ -n "$interactive" ]; then
  stty "$tty_state"
  tty_state=
  $PY -m services.teleop --robot "$ROBOT" "${BUS[@]}" || true  # reads Ctrl-C as a key, and leaves
else
  echo "venus: no terminal for teleop; showing the world state's rate instead"
  $VENUS topic hz world "${BUS[@]}" 2>>"$LOG" &
  shown=$!
  wait "$shown" || true  # a signal to this script ends the wait (and quit ends it)
fi
quit 0

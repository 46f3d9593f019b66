#!/usr/bin/env bash
# The main job: a simulated match on this laptop (compose/match.yaml: the router, the simulator
# with its four simavr boards, one gateway per robot, vision on the simulator's camera, our pair's
# strategies against two chasers, the field maps and the dashboard). It prints the dashboard's
# address, then the score as it changes; Ctrl-C (or Ctrl-D) stops everything, with status 0.
# From another terminal, `venus teleop --robot ROBOT` takes over a robot ('r' hands it back).
#
#   scripts/run.sh [--namespace NS] [--port PORT] [--dashboard-port PORT] [--compose FILE]
#                                                      (make run ARGS="--namespace venus/pitch1")
#
# --compose (or $VENUS_COMPOSE) runs another deployment, e.g. compose/teammate.yaml (another
# group's strategy as our teammate) or compose/sim.yaml (no strategies: drive by hand).
# Several deployments share a machine, one per namespace (default $VENUS_NAMESPACE, else
# venus/pitch0), each with its own router port (7447 for venus/pitch0, else one derived from the
# namespace, or --port), its own dashboard port (8080 for venus/pitch0, else one derived from the
# namespace, or --dashboard-port) and its own files, owned by its run:
#   /tmp/venus-run/<ns with - for />/   the run's lock and pid (a second run in the same
#                                       namespace says so in one line and leaves it alone)
#   /tmp/venus-sim/<ns ...>/            the simulated robots' serial ports (the simulator's)
#   out/<ns ...>/run.log                the services' output
set -euo pipefail
cd "$(dirname "$0")/.."
VENUS=.venv/bin/venus
PY=.venv/bin/python
COMPOSE=${VENUS_COMPOSE:-compose/match.yaml}
ROBOT=${VENUS_ROBOT:-yellow-green}
NS=${VENUS_NAMESPACE:-venus/pitch0}
PORT=
DASH_PORT=

while [ $# -gt 0 ]; do
  case "$1" in
    --namespace) NS=${2:?--namespace needs a value}; shift 2 ;;
    --namespace=*) NS=${1#*=}; shift ;;
    --port) PORT=${2:?--port needs a value}; shift 2 ;;
    --port=*) PORT=${1#*=}; shift ;;
    --dashboard-port) DASH_PORT=${2:?--dashboard-port needs a value}; shift 2 ;;
    --dashboard-port=*) DASH_PORT=${1#*=}; shift ;;
    --compose) COMPOSE=${2:?--compose needs a file}; shift 2 ;;
    --compose=*) COMPOSE=${1#*=}; shift ;;
    -h|--help) sed -n '2,24p' "$0" | sed 's/^# \{0,1\}//'; exit 0 ;;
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
if [ -z "$DASH_PORT" ]; then
  DASH_PORT=$($PY -c 'import sys, zlib; ns = sys.argv[1]
print(8080 if ns == "venus/pitch0" else 9500 + zlib.crc32(ns.encode()) % 500)' "$NS")
fi
[ -f "$COMPOSE" ] || { echo "venus: no compose file $COMPOSE" >&2; exit 2; }
# the dashboard's address, if this deployment has one
DASHBOARD=
if $VENUS launch "$COMPOSE" --list 2>/dev/null | grep -q '^dashboard:'; then DASHBOARD=1; fi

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
port_free() {
  $PY -c 'import socket, sys
s = socket.socket(); s.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
s.bind(("127.0.0.1", int(sys.argv[1])))' "$1" 2>/dev/null
}
if ! port_free "$PORT"; then
  echo "venus: port $PORT is in use by another program; choose one with --port" >&2
  exit 1
fi
if [ -n "$DASHBOARD" ] && ! port_free "$DASH_PORT"; then
  echo "venus: port $DASH_PORT (the dashboard's) is in use by another program; choose one with --dashboard-port" >&2
  exit 1
fi

LOG_DIR=out/$SLUG
mkdir -p "$LOG_DIR"
LOG=$LOG_DIR/run.log
BUS=(--connect "tcp/127.0.0.1:$PORT" --namespace "$NS")
export VENUS_ROUTER_PORT=$PORT VENUS_DASHBOARD_PORT=$DASH_PORT VENUS_NAMESPACE=$NS

# In a terminal, Ctrl-C does not become a signal: it is read as a key below (during start-up and
# the match alike), so neither make nor the services see an interrupt, and the script leaves
# quietly. Without a terminal, SIGINT/SIGTERM/SIGHUP do the same.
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

# wait_while PID: until that background job ends, reading Ctrl-C / Ctrl-D from the terminal (and
# watching the launcher); then its exit status
wait_while() {
  while kill -0 "$1" 2>/dev/null; do
    if [ -n "$interactive" ]; then
      # (not bash's `read -n`: it turns signals on again while it waits)
      key=$(dd bs=1 count=1 2>/dev/null | od -An -tx1 | tr -d ' \n')
      case "$key" in 03|04) quit 0 ;; esac  # Ctrl-C, Ctrl-D
    else
      sleep 0.2
    fi
    kill -0 "$launcher" 2>/dev/null || { echo "venus: the launcher stopped; see $LOG" >&2; quit 1; }
  done
  wait "$1"
}

$VENUS topic echo "robot/$ROBOT/status" --field link_up --once --timeout 90 "${BUS[@]}" >/dev/null 2>&1 &
waiter=$!
if ! wait_while "$waiter"; then
  echo "venus: no status from $ROBOT's gateway after 90 s; see $LOG" >&2
  quit 1
fi
BUS_HINT=
if [ "$NS" != venus/pitch0 ] || [ "$PORT" != 7447 ]; then BUS_HINT=" ${BUS[*]}"; fi
echo "venus: $ROBOT's link is up. In another terminal: $VENUS topic echo world$BUS_HINT"
if [ -n "$DASHBOARD" ]; then
  $PY -c 'import socket, sys, time
deadline = time.monotonic() + 60
while time.monotonic() < deadline:
    try:
        socket.create_connection(("127.0.0.1", int(sys.argv[1])), 1).close()
        sys.exit(0)
    except OSError:
        time.sleep(0.2)
sys.exit(1)' "$DASH_PORT" &
  waiter=$!
  wait_while "$waiter" || echo "venus: the dashboard does not answer on port $DASH_PORT yet; see $LOG" >&2
  echo "venus: the dashboard: http://127.0.0.1:$DASH_PORT/"
fi
echo "venus: take over a robot from another terminal: $VENUS teleop --robot $ROBOT$BUS_HINT ('r' hands it back)"
echo "venus: Ctrl-C stops the match"
$VENUS score "${BUS[@]}" 2>>"$LOG" &
shown=$!
if [ -n "$interactive" ]; then
  wait_while "$shown" || true
else
  wait "$shown" || true  # a signal to this script ends the wait (and quit ends it)
fi
quit 0

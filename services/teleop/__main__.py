"""Drive one robot from the keyboard (teleop_twist_keyboard's layout).

    python -m services.teleop --robot yellow-green

Keys: u i o / j k l / m , . move and turn; shift strafes (or tab toggles holonomic mode);
q/z scale speeds by 10%; space or k stops; r hands control back; `:` takes an operator command
(f CM, c DEG, o, g, ee, query_ball, s); Ctrl-C or Ctrl-D exits. Any other key stops. Exiting,
Ctrl-C and a lost terminal send stop. The screen shows the robot's link, who is in control, the
speeds asked (true m/s and rad/s) and what vision sees the robot do.
"""
from __future__ import annotations

import argparse
import curses
import math
import signal
import sys
import time

from schemas import keys
from schemas.messages import MotionCommand, RobotStatus, WorldState
from services.teleop.core import HELP, OPERATOR_HELP, Teleop, TeleopConfig
from venus import bus
from venus.logs import setup_logging

LOOP_S = 0.02
EXIT_KEYS = {3, 4}  # Ctrl-C, Ctrl-D: the terminal is in raw mode, so Ctrl-C is a key, not SIGINT


def describe(cmd: MotionCommand | None) -> str:
    if cmd is None:
        return "nothing sent yet"
    if cmd.release or cmd.lease_ms == 0:
        return f"release: control handed back (seq {cmd.seq})"
    if cmd.stop:
        return f"stop (lease {cmd.lease_ms} ms, seq {cmd.seq})"
    parts = []
    if cmd.move_cm:
        parts.append(f"forward {cmd.move_cm:g} cm")
    if cmd.rotate_deg:
        parts.append(f"rotate {cmd.rotate_deg:g} deg anticlockwise")
    if cmd.grabber != "none":
        parts.append(f"grabber {cmd.grabber}")
    if cmd.kick != "none":
        parts.append(f"kick {cmd.kick}")
    if not parts:
        parts.append(f"move {cmd.speed:.2f} m/s at {math.degrees(cmd.direction):+.0f} deg, "
                     f"turn {cmd.turn_rate:+.2f} rad/s")
    return ", ".join(parts) + f" (lease {cmd.lease_ms} ms, seq {cmd.seq})"


def status_lines(robot: str, status: RobotStatus | None, fresh: bool) -> list[str]:
    if status is None:
        return [f"link: no status from the gateway of {robot} yet"]
    link = "up" if status.link_up else "DOWN"
    stale = "" if fresh else "  (status is STALE)"
    saturated = f"  SATURATED: beyond the robot, scaled x{status.command_scale:.2f}" if status.saturated else ""
    return [f"link: {link} {status.port} {status.firmware} rtt {status.rtt_s * 1000:.1f} ms  "
            f"acks {status.acks} retries {status.retries} reconnects {status.reconnects}{stale}",
            f"in control: {status.source_in_control or 'nobody'} ({status.control_reason})  "
            f"ball sensor: {'ball' if status.ball_sensor else 'no ball'}  motors {status.motor_powers}{saturated}"]


def seen_line(robot: str, world: WorldState | None, fresh: bool) -> str:
    """What the robot really does, as vision sees it (speeds are true units end to end)."""
    me = next((r for r in world.robots if r.robot_id == robot), None) if world is not None and fresh else None
    if me is None or not me.visible:
        return "seen: no fresh sight of the robot from vision"
    return (f"seen: {math.hypot(me.vx, me.vy):.2f} m/s, turning {me.omega:+.2f} rad/s "
            f"at ({me.x:+.2f}, {me.y:+.2f}) m, heading {math.degrees(me.heading):+.0f} deg")


def draw(scr, robot: str, ns: str, core: Teleop, status: RobotStatus | None, fresh: bool,
         last: MotionCommand | None, prompt: str | None, seen: str = "") -> None:
    scr.erase()
    lines = [f"Venus teleop: robot {robot}  (namespace {ns})", *status_lines(robot, status, fresh), seen,
             f"speed {core.speed:.2f} m/s  turn {core.turn:.2f} rad/s  mode: "
             f"{'holonomic' if core.holonomic else 'turning'}  teleop holds control: "
             f"{'yes' if core.in_control else 'no'}",
             f"last sent: {describe(last)}",
             f": {prompt}" if prompt is not None else (core.message or " "), "", *HELP.splitlines(),
             *OPERATOR_HELP.splitlines(), "Ctrl-C or Ctrl-D: exit"]
    height, width = scr.getmaxyx()
    for y, text in enumerate(lines[:height]):
        try:
            scr.addnstr(y, 0, text, max(1, width - 1))
        except curses.error:
            pass
    scr.refresh()


def run(scr, node: bus.Node, robot: str, core: Teleop) -> None:
    curses.curs_set(0)
    curses.raw()  # Ctrl-C arrives as a key: teleop leaves cleanly, and `make run` around it sees no interrupt
    scr.nodelay(True)
    pub = node.publisher(keys.ROBOT_CMD, robot=robot)
    status = node.latest(keys.ROBOT_STATUS, robot=robot)
    world = node.latest(keys.WORLD)
    last: MotionCommand | None = None
    prompt: str | None = None
    redraw_at = 0.0

    def send(cmds: list[MotionCommand]) -> None:
        nonlocal last
        for cmd in cmds:
            pub.put(cmd)
            last = cmd

    try:
        while node.running:
            now = time.monotonic()
            ch = scr.getch()
            while ch != -1:
                if ch in EXIT_KEYS:
                    node.stop()
                    break
                if prompt is not None:  # typing an operator command; the robot holds still
                    if ch in (10, 13, curses.KEY_ENTER):
                        send(core.operator(prompt, now))
                        prompt = None
                    elif ch == 27:
                        prompt = None
                    elif ch in (8, 127, curses.KEY_BACKSPACE):
                        prompt = prompt[:-1]
                    elif 32 <= ch < 127:
                        prompt += chr(ch)
                elif ch == ord(":"):
                    prompt = ""
                    send([core.stop(now)] if core.in_control else [])
                elif 0 <= ch < 256:
                    send(core.on_key(chr(ch), now))
                else:
                    send(core.on_key(f"<{ch}>", now))  # arrows, function keys: unbound, stop
                redraw_at = 0.0
                ch = scr.getch()
            send(core.tick(now))
            status.poll()
            world.poll()
            if now >= redraw_at:
                draw(scr, robot, node.namespace, core, status.msg, status.fresh, last, prompt,
                     seen_line(robot, world.msg, world.fresh))
                redraw_at = now + 0.1
            time.sleep(LOOP_S)
    finally:
        # exit, Ctrl-C, a lost terminal: stop, then let control pass back
        pub.put(core.stop(time.monotonic(), lease_s=core.config.hold_lease_s))
        time.sleep(0.05)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m services.teleop", description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--robot", default="yellow-green", help="robot id, team-marker (default yellow-green)")
    parser.add_argument("--speed", type=float, default=TeleopConfig.speed, help="initial speed, m/s")
    parser.add_argument("--turn", type=float, default=TeleopConfig.turn, help="initial turn rate, rad/s")
    parser.add_argument("--repeat-lease-ms", type=int, default=int(TeleopConfig.repeat_lease_s * 1000),
                        help="deadman once a key auto-repeats (default 200)")
    bus.add_session_arguments(parser)
    args = parser.parse_args(argv)
    setup_logging("WARNING")
    keys.check_segment(args.robot, "robot")
    core = Teleop(TeleopConfig(speed=args.speed, turn=args.turn, repeat_lease_s=args.repeat_lease_ms / 1000))
    if not sys.stdin.isatty():
        parser.error("teleop needs a terminal (run it in a terminal or under tmux)")
    with bus.Node("teleop", bus.SessionOptions.from_args(args)) as node:
        signal.signal(signal.SIGHUP, lambda *_: node.stop())
        curses.wrapper(run, node, args.robot, core)
    return 0


if __name__ == "__main__":
    sys.exit(main())

"""The Arduino gateway: the one process that opens a robot's serial port. One instance per robot.

    python -m services.arduino_gateway --robot yellow-green --port '/dev/ttyACM*'
    python -m services.arduino_gateway --robot blue-pink --port usb:2341:0043 --firmware original
    python -m services.arduino_gateway --robot blue-pink --port sim   # the simulator's pty

It takes MotionCommands from robot/<robot>/cmd (any number of sources; priority and lease
decide who is in control), turns them into protocol lines on the serial port, and publishes
RobotStatus on robot/<robot>/status at a fixed rate. The port is found again when it vanishes
(by pattern or USB id), the board is handshaken and the commanded state restored.
"""
from __future__ import annotations

import argparse
import logging
import sys
import time

from schemas import keys
from schemas.messages import MotionCommand, SimBoard
from services.arduino_gateway.core import Arrival, Gateway
from services.arduino_gateway.link import Link
from services.arduino_gateway.primitives import Calibration
from services.arduino_gateway.serial_link import SerialDriver
from venus import bus
from venus.drive import DriveSpec
from venus.logs import setup_logging

log = logging.getLogger("venus.arduino_gateway")


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="python -m services.arduino_gateway", description=__doc__,
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--robot", default="yellow-green", help="robot id, as in the keys (default: yellow-green)")
    p.add_argument("--port", default="/dev/ttyACM*",
                   help="serial port: a path, a glob (default: /dev/ttyACM*), usb:VID:PID[:SERIAL], or sim: "
                        "the path the simulator publishes on sim/board/<robot>, followed when it changes")
    p.add_argument("--baud", type=int, default=None, help="baud rate (default: the protocol's, 115200)")
    p.add_argument("--firmware", choices=("venus", "original", "auto"), default="auto",
                   help="venus: CRC line check on at the handshake; original: the 2016 wire format; "
                        "auto: find out at the handshake (default)")
    p.add_argument("--calibration", help="calibration YAML (default: robots/<robot>.yaml, else robots/default.yaml)")
    p.add_argument("--drive", help="the robot's drive description, YAML (default: venus/robots/<robot>.yaml, "
                                   "else venus/robots/default.yaml): wheel geometry, motor top speed, dead band")
    p.add_argument("--ack-margin-ms", type=float, default=20.0,
                   help="ack timeout = the line's wire time + this (default: 20)")
    p.add_argument("--retries", type=int, default=30,
                   help="a line fails after this many copies in a row got no reply at all (and nothing was "
                        "heard for --silence-s); a board that answers (if only to say a copy arrived damaged) "
                        "gets the line again (default: 30)")
    p.add_argument("--silence-s", type=float, default=2.0,
                   help="a line fails only when the board has also sent nothing at all for this long: a "
                        "loaded host's pauses are not a dead link (default: 2)")
    p.add_argument("--confirm", choices=("never", "noisy", "always"), default="noisy",
                   help="confirm acks by a duplicate copy: on a noisy link (default), always or never")
    p.add_argument("--deadman-ms", type=float, default=250.0,
                   help="a velocity command counts for at most this long (default: 250)")
    p.add_argument("--reopen-after-s", type=float, default=5.0,
                   help="an open port with no handshake for this long is closed and looked for again "
                        "(never while motors may run on a board without a watchdog: the original firmware; "
                        "default: 5)")
    p.add_argument("--max-age-ms", type=float, default=100.0,
                   help="commands older than this by their stamp_ns (on the lab's NTP-kept wall clocks) are "
                        "refused, as are those marked valid: false (default: 100)")
    p.add_argument("--status-hz", type=float, default=keys.ROBOT_STATUS.rate_hz,
                   help=f"status rate (default: {keys.ROBOT_STATUS.rate_hz:g})")
    p.add_argument("--log-level", default=None, help="DEBUG, INFO (default), WARNING")
    bus.add_session_arguments(p)
    return p


def make_link(args: argparse.Namespace) -> Link:
    """The link as the flags say: bench/gateway.py's shipped-defaults phase builds it here too."""
    link = Link(firmware=args.firmware, margin_s=args.ack_margin_ms / 1000.0, retries=args.retries,
                confirm=args.confirm, silence_s=args.silence_s)
    if args.baud:
        link.byte_s = link.spec.bits_per_byte / args.baud  # ack timeouts at the rate in use
    return link


SIM_PORT = "sim"
SIM_POLL_S = 0.1  # how often the serial thread looks at the simulator's latest SimBoard


def sim_port(msg: SimBoard | None, robot: str) -> str | None:
    """The path to open from the simulator's latest SimBoard for this robot: its stable symlink,
    else the pty itself; None when there is nothing (yet) to follow, "" when the simulator runs
    this robot without a board (--firmware none)."""
    if msg is None:
        return None
    if msg.robot and msg.robot != robot:
        raise ValueError(f"SimBoard for {msg.robot!r} on {robot!r}'s key")
    return msg.port or msg.pty


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    setup_logging(args.log_level)
    sys.setswitchinterval(0.0005)  # measured-notes: callbacks wait a GIL switch otherwise
    keys.check_segment(args.robot, "robot")
    cal, cal_path = Calibration.for_robot(args.robot, args.calibration)
    link = make_link(args)
    drive = DriveSpec.for_robot(args.robot, args.drive)
    gateway = Gateway(args.robot, cal, link, deadman_s=args.deadman_ms / 1000.0, drive=drive,
                      max_age_s=args.max_age_ms / 1000.0)
    log.info("robot %s, port %s, firmware %s, calibration %s, top speed %.2f m/s ahead, %.1f rad/s turning",
             args.robot, args.port, args.firmware, cal_path, drive.top_speed(0.0), drive.top_turn_rate)

    with bus.Node("arduino_gateway", bus.SessionOptions.from_args(args), instance=args.robot, unique=True) as node:
        status_pub = node.publisher(keys.ROBOT_STATUS, robot=args.robot)

        act_now = [lambda: None]  # the serial driver's act_now(), once it exists

        def on_command(cmd: MotionCommand, key: str, info: bus.SampleInfo) -> None:
            arrival = Arrival(time.time_ns(), info.timestamp_ns, info.sender)
            why = gateway.offer(cmd, time.monotonic(), arrival)
            if why is None:
                act_now[0]()  # its line written now, from this thread (or the serial thread woken to)
            else:
                node.counters.add("robot_cmd.rejected")
                node.ratelog.warning(f"reject:{cmd.source}", "refused a command from %r on %s: %s",
                                     cmd.source, key, why)

        def on_alive(alive_key: str, alive: bool) -> None:
            """A command source's process vanishing ends its control at once (not at its lease)."""
            if alive:
                gateway.sender_back(alive_key)
            else:
                gateway.sender_gone(alive_key, time.monotonic())

        node.watch_alive(on_alive)
        node.subscribe(keys.ROBOT_CMD, on_command, with_info=True, robot=args.robot)
        period = 1.0 / args.status_hz
        next_status = [0.0]
        sim_board = node.latest(keys.SIM_BOARD, robot=args.robot) if args.port == SIM_PORT else None
        next_sim = [0.0]

        def follow_sim(now: float) -> None:
            """`--port sim`: open the path the simulator publishes, and follow it."""
            next_sim[0] = now + SIM_POLL_S
            try:
                path = sim_port(sim_board.poll(), args.robot)
            except ValueError as exc:
                node.counters.add("sim_board.rejected")
                node.ratelog.warning("sim_board", "ignored: %s", exc)
                return
            if path is not None and driver.set_port(path, now):
                if not path:
                    node.ratelog.warning("sim_board_none", "the simulator runs %s without a board", args.robot)

        def tick(now: float) -> None:
            if sim_board is not None and now >= next_sim[0]:
                follow_sim(now)
            try:
                gateway.step(now)
            except Exception as exc:  # a bug on one step must not leave the robot without a gateway
                node.counters.add("arduino_gateway.errors")
                node.ratelog.warning("step", "gateway step failed: %r", exc)
                log.debug("step traceback", exc_info=True)

        def publish_status(now: float) -> None:
            """After the turn's line is written: the status never delays a command."""
            if now >= next_status[0] or gateway.ball_fresh:
                next_status[0] = max(next_status[0] + period, now) if now < next_status[0] + period else now + period
                msg = gateway.status(node.counters.by_reason(keys.ROBOT_CMD))
                status_pub.put(msg)

        def on_open(path: str) -> None:
            if driver.opens > 1:
                gateway.reconnects += 1
            gateway.port = path

        driver = SerialDriver(link, "" if sim_board is not None else args.port, tick, baud=args.baud,
                              on_open=on_open, may_reopen=gateway.may_reopen, stuck_s=args.reopen_after_s,
                              on_written=gateway.written, after=publish_status)
        act_now[0] = driver.act_now
        node.spawn(lambda: driver.run(lambda: node.running), name="serial")
        node.wait()
    log.info("stopped")
    return 0


if __name__ == "__main__":
    sys.exit(main())

#!/usr/bin/env python3
"""A goalkeeper for a Venus match, written as another group would write one: against the JSON
Schemas of schemas/json/ and the key layout of schemas/README.md only, with plain `zenoh` and
`msgpack` (pip install eclipse-zenoh msgpack). It imports nothing from Venus.

    python keeper.py --robot yellow-pink                               # the local router, venus/pitch0
    python keeper.py --robot yellow-pink --connect tcp/10.0.0.1:7447 --mode client \\
        --user yellow --password-file ~/.venus/yellow                  # the lab's router
    venus launch compose/teammate.yaml                                 # a match with it as our teammate

What it does, at every world state (30 Hz): in `play`, it stands on the arc in front of its own
goal between the ball and the goal's centre, facing it; when the ball comes into its end
(within `--clear-m` of its goal line) and it is the nearer of its pair (or the ball is about to
reach the goal), it takes the ball out towards the other goal, then goes back. With room behind
the ball it gets behind it and drives through it; against its own end wall, in a corner or
along a side wall deep in its end, where no robot gets behind the ball, it grabs it: faces it
from the pitch's side with the grabber open, creeps in, closes the grabber, carries the ball
out turning towards the other goal and opens the grabber at speed, which lets the ball go with
the robot's velocity. At a kick-off it takes its place in front of its goal; in the other
phases (before the game, after a goal, paused, ended) it holds the robot still.

On the bus (keys under the namespace NS, e.g. venus/pitch0; TEAM is the robot id's colour):
  in   NS/world                            WorldState (schemas/json/WorldState.json)
       NS/referee                          Referee: phase, who attacks which goal, the pitch
  out  NS/team/TEAM/robot/ROBOT/cmd         MotionCommand, priority 10, lease 300 ms
       NS/team/TEAM/strategy/ROBOT/status   StrategyStatus, 10 Hz: what it does, in words
       NS/team/ME/heartbeat/teammate/ROBOT  Heartbeat, 1 Hz (ME: the user it logged in as, or lab)
       NS/team/ME/alive/teammate/ROBOT      its liveliness token (each put carries this key as
                                            its attachment: the gateway drops our lease at once
                                            when the token goes)
"""
from __future__ import annotations

import argparse
import json
import math
import os
import signal
import socket
import sys
import threading
import time
from dataclasses import dataclass

import msgpack
import zenoh

SERVICE = "teammate"
PRIORITY = 10  # a strategy's rank: teleop (50) and an e-stop (100) take over from it
LEASE_MS = 300  # the gateway holds a velocity command for at most 250 ms: we send one every world
MAX_AGE_S = 0.1  # the gateway refuses commands older than this by their stamp_ns: no use sending
ROBOT_HALF_M = 0.10  # the robots are 20 cm squares, the grabber's mouth in front
BALL_R_M = 0.025
MOUTH_M = ROBOT_HALF_M + 0.035  # where a ball sits in the open mouth, from the robot's centre (the arms reach 7 cm)
MOUTH_HALF_M = 0.035  # ... and how far off the robot's axis it may be for the arms to close on it
WALL_NEAR_M = ROBOT_HALF_M + 0.06  # a ball this near a wall has no room behind it for a robot
GRABBER_S = 0.7  # the grabber's travel (a 600 ms run of motor 4), and a margin
APPROACH_M = 0.22  # where the grab starts from: this far out from the ball, facing it
CARRY_SPEED = 0.8  # m/s, with the ball held
RELEASE_S = 0.3  # opening, the arms let go of the ball within a third of their travel: at speed until then


# ------------------------------------------------------------------------ the decision (no I/O)


def wrap(angle: float) -> float:
    return math.remainder(angle, math.tau)


@dataclass
class Pitch:
    length: float = 2.741
    width: float = 2.07
    goal_width: float = 0.54


@dataclass
class Move:
    """What to do now: go to (x, y) facing `face` (rad), or hold still; and why."""

    state: str
    action: str
    x: float = 0.0
    y: float = 0.0
    face: float = 0.0
    stop: bool = False
    fast: bool = False  # clearing: go at full speed, through the target
    top_speed: float = math.inf  # no faster than this (m/s): creeping in on the ball, carrying it
    grabber: str = "none"  # open | close: move the grabber (once: the keeper remembers what it sent)


class Keeper:
    """The goalkeeper's decisions, from decoded messages (dicts as msgpack gives them).

    Clearing: a ball with room behind it (seen from the other goal) is pushed out, the robot
    driving through it. A ball against our end wall or in one of our corners has no such room:
    the keeper grabs it (faces it from the pitch's side, grabber open, creeps in until the ball
    is in the mouth, closes), turns with it towards the other goal while driving out of our end,
    and lets it go at speed (opening the grabber releases the ball with the robot's velocity).
    Its time is the worlds' capture stamps, so the same worlds give the same decisions.
    """

    def __init__(self, robot: str, clear_m: float = 0.75, guard_m: float = 0.22, max_speed: float = 1.0,
                 max_turn: float = 4.0) -> None:
        self.robot = robot
        self.team, self.marker = robot.split("-", 1)
        self.clear_m, self.guard_m = clear_m, guard_m
        self.max_speed, self.max_turn = max_speed, max_turn
        self.clearing = False
        self.grab = ""  # the grab's step: "" (none), approach, creep, close, carry, release
        self.grab_t = 0.0  # when that step began (world time, s)
        self.grab_from = (0.0, 0.0)  # the unit vector from the ball to where the grab comes from
        self.grabber = "unknown"  # what we last told the grabber, and when
        self.grabber_t = -math.inf

    def defends(self, referee: dict | None) -> float:
        """-1 if we defend the left goal (x = -length/2), +1 the right one."""
        attacks = (referee or {}).get(f"{self.team}_attacks") or ("right" if self.team == "yellow" else "left")
        return -1.0 if attacks == "right" else 1.0

    @staticmethod
    def pitch(referee: dict | None) -> Pitch:
        p = (referee or {}).get("pitch") or {}
        if p.get("length_m", 0) > 0 and p.get("width_m", 0) > 0:
            return Pitch(p["length_m"], p["width_m"], p.get("goal_width_m") or 0.54)
        return Pitch()

    def decide(self, world: dict, referee: dict | None) -> Move:
        phase = (referee or {}).get("phase", "play")
        side = self.defends(referee)
        pitch = self.pitch(referee)
        goal_x = side * pitch.length / 2
        home = (goal_x - side * self.guard_m, 0.0)
        t = float(world.get("stamp_ns", 0)) * 1e-9
        if phase != "play":
            self.clearing, self.grab = False, ""
            if phase == "kickoff":
                return Move("KICKOFF", "to my place in front of our goal", *home, face=0.0 if side < 0 else math.pi)
            return Move("HOLD", f"holding still ({phase})", stop=True)
        ball = world.get("ball") or {}
        me = self.find(world, self.robot)
        bx, by = float(ball.get("x", 0.0)), float(ball.get("y", 0.0))
        vx, vy = float(ball.get("vx", 0.0)), float(ball.get("vy", 0.0))
        # from our goal line, inwards: how deep the ball is in our end
        depth = side * (goal_x - bx)
        coming = side * vx > 0.2 and depth < 1.2  # rolling at our goal
        if self.grab == "release" and t - self.grabber_t >= RELEASE_S:
            self.grab, self.clearing = "", False  # let go: the ball rolls on out of our end
        if self.grab in ("close", "carry", "release"):  # the ball is in our grabber: out with it, whoever is nearer
            return self.grab_and_turn(bx, by, goal_x, side, pitch, me, t, ball)
        mate = self.find(world, f"{self.team}-{'pink' if self.marker == 'green' else 'green'}")
        me_d = math.hypot(bx - me["x"], by - me["y"])
        mate_d = math.hypot(bx - mate["x"], by - mate["y"]) if mate and self.usable(mate) else math.inf
        # once at it, it clears the ball well out (0.3 m beyond where it starts clearing): a clear
        # that stops where it began leaves the ball where the next attack picks it up
        in_our_end = depth < self.clear_m + (0.3 if self.clearing else 0.0) and abs(by) < pitch.width / 2
        # the ball is ours to clear when we are the nearer (a margin more once we are at it, so
        # that the two do not take turns), or when it is nearly in
        margin = 0.25 if self.clearing else 0.1
        self.clearing = in_our_end and (me_d <= mate_d + margin or depth < 0.35)
        if self.clearing:
            return self.clear(bx, by, goal_x, side, pitch, me, t, ball)
        self.grab = ""
        # guard: on the arc of radius guard_m round our goal's centre, on the line to where the
        # ball will be in a moment, facing it
        ax, ay = (bx + 0.3 * vx, by + 0.3 * vy) if coming else (bx, by)
        ang = math.atan2(ay, (ax - goal_x) * -side)  # 0 straight out of the goal
        ang = max(-1.2, min(1.2, ang))
        gx = goal_x - side * self.guard_m * math.cos(ang)
        gy = self.guard_m * math.sin(ang) * 1.6
        gy = max(-pitch.goal_width / 2 - 0.05, min(pitch.goal_width / 2 + 0.05, gy))
        face = math.atan2(by - gy, bx - gx)
        return Move("GUARD", "guard the goal: between the ball and its centre", gx, gy, face)

    def clear(self, bx: float, by: float, goal_x: float, side: float, pitch: Pitch, me: dict, t: float,
              ball: dict) -> Move:
        """Drive the ball out of our end: pushed through when there is room behind it, else grabbed."""
        aim = math.atan2(-by, -goal_x - bx)  # at the other goal's centre
        wall_y = pitch.width / 2 - ROBOT_HALF_M - 0.01  # the furthest off the axis a robot's centre gets
        if abs(by) > pitch.width / 2 - WALL_NEAR_M:  # along a side wall: along it, out of our end
            aim = math.atan2(0.0, -side)
        behind = (bx - math.cos(aim) * (ROBOT_HALF_M + 0.06), by - math.sin(aim) * (ROBOT_HALF_M + 0.06))
        # no room behind it (against our end wall, in a corner, along a side wall deep in our end):
        # the robot's centre cannot get there, nor near enough beside it to push with its front's edge
        room = (side * (goal_x - behind[0]) >= ROBOT_HALF_M + 0.01
                and abs(behind[1]) <= wall_y + ROBOT_HALF_M - 0.03)
        if self.grab or not room:
            return self.grab_and_turn(bx, by, goal_x, side, pitch, me, t, ball)
        behind = (behind[0], max(-wall_y, min(wall_y, behind[1])))  # never a point the robot cannot reach
        # lined up: facing along `aim`, the ball ahead of our front (off its middle by the room the
        # wall leaves at most)
        rel = math.atan2(by - me["y"], bx - me["x"])
        along = (bx - me["x"]) * math.cos(aim) + (by - me["y"]) * math.sin(aim)
        across = -(bx - me["x"]) * math.sin(aim) + (by - me["y"]) * math.cos(aim)
        facing = abs(wrap(me["heading"] - aim)) < 0.5
        if facing and 0.05 < along < 0.35 and abs(across) < ROBOT_HALF_M - 0.01:
            through = (bx + math.cos(aim) * 0.3, max(-wall_y, min(wall_y, by + math.sin(aim) * 0.3)))
            return Move("CLEAR", "clearing: driving the ball out of our end", *through, face=aim, fast=True)
        # go round the ball, not through it: pass it on the side we are on
        d = math.hypot(me["x"] - behind[0], me["y"] - behind[1])
        if d > 0.12 and abs(wrap(rel - aim)) > 1.2:
            off = math.copysign(0.2, wrap(math.atan2(me["y"] - by, me["x"] - bx) - aim))
            behind = (bx - math.cos(aim) * 0.15 + math.cos(aim + math.pi / 2) * off,
                      by - math.sin(aim) * 0.15 + math.sin(aim + math.pi / 2) * off)
            behind = (behind[0], max(-wall_y, min(wall_y, behind[1])))
        return Move("CLEAR", "clearing: getting behind the ball", *behind, face=aim)

    def grab_and_turn(self, bx: float, by: float, goal_x: float, side: float, pitch: Pitch, me: dict, t: float,
                      ball: dict) -> Move:
        """The grab of a ball nobody gets behind: approach it from the pitch's side facing it,
        grabber open; creep in until it is in the mouth; close; carry it out of our end turning
        towards the other goal; let it go at speed."""
        def step(name: str) -> None:
            self.grab, self.grab_t = name, t

        def grabber(want: str) -> str:  # the grabber field: once per change
            if self.grabber == want:
                return "none"
            self.grabber, self.grabber_t = want, t
            return want

        c, s = math.cos(me["heading"]), math.sin(me["heading"])
        lx = (bx - me["x"]) * c + (by - me["y"]) * s  # the ball in the robot's frame
        ly = -(bx - me["x"]) * s + (by - me["y"]) * c
        if self.grab in ("", "approach"):
            # from the pitch's side: away from our end wall and from a side wall it is near
            ux = -side
            uy = -math.copysign(1.0, by) if abs(by) > pitch.width / 2 - WALL_NEAR_M else 0.0
            n = math.hypot(ux, uy)
            self.grab_from = (ux / n, uy / n)
            if not self.grab:
                step("approach")
        ux, uy = self.grab_from
        face_ball = math.atan2(-uy, -ux)
        if self.grab == "approach":
            start = (bx + ux * APPROACH_M, by + uy * APPROACH_M)
            out = (me["x"] - bx) * ux + (me["y"] - by) * uy  # how far out of the ball we are
            g = grabber("open")
            if out < APPROACH_M - 0.06:  # beside the ball: out first, straight away from it, then across
                across = (me["x"] - bx) * -uy + (me["y"] - by) * ux
                if abs(across) > ROBOT_HALF_M + 0.02:
                    start = (bx + ux * (APPROACH_M + 0.08) - uy * across, by + uy * (APPROACH_M + 0.08) + ux * across)
            ready = (math.hypot(me["x"] - start[0], me["y"] - start[1]) < 0.05
                     and abs(wrap(me["heading"] - face_ball)) < 0.2 and t - self.grabber_t >= GRABBER_S)
            if ready:
                step("creep")
            else:
                return Move("CLEAR", "grab: facing the ball from the pitch's side, grabber open", *start,
                            face=face_ball, grabber=g)
        if self.grab == "creep":
            if abs(ly) > 0.08 or lx < 0.0 or t - self.grab_t > 3.0:  # it got away: start again
                step("approach")
                return Move("CLEAR", "grab: the ball got away, again", bx + ux * APPROACH_M, by + uy * APPROACH_M,
                            face=face_ball)
            if lx < ROBOT_HALF_M + 0.065 and abs(ly) < MOUTH_HALF_M:  # between the arms (7 cm long)
                step("close")
            else:
                tx, ty = bx - c * MOUTH_M, by - s * MOUTH_M
                return Move("CLEAR", "grab: creeping in on the ball", tx, ty, face=math.atan2(by - me["y"], bx - me["x"]),
                            top_speed=0.25)
        if self.grab == "close":
            g = grabber("close")
            if t - self.grabber_t < GRABBER_S:
                return Move("CLEAR", "grab: closing the grabber on the ball", me["x"], me["y"], face=me["heading"],
                            grabber=g)
            step("carry")
        aim = math.atan2(-me["y"], -goal_x - me["x"])  # the other goal's centre
        out_x = goal_x - side * 1.4  # (well beyond where it lets go: still at speed then)
        if self.grab == "release":  # at speed until the arms have let go (decide() ends this step)
            return Move("CLEAR", "clearing: letting the ball go towards the other goal", out_x, me["y"] * 0.5,
                        face=aim, fast=True)
        # carry: out of our end, turning to face the other goal, then let it go at speed
        held = (abs(lx - MOUTH_M) < 0.08 and abs(ly) < 0.08) or not ball.get("visible", True)
        if not held or t - self.grab_t > 4.0:
            step("approach")
            return Move("CLEAR", "grab: lost the ball, again", me["x"], me["y"], face=me["heading"],
                        grabber=grabber("open"))
        depth = side * (goal_x - me["x"])
        if depth > 0.45 and abs(wrap(me["heading"] - aim)) < 0.45 or depth > 0.8:
            step("release")
            return Move("CLEAR", "clearing: letting the ball go towards the other goal", out_x, me["y"] * 0.5,
                        face=aim, fast=True, grabber=grabber("open"))
        return Move("CLEAR", "clearing: carrying the ball out of our end", out_x, me["y"] * 0.5, face=aim,
                    top_speed=CARRY_SPEED)

    def command(self, move: Move, me: dict) -> dict:
        """The MotionCommand fields (without stamp and seq) for a move, from where we are."""
        if move.stop:
            return {"stop": True}
        dx, dy = move.x - me["x"], move.y - me["y"]
        dist = math.hypot(dx, dy)
        speed = self.max_speed if move.fast else min(self.max_speed, 2.5 * dist)
        speed = min(speed, move.top_speed)
        if dist < 0.015 and not move.fast:
            speed = 0.0
        turn = max(-self.max_turn, min(self.max_turn, 5.0 * wrap(move.face - me["heading"])))
        cmd = {"direction": wrap(math.atan2(dy, dx) - me["heading"]), "speed": speed, "turn_rate": turn}
        if move.grabber != "none":
            cmd["grabber"] = move.grabber
        return cmd

    @staticmethod
    def find(world: dict, robot: str) -> dict | None:
        team, marker = robot.split("-", 1)
        for r in world.get("robots") or []:
            if isinstance(r, dict) and r.get("team") == team and r.get("marker") == marker:
                return {"x": 0.0, "y": 0.0, "heading": 0.0, "visible": False, "ghost": False, **r}
        return None

    @staticmethod
    def usable(r: dict | None) -> bool:
        return bool(r) and r.get("visible", False) and not r.get("ghost", False)


# ------------------------------------------------------------------------ the bus (thin shell)


def zenoh_config(args: argparse.Namespace) -> zenoh.Config:
    conf = zenoh.Config.from_file(args.config) if args.config else zenoh.Config()
    conf.insert_json5("mode", json.dumps(args.mode))
    conf.insert_json5("connect/endpoints", json.dumps(args.connect or ["tcp/127.0.0.1:7447"]))
    if args.mode == "peer":  # a peer listens on every interface unless told: keep it on loopback
        conf.insert_json5("listen/endpoints", json.dumps(args.listen or ["tcp/127.0.0.1:0"]))
    conf.insert_json5("scouting/multicast/enabled", json.dumps(args.scouting))
    conf.insert_json5("timestamping/enabled", "true")  # receivers judge our samples' age by it
    if args.user:
        password = open(args.password_file).read().strip()
        conf.insert_json5("transport/auth/usrpwd", json.dumps({"user": args.user, "password": password}))
    return conf


class Latest:
    """The newest sample of a key, decoded, and when it arrived (Zenoh's thread writes it)."""

    def __init__(self) -> None:
        self.msg: dict | None = None
        self.at = 0.0
        self.new = threading.Event()
        self.bad = 0

    def __call__(self, sample: zenoh.Sample) -> None:
        try:
            msg = msgpack.unpackb(sample.payload.to_bytes(), raw=False)
        except Exception:
            self.bad += 1  # not MessagePack: count it and carry on
            return
        if not isinstance(msg, dict) or not msg.get("stamp_ns"):
            self.bad += 1  # every message is a map with its stamp_ns (schemas/README.md)
            return
        self.msg, self.at = msg, time.monotonic()
        self.new.set()


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--robot", default="yellow-pink", help="the robot it drives, TEAM-MARKER (default yellow-pink)")
    p.add_argument("--clear-m", type=float, default=0.75, help="clear the ball when it is this close to our goal line")
    p.add_argument("--max-speed", type=float, default=1.0, help="top speed asked, m/s (the gateway scales down)")
    # the same bus flags every Venus service takes, so `venus launch` can hand them on
    p.add_argument("--mode", choices=("peer", "client"), default="peer")
    p.add_argument("--connect", "-e", action="append", metavar="ENDPOINT", help="default tcp/127.0.0.1:7447")
    p.add_argument("--listen", "-l", action="append", metavar="ENDPOINT")
    p.add_argument("--namespace", default=os.environ.get("VENUS_NAMESPACE", "venus/pitch0"))
    p.add_argument("--config", help="a Zenoh JSON5 config file; the flags go on top of it")
    p.add_argument("--scouting", action="store_true", help="multicast scouting (off by default)")
    p.add_argument("--user", help="the login, for a router that asks for one (the lab's)")
    p.add_argument("--password-file")
    args = p.parse_args(argv)
    team = args.robot.split("-", 1)[0]
    if team not in ("yellow", "blue") or args.robot.split("-", 1)[-1] not in ("green", "pink"):
        p.error("--robot is TEAM-MARKER: yellow-green, yellow-pink, blue-green or blue-pink")
    if args.user and not args.password_file:
        p.error("--user needs --password-file")
    ns = args.namespace.strip("/")
    me_team = args.user or "lab"  # heartbeats and tokens go in the subtree of who we logged in as
    cmd_key = f"{ns}/team/{team}/robot/{args.robot}/cmd"
    status_key = f"{ns}/team/{team}/strategy/{args.robot}/status"
    alive_key = f"{ns}/team/{me_team}/alive/{SERVICE}/{args.robot}"
    heartbeat_key = f"{ns}/team/{me_team}/heartbeat/{SERVICE}/{args.robot}"
    source = f"{SERVICE}-{args.robot}"

    stop = threading.Event()
    for sig in (signal.SIGINT, signal.SIGTERM):  # end the loop; the session closes on the main thread
        signal.signal(sig, lambda *_: stop.set())
    world, referee = Latest(), Latest()
    keeper = Keeper(args.robot, clear_m=args.clear_m, max_speed=args.max_speed)
    counts = {"world.received": 0, "cmd.sent": 0, "stale_worlds": 0}
    started = time.monotonic()
    while True:  # the router may not be up yet
        try:
            session = zenoh.open(zenoh_config(args))
            break
        except zenoh.ZError as exc:
            print(f"keeper: cannot join the bus yet ({exc}); trying again", file=sys.stderr, flush=True)
            if stop.wait(1.0):
                return 0
    with session:
        token = session.liveliness().declare_token(alive_key)
        subs = [session.declare_subscriber(f"{ns}/world", world),
                session.declare_subscriber(f"{ns}/referee", referee)]
        cmd_pub = session.declare_publisher(cmd_key)
        status_pub = session.declare_publisher(status_key)
        attachment = alive_key.encode()

        def put(pub, msg: dict) -> None:
            pub.put(msgpack.packb(msg, use_bin_type=True), attachment=attachment)

        hb_pub = session.declare_publisher(heartbeat_key)

        def heartbeats() -> None:  # once a second, while the decision loop goes round
            while not stop.wait(1.0):
                if time.monotonic() - alive_at[0] > 2.0:
                    continue  # the loop is stuck: say nothing, so a launcher restarts us
                put(hb_pub, {"stamp_ns": time.time_ns(), "service": SERVICE, "instance": args.robot,
                             "host": socket.gethostname(), "pid": os.getpid(),
                             "uptime_s": time.monotonic() - started,
                             "counters": dict(counts, **{"world.dropped": world.bad, "referee.dropped": referee.bad}),
                             "publishes": [cmd_key, status_key, heartbeat_key]})

        alive_at = [time.monotonic()]
        beat = threading.Thread(target=heartbeats, daemon=True)
        beat.start()
        print(f"keeper: {args.robot} in {ns}, commands on {cmd_key}", flush=True)
        seq, last_state, next_status = 0, "", 0.0
        while not stop.is_set():
            alive_at[0] = time.monotonic()
            if not world.new.wait(0.1):
                continue
            world.new.clear()
            w = world.msg
            counts["world.received"] += 1
            ref = referee.msg if time.monotonic() - referee.at < 1.0 else None
            me = keeper.find(w, args.robot)
            age_s = time.time_ns() * 1e-9 - w["stamp_ns"] * 1e-9
            if not w.get("valid", True) or not keeper.usable(me) or age_s > MAX_AGE_S:
                # bad input: send nothing, the lease lapses and the gateway stops the motors
                counts["stale_worlds"] += 1
                move = Move("STOPPED", "stopped: no fresh world, or my robot is not seen")
            else:
                move = keeper.decide(w, ref)
                seq += 1
                cmd = {"stamp_ns": w["stamp_ns"], "source": source, "priority": PRIORITY, "lease_ms": LEASE_MS,
                       "seq": seq, **keeper.command(move, me)}
                put(cmd_pub, cmd)
                counts["cmd.sent"] += 1
            now = time.monotonic()
            if move.state != last_state or now >= next_status:
                last_state, next_status = move.state, now + 0.1
                put(status_pub, {"stamp_ns": w["stamp_ns"], "robot": args.robot, "state": move.state,
                                 "action": move.action, "target_x": move.x, "target_y": move.y})
        beat.join()
        for s in subs:
            s.undeclare()
        token.undeclare()
    return 0


if __name__ == "__main__":
    sys.exit(main())

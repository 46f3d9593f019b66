"""The dashboard's core: the latest of everything the page shows, with its age. No I/O.

    board = Board(namespace, Geometry())
    board.on_world(msg, now)                   # from the bus (any thread; now: time.monotonic())
    board.on_alive(alive_key, True, now)
    snap = board.snapshot(now)                 # a JSON-able dict for the page

Every input is kept with the time it arrived. It is *stale* when nothing new has come for
`STALE_PERIODS` of its topic's nominal rate (the world after 0.17 s, a gateway's status after
0.5 s, a heartbeat after 5 s): the page greys it and says how old it is, and it is live again
with the next message. A service instance is alive while its liveliness token is there; its
heartbeat gives its counters.
"""
from __future__ import annotations

import threading
from dataclasses import dataclass

from schemas import keys
from schemas.keys import Topic
from schemas.messages import (CameraFrame, FieldMap, Heartbeat, Message, Referee, RobotStatus, StrategyStatus,
                              WorldState)
from venus.strategy.geometry import Geometry

STALE_PERIODS = 5.0
ROBOTS = ("yellow-green", "yellow-pink", "blue-green", "blue-pink")


@dataclass
class Seen:
    msg: Message
    at: float  # arrival, the caller's monotonic clock [s]
    view: dict | None = None  # what the page shows of it, digested once on arrival


def _r(v: float, nd: int = 4) -> float:
    return round(float(v), nd)


class Board:
    def __init__(self, namespace: str, geometry: Geometry | None = None) -> None:
        self.namespace = namespace
        self.default_geometry = geometry or Geometry()
        self.lock = threading.Lock()
        self.world: Seen | None = None
        self.referee: Seen | None = None
        self.feed: Seen | None = None
        self.feed_seq = 0  # +1 for every feed frame that arrives
        self.world_seq = 0
        self.strategies: dict[str, Seen] = {}
        self.gateways: dict[str, Seen] = {}
        self.field_maps: dict[str, Seen] = {}  # robot -> its last FieldMap's header (no cells: see maps)
        self.heartbeats: dict[str, Seen] = {}  # alive key -> its instance's last heartbeat
        self.alive: dict[str, tuple[bool, float]] = {}  # alive key -> (alive, since)
        self.estops: dict[str, dict] = {}  # robot -> what the e-stop controller says (services/dashboard/estop.py)
        self._names: dict[str, dict[str, str]] = {}  # alive key -> its team, service and instance

    # ------------------------------------------------------------------ inputs

    def on_world(self, msg: WorldState, now: float) -> None:
        view = _world(msg)
        with self.lock:
            self.world_seq += 1
            view["seq"] = self.world_seq
            self.world = Seen(msg, now, view)

    def on_referee(self, msg: Referee, now: float) -> None:
        view = _referee(msg)
        with self.lock:
            self.referee = Seen(msg, now, view)

    def on_feed(self, msg: CameraFrame, now: float) -> None:
        with self.lock:
            self.feed_seq += 1
            self.feed = Seen(msg, now, {"seq": self.feed_seq, "size": [msg.width_px, msg.height_px]})

    def on_strategy(self, msg: StrategyStatus, robot: str, now: float) -> None:
        view = _strategy(msg)
        with self.lock:
            self.strategies[robot] = Seen(msg, now, view)

    def on_robot_status(self, msg: RobotStatus, robot: str, now: float) -> None:
        view = _gateway(msg)
        with self.lock:
            self.gateways[robot] = Seen(msg, now, view)

    def on_field_map(self, header: FieldMap, robot: str, now: float) -> None:
        """A field map's header (state, grid; its cells are not kept here)."""
        view = {"state": header.state, "cells": header.rows * header.cols}
        with self.lock:
            self.field_maps[robot] = Seen(header, now, view)

    def on_heartbeat(self, msg: Heartbeat, team: str, now: float) -> None:
        key = keys.alive_key(self.namespace, msg.service, msg.instance, team=team)
        c = msg.counters
        view = {"host": msg.host, "pid": msg.pid, "uptime_s": round(msg.uptime_s, 1), "received": c.get("received", 0),
                "dropped": c.get("dropped", 0), "errors": c.get("errors", 0),
                "sent": sum(v for k, v in c.items() if k.endswith(".sent"))}
        with self.lock:
            self.heartbeats[key] = Seen(msg, now, view)
            self._names.setdefault(key, keys.parse_alive(self.namespace, key) or {})

    def on_alive(self, alive_key: str, alive: bool, now: float) -> None:
        names = keys.parse_alive(self.namespace, alive_key) or {}
        with self.lock:
            self._names.setdefault(alive_key, names)
            before = self.alive.get(alive_key)
            if before is None or before[0] != alive:
                self.alive[alive_key] = (alive, now)

    def feed_jpeg(self) -> tuple[int, bytes] | None:
        """(its seq, the annotated feed's JPEG) or None."""
        with self.lock:
            if self.feed is None or self.feed.msg.encoding != "jpeg":
                return None
            return self.feed_seq, self.feed.msg.data

    # ------------------------------------------------------------------ the page's view

    def geometry(self) -> Geometry:
        ref = self.referee.msg if self.referee is not None else None
        if ref is not None and ref.pitch.length_m > 0 and ref.pitch.width_m > 0:
            return Geometry.from_message(ref.pitch, self.default_geometry)
        return self.default_geometry

    def snapshot(self, now: float) -> dict:
        with self.lock:
            g = self.geometry()
            return {
                "type": "state",
                "namespace": self.namespace,
                "pitch": {"half_length": g.half_length, "half_width": g.half_width, "goal_half": g.goal_half,
                          "box_depth": g.box_depth, "box_half_width": g.box_half_width},
                "robots": list(ROBOTS),
                "world": _aged(self.world, keys.WORLD, now),
                "referee": _aged(self.referee, keys.REFEREE, now),
                "feed": _aged(self.feed, keys.FEED, now),
                "strategies": {r: _aged(s, keys.STRATEGY_STATUS, now) for r, s in sorted(self.strategies.items())},
                "gateways": {r: _aged(s, keys.ROBOT_STATUS, now) for r, s in sorted(self.gateways.items())},
                "field_maps": {r: _aged(s, keys.FIELD_MAP, now) for r, s in sorted(self.field_maps.items())},
                "services": self._services(now),
                "estops": dict(self.estops),
            }

    def _services(self, now: float) -> list[dict]:
        out = []
        for key in sorted(set(self.alive) | set(self.heartbeats)):
            names = self._names.get(key, {})
            alive, since = self.alive.get(key, (None, None))
            out.append({"key": key, "team": names.get("team", ""), "service": names.get("service", ""),
                        "instance": names.get("instance", ""), "alive": alive,
                        "since_s": None if since is None else round(now - since, 1),
                        "heartbeat": _aged(self.heartbeats.get(key), keys.HEARTBEAT, now)})
        return out


def _aged(seen: Seen | None, topic: Topic, now: float) -> dict | None:
    """What the page shows of an input, with its age, and whether it is stale."""
    if seen is None:
        return None
    age = now - seen.at
    return {**seen.view, "age_s": round(age, 2), "stale": age > topic.stale_after_s(STALE_PERIODS),
            "valid": seen.msg.valid}


def _world(w: WorldState) -> dict:
    b = w.ball
    return {"frame_seq": w.frame_seq, "latency_ms": round(w.latency_ns / 1e6, 1), "undistorted": w.undistorted,
            "ball": {"x": _r(b.x), "y": _r(b.y), "vx": _r(b.vx, 3), "vy": _r(b.vy, 3), "visible": b.visible,
                     "imaginary": b.imaginary},
            "robots": [{"id": r.robot_id, "team": r.team, "marker": r.marker, "x": _r(r.x), "y": _r(r.y),
                        "heading": _r(r.heading), "vx": _r(r.vx, 3), "vy": _r(r.vy, 3), "visible": r.visible,
                        "ghost": r.ghost} for r in w.robots]}


def _referee(r: Referee) -> dict:
    return {"phase": r.phase, "score_yellow": r.score_yellow, "score_blue": r.score_blue,
            "match_time_s": round(r.match_time_s, 1), "remaining_s": round(r.remaining_s, 1),
            "kickoff_team": r.kickoff_team, "last_goal_team": r.last_goal_team, "yellow_attacks": r.yellow_attacks}


def _strategy(s: StrategyStatus) -> dict:
    return {"state": s.state, "potential": round(s.potential, 3), "action": s.action,
            "target": [_r(s.target_x, 3), _r(s.target_y, 3)]}


def _gateway(s: RobotStatus) -> dict:
    return {"link_up": s.link_up, "port": s.port, "firmware": s.firmware, "source_in_control": s.source_in_control,
            "control_reason": s.control_reason, "rtt_ms": round(s.rtt_s * 1e3, 2), "acks": s.acks,
            "retries": s.retries, "timeouts": s.timeouts, "checksum_errors": s.checksum_errors,
            "reconnects": s.reconnects, "motor_powers": list(s.motor_powers), "ball_sensor": s.ball_sensor,
            "ball_sensor_stamp_ns": s.ball_sensor_stamp_ns, "saturated": s.saturated,
            "command_scale": round(s.command_scale, 3), "rejected": s.rejected_commands, "refused": dict(s.refused),
            "clock_warning": s.clock_warning}

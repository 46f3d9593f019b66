"""The dashboard's web shell: the page, its script, one WebSocket per page, the e-stop.

On the WebSocket (`/ws`), from the server:
- text: the board's snapshot as JSON (`"type": "state"`), at the world's rate (every new world
  state, at most `MAX_HZ`), and every `IDLE_S` when no world comes, so ages go on counting;
- binary `F` + JPEG: the annotated feed, each new frame;
- binary `M` + 4-byte little-endian header length + the header (JSON, padded with spaces to a
  multiple of 4 bytes) + float32 potential, force x, force y (rows * cols each, row-major):
  the field map of the robot this page asked for, each new one.
From the page: `{"fieldmap": "<robot>"}` chooses the robot whose map it gets (a view, nothing
more). The page drives nothing; the one exception is the e-stop, `POST /api/estop` with
`{"robot": ..., "engage": true|false}` (services/dashboard/estop.py).

Each page has its own sender that keeps only the newest of each kind, so a slow page skips
states rather than queueing them, and never holds up another page.

The feed is subscribed to only while a page is open or `/api/feed.jpg` was asked for (and
`MAP_KEEP_S` after): vision draws and encodes the annotated feed only for someone watching (its
publisher's matching status), so with no browser open the match pays for no feed at all.
"""
from __future__ import annotations

import array
import asyncio
import json
import logging
import math
import struct
import sys
import time
from pathlib import Path
from typing import Callable

import msgspec
from aiohttp import WSMsgType, web

from schemas.messages import FieldMap, MotionCommand, now_ns
from services.dashboard.board import ROBOTS, Board
from services.dashboard.estop import EStops
from venus.web import error, json_object, serve_app

log = logging.getLogger("venus.dashboard")
_json = msgspec.json.Encoder()
STATIC = Path(__file__).with_name("static")
MAX_HZ = 60.0
IDLE_S = 0.25
MAP_KEEP_S = 10.0  # a field map subscription outlives the last page showing it this long


def encode_map(msg: FieldMap) -> bytes:
    """A field map for the page (see the module docstring)."""
    header = json.dumps({"robot": msg.robot, "state": msg.state, "valid": msg.valid, "stamp_ns": msg.stamp_ns,
                         "x0": msg.x0, "y0": msg.y0, "resolution": msg.resolution, "rows": msg.rows,
                         "cols": msg.cols}).encode()
    header += b" " * (-(len(header) + 5) % 4)  # the floats start on a 4-byte boundary
    n = msg.rows * msg.cols
    cells = b""
    if n and len(msg.potential) == len(msg.force_x) == len(msg.force_y) == n:
        cells = b"".join(array.array("f", v).tobytes() for v in (msg.potential, msg.force_x, msg.force_y))
        if sys.byteorder != "little":
            cells = b"".join(_swapped(v) for v in (msg.potential, msg.force_x, msg.force_y))
    return b"M" + struct.pack("<I", len(header)) + header + cells


def _swapped(values: list[float]) -> bytes:
    a = array.array("f", values)
    a.byteswap()
    return a.tobytes()


class Page:
    """One open page: what it wants, and the newest of each thing not yet sent to it."""

    def __init__(self, ws: web.WebSocketResponse) -> None:
        self.ws = ws
        self.wants_map: str | None = None
        self.state: str | None = None
        self.feed: bytes | None = None
        self.field_map: bytes | None = None
        self.sent_map: tuple | None = None
        self.ready = asyncio.Event()
        self.sent_states = 0

    async def sender(self) -> None:
        try:
            await self._send()
        except (ConnectionResetError, RuntimeError):
            pass  # the page went away mid-send

    async def _send(self) -> None:
        while not self.ws.closed:
            await self.ready.wait()
            self.ready.clear()
            for kind in ("feed", "field_map", "state"):
                data = getattr(self, kind)
                if data is None:
                    continue
                setattr(self, kind, None)
                if isinstance(data, str):
                    await self.ws.send_str(data)
                    self.sent_states += 1
                else:
                    await self.ws.send_bytes(data)


class Hub:
    """Pushes the board to every page."""

    def __init__(self, board: Board, estops: EStops, publish_cmd: Callable[[str, MotionCommand], None],
                 subscribe_map: Callable[[str], object] | None = None,
                 unsubscribe: Callable[[object], None] | None = None,
                 subscribe_feed: Callable[[], object] | None = None) -> None:
        self.board = board
        self.estops = estops
        self.publish_cmd = publish_cmd
        # robot -> a bus.Latest of its FieldMap, declared while some page shows that robot's map
        # (a map is ~380 kB: nobody's maps are decoded for nothing)
        self.subscribe_map = subscribe_map
        self.unsubscribe = unsubscribe or (lambda latest: latest.undeclare())
        self.field_maps: dict[str, object] = {}
        # the feed's subscription, declared while a page is open or the feed was asked for lately
        self.subscribe_feed = subscribe_feed
        self.feed_sub: object | None = None
        self._feed_wanted_at = -math.inf
        self._unwanted_since: dict[str, float] = {}
        self.pages: set[Page] = set()
        self.loop: asyncio.AbstractEventLoop | None = None
        self.wake: asyncio.Event | None = None
        self._newest: dict[str, tuple[float, FieldMap]] = {}  # robot -> (arrival, its newest map)
        self._encoded: dict[str, tuple[float, bytes]] = {}  # robot -> (arrival, that map for the pages)
        self.ticks = 0
        self.states = 0  # snapshots made

    # -- from any thread
    def notify(self) -> None:
        """A new world (or feed frame): push now. Safe from Zenoh's threads. With no page open
        and no e-stop engaged there is nobody to push to: the loop keeps its IDLE_S tick (the
        maps' and the feed's subscriptions), and does not wake for each of the 30 worlds a second."""
        if not self.pages and not self.estops.engaged:
            return
        loop, wake = self.loop, self.wake
        if loop is not None and wake is not None and not loop.is_closed():
            loop.call_soon_threadsafe(wake.set)

    # -- on the loop
    def _poll_maps(self, now: float) -> None:
        wanted = {p.wants_map for p in self.pages if p.wants_map is not None}
        if self.subscribe_map is not None:
            for robot in wanted - set(self.field_maps):
                self.field_maps[robot] = self.subscribe_map(robot)
            for robot in set(self.field_maps) - wanted:  # nobody has looked for a while: let it go
                if now - self._unwanted_since.setdefault(robot, now) >= MAP_KEEP_S:
                    self.unsubscribe(self.field_maps.pop(robot))
                    self._unwanted_since.pop(robot)
                    self._newest.pop(robot, None)
                    self._encoded.pop(robot, None)
            for robot in wanted:
                self._unwanted_since.pop(robot, None)
        for robot, latest in self.field_maps.items():
            before = latest.recv_mono
            msg = latest.poll()
            if msg is not None and latest.recv_mono != before:
                self.board.on_field_map(msg, robot, now)
                self._newest[robot] = (latest.recv_mono, msg)

    def want_feed(self, now: float) -> None:
        """Someone asked for the feed (a page is open, /api/feed.jpg): subscribe, if not yet."""
        self._feed_wanted_at = now
        self._poll_feed(now)

    def _poll_feed(self, now: float) -> None:
        if self.subscribe_feed is None:
            return
        if self.pages:
            self._feed_wanted_at = now
        wanted = now - self._feed_wanted_at < MAP_KEEP_S
        if wanted and self.feed_sub is None:
            self.feed_sub = self.subscribe_feed()
        elif not wanted and self.feed_sub is not None:
            self.unsubscribe(self.feed_sub)
            self.feed_sub = None

    def _map_for(self, robot: str) -> tuple[float, bytes] | None:
        """(arrival, encoded) of the robot's newest map, encoded once for every page that wants it."""
        newest = self._newest.get(robot)
        if newest is None:
            return None
        done = self._encoded.get(robot)
        if done is None or done[0] != newest[0]:
            done = self._encoded[robot] = (newest[0], encode_map(newest[1]))
        return done

    def _estops(self, now: float) -> None:
        for robot, cmd in self.estops.due(now, now_ns()):
            self.publish_cmd(robot, cmd)
        self.board.estops = self.estops.view(now)

    async def run(self, running: Callable[[], bool]) -> None:
        self.loop = asyncio.get_running_loop()
        self.wake = asyncio.Event()
        sent_feed = sent_world = 0
        last = last_state = 0.0
        while running():
            try:
                await asyncio.wait_for(self.wake.wait(), IDLE_S)
            except asyncio.TimeoutError:
                pass
            self.wake.clear()
            wait = 1.0 / MAX_HZ - (time.monotonic() - last)
            if wait > 0:
                await asyncio.sleep(wait)
            now = last = time.monotonic()
            self.ticks += 1
            self._poll_maps(now)
            self._poll_feed(now)
            self._estops(now)
            if not self.pages:
                continue
            world = self.board.world_seq
            fresh_page = any(p.sent_states == 0 and p.state is None for p in self.pages)
            text = None
            if world != sent_world or now - last_state >= IDLE_S or fresh_page:  # not for a feed frame alone
                text = _json.encode(self.board.snapshot(now)).decode()
                sent_world, last_state = world, now
                self.states += 1
            feed = self.board.feed_jpeg()
            new_feed = feed is not None and feed[0] != sent_feed
            for page in self.pages:
                if text is not None:
                    page.state = text
                if new_feed:
                    page.feed = b"F" + feed[1]
                if page.wants_map is not None:
                    m = self._map_for(page.wants_map)
                    if m is not None and page.sent_map != (page.wants_map, m[0]):
                        page.field_map, page.sent_map = m[1], (page.wants_map, m[0])
                page.ready.set()
            if new_feed:
                sent_feed = feed[0]

    # -- the e-stop
    def estop(self, robot: object, engage: object) -> dict:
        if not isinstance(engage, bool):
            raise ValueError(f"engage must be true or false, not {engage!r}")
        robot = self.estops.check(robot)
        now = time.monotonic()
        cmd = self.estops.engage(robot, now, now_ns()) if engage else self.estops.release(robot, now, now_ns())
        if cmd is not None:
            self.publish_cmd(robot, cmd)
            log.warning("e-stop %s for %s (%s, priority %d)", "engaged" if engage else "released", robot,
                        self.estops.source, cmd.priority)
        self.board.estops = self.estops.view(now)
        return self.board.estops


def make_app(hub: Hub) -> web.Application:
    async def index(request: web.Request) -> web.FileResponse:
        return web.FileResponse(STATIC / "index.html", headers={"Cache-Control": "no-cache"})

    async def script(request: web.Request) -> web.FileResponse:
        return web.FileResponse(STATIC / "dashboard.js", headers={"Cache-Control": "no-cache"})

    async def state(request: web.Request) -> web.Response:
        return web.json_response(hub.board.snapshot(time.monotonic()))

    async def feed(request: web.Request) -> web.Response:
        hub.want_feed(time.monotonic())
        f = hub.board.feed_jpeg()
        if f is None:
            return error(404, "no annotated feed yet (vision publishes it on vision/feed, for whoever "
                              "subscribes: the dashboard does now, ask again in a moment)")
        return web.Response(body=f[1], content_type="image/jpeg", headers={"Cache-Control": "no-store"})

    async def estop(request: web.Request) -> web.Response:
        try:
            body = await json_object(request, '{"robot": ..., "engage": true|false}')
            return web.json_response({"estops": hub.estop(body.get("robot"), body.get("engage"))})
        except ValueError as exc:
            return error(400, str(exc))

    async def socket(request: web.Request) -> web.WebSocketResponse:
        # no per-message deflate: JPEG and float32 cells do not shrink, and zlib would cost a core's share
        ws = web.WebSocketResponse(heartbeat=10.0, max_msg_size=64 * 1024, compress=False)
        await ws.prepare(request)
        page = Page(ws)
        hub.pages.add(page)
        sender = asyncio.create_task(page.sender())
        hub.notify()
        try:
            async for msg in ws:
                if msg.type != WSMsgType.TEXT:
                    continue
                try:
                    wanted = json.loads(msg.data).get("fieldmap")
                except (ValueError, AttributeError):
                    continue
                if wanted is None or wanted in ROBOTS:
                    page.wants_map, page.sent_map = wanted, None
                    hub.notify()
        except (ConnectionResetError, RuntimeError):
            pass  # the page went away
        finally:
            hub.pages.discard(page)
            sender.cancel()
        return ws

    async def no_icon(request: web.Request) -> web.Response:
        return web.Response(status=204)

    app = web.Application(client_max_size=64 * 1024)
    app.add_routes([web.get("/", index), web.get("/dashboard.js", script), web.get("/favicon.ico", no_icon),
                    web.get("/api/state", state), web.get("/api/feed.jpg", feed), web.post("/api/estop", estop),
                    web.get("/ws", socket)])
    return app


async def serve(hub: Hub, host: str, port: int, running: Callable[[], bool]) -> None:
    """Serve until `running()` turns false."""
    await serve_app(make_app(hub), host, port, running, name="dashboard", log=log, tasks=[hub.run(running)])

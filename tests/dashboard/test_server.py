"""`python -m services.dashboard` as a process over a real router, read by a WebSocket client
(aiohttp's): a state for every world (not for every feed frame), the feed's JPEG as it came,
the field map asked for and only that one; the e-stop's stops at e-stop priority, again while
engaged, and its release; bad requests get a clear 400."""
from __future__ import annotations

import asyncio
import json
import struct
import threading
import time
import urllib.error
import urllib.request

import aiohttp

from schemas import keys
from schemas.messages import PRIORITY_ESTOP, CameraFrame, FieldMap, now_ns
from tests.conftest import free_port, post_json, wait_for, wait_port
from tests.strategy.worlds import world
from venus import bus

JPEG = b"\xff\xd8\xff\xe0" + bytes(range(256)) * 8 + b"\xff\xd9"


async def listen(url: str, seconds: float, wants_map: str) -> dict:
    got = {"states": [], "feeds": [], "maps": []}
    async with aiohttp.ClientSession() as http, http.ws_connect(url) as ws:
        await ws.send_str(json.dumps({"fieldmap": wants_map}))
        end = time.monotonic() + seconds
        while (left := end - time.monotonic()) > 0:
            try:
                msg = await ws.receive(timeout=left)
            except asyncio.TimeoutError:
                break
            if msg.type == aiohttp.WSMsgType.TEXT:
                got["states"].append((time.monotonic(), json.loads(msg.data)))
            elif msg.type == aiohttp.WSMsgType.BINARY:
                got["feeds" if msg.data[:1] == b"F" else "maps"].append(msg.data)
            else:
                break
    return got


def test_one_websocket_at_the_worlds_rate_with_the_feed_and_the_chosen_map_and_the_estop(router, procs):
    port = free_port()
    dash = procs.python("-m", "services.dashboard", "--port", str(port), *router.argv())
    wait_port(port, 30)
    base = f"http://127.0.0.1:{port}"
    stop = threading.Event()
    commands = []
    with bus.Node("probe", router.options(), heartbeat=False, handle_signals=False) as node:
        worlds = node.publisher(keys.WORLD)
        feed = node.publisher(keys.FEED)
        maps = {r: node.publisher(keys.FIELD_MAP, robot=r) for r in ("yellow-green", "blue-pink")}
        node.subscribe(keys.ROBOT_CMD, lambda m, k: commands.append((time.monotonic(), k, m)))
        sent = {"worlds": 0}

        def publish() -> None:  # worlds at 30 Hz, the feed at 10 Hz, two robots' maps at 2 Hz
            k = 0
            while not stop.wait(1 / 30):
                worlds.put(world(ball=(0.01 * (k % 100), 0.2), stamp_ns=now_ns()))
                sent["worlds"] += 1
                if k % 3 == 0:
                    feed.put(CameraFrame(stamp_ns=now_ns(), seq=k, width_px=640, height_px=480, data=JPEG))
                if k % 15 == 0:
                    for r, pub in maps.items():
                        pub.put(FieldMap(stamp_ns=now_ns(), robot=r, state=f"STATE_OF_{r}", x0=-1.0, y0=-0.5,
                                         resolution=0.5, rows=2, cols=3, potential=[k, 1.0, 2.0, 3.0, 4.0, 5.0],
                                         force_x=[0.5] * 6, force_y=[-0.5] * 6))
                k += 1

        t = threading.Thread(target=publish, daemon=True)
        t.start()
        try:
            assert worlds.wait_matched(20)
            wait_for(lambda: json.loads(urllib.request.urlopen(base + "/api/state", timeout=5).read())["world"], 20)
            n0 = sent["worlds"]
            got = asyncio.run(listen(f"ws://127.0.0.1:{port}/ws", 3.0, "blue-pink"))
            worlds_sent = sent["worlds"] - n0
            states = got["states"]
            # a state for each world (coalesced at most), not one more for each feed frame
            assert 0.6 * worlds_sent <= len(states) <= 1.15 * worlds_sent + 3, (len(states), worlds_sent)
            seqs = [s["world"]["seq"] for _, s in states]
            assert seqs == sorted(seqs) and len(set(seqs)) >= len(seqs) - 3
            last = states[-1][1]
            assert not last["world"]["stale"] and len(last["world"]["robots"]) == 4
            assert last["estops"] == {} and last["robots"] == ["yellow-green", "yellow-pink", "blue-green", "blue-pink"]
            assert 15 <= len(got["feeds"]) <= 40 and all(f == b"F" + JPEG for f in got["feeds"])
            # only the map asked for, each new one once
            assert 3 <= len(got["maps"]) <= 8
            for m in got["maps"]:
                (n,) = struct.unpack("<I", m[1:5])
                header = json.loads(m[5:5 + n])
                assert header["robot"] == "blue-pink" and header["state"] == "STATE_OF_blue-pink"
                assert struct.unpack("<18f", m[5 + n:])[1:6] == (1.0, 2.0, 3.0, 4.0, 5.0)
            assert "blue-pink" in last["field_maps"]
            with urllib.request.urlopen(base + "/api/feed.jpg", timeout=5) as r:
                assert r.read() == JPEG and r.headers["Content-Type"] == "image/jpeg"

            # the e-stop: stop at priority 100, again and again while engaged; then the release
            status, out = post_json(base + "/api/estop", b'{"robot": "yellow-green", "engage": true}')
            assert status == 200 and out["estops"]["yellow-green"]["priority"] == PRIORITY_ESTOP
            engaged = time.monotonic()
            time.sleep(1.2)
            stops = [(t, m) for t, k, m in commands if k == keys.ROBOT_CMD.key(router.namespace, robot="yellow-green")]
            assert len(stops) >= 4 and all(m.stop and m.priority == PRIORITY_ESTOP and m.lease_ms >= 500
                                           and m.source.startswith("dashboard-estop") for _, m in stops)
            assert stops[0][0] - engaged < 0.3
            assert json.loads(urllib.request.urlopen(base + "/api/state", timeout=5).read())["estops"]["yellow-green"]
            status, out = post_json(base + "/api/estop", b'{"robot": "yellow-green", "engage": false}')
            assert status == 200 and out["estops"] == {}
            wait_for(lambda: commands[-1][2].release, 5)
            n = len(commands)
            time.sleep(0.6)
            assert len(commands) == n  # released: nothing more is sent
            for body, message in ((b"{nope", "not JSON"), (b"[1]", "JSON object"),
                                  (b'{"robot": "red-green", "engage": true}', "robot must be one of"),
                                  (b'{"robot": "blue-pink", "engage": 1}', "engage must be true or false")):
                status, out = post_json(base + "/api/estop", body)
                assert status == 400 and message in out["error"], (body, out)
            assert not any(k.endswith("blue-pink/cmd") for _, k, _ in commands)  # bad requests sent nothing
            assert dash.poll() is None
        finally:
            stop.set()
            t.join()


def test_the_feed_is_subscribed_to_only_while_someone_watches(router, procs):
    """Vision draws and encodes the annotated feed only for a subscriber (its publisher's
    matching status): the dashboard subscribes only while a page is open or the feed was asked
    for, and lets it go MAP_KEEP_S (10 s) after the last page has gone."""
    from services.dashboard.server import MAP_KEEP_S

    port = free_port()
    dash = procs.python("-m", "services.dashboard", "--port", str(port), *router.argv())
    wait_port(port, 30)
    with bus.Node("probe", router.options(), heartbeat=False, handle_signals=False) as node:
        feed = node.publisher(keys.FEED)
        assert not feed.wait_matched(3.0)  # up, and no page: nobody wants the feed

        async def page(seconds: float) -> None:
            async with aiohttp.ClientSession() as http, http.ws_connect(f"http://127.0.0.1:{port}/ws"):
                await asyncio.sleep(seconds)
                assert feed.matched  # while the page is open

        asyncio.run(page(2.0))
        closed = time.monotonic()
        wait_for(lambda: not feed.matched, MAP_KEEP_S + 10, 0.1)
        assert time.monotonic() - closed >= MAP_KEEP_S - 1.0  # kept a while for a page reloading
        # /api/feed.jpg asks for it too: no frame yet, then the frame
        try:
            urllib.request.urlopen(f"http://127.0.0.1:{port}/api/feed.jpg", timeout=5)
            raise AssertionError("a feed before there was any")
        except urllib.error.HTTPError as exc:
            assert exc.code == 404 and "ask again" in json.loads(exc.read())["error"]
        assert feed.wait_matched(5.0)
        feed.put(CameraFrame(stamp_ns=now_ns(), seq=1, width_px=640, height_px=480, data=JPEG))
        got = wait_for(lambda: _feed(port), 5, 0.1)
        assert got == JPEG
        assert dash.poll() is None


def _feed(port: int) -> bytes | None:
    try:
        with urllib.request.urlopen(f"http://127.0.0.1:{port}/api/feed.jpg", timeout=5) as r:
            return r.read()
    except urllib.error.HTTPError:
        return None

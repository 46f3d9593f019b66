"""`python -m services.foxglove` against a real WebSocket client (the `websockets` package)
speaking the `foxglove.sdk.v1` subprotocol, as Lichtblick and Foxglove do: it subscribes to the
world (JSON and SceneUpdate), the feed (CompressedImage, ImageAnnotations) and a field map
(Grid), and decodes every message against the schema the server advertised (JSON Schema with
jsonschema, protobuf descriptors with google.protobuf). The publisher is killed and another
started: the bridge goes on; its --mcap file holds the same channels."""
from __future__ import annotations

import asyncio
import base64
import json
import math
import signal
import struct
import subprocess
import time

import cv2
import jsonschema
import numpy as np
import websockets
from mcap.reader import make_reader

from schemas import keys
from services.foxglove.bridge import view_channels
from tests.bridge.proto import message_class
from tests.conftest import free_port, wait_port
from venus import bus
from venus.bag import codec
from venus.bag.play import choose_channels
from venus.bag.reader import open_bag

SUBPROTOCOL = "foxglove.sdk.v1"
MESSAGE_DATA = 0x01


class Client:
    """The protocol from the client's side: advertisements, subscriptions, decoded messages."""

    def __init__(self, ws) -> None:
        self.ws = ws
        self.channels: dict[str, dict] = {}  # topic -> advertised channel
        self.subscribed: dict[int, dict] = {}  # subscription id -> channel
        self.decoders: dict[int, object] = {}
        self.got: dict[str, list] = {}
        self.server_info: dict | None = None

    async def pump(self, until, timeout_s: float) -> None:
        deadline = time.monotonic() + timeout_s
        while not until():
            left = deadline - time.monotonic()
            assert left > 0, f"timed out; have {sorted((k, len(v)) for k, v in self.got.items())}"
            try:
                frame = await asyncio.wait_for(self.ws.recv(), min(left, 0.5))
            except asyncio.TimeoutError:
                continue
            if isinstance(frame, str):
                msg = json.loads(frame)
                if msg["op"] == "serverInfo":
                    self.server_info = msg
                elif msg["op"] == "advertise":
                    for c in msg["channels"]:
                        self.channels[c["topic"]] = c
                elif msg["op"] == "unadvertise":
                    for cid in msg["channelIds"]:
                        self.channels = {t: c for t, c in self.channels.items() if c["id"] != cid}
            else:
                assert frame[0] == MESSAGE_DATA
                sub_id, log_time = struct.unpack_from("<IQ", frame, 1)
                channel = self.subscribed[sub_id]
                self.got.setdefault(channel["topic"], []).append((log_time, self.decoders[sub_id](frame[13:])))

    async def subscribe(self, topics: list[str]) -> None:
        subs = []
        for topic in topics:
            c = self.channels[topic]
            sid = len(self.subscribed) + 1
            self.subscribed[sid] = c
            if c["encoding"] == "json":
                assert c["schemaEncoding"] == "jsonschema"
                validator = jsonschema.Draft202012Validator(json.loads(c["schema"]))

                def decode(data: bytes, validator=validator) -> dict:
                    doc = json.loads(data)
                    validator.validate(doc)
                    return doc
            else:
                assert c["encoding"] == "protobuf" and c["schemaEncoding"] == "protobuf"
                cls = message_class(c["schemaName"], base64.b64decode(c["schema"]))

                def decode(data: bytes, cls=cls):
                    return cls.FromString(data)
            self.decoders[sid] = decode
            subs.append({"id": sid, "channelId": c["id"]})
        await self.ws.send(json.dumps({"op": "subscribe", "subscriptions": subs}))


async def scenario(ws_url: str, ns: str, start_publisher, kill_publisher, bridge) -> dict:
    views = view_channels(ns)
    world, fmap = keys.WORLD.key(ns), keys.FIELD_MAP.key(ns, robot="yellow-green")
    wanted = [world, views["world_scene"], views["feed_image"], views["feed_annotations"], views["grid_yellow-green"],
              fmap]
    async with websockets.connect(ws_url, subprotocols=[SUBPROTOCOL], max_size=None) as ws:
        assert ws.subprotocol == SUBPROTOCOL
        client = Client(ws)
        await client.pump(lambda: all(t in client.channels for t in wanted), 30)
        assert client.server_info is not None
        await client.subscribe(wanted)
        await client.pump(lambda: all(len(client.got.get(t, [])) >= 3 for t in wanted), 30)
        first = {t: list(v) for t, v in client.got.items()}
        # the publisher dies (SIGKILL) and a payload that is no message arrives: the bridge goes on
        kill_publisher()
        bridge["junk"]()
        await asyncio.sleep(1.0)  # nothing to wait on: the publisher is gone
        assert bridge["proc"].poll() is None
        start_publisher()
        counts = {t: len(client.got.get(t, [])) for t in wanted}
        await client.pump(lambda: all(len(client.got.get(t, [])) >= counts[t] + 3 for t in wanted), 30)
        return {"first": first, "all": client.got, "channels": client.channels}


def test_the_bridge_serves_the_bus_to_a_foxglove_client_and_outlives_its_publishers(router, procs, tmp_path):
    ns = router.namespace
    port = free_port()
    mcap_path = tmp_path / "bridge.mcap"
    bridge = procs.python("-m", "services.foxglove", "--port", str(port), "--mcap", str(mcap_path), *router.argv())
    wait_port(port, 30)
    publishers = []

    def start_publisher():
        publishers.append(procs.python("-m", "tests.bridge.publisher", *router.argv(),
                                       stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL))

    def kill_publisher():
        publishers[-1].send_signal(signal.SIGKILL)
        publishers[-1].wait(10)

    def junk():
        with bus.Node("junk", router.options(), heartbeat=False, handle_signals=False) as node:
            node.session.declare_publisher(keys.WORLD.key(ns)).put(b"\xc1 not a message")
            time.sleep(0.2)  # let it leave before the session closes

    start_publisher()
    out = asyncio.run(scenario(f"ws://127.0.0.1:{port}", ns, start_publisher, kill_publisher,
                               {"proc": bridge, "junk": junk}))
    views = view_channels(ns)
    got, channels = out["all"], out["channels"]

    # the world as JSON, fitting its JSON Schema, and as a scene of pitch, robots and ball
    world_key = keys.WORLD.key(ns)
    assert channels[world_key]["schemaName"] == "WorldState"
    assert json.loads(channels[world_key]["schema"]) == codec.viewer_schema(keys.WORLD.type)
    worlds = [m for _, m in got[world_key]]
    assert all(len(w["robots"]) == 4 for w in worlds)
    scenes = [m for _, m in got[views["world_scene"]]]
    assert channels[views["world_scene"]]["schemaName"] == "foxglove.SceneUpdate"
    ids = {e.id for e in scenes[-1].entities}
    assert ids == {"pitch", "ball", "yellow-green", "yellow-pink", "blue-green", "blue-pink"}
    pitch = next(e for e in scenes[-1].entities if e.id == "pitch")
    xs = [p.x for p in pitch.lines[0].points]
    assert max(xs) == 1.2 + 0.1 and min(xs) == -1.3  # the referee's 2.4 m pitch and its 10 cm goals
    by_stamp = {w["stamp_ns"]: w for w in worlds}
    matched = 0
    for s in scenes:
        robot = next(e for e in s.entities if e.id == "blue-pink")
        stamp = robot.timestamp.seconds * 1_000_000_000 + robot.timestamp.nanos
        if stamp in by_stamp:
            w = next(r for r in by_stamp[stamp]["robots"] if r["team"] == "blue" and r["marker"] == "pink")
            cube = robot.cubes[0].pose
            assert math.isclose(cube.position.x, w["x"], abs_tol=1e-9) and math.isclose(cube.position.y, w["y"], abs_tol=1e-9)
            assert math.isclose(2 * math.atan2(cube.orientation.z, cube.orientation.w), w["heading"], abs_tol=1e-6)
            assert robot.arrows and robot.texts[0].text == "blue-pink"
            matched += 1
    assert matched >= 3

    # the feed as a JPEG the viewers show, and vision's plates over it
    images = [m for _, m in got[views["feed_image"]]]
    assert images[0].format == "jpeg"
    assert cv2.imdecode(np.frombuffer(images[0].data, np.uint8), cv2.IMREAD_COLOR).shape == (480, 640, 3)
    notes = [m for _, m in got[views["feed_annotations"]]]
    assert len(notes[-1].circles) == 5 and {round(c.position.x) for c in notes[-1].circles} >= {100, 220, 340, 460, 320}

    # the field map as a grid of float32 potential / force, and as JSON
    grids = [m for _, m in got[views["grid_yellow-green"]]]
    g = grids[-1]
    assert g.column_count == 16 and g.cell_stride == 12 and g.row_stride == 16 * 12 and len(g.data) == 12 * 16 * 12
    assert [f.name for f in g.fields] == ["potential", "force_x", "force_y"]
    fm = [m for _, m in got[keys.FIELD_MAP.key(ns, robot="yellow-green")]][-1]
    cells = np.frombuffer(g.data, "<f4").reshape(12 * 16, 3)
    assert math.isclose(g.pose.position.x, fm["x0"] - fm["resolution"] / 2, abs_tol=1e-9)
    if (g.timestamp.seconds * 1_000_000_000 + g.timestamp.nanos) == fm["stamp_ns"]:
        assert np.allclose(cells[:, 0], fm["potential"]) and np.allclose(cells[:, 1], fm["force_x"], atol=1e-6)

    # the bridge kept running through the publisher's death and a junk payload, and records
    assert bridge.poll() is None
    bridge.send_signal(signal.SIGTERM)
    assert bridge.wait(20) == 0
    with open(mcap_path, "rb") as f:
        reader = make_reader(f)
        topics = {c.topic: c for c in reader.get_summary().channels.values()}
        assert topics[world_key].message_encoding == "json"
        assert topics[views["world_scene"]].message_encoding == "protobuf"
        n = sum(1 for _ in reader.iter_messages(topics=[world_key]))
        assert n >= len(worlds)
    # and venus play can replay its JSON channels (the views are for the viewers only)
    bag = open_bag(mcap_path)
    assert bag.namespace == ns
    playable = {c.channel.topic for c in choose_channels(bag, [], [], commands=False).values()}
    assert world_key in playable and views["world_scene"] not in playable

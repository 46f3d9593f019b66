"""The bus as Foxglove channels: every registry topic as JSON with its JSON Schema (one channel
per key, as in a recording), and the views the viewers draw natively beside them.

View channels are named after the key they come from:

| channel | type | from |
| --- | --- | --- |
| `<feed key>/image` | foxglove.CompressedImage | vision's annotated feed |
| `<feed key>/annotations` | foxglove.ImageAnnotations | world: plates and ball over the feed |
| `<camera frame key>/image` | foxglove.CompressedImage | raw camera frames |
| `<world key>/scene` | foxglove.SceneUpdate | world: pitch lines, robots, ball |
| `<truth key>/scene` | foxglove.SceneUpdate | the simulator's truth, translucent |
| `<field map key>/grid` | foxglove.Grid | each robot's field map |

A view is only built while something listens to its channel (a viewer subscribed, or --mcap).
"""
from __future__ import annotations

import threading
import time
from typing import Callable

import foxglove
from foxglove import channels as fgc

from schemas import keys
from schemas.keys import Topic
from schemas.messages import CameraFrame, FieldMap, Message, Pitch, Referee
from services.foxglove import views
from venus import bus
from venus.bag import codec
from venus.pitch import default_pitch

VIEWS = ("image", "annotations", "scene", "grid")


def view_topic(key: str, view: str) -> str:
    """The channel of a view of `key` (a registry key), e.g. <ns>/world/scene."""
    if view not in VIEWS:
        raise ValueError(f"no view {view!r}")
    return f"{key}/{view}"


def view_channels(namespace: str, robots: tuple[str, ...] = views.ORDER, camera: str = "cam0") -> dict[str, str]:
    """What each view channel is called in `namespace` (the layout file uses these)."""
    ns = keys.check_namespace(namespace)
    out = {
        "feed_image": view_topic(keys.FEED.key(ns), "image"),
        "feed_annotations": view_topic(keys.FEED.key(ns), "annotations"),
        "camera_image": view_topic(keys.CAMERA_FRAME.key(ns, camera=camera), "image"),
        "world_scene": view_topic(keys.WORLD.key(ns), "scene"),
        "truth_scene": view_topic(keys.TRUTH.key(ns), "scene"),
    }
    for r in robots:
        out[f"grid_{r}"] = view_topic(keys.FIELD_MAP.key(ns, robot=r), "grid")
    return out


def fallback_pitch() -> Pitch:
    """Pitch 0's geometry from the bundled files, until a referee message gives the real one."""
    p = default_pitch()
    goal_w = float(abs(p.left_goal_m[0][1] - p.left_goal_m[-1][1]))
    d = p.left_defence_m
    depth = float(d[:, 0].max() - d[:, 0].min())
    width = float(d[:, 1].max() - d[:, 1].min())
    return Pitch(length_m=p.length_m, width_m=p.width_m, goal_width_m=goal_w, goal_depth_m=0.0,
                 defence_depth_m=depth, defence_width_m=width)


class Bridge:
    def __init__(self, node: bus.Node, our_robot: str = views.ORDER[0]) -> None:
        self.node = node
        self.namespace = node.namespace
        self.our_robot = our_robot
        self.pitch = fallback_pitch()
        self._lock = threading.Lock()
        self._json: dict[str, foxglove.Channel] = {}
        self._views: dict[str, object] = {}
        self._handlers: dict[Topic, Callable[[Message, str, int], None]] = {
            keys.FEED: self._feed, keys.CAMERA_FRAME: self._camera, keys.WORLD: self._world,
            keys.TRUTH: self._truth, keys.FIELD_MAP: self._field_map, keys.REFEREE: self._referee,
        }
        for topic in keys.TOPICS:
            node.subscribe(topic, self._receiver(topic))

    def _receiver(self, topic: Topic) -> Callable[[Message, str], None]:
        view = self._handlers.get(topic)

        def on_message(msg: Message, key: str) -> None:
            now = time.time_ns()
            ch = self._json_channel(topic, key)
            if ch.has_sinks():
                ch.log(codec.to_json(msg), log_time=now)
                self.node.counters.add("bridge.json")
            if view is not None:
                view(msg, key, now)

        return on_message

    # ------------------------------------------------------------------ channels

    def _json_channel(self, topic: Topic, key: str) -> foxglove.Channel:
        ch = self._json.get(key)
        if ch is None:
            with self._lock:
                ch = self._json.get(key)
                if ch is None:
                    schema = foxglove.Schema(name=codec.schema_name(topic.type), encoding=codec.SCHEMA_ENCODING,
                                             data=codec.viewer_schema_bytes(topic.type))
                    ch = foxglove.Channel(key, schema=schema, message_encoding=codec.MESSAGE_ENCODING,
                                          metadata={"venus.topic": topic.name, "venus.namespace": self.namespace})
                    self._json[key] = ch
        return ch

    def _view(self, name: str, kind: type):
        ch = self._views.get(name)
        if ch is None:
            with self._lock:
                ch = self._views.get(name)
                if ch is None:
                    ch = kind(name)
                    self._views[name] = ch
        return ch

    def _log(self, channel, message, log_time: int) -> None:
        if message is not None:
            channel.log(message, log_time=log_time)
            self.node.counters.add("bridge.views")

    # ------------------------------------------------------------------ views

    def _image(self, frame: CameraFrame, key: str, now: int) -> None:
        ch = self._view(view_topic(key, "image"), fgc.CompressedImageChannel)
        if ch.has_sinks():
            self._log(ch, views.compressed_image(frame), now)

    _feed = _image
    _camera = _image

    def _world(self, world, key: str, now: int) -> None:
        scene = self._view(view_topic(key, "scene"), fgc.SceneUpdateChannel)
        if scene.has_sinks():
            self._log(scene, views.scene_update(world, self.pitch), now)
        spots = self._view(view_topic(keys.FEED.key(self.namespace), "annotations"), fgc.ImageAnnotationsChannel)
        if spots.has_sinks():
            self._log(spots, views.image_annotations(world, self.our_robot), now)

    def _truth(self, truth, key: str, now: int) -> None:
        scene = self._view(view_topic(key, "scene"), fgc.SceneUpdateChannel)
        if scene.has_sinks():
            self._log(scene, views.scene_update(truth, self.pitch, prefix="truth/", alpha=0.35), now)

    def _field_map(self, fm: FieldMap, key: str, now: int) -> None:
        ch = self._view(view_topic(key, "grid"), fgc.GridChannel)
        if ch.has_sinks():
            g = views.grid(fm)
            if g is None:
                self.node.ratelog.warning(f"grid:{key}", "field map on %s: arrays do not hold rows x cols", key)
            self._log(ch, g, now)

    def _referee(self, ref: Referee, key: str, now: int) -> None:
        if ref.pitch.length_m > 0 and ref.pitch.width_m > 0:
            self.pitch = ref.pitch

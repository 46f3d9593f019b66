"""The layout file in the repo is the one services/foxglove/layout.py makes, its panels are all
placed, and every message path in it names a channel the bridge serves and a field its schema has."""
from __future__ import annotations

import json
import re

from schemas import keys
from services.foxglove import layout
from services.foxglove.bridge import view_channels
from venus.bag import codec


def leaves(node) -> list[str]:
    return [node] if isinstance(node, str) else leaves(node["first"]) + leaves(node["second"])


def field_exists(schema: dict, path: str) -> bool:
    """`.a.b[:]{c=="x"}.d` against a JSON Schema: each name a property, each filter a field of the items."""
    node = schema
    for part in re.findall(r'\.\w+|\[[^\]]*\]|\{[^}]*\}', path):
        if part.startswith("."):
            props = node.get("properties", {})
            if part[1:] not in props:
                return False
            node = props[part[1:]]
        elif part.startswith("["):
            if node.get("type") != "array":
                return False
            node = node["items"]
        else:
            name = part[1:].split("==")[0]
            if name not in node.get("properties", {}):
                return False
    return True


def test_the_committed_layout_is_the_generated_one():
    assert layout.LAYOUT_FILE.read_text() == layout.render()


def test_every_panel_is_placed_and_every_path_is_served():
    doc = json.loads(layout.LAYOUT_FILE.read_text())
    assert sorted(leaves(doc["layout"])) == sorted(doc["configById"])
    ns = keys.DEFAULT_NAMESPACE
    views = set(view_channels(ns).values())
    cfg = doc["configById"]
    topics = set(cfg["3D!pitch"]["topics"]) | {cfg["Image!feed"]["imageMode"]["imageTopic"]}
    topics |= set(cfg["Image!feed"]["imageMode"]["annotations"])
    assert topics <= views
    paths = [p["value"] for c in cfg.values() for p in c.get("paths", [])] + [cfg["RawMessages!referee"]["topicPath"]]
    assert len(paths) >= 8
    for value in paths:
        topic, _, rest = value.partition(".")
        found = keys.resolve(ns, topic)
        assert found is not None and "*" not in found[1], value
        assert not rest or field_exists(codec.viewer_schema(found[0].type), "." + rest), value
    assert not field_exists(codec.viewer_schema(keys.WORLD.type), ".ball.nonsense")

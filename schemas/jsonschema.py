"""JSON Schema export: one file per message type, for clients in other languages."""
from __future__ import annotations

import json
from pathlib import Path

import msgspec

from schemas.keys import TOPICS
from schemas.messages import ALL_MESSAGES, REQUIRED_ON_WIRE, Message

JSON_DIR = Path(__file__).resolve().parent / "json"


def schema_of(msg_type: type[Message]) -> dict:
    (schema,), components = msgspec.json.schema_components([msg_type], ref_template="#/$defs/{name}")
    body = dict(components[msg_type.__name__])
    body["required"] = sorted(set(body.get("required", [])) | set(REQUIRED_ON_WIRE))
    props = dict(body["properties"])
    for name in REQUIRED_ON_WIRE:  # required on the wire, and more than 0 (codec.decode)
        props[name] = {**props[name], "minimum": 1}
    body["properties"] = props
    defs = {k: v for k, v in components.items() if k != msg_type.__name__}
    doc = {
        "$schema": "https://json-schema.org/draft/2020-12/schema",
        "$id": f"venus/{msg_type.__name__}.json",
        **body,
        "x-venus-topics": [t.rel for t in TOPICS if t.type is msg_type],
        "x-venus-wire": "MessagePack map with string keys (bytes fields are MessagePack bin)",
    }
    if defs:
        doc["$defs"] = defs
    return doc


def rendered() -> dict[str, str]:
    """File name -> file text, for every message type."""
    return {f"{t.__name__}.json": json.dumps(schema_of(t), indent=2, sort_keys=True) + "\n" for t in ALL_MESSAGES}


def export(out: Path = JSON_DIR) -> list[Path]:
    out.mkdir(parents=True, exist_ok=True)
    written = []
    for name, text in rendered().items():
        path = out / name
        path.write_text(text)
        written.append(path)
    for stale in out.glob("*.json"):
        if stale.name not in rendered():
            stale.unlink()
    return written


def out_of_date(out: Path = JSON_DIR) -> list[str]:
    """Names of the files that `export` would change."""
    want = rendered()
    have = {p.name: p.read_text() for p in out.glob("*.json")} if out.is_dir() else {}
    return sorted(n for n in set(want) | set(have) if want.get(n) != have.get(n))

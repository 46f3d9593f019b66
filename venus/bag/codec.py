"""Messages as JSON for MCAP files and the Foxglove bridge, and their JSON Schemas for the viewers.

A recording stores every message as JSON (MCAP message encoding `json`) with its JSON Schema
(schema encoding `jsonschema`), so Foxglove and Lichtblick open the file and plot any field:

- `bytes` fields are base64 strings (`contentEncoding: base64` in the schema);
- an optional field (`X | None`, default None) that holds None is left out: the viewers' JSON
  Schema reader has no "or null", and a field left out decodes back to its default;
- a float that is not finite becomes the string "NaN", "Infinity" or "-Infinity" (JSON has no
  such numbers; the viewers' JSON.parse refuses a bare NaN), read back exactly.

Decoding the JSON and encoding it to MessagePack again gives the bytes the publisher sent
(tests/record/test_codec.py checks it for every message type, on random messages).

`viewer_schema(type)` is the type's file in schemas/json/ rewritten into the subset of JSON
Schema that the viewers read (Lichtblick's and Foxglove's `parseJsonSchema`): every `$ref`
inlined, a type on every enum, nullable fields as their non-null type, fixed-size tuples as
arrays of their item type, `properties` on maps. It accepts the same JSON messages.
"""
from __future__ import annotations

import copy
import json
import math
from functools import lru_cache
from typing import TypeVar

import msgspec

from schemas import codec
from schemas.jsonschema import JSON_DIR
from schemas.messages import Message

M = TypeVar("M", bound=Message)

SCHEMA_ENCODING = "jsonschema"
MESSAGE_ENCODING = "json"

_NONFINITE = {math.inf: "Infinity", -math.inf: "-Infinity"}
_json_encoder = msgspec.json.Encoder()


@lru_cache(maxsize=None)
def _none_default_fields(struct_type: type) -> frozenset[str]:
    """The fields of a Struct type whose default is None (left out of the JSON when None)."""
    return frozenset(f.name for f in msgspec.structs.fields(struct_type) if f.default is None)


def _plain(value: object) -> object:
    """Builtins for the JSON encoder: None-valued optional fields dropped, non-finite floats named."""
    if isinstance(value, msgspec.Struct):
        skip = _none_default_fields(type(value))
        out = {}
        for name in value.__struct_fields__:
            v = getattr(value, name)
            if v is None and name in skip:
                continue
            out[name] = _plain(v)
        return out
    if isinstance(value, float):
        if math.isfinite(value):
            return value
        return "NaN" if math.isnan(value) else _NONFINITE[value]
    if isinstance(value, (list, tuple)):
        return [_plain(v) for v in value]
    if isinstance(value, dict):
        return {k: _plain(v) for k, v in value.items()}
    return value


def to_json(msg: Message) -> bytes:
    """A message as the JSON a recording and the bridge carry."""
    out = _json_encoder.encode(msg)
    # msgspec writes None and non-finite floats as null: only then is the slow path needed
    # (a "null" inside a string or base64 text takes it too, and comes out the same)
    if b"null" not in out:
        return out
    return _json_encoder.encode(_plain(msg))


@lru_cache(maxsize=None)
def _json_decoder(msg_type: type, strict: bool) -> msgspec.json.Decoder:
    return msgspec.json.Decoder(msg_type, strict=strict)


def from_json(data: bytes | bytearray | memoryview, msg_type: type[M]) -> M:
    """JSON (as `to_json` writes it) back to a validated message; raises codec.DecodeError."""
    try:
        return _json_decoder(msg_type, True).decode(data)
    except msgspec.ValidationError:
        pass  # perhaps a named non-finite float: read those in lax mode
    except msgspec.DecodeError as exc:
        raise codec.DecodeError(f"{msg_type.__name__}: {exc}") from None
    try:
        return _json_decoder(msg_type, False).decode(data)
    except (msgspec.DecodeError, msgspec.ValidationError) as exc:
        raise codec.DecodeError(f"{msg_type.__name__}: {exc}") from None


def msgpack_to_json(payload: bytes | bytearray | memoryview, msg_type: type[Message]) -> bytes:
    """A bus payload (MessagePack) to JSON, validating it on the way; raises codec.DecodeError."""
    return to_json(codec.decode(payload, msg_type))


def json_to_msgpack(data: bytes | bytearray | memoryview, msg_type: type[Message]) -> bytes:
    """Recorded JSON back to the bus's MessagePack; raises codec.DecodeError."""
    return codec.encode(from_json(data, msg_type))


# --------------------------------------------------------------------------- schemas


def schema_file(msg_type: type[Message]) -> dict:
    """The type's JSON Schema as exported in schemas/json/."""
    return json.loads((JSON_DIR / f"{msg_type.__name__}.json").read_text())


def _enum_type(values: list) -> str | None:
    if all(isinstance(v, str) for v in values):
        return "string"
    if all(isinstance(v, bool) for v in values):
        return "boolean"
    if all(isinstance(v, int) and not isinstance(v, bool) for v in values):
        return "integer"
    if all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in values):
        return "number"
    return None


def _normalise(node: dict, defs: dict) -> dict:
    node = dict(node)
    ref = node.pop("$ref", None)
    if ref is not None:
        node = {**_normalise(defs[ref.rsplit("/", 1)[-1]], defs), **node}
    alternatives = node.get("anyOf")
    if alternatives is not None:
        kept = [a for a in alternatives if a.get("type") != "null"]
        if len(kept) == 1 and len(kept) < len(alternatives):
            # optional: the JSON leaves the field out when it is None (see to_json)
            del node["anyOf"]
            if node.get("default", 0) is None:
                del node["default"]
            inner = _normalise(kept[0], defs)
            note = "left out when unset"
            inner["description"] = f"{inner['description']} ({note})" if "description" in inner else note
            node = {**inner, **{k: v for k, v in node.items() if k not in inner}}
    if "enum" in node and "type" not in node:
        kind = _enum_type(node["enum"])
        if kind:
            node["type"] = kind
    kind = node.get("type")
    if kind == "object":
        node["properties"] = {k: _normalise(v, defs) for k, v in node.get("properties", {}).items()}
        extra = node.get("additionalProperties")
        if isinstance(extra, dict):
            node["additionalProperties"] = _normalise(extra, defs)
    elif kind == "array":
        items = node.get("items")
        if isinstance(items, dict):
            node["items"] = _normalise(items, defs)
        elif "prefixItems" in node:
            prefix = [_normalise(p, defs) for p in node["prefixItems"]]
            node["prefixItems"] = prefix
            if prefix and all(p == prefix[0] for p in prefix):
                # a fixed-size tuple of one item type (minItems/maxItems keep its size)
                node["items"] = copy.deepcopy(prefix[0])
    return node


@lru_cache(maxsize=None)
def _viewer_schema_text(msg_type: type[Message]) -> str:
    doc = schema_file(msg_type)
    defs = doc.pop("$defs", {})
    return json.dumps(_normalise(doc, defs), sort_keys=True)


def viewer_schema(msg_type: type[Message]) -> dict:
    """The type's JSON Schema in the subset Foxglove and Lichtblick read (a fresh copy)."""
    return json.loads(_viewer_schema_text(msg_type))


def viewer_schema_bytes(msg_type: type[Message]) -> bytes:
    return _viewer_schema_text(msg_type).encode()


def schema_name(msg_type: type[Message]) -> str:
    """The schema's name in a recording and on the bridge: the type's name (its JSON Schema title)."""
    return msg_type.__name__

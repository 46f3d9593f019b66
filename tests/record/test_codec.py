"""Messages as recorded JSON and back: the same bytes on the bus, for every message type; the
JSON Schemas the recordings carry are ones Foxglove and Lichtblick read, and the JSON fits them."""
from __future__ import annotations

import json
import math

import jsonschema
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from schemas import codec as wire
from schemas.messages import ALL_MESSAGES, CameraFrame, Referee, VisionControl, WorldState
from tests.foundation.samples import sample_of
from tests.record.strategies import messages
from venus.bag import codec

TYPES = pytest.mark.parametrize("msg_type", ALL_MESSAGES, ids=lambda t: t.__name__)
SETTINGS = settings(max_examples=120, deadline=None, suppress_health_check=[HealthCheck.too_slow])


def replayed(payload: bytes, msg_type: type) -> bytes:
    """What `venus play` publishes for a payload `venus record` received."""
    return codec.json_to_msgpack(codec.msgpack_to_json(payload, msg_type), msg_type)


@TYPES
def test_decode_encode_gives_the_same_bus_bytes(msg_type):
    @SETTINGS
    @given(messages(msg_type))
    def check(msg):
        payload = wire.encode(msg)
        assert replayed(payload, msg_type) == payload

    check()
    sample = wire.encode(sample_of(msg_type))
    assert replayed(sample, msg_type) == sample


def test_the_json_a_viewer_sees():
    frame = CameraFrame(stamp_ns=5, data=b"\x00\xffjpeg")
    assert json.loads(codec.to_json(frame))["data"] == "AP9qcGVn"  # base64, as the schema says
    ref = json.loads(codec.to_json(Referee(last_goal_team=None, match_time_s=math.inf)))
    assert "last_goal_team" not in ref and ref["match_time_s"] == "Infinity"
    back = codec.from_json(codec.to_json(WorldState(latency_ns=3, ball=WorldState().ball.__class__(x=math.nan))), WorldState)
    assert math.isnan(back.ball.x) and back.latency_ns == 3
    vc = VisionControl(undistort=False)
    assert json.loads(codec.to_json(vc)) == {"schema_version": 1, "stamp_ns": 0, "valid": True, "undistort": False}
    with pytest.raises(wire.DecodeError):
        codec.from_json(b'{"speed": "fast"}', ALL_MESSAGES[3])
    with pytest.raises(wire.DecodeError):
        codec.from_json(b"not json", WorldState)


# --------------------------------------------------------------------------- viewer schemas


def parse_like_the_viewers(schema: dict, path: str = "") -> None:
    """The rules of Lichtblick's / Foxglove's parseJsonSchema (packages/mcap-support), which
    turn a channel's JSON Schema into the fields their panels offer; a schema they reject
    leaves the whole channel undecoded in the viewer."""
    assert schema.get("type") == "object", f"{path or 'root'}: type must be object"
    assert isinstance(schema.get("properties"), dict), f"{path}: an object needs properties"
    for name, field in schema["properties"].items():
        where = f"{path}.{name}"
        if "oneOf" in field:
            assert all(isinstance(a.get("const"), (int, float)) for a in field["oneOf"]), where
            continue
        kind = field.get("type")
        if kind == "string":
            assert field.get("contentEncoding") in (None, "base64"), where
        elif kind == "object":
            parse_like_the_viewers(field, where)
        elif kind == "array":
            items = field.get("items")
            assert isinstance(items, dict), f"{where}: an array needs items with a type"
            assert items.get("type") in ("boolean", "string", "number", "integer", "object"), where
            if items["type"] == "string":
                assert "contentEncoding" not in items, where
            if items["type"] == "object":
                parse_like_the_viewers(items, where + "[]")
        else:
            assert kind in ("boolean", "number", "integer"), f"{where}: type {kind!r} is not one the viewers read"


@TYPES
def test_viewer_schemas_parse_as_the_viewers_do(msg_type):
    schema = codec.viewer_schema(msg_type)
    parse_like_the_viewers(schema)
    jsonschema.Draft202012Validator.check_schema(schema)
    assert schema["title"] == codec.schema_name(msg_type)
    # the same fields as the exported file in schemas/json/
    assert set(schema["properties"]) == set(codec.schema_file(msg_type)["properties"])


@TYPES
def test_recorded_json_fits_its_viewer_schema(msg_type):
    validator = jsonschema.Draft202012Validator(codec.viewer_schema(msg_type))

    @SETTINGS
    @given(st.one_of(messages(msg_type, finite=True), st.just(sample_of(msg_type))))
    def check(msg):
        errors = list(validator.iter_errors(json.loads(codec.to_json(msg))))
        assert not errors, errors[0].message

    check()

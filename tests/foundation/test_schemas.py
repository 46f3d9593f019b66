"""Schemas and the key registry, without Zenoh."""
from __future__ import annotations

import math

import msgpack
import msgspec
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from schemas import codec, jsonschema, keys
from schemas import messages as m
from tests.foundation.samples import sample_of

TYPES = list(m.ALL_MESSAGES)


@pytest.mark.parametrize("msg_type", TYPES, ids=lambda t: t.__name__)
def test_round_trip_every_type(msg_type):
    msg = sample_of(msg_type)
    assert codec.decode(codec.encode(msg), msg_type) == msg


@pytest.mark.parametrize("msg_type", TYPES, ids=lambda t: t.__name__)
def test_plain_msgpack_client_reads_every_field(msg_type):
    """A client with only the `msgpack` package sees a map with string keys and every field."""
    msg = sample_of(msg_type)
    plain = msgpack.unpackb(codec.encode(msg), raw=False)
    assert isinstance(plain, dict)
    assert all(isinstance(k, str) for k in plain)
    assert set(plain) == set(msg_type.__struct_fields__)
    assert plain["schema_version"] >= 1 and "stamp_ns" in plain and "valid" in plain


@pytest.mark.parametrize("msg_type", TYPES, ids=lambda t: t.__name__)
def test_plain_msgpack_client_writes_every_type(msg_type):
    """A message written by plain msgpack (tuples as lists, bytes as bin) decodes and validates."""
    msg = sample_of(msg_type)
    as_plain = msgpack.unpackb(codec.encode(msg), raw=False)
    written = msgpack.packb(as_plain, use_bin_type=True)
    assert codec.decode(written, msg_type) == msg


def test_plain_msgpack_partial_message_gets_defaults_and_unknown_fields_are_ignored():
    data = msgpack.packb({"stamp_ns": 5, "source": "mybot", "stop": True, "some_future_field": [1, 2]})
    cmd = codec.decode(data, m.MotionCommand)
    assert cmd.stop and cmd.stamp_ns == 5 and cmd.lease_ms == m.MotionCommand(source="x").lease_ms


@pytest.mark.parametrize("msg_type", TYPES, ids=lambda t: t.__name__)
def test_an_empty_map_is_refused_on_every_type_as_a_missing_field(msg_type):
    """Issue #11: `{}` on sim/control reset the match, thirty `{}` on a cmd key took control."""
    with pytest.raises(codec.DecodeError) as err:
        codec.decode(msgpack.packb({}), msg_type)
    assert err.value.reason == "missing_field" and "missing required field" in str(err.value)


@pytest.mark.parametrize("msg_type, payload, field", [
    (m.MotionCommand, {"stamp_ns": 5, "speed": 0.3}, "source"),
    (m.MotionCommand, {"source": "mybot", "speed": 0.3}, "stamp_ns"),
    (m.MotionCommand, {"stamp_ns": 0, "source": "mybot"}, "stamp_ns"),
    (m.SimControl, {"stamp_ns": 5}, "action"),
    (m.SimControl, {"stamp_ns": 5, "robot": "blue-pink", "x": 0.0}, "action"),
    (m.WorldState, {"robots": []}, "stamp_ns"),
])
def test_partial_payloads_without_a_required_field_are_refused_naming_it(msg_type, payload, field):
    with pytest.raises(codec.DecodeError) as err:
        codec.decode(msgpack.packb(payload), msg_type)
    assert err.value.reason == "missing_field" and f"`{field}`" in str(err.value)


@pytest.mark.parametrize("payload, reason", [
    (b"", "undecodable"), (b"\xc1", "undecodable"), (msgpack.packb([1, 2]), "undecodable"),
    (msgpack.packb("a string"), "undecodable"),
    (msgpack.packb({"stamp_ns": 5, "source": "x", "speed": -1.0}), "invalid"),
    (msgpack.packb({"stamp_ns": 5, "source": "x", "direction": 4.0}), "invalid"),
    (msgpack.packb({"stamp_ns": 5, "source": "", "speed": 0.1}), "invalid"),
    (msgpack.packb({"stamp_ns": "soon", "source": "x"}), "invalid"),
])
def test_decode_errors_say_their_reason(payload, reason):
    with pytest.raises(codec.DecodeError) as err:
        codec.decode(payload, m.MotionCommand)
    assert err.value.reason == reason and err.value.reason in m.REFUSAL_REASONS


def test_json_schemas_mark_the_required_fields_and_describe_every_field():
    for t in TYPES:
        schema = jsonschema.schema_of(t)
        assert "stamp_ns" in schema["required"] and schema["properties"]["stamp_ns"]["minimum"] == 1
        for name, prop in schema["properties"].items():
            assert prop.get("description"), f"{t.__name__}.{name} has no description"
        for sub, body in schema.get("$defs", {}).items():
            for name, prop in body.get("properties", {}).items():
                assert prop.get("description"), f"{sub}.{name} has no description"
    assert "source" in jsonschema.schema_of(m.MotionCommand)["required"]
    assert "action" in jsonschema.schema_of(m.SimControl)["required"]
    direction = jsonschema.schema_of(m.MotionCommand)["properties"]["direction"]
    assert direction["minimum"] == -math.pi and direction["maximum"] == math.pi


def test_the_control_contract_is_in_what_a_teammate_reads():
    """Priorities, leases, the deadman cap, ties and release: in the JSON Schema and the README."""
    readme = (jsonschema.JSON_DIR.parent / "README.md").read_text()
    desc = jsonschema.schema_of(m.MotionCommand)["description"]
    for text in (desc, readme):
        for words in ("strategy 10", "teleop 50", "e-stop", "250 ms", "most recent", "release", "lease_ms` 0",
                      "saturated"):
            assert words in text, words
    status = jsonschema.schema_of(m.RobotStatus)["properties"]
    for reason in m.REFUSAL_REASONS:
        assert reason in status["refused"]["description"]
    assert "back-right" in status["motor_powers"]["description"]
    assert m.RobotStatus().refused == dict.fromkeys(m.REFUSAL_REASONS, 0)


@pytest.mark.parametrize("payload", [
    b"", b"\xc1", b"garbage\xff\x00", msgpack.packb([1, 2, 3]), msgpack.packb({"stamp_ns": "yesterday"}),
    msgpack.packb({"stamp_ns": -1}), msgpack.packb({"speed": -1.0}), msgpack.packb({"priority": 1000}),
    msgpack.packb({"grabber": "sideways"}), codec.encode(m.Heartbeat())[:-3],
])
def test_bad_payloads_raise_decode_error(payload):
    with pytest.raises(codec.DecodeError):
        codec.decode(payload, m.MotionCommand)


def test_wrong_type_payload_is_rejected_where_it_matters():
    # A WorldState sent on a motion-command key: `ball` is unknown there and ignored, but a
    # field with the wrong type is an error.
    data = msgpack.packb({"robots": "four"})
    with pytest.raises(codec.DecodeError):
        codec.decode(data, m.WorldState)


@settings(max_examples=200, deadline=None)
@given(direction=st.floats(-math.pi, math.pi), speed=st.floats(0, 5), turn=st.floats(-50, 50),
       lease=st.integers(0, 60_000), prio=st.integers(0, 255), seq=st.integers(0, 2**63 - 1),
       grab=st.sampled_from(["none", "open", "close"]), stamp=st.integers(1, 2**63 - 1))
def test_motion_command_round_trips(direction, speed, turn, lease, prio, seq, grab, stamp):
    cmd = m.MotionCommand(stamp_ns=stamp, source="strategy", direction=direction, speed=speed, turn_rate=turn, lease_ms=lease,
                          priority=prio, seq=seq, grabber=grab)
    back = codec.decode(msgpack.packb(msgpack.unpackb(codec.encode(cmd))), m.MotionCommand)
    assert back == cmd


@settings(max_examples=100, deadline=None)
@given(st.binary(max_size=200))
def test_random_bytes_never_escape_as_other_errors(data):
    for t in TYPES:
        try:
            codec.decode(data, t)
        except codec.DecodeError:
            pass


def test_from_builtins_validates_yaml_like_input():
    cmd = codec.from_builtins({"source": "me", "speed": 0.5, "direction": math.pi / 2}, m.MotionCommand)
    assert cmd.speed == 0.5
    with pytest.raises(codec.DecodeError):
        codec.from_builtins({"source": "me", "speed": "fast"}, m.MotionCommand)


def test_json_schema_files_are_up_to_date():
    stale = jsonschema.out_of_date()
    assert not stale, f"run `python -m schemas export`: {stale}"


def test_json_schema_describes_units_and_limits():
    schema = jsonschema.schema_of(m.MotionCommand)
    props = schema["properties"]
    assert props["speed"]["minimum"] == 0.0 and props["priority"]["maximum"] == 255
    assert "team/{team}/robot/{robot}/cmd" in schema["x-venus-topics"]


# --------------------------------------------------------------------------- registry


def test_registry_keys_and_names_are_unique_and_typed():
    ns = keys.DEFAULT_NAMESPACE
    names = [t.name for t in keys.TOPICS]
    patterns = [t.pattern(ns) for t in keys.TOPICS]
    assert len(set(names)) == len(names)
    assert len(set(patterns)) == len(patterns)
    for t in keys.TOPICS:
        assert t.type in m.ALL_MESSAGES, t.name
        assert t.rate_hz >= 0 and t.publisher and t.doc


def test_no_two_topics_overlap():
    """No concrete key of one topic can be an instance of another (else a key has two types)."""
    ns = keys.DEFAULT_NAMESPACE
    for t in keys.TOPICS:
        concrete = t.key(ns, **{p: "x1" for p in t.params})
        owners = [u.name for u in keys.TOPICS if u.match(ns, concrete) is not None]
        assert owners == [t.name], (concrete, owners)


def test_keys_follow_the_namespace():
    assert keys.WORLD.key("venus/pitch1") == "venus/pitch1/world"
    assert keys.ROBOT_CMD.key("lab/team3", robot="blue-pink") == "lab/team3/team/blue/robot/blue-pink/cmd"
    assert keys.ROBOT_CMD.pattern("venus/pitch0") == "venus/pitch0/team/*/robot/*/cmd"
    assert keys.ROBOT_CMD.pattern("venus/pitch0", robot="blue-pink") == "venus/pitch0/team/blue/robot/blue-pink/cmd"
    assert keys.ROBOT_CMD.pattern("venus/pitch0", team="blue") == "venus/pitch0/team/blue/robot/*/cmd"
    for typed in ("robot/blue-pink/cmd", "team/blue/robot/blue-pink/cmd", "venus/pitch0/team/blue/robot/blue-pink/cmd"):
        topic, key, params = keys.resolve("venus/pitch0", typed)
        assert topic is keys.ROBOT_CMD and params == {"robot": "blue-pink"}, typed
        assert key == "venus/pitch0/team/blue/robot/blue-pink/cmd", typed
    assert keys.resolve("venus/pitch0", "robot/*/cmd")[1] == "venus/pitch0/team/*/robot/*/cmd"
    assert keys.resolve("venus/pitch0", "world")[0] is keys.WORLD
    assert keys.resolve("venus/pitch0", "nothing/here") is None
    assert keys.resolve("venus/pitch0", "team/yellow/robot/blue-pink/cmd") is None  # not blue's subtree


def test_team_keys_sit_in_their_team_subtree_and_shared_keys_outside():
    """What the lab router's per-team rules rest on: every team key of a robot, and every
    service's heartbeat and liveliness token, is inside `<ns>/team/<team>/`; no shared key is."""
    ns = keys.DEFAULT_NAMESPACE
    team_topics = {keys.ROBOT_CMD, keys.ROBOT_STATUS, keys.STRATEGY_STATUS, keys.FIELD_MAP, keys.HEARTBEAT}
    shared = {keys.WORLD, keys.FEED, keys.REFEREE, keys.CAMERA_FRAME, keys.VISION_CONTROL,
              keys.VISION_CALIBRATION, keys.TRUTH, keys.SIM_BOARD, keys.SIM_CONTROL}
    assert team_topics | shared == set(keys.TOPICS)
    for t in team_topics:
        assert t.team_scoped, t.name
        params = {p: "x1" for p in t.params}
        if "robot" in t.params:
            params["robot"] = "yellow-green"
        else:
            params["team"] = "yellow"
        assert t.key(ns, **params).startswith(keys.team_pattern(ns, "yellow")[:-2]), t.name
    for t in shared:
        assert not t.team_scoped and not t.key(ns, **{p: "x1" for p in t.params}).startswith(f"{ns}/team/")
    assert keys.alive_key(ns, "strategy", "a1", team="blue") == f"{ns}/team/blue/alive/strategy/a1"
    assert keys.alive_key(ns, "strategy", "a1") == f"{ns}/team/lab/alive/strategy/a1"
    assert keys.parse_alive(ns, f"{ns}/team/blue/alive/strategy/a1") == {"team": "blue", "service": "strategy",
                                                                          "instance": "a1"}
    assert keys.alive_pattern(ns) == f"{ns}/team/*/alive/*/*"
    assert keys.team_of("blue-pink") == "blue"
    with pytest.raises(ValueError, match="belongs to team"):
        keys.ROBOT_CMD.key(ns, robot="blue-pink", team="yellow")


@pytest.mark.parametrize("bad", ["", "Venus/Pitch0", "venus/*", "venus/$x", "a//b"])
def test_bad_namespaces_are_refused(bad):
    with pytest.raises(ValueError):
        keys.check_namespace(bad)


def test_placeholders_must_be_plain_segments():
    with pytest.raises(ValueError):
        keys.ROBOT_CMD.key("venus/pitch0", robot="a/b")
    with pytest.raises(KeyError):
        keys.ROBOT_CMD.key("venus/pitch0")


def test_freshness_comes_from_the_rate():
    assert keys.WORLD.stale_after_s() == pytest.approx(5 / 30)
    assert keys.VISION_CONTROL.stale_after_s() == float("inf")


def test_services_type_no_key_strings():
    """No service or tool spells a registry key: they all come from schemas.keys."""
    import re
    from pathlib import Path
    root = Path(__file__).resolve().parents[2]
    firsts = ({t.rel.split("/")[0] for t in keys.TOPICS} | {t.short_rel.split("/")[0] for t in keys.TOPICS}
              | {"alive", keys.DEFAULT_NAMESPACE.split("/")[0]})
    key_string = re.compile(r"[\"'](" + "|".join(map(re.escape, sorted(firsts))) + r")/[a-z{*]")
    offenders = []
    for path in list((root / "services").rglob("*.py")) + list((root / "venus").rglob("*.py")):
        for n, line in enumerate(path.read_text().splitlines(), 1):
            if key_string.search(line):
                offenders.append(f"{path.relative_to(root)}:{n}: {line.strip()}")
    assert not offenders, offenders


def test_the_registry_listing_names_the_liveliness_tokens(capsys):
    from schemas.__main__ import main
    assert main(["keys", "--namespace", "lab/team3"]) == 0
    lines = capsys.readouterr().out.splitlines()
    assert any(line.startswith("lab/team3/team/*/alive/*/*") and "liveliness" in line for line in lines)
    assert len(lines) == len(keys.TOPICS) + 1

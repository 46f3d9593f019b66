"""MessagePack encoding and validating decoding of the messages in schemas.messages."""
from __future__ import annotations

from functools import lru_cache
from typing import TypeVar

import msgspec

from schemas.messages import Message

M = TypeVar("M", bound=Message)

_encoder = msgspec.msgpack.Encoder()


class DecodeError(ValueError):
    """A payload that is not a valid message of the expected type."""


def encode(msg: Message) -> bytes:
    """The wire form: a MessagePack map with string keys, every field present."""
    return _encoder.encode(msg)


@lru_cache(maxsize=None)
def _decoder(msg_type: type[M]) -> msgspec.msgpack.Decoder:
    return msgspec.msgpack.Decoder(msg_type)


def decode(data: bytes | bytearray | memoryview, msg_type: type[M]) -> M:
    """Decode and validate; raises DecodeError with the reason and the field's path."""
    try:
        return _decoder(msg_type).decode(data)
    except (msgspec.DecodeError, msgspec.ValidationError) as exc:
        raise DecodeError(f"{msg_type.__name__}: {exc}") from None


def from_builtins(obj: object, msg_type: type[M]) -> M:
    """Validate plain Python data (parsed YAML or JSON) into a message."""
    try:
        return msgspec.convert(obj, msg_type, strict=False)
    except msgspec.ValidationError as exc:
        raise DecodeError(f"{msg_type.__name__}: {exc}") from None


def to_builtins(msg: Message) -> dict:
    return msgspec.to_builtins(msg)

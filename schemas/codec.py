"""MessagePack encoding and validating decoding of the messages in schemas.messages."""
from __future__ import annotations

from functools import lru_cache
from typing import TypeVar

import msgspec

from schemas.messages import (REFUSED_INVALID, REFUSED_MISSING_FIELD, REFUSED_UNDECODABLE, REQUIRED_ON_WIRE,
                              Message)

M = TypeVar("M", bound=Message)

_encoder = msgspec.msgpack.Encoder()


class DecodeError(ValueError):
    """A payload that is not a valid message of the expected type.

    `reason` says which kind (the keys of RobotStatus.refused): undecodable (not a MessagePack
    map), missing_field (a required field absent), invalid (a wrong type or a value out of range).
    """

    def __init__(self, message: str, reason: str = REFUSED_INVALID) -> None:
        super().__init__(message)
        self.reason = reason


def encode(msg: Message) -> bytes:
    """The wire form: a MessagePack map with string keys, every field present."""
    return _encoder.encode(msg)


@lru_cache(maxsize=None)
def _decoder(msg_type: type[M]) -> msgspec.msgpack.Decoder:
    return msgspec.msgpack.Decoder(msg_type)


def _invalid(msg_type: type, exc: msgspec.ValidationError) -> DecodeError:
    text = str(exc)
    if text.startswith("Object missing required field"):
        reason = REFUSED_MISSING_FIELD
    elif text.startswith("Expected `object`") and " - at `" not in text:
        reason = REFUSED_UNDECODABLE  # valid MessagePack, but not a map
    else:
        reason = REFUSED_INVALID
    return DecodeError(f"{msg_type.__name__}: {text}", reason)


def decode(data: bytes | bytearray | memoryview, msg_type: type[M]) -> M:
    """Decode and validate; raises DecodeError with the reason and the field's path.

    Besides the schema's own checks, `stamp_ns` must be there and > 0 (REQUIRED_ON_WIRE): a
    message without its time cannot be judged fresh, and `{}` is never a message."""
    try:
        msg = _decoder(msg_type).decode(data)
    except msgspec.ValidationError as exc:
        raise _invalid(msg_type, exc) from None
    except msgspec.DecodeError as exc:
        raise DecodeError(f"{msg_type.__name__}: {exc}", REFUSED_UNDECODABLE) from None
    for name in REQUIRED_ON_WIRE:
        if not getattr(msg, name):
            raise DecodeError(f"{msg_type.__name__}: Object missing required field `{name}` (or 0)",
                              REFUSED_MISSING_FIELD)
    return msg


def from_builtins(obj: object, msg_type: type[M]) -> M:
    """Validate plain Python data (parsed YAML or JSON) into a message."""
    try:
        return msgspec.convert(obj, msg_type, strict=False)
    except msgspec.ValidationError as exc:
        raise _invalid(msg_type, exc) from None


def to_builtins(msg: Message) -> dict:
    return msgspec.to_builtins(msg)

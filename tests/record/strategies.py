"""Hypothesis strategies for any message type, read from its msgspec type info (so a field or a
type added to schemas/messages.py is covered without touching the tests): bounds kept, NaN and
infinities in unbounded floats, None in optional fields, any text and bytes."""
from __future__ import annotations

import math
from functools import lru_cache

import msgspec
from hypothesis import strategies as st

from schemas.messages import REQUIRED_ON_WIRE

I = msgspec.inspect


def _ints(t: I.IntType) -> st.SearchStrategy:
    lo = t.ge if t.ge is not None else (t.gt + 1 if t.gt is not None else -(2**63))
    hi = t.le if t.le is not None else (t.lt - 1 if t.lt is not None else 2**64 - 1)
    if lo >= 0 and hi > 2**64 - 1:
        hi = 2**64 - 1
    return st.integers(lo, hi)


def _floats(t: I.FloatType, finite: bool) -> st.SearchStrategy:
    bounded = finite or any(b is not None for b in (t.ge, t.gt, t.le, t.lt))
    lo = t.ge if t.ge is not None else t.gt
    hi = t.le if t.le is not None else t.lt
    values = st.floats(min_value=lo, max_value=hi, exclude_min=t.gt is not None, exclude_max=t.lt is not None,
                       allow_nan=not bounded, allow_infinity=not bounded)
    # one NaN (math.nan): a NaN's sign and payload bits are not a message's content
    return values.map(lambda v: math.nan if v != v else v)


def strategy(t: I.Type, finite: bool = False) -> st.SearchStrategy:
    if isinstance(t, I.Metadata):  # a description or JSON Schema extra around the type
        return strategy(t.type, finite)
    if isinstance(t, I.StructType):
        fields = {f.name: strategy(f.type, finite) for f in t.fields}
        for name in REQUIRED_ON_WIRE:  # must be there and true (> 0) on the wire
            if name in fields:
                fields[name] = fields[name].filter(bool)
        return st.fixed_dictionaries(fields).map(lambda kw: t.cls(**kw))
    if isinstance(t, I.BoolType):
        return st.booleans()
    if isinstance(t, I.IntType):
        return _ints(t)
    if isinstance(t, I.FloatType):
        return _floats(t, finite)
    if isinstance(t, I.StrType):
        return st.text(min_size=t.min_length or 0, max_size=t.max_length if t.max_length is not None else 20)
    if isinstance(t, I.BytesType):
        return st.binary(max_size=64)
    if isinstance(t, I.NoneType):
        return st.none()
    if isinstance(t, I.LiteralType):
        return st.sampled_from(t.values)
    if isinstance(t, I.UnionType):
        return st.one_of([strategy(x, finite) for x in t.types])
    if isinstance(t, I.ListType):
        return st.lists(strategy(t.item_type, finite), max_size=5)
    if isinstance(t, I.TupleType):
        return st.tuples(*(strategy(x, finite) for x in t.item_types))
    if isinstance(t, I.VarTupleType):
        return st.lists(strategy(t.item_type, finite), max_size=5).map(tuple)
    if isinstance(t, I.DictType):
        return st.dictionaries(strategy(t.key_type, finite), strategy(t.value_type, finite), max_size=4)
    raise TypeError(f"no strategy for {t!r}: teach tests/record/strategies.py this type")


@lru_cache(maxsize=None)
def messages(msg_type: type, finite: bool = False) -> st.SearchStrategy:
    """Any valid message of the type; `finite`: no NaN or infinity anywhere."""
    return strategy(I.type_info(msg_type), finite)

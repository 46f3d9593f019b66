"""Protobuf decoding from a FileDescriptorSet, as a viewer does with a channel's schema."""
from __future__ import annotations

from functools import lru_cache

from google.protobuf import descriptor_pb2, descriptor_pool, message_factory


@lru_cache(maxsize=None)
def message_class(schema_name: str, descriptor_set: bytes):
    files = descriptor_pb2.FileDescriptorSet.FromString(descriptor_set)
    pool = descriptor_pool.DescriptorPool()
    pending = list(files.file)
    done: set[str] = set()
    while pending:  # each file once its dependencies are in
        ready = [f for f in pending if set(f.dependency) <= done]
        assert ready, "unresolvable protobuf descriptors"
        for f in ready:
            pool.Add(f)
            done.add(f.name)
            pending.remove(f)
    return message_factory.GetMessageClass(pool.FindMessageTypeByName(schema_name))


def decoded(msg):
    """A foxglove-sdk message (write-only from Python) as the protobuf a viewer receives."""
    schema = msg.get_schema()
    return message_class(schema.name, bytes(schema.data)).FromString(msg.encode())

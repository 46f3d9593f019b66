"""Writing a recording: one MCAP channel per key, JSON messages with their JSON Schemas.

`BagWriter` is the pure part of `venus record` (no Zenoh): give it (key, arrival time, bus
payload) and it validates the payload, writes it as JSON with log time = arrival and publish
time = the message's `stamp_ns`, and closes a chunk when it reaches `chunk_size` bytes or has
been open `chunk_s` seconds, so a recorder killed outright leaves a file readable up to its last
chunk. `close()` writes the summary (statistics, chunk and message indexes).
"""
from __future__ import annotations

import os
import socket
import time
from dataclasses import dataclass, field
from datetime import datetime, timezone
from pathlib import Path

from mcap.writer import CompressionType, Writer

from schemas import codec as wire
from schemas import keys
from schemas.keys import Topic
from venus.bag import codec

COMPRESSIONS = {"zstd": CompressionType.ZSTD, "lz4": CompressionType.LZ4, "none": CompressionType.NONE}
DEFAULT_CHUNK_BYTES = 1 << 20
DEFAULT_CHUNK_S = 1.0
PROFILE = ""  # not a ROS profile: plain json/jsonschema channels
METADATA_NAME = "venus"
LIBRARY = "venus record"

# channel metadata keys
META_TOPIC = "venus.topic"  # the registry name (world, robot_cmd, ...)
META_NAMESPACE = "venus.namespace"  # the namespace the key was recorded in


class RecordError(Exception):
    """A recording that cannot start or go on: the message says why, for the user."""


@dataclass
class ChannelInfo:
    id: int
    key: str
    topic: Topic
    params: dict[str, str]
    count: int = 0


@dataclass
class WriterStats:
    messages: int = 0
    rejected: int = 0  # payloads that did not validate, or keys outside the registry
    per_topic: dict[str, int] = field(default_factory=dict)


class BagWriter:
    def __init__(self, path: str | os.PathLike, namespace: str, *, overwrite: bool = False,
                 compression: str = "zstd", chunk_size: int = DEFAULT_CHUNK_BYTES,
                 chunk_s: float = DEFAULT_CHUNK_S, metadata: dict[str, str] | None = None) -> None:
        if compression not in COMPRESSIONS:
            raise RecordError(f"unknown compression {compression!r}: choose {', '.join(COMPRESSIONS)}")
        self.path = Path(path)
        self.namespace = keys.check_namespace(namespace)
        self.chunk_s = chunk_s
        try:
            self._file = open(self.path, "wb" if overwrite else "xb")
        except FileExistsError:
            raise RecordError(f"{self.path} exists: choose another name or pass --overwrite") from None
        except OSError as exc:
            raise RecordError(f"cannot create {self.path}: {exc.strerror or exc}") from None
        self._mcap = Writer(self._file, chunk_size=chunk_size, compression=COMPRESSIONS[compression])
        self._channels: dict[str, ChannelInfo | None] = {}
        self._schemas: dict[type, int] = {}
        self._chunk_opened: float | None = None  # monotonic time of the open chunk's first message
        self._closed = False
        self._final_size = 0
        self.stats = WriterStats()
        self.compression = compression
        started = datetime.now(timezone.utc).isoformat(timespec="milliseconds")
        info = {"namespace": self.namespace, "started": started, "host": socket.gethostname(),
                "compression": compression}
        info.update(metadata or {})
        self._mcap.start(profile=PROFILE, library=LIBRARY)
        self._mcap.add_metadata(METADATA_NAME, info)

    # ------------------------------------------------------------------ channels

    def channel(self, key: str) -> ChannelInfo | None:
        """The channel of a key (registered on first sight), or None for a key outside the registry."""
        if key in self._channels:
            return self._channels[key]
        found = keys.resolve(self.namespace, key)
        info = None
        if found is not None and "*" not in found[1]:
            topic, _, params = found
            schema_id = self._schemas.get(topic.type)
            if schema_id is None:
                schema_id = self._mcap.register_schema(codec.schema_name(topic.type), codec.SCHEMA_ENCODING,
                                                       codec.viewer_schema_bytes(topic.type))
                self._schemas[topic.type] = schema_id
            meta = {META_TOPIC: topic.name, META_NAMESPACE: self.namespace, **params}
            cid = self._mcap.register_channel(key, codec.MESSAGE_ENCODING, schema_id, meta)
            info = ChannelInfo(cid, key, topic, params)
        self._channels[key] = info
        return info

    @property
    def channels(self) -> list[ChannelInfo]:
        return [c for c in self._channels.values() if c is not None]

    # ------------------------------------------------------------------ messages

    def write(self, key: str, log_time_ns: int, payload: bytes) -> bool:
        """One bus sample; False (and counted as rejected) if it is not a valid registry message."""
        ch = self.channel(key)
        if ch is None:
            self.stats.rejected += 1
            return False
        try:
            msg = wire.decode(payload, ch.topic.type)
        except wire.DecodeError:
            self.stats.rejected += 1
            return False
        self.write_message(ch, log_time_ns, msg)
        return True

    def write_message(self, ch: ChannelInfo, log_time_ns: int, msg) -> None:
        ch.count += 1
        self._mcap.add_message(ch.id, log_time=log_time_ns, data=codec.to_json(msg),
                               publish_time=msg.stamp_ns, sequence=ch.count)
        self.stats.messages += 1
        self.stats.per_topic[ch.topic.name] = self.stats.per_topic.get(ch.topic.name, 0) + 1
        if self._chunk_opened is None:
            self._chunk_opened = time.monotonic()

    def tick(self, now: float | None = None) -> None:
        """Close the open chunk if it has been open `chunk_s`, and hand the bytes to the OS."""
        now = time.monotonic() if now is None else now
        if self._chunk_opened is not None and now - self._chunk_opened >= self.chunk_s:
            self.close_chunk()
        self._file.flush()

    def close_chunk(self) -> None:
        # mcap 1.6's Writer closes a chunk by size only; closing it by time goes through the
        # Writer's own chunk finalisation (a private method of the pinned version: the kill test
        # in tests/record covers it)
        self._mcap._Writer__finalize_chunk()  # noqa: SLF001
        self._chunk_opened = None

    @property
    def size_bytes(self) -> int:
        return self._final_size if self._closed else self._file.tell()

    def close(self) -> None:
        """Write the summary and close the file (once)."""
        if self._closed:
            return
        self._final_size = self._file.tell()
        self._closed = True
        try:
            self._mcap.finish()
            self._file.flush()
            self._final_size = self._file.tell()
            os.fsync(self._file.fileno())
        finally:
            self._file.close()

    def abandon(self) -> None:
        """Close the file without a summary (after a write error): it stays readable up to its last chunk."""
        if self._closed:
            return
        self._final_size = self._file.tell()
        self._closed = True
        try:
            self._file.close()
        except OSError:
            pass  # the buffered tail could not be written either: the last whole chunk is what remains

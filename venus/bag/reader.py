"""Reading a recording: its channels, figures and messages, whole or cut short.

A file closed cleanly has a summary (statistics, chunk and message indexes) and is read through
mcap's SeekingReader. A file without one (the recorder was killed, or the disk filled) is read
record by record up to the last chunk that is whole; `Bag.complete` says which it was.
"""
from __future__ import annotations

import io
import os
import struct
from dataclasses import dataclass, field
from pathlib import Path
from typing import Iterator

from mcap.data_stream import ReadDataStream
from mcap.exceptions import McapError
from mcap.opcode import Opcode
from mcap.reader import SeekingReader
from mcap.records import Channel, Chunk, Header, Message, MessageIndex, Metadata, Schema
from mcap.stream_reader import breakup_chunk

from schemas import keys
from schemas.keys import Topic
from venus.bag import writer as w

MAGIC = b"\x89MCAP0\r\n"
_RECORD_HEAD = 9  # opcode (1 byte) and length (8 bytes)


class BagError(Exception):
    """A file that is not a readable recording: the message says why, for the user."""


@dataclass
class ChannelStats:
    channel: Channel
    schema_name: str
    topic: Topic | None  # the registry's topic, if the key is one of its keys
    params: dict[str, str]
    count: int = 0
    first_ns: int | None = None
    last_ns: int | None = None

    @property
    def rate_hz(self) -> float:
        if self.count < 2 or self.first_ns is None or self.last_ns is None or self.last_ns <= self.first_ns:
            return 0.0
        return (self.count - 1) / ((self.last_ns - self.first_ns) / 1e9)

    def see(self, log_time: int) -> None:
        self.count += 1
        self.first_ns = log_time if self.first_ns is None else min(self.first_ns, log_time)
        self.last_ns = log_time if self.last_ns is None else max(self.last_ns, log_time)


@dataclass
class Bag:
    path: Path
    size_bytes: int
    complete: bool
    library: str = ""
    profile: str = ""
    metadata: dict[str, str] = field(default_factory=dict)
    schemas: dict[int, Schema] = field(default_factory=dict)
    channels: dict[int, ChannelStats] = field(default_factory=dict)
    chunk_count: int = 0
    compression: set[str] = field(default_factory=set)
    message_count: int = 0
    start_ns: int | None = None
    end_ns: int | None = None
    truncated_bytes: int = 0  # bytes after the last whole record of a file cut short

    @property
    def namespace(self) -> str | None:
        if "namespace" in self.metadata:
            return self.metadata["namespace"]
        for c in self.channels.values():
            if w.META_NAMESPACE in c.channel.metadata:
                return c.channel.metadata[w.META_NAMESPACE]
        return None

    @property
    def duration_s(self) -> float:
        if self.start_ns is None or self.end_ns is None:
            return 0.0
        return (self.end_ns - self.start_ns) / 1e9

    def by_key(self) -> dict[str, ChannelStats]:
        return {c.channel.topic: c for c in self.channels.values()}

    # ------------------------------------------------------------------ messages

    def messages(self, keys_wanted: set[str] | None = None, start_ns: int | None = None,
                 end_ns: int | None = None) -> Iterator[tuple[ChannelStats, Message]]:
        """Messages in log-time order, optionally only some keys and from `start_ns` on."""
        if self.complete:
            with open(self.path, "rb") as f:
                reader = SeekingReader(f)
                for _schema, channel, message in reader.iter_messages(
                        topics=sorted(keys_wanted) if keys_wanted is not None else None,
                        start_time=start_ns, end_time=end_ns, log_time_order=True):
                    yield self.channels[channel.id], message
            return
        for batch in _scan_batches(self.path):
            batch.sort(key=lambda m: m.log_time)  # a chunk is in arrival order already
            for message in batch:
                ch = self.channels.get(message.channel_id)
                if ch is None or (keys_wanted is not None and ch.channel.topic not in keys_wanted):
                    continue
                if start_ns is not None and message.log_time < start_ns:
                    continue
                if end_ns is not None and message.log_time >= end_ns:
                    continue
                yield ch, message


def _channel_stats(channel: Channel, schemas: dict[int, Schema]) -> ChannelStats:
    schema = schemas.get(channel.schema_id)
    ns = channel.metadata.get(w.META_NAMESPACE)
    topic, params = None, {}
    if ns:
        try:
            found = keys.resolve(ns, channel.topic)
        except ValueError:
            found = None
        if found is not None:
            topic, _, params = found
    return ChannelStats(channel, schema.name if schema else "", topic, params)


# --------------------------------------------------------------------------- opening


def open_bag(path: str | os.PathLike) -> Bag:
    """The recording's header, metadata, channels and figures (messages are read on demand)."""
    path = Path(path)
    try:
        size = path.stat().st_size
        with open(path, "rb") as f:
            head = f.read(len(MAGIC))
            if head != MAGIC:
                raise BagError(f"{path} is not an MCAP file")
            tail = _tail(f, size)
    except FileNotFoundError:
        raise BagError(f"{path}: no such file") from None
    except IsADirectoryError:
        raise BagError(f"{path} is a directory, not an MCAP file") from None
    if tail:
        try:
            return _from_summary(path, size)
        except (McapError, struct.error, KeyError, ValueError):
            pass  # a summary that does not read: fall back to the records themselves
    return _from_scan(path, size)


def _tail(f, size: int) -> bool:
    """The file ends with a footer and the closing magic."""
    if size < len(MAGIC) * 2 + _RECORD_HEAD + 20:
        return False
    f.seek(size - len(MAGIC))
    if f.read(len(MAGIC)) != MAGIC:
        return False
    f.seek(size - len(MAGIC) - _RECORD_HEAD - 20)
    return f.read(1)[0] == Opcode.FOOTER


def _from_summary(path: Path, size: int) -> Bag:
    with open(path, "rb") as f:
        reader = SeekingReader(f)
        header = reader.get_header()
        summary = reader.get_summary()
        if summary is None or summary.statistics is None:
            raise McapError("no summary")
        bag = Bag(path, size, complete=True, library=header.library, profile=header.profile)
        for m in reader.iter_metadata():
            if m.name == w.METADATA_NAME:
                bag.metadata.update(m.metadata)
        bag.schemas = dict(summary.schemas)
        bag.channels = {cid: _channel_stats(c, bag.schemas) for cid, c in summary.channels.items()}
        stats = summary.statistics
        bag.message_count = stats.message_count
        bag.chunk_count = stats.chunk_count
        if stats.message_count:
            bag.start_ns, bag.end_ns = stats.message_start_time, stats.message_end_time
        for ci in summary.chunk_indexes:
            bag.compression.add(ci.compression or "none")
            for cid, offset in ci.message_index_offsets.items():
                f.seek(offset)
                stream = ReadDataStream(f)
                if stream.read1() != Opcode.MESSAGE_INDEX:
                    raise McapError("bad message index offset")
                stream.read8()
                index = MessageIndex.read(stream)
                ch = bag.channels[cid]
                if index.records:
                    times = [t for t, _ in index.records]
                    ch.count += len(times)
                    lo, hi = min(times), max(times)
                    ch.first_ns = lo if ch.first_ns is None else min(ch.first_ns, lo)
                    ch.last_ns = hi if ch.last_ns is None else max(ch.last_ns, hi)
        return bag


def _records(path: Path) -> Iterator[tuple[int, bytes, int]]:
    """(opcode, body, end offset) of each whole top-level record, stopping where the file is cut."""
    size = path.stat().st_size
    with open(path, "rb") as f:
        if f.read(len(MAGIC)) != MAGIC:
            raise BagError(f"{path} is not an MCAP file")
        pos = len(MAGIC)
        while pos + _RECORD_HEAD <= size:
            opcode, length = struct.unpack("<BQ", f.read(_RECORD_HEAD))
            if pos + _RECORD_HEAD + length > size:
                return
            body = f.read(length)
            pos += _RECORD_HEAD + length
            yield opcode, body, pos
            if opcode == Opcode.FOOTER:
                return


def _chunk_records(body: bytes) -> tuple[Chunk, list] | None:
    try:
        chunk = Chunk.read(ReadDataStream(io.BytesIO(body)))
        return chunk, breakup_chunk(chunk, validate_crc=True)
    except Exception:  # a chunk the disk or a kill spoilt: what follows it cannot be trusted
        return None


def _scan_batches(path: Path) -> Iterator[list[Message]]:
    for opcode, body, _ in _records(path):
        if opcode == Opcode.CHUNK:
            found = _chunk_records(body)
            if found is None:
                return
            yield [r for r in found[1] if isinstance(r, Message)]
        elif opcode == Opcode.MESSAGE:
            yield [Message.read(ReadDataStream(io.BytesIO(body)), len(body))]
        elif opcode == Opcode.DATA_END:
            return


def _from_scan(path: Path, size: int) -> Bag:
    bag = Bag(path, size, complete=False)
    channels: dict[int, Channel] = {}
    last_end = len(MAGIC)

    def take(record) -> None:
        if isinstance(record, Schema):
            bag.schemas[record.id] = record
        elif isinstance(record, Channel):
            channels[record.id] = record
            bag.channels[record.id] = _channel_stats(record, bag.schemas)
        elif isinstance(record, Message):
            ch = bag.channels.get(record.channel_id)
            if ch is not None:
                ch.see(record.log_time)
                bag.message_count += 1
                bag.start_ns = record.log_time if bag.start_ns is None else min(bag.start_ns, record.log_time)
                bag.end_ns = record.log_time if bag.end_ns is None else max(bag.end_ns, record.log_time)

    for opcode, body, end in _records(path):
        stream = ReadDataStream(io.BytesIO(body))
        if opcode == Opcode.HEADER:
            header = Header.read(stream)
            bag.library, bag.profile = header.library, header.profile
        elif opcode == Opcode.METADATA:
            m = Metadata.read(stream)
            if m.name == w.METADATA_NAME:
                bag.metadata.update(m.metadata)
        elif opcode == Opcode.SCHEMA:
            take(Schema.read(stream))
        elif opcode == Opcode.CHANNEL:
            take(Channel.read(stream))
        elif opcode == Opcode.MESSAGE:
            take(Message.read(stream, len(body)))
        elif opcode == Opcode.CHUNK:
            found = _chunk_records(body)
            if found is None:
                break
            chunk, records = found
            bag.chunk_count += 1
            bag.compression.add(chunk.compression or "none")
            for r in records:
                take(r)
        elif opcode in (Opcode.DATA_END, Opcode.FOOTER):
            last_end = end
            break
        last_end = end
    bag.truncated_bytes = size - last_end
    return bag

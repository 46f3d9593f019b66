"""`venus info FILE.mcap`: what a recording holds, as `ros2 bag info` and `mcap info` print it."""
from __future__ import annotations

import argparse
import json
import sys
from datetime import datetime, timezone

from schemas import codec as wire
from schemas import keys
from schemas.messages import Referee
from venus.bag import codec
from venus.bag.reader import Bag, BagError, open_bag


def add_parser(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("info", help="topics, types, counts, rates and duration of a recording")
    p.add_argument("file", help="an MCAP file")
    p.add_argument("--json", action="store_true", help="print the figures as one JSON object")
    p.set_defaults(func=cmd_info)


def last_referee(bag: Bag) -> Referee | None:
    """The recording's last referee message (score, phase, match time), if it has one."""
    ref_keys = {c.channel.topic for c in bag.channels.values() if c.topic is keys.REFEREE}
    if not ref_keys or bag.end_ns is None:
        return None
    last = None
    # the last second or so holds it in a live recording; fall back to the whole file
    for start in (bag.end_ns - 2_000_000_000, None):
        for _, message in bag.messages(ref_keys, start_ns=start):
            last = message
        if last is not None:
            break
    if last is None:
        return None
    try:
        return codec.from_json(last.data, Referee)
    except wire.DecodeError:
        return None


def figures(bag: Bag) -> dict:
    """Everything `venus info` prints, as plain data."""
    ref = last_referee(bag)
    return {
        "file": str(bag.path),
        "size_bytes": bag.size_bytes,
        "complete": bag.complete,
        "truncated_bytes": bag.truncated_bytes,
        "library": bag.library,
        "namespace": bag.namespace,
        "compression": sorted(bag.compression),
        "chunks": bag.chunk_count,
        "messages": bag.message_count,
        "start_ns": bag.start_ns,
        "end_ns": bag.end_ns,
        "duration_s": bag.duration_s,
        "metadata": bag.metadata,
        "match": None if ref is None else {"phase": ref.phase, "match_time_s": ref.match_time_s,
                                            "score_yellow": ref.score_yellow, "score_blue": ref.score_blue},
        "topics": [{"key": c.channel.topic, "topic": c.topic.name if c.topic else None, "type": c.schema_name,
                    "encoding": c.channel.message_encoding, "count": c.count, "rate_hz": round(c.rate_hz, 3),
                    "first_ns": c.first_ns, "last_ns": c.last_ns}
                   for c in sorted(bag.channels.values(), key=lambda c: c.channel.topic)],
    }


def _when(ns: int | None) -> str:
    if ns is None:
        return "-"
    t = datetime.fromtimestamp(ns / 1e9, tz=timezone.utc)
    return f"{t:%Y-%m-%d %H:%M:%S}.{t.microsecond // 1000:03d} UTC ({ns / 1e9:.3f})"


def _size(n: int) -> str:
    for unit in ("B", "KiB", "MiB", "GiB"):
        if n < 1024 or unit == "GiB":
            return f"{n:.1f} {unit}" if unit != "B" else f"{n} B"
        n /= 1024
    return f"{n} B"


def render(f: dict) -> str:
    state = "complete (summary and indexes)" if f["complete"] else (
        f"INCOMPLETE: no summary, the recording was cut short; read up to its last whole chunk"
        f" ({f['truncated_bytes']} bytes after it)")
    rows = [
        ("Files", f["file"]),
        ("Bag size", _size(f["size_bytes"])),
        ("Storage", f"mcap, {f['chunks']} chunks ({', '.join(f['compression']) or 'none'}), {f['library'] or '?'}"),
        ("State", state),
        ("Namespace", f["namespace"] or "?"),
        ("Duration", f"{f['duration_s']:.3f} s"),
        ("Start", _when(f["start_ns"])),
        ("End", _when(f["end_ns"])),
        ("Messages", str(f["messages"])),
    ]
    m = f["match"]
    if m is not None:
        mins, secs = divmod(m["match_time_s"], 60)
        rows.append(("Match", f"yellow {m['score_yellow']} - {m['score_blue']} blue, {m['phase']}, "
                              f"match time {int(mins):02d}:{secs:04.1f} (last referee message)"))
    out = [f"{k + ':':<19}{v}" for k, v in rows]
    topics = f["topics"]
    out.append(f"{'Topics:':<19}{len(topics)}")
    if topics:
        w_key = max(len(t["key"]) for t in topics)
        w_type = max(len(t["type"]) for t in topics)
        out.append(f"  {'key':<{w_key}}  {'type':<{w_type}}  {'count':>8}  {'rate':>9}  encoding")
        for t in topics:
            out.append(f"  {t['key']:<{w_key}}  {t['type']:<{w_type}}  {t['count']:>8}  "
                       f"{t['rate_hz']:>6.1f} Hz  {t['encoding']}")
    return "\n".join(out)


def cmd_info(args: argparse.Namespace) -> int:
    try:
        bag = open_bag(args.file)
    except BagError as exc:
        print(f"venus info: {exc}", file=sys.stderr)
        return 1
    f = figures(bag)
    print(json.dumps(f) if args.json else render(f))
    return 0

"""BagWriter without Zenoh: what it refuses, its chunks closed by time, the file's records."""
from __future__ import annotations

import json
import time

import pytest
from mcap.reader import make_reader

from schemas import codec as wire
from schemas import keys
from schemas.messages import WorldState
from venus.bag import codec
from venus.bag.reader import open_bag
from venus.bag.writer import BagWriter, RecordError

NS = "venus/writertest"


def test_refuses_what_is_not_a_registry_message_and_keeps_the_rest(tmp_path):
    w = BagWriter(tmp_path / "a.mcap", NS)
    world = keys.WORLD.key(NS)
    assert w.write(world, 10, wire.encode(WorldState(stamp_ns=5, frame_seq=1)))
    assert not w.write(world, 11, b"\xc1 not msgpack")
    assert not w.write(world, 12, wire.encode({"frame_seq": 2}))  # no stamp_ns: refused on the wire
    assert not w.write(f"{NS}/not/a/topic", 13, b"")
    assert w.write(world, 14, wire.encode(WorldState(stamp_ns=6, frame_seq=3)))
    w.close()
    assert (w.stats.messages, w.stats.rejected) == (2, 3)
    with open(tmp_path / "a.mcap", "rb") as f:
        reader = make_reader(f)
        got = [(c.topic, m.log_time, m.publish_time, m.sequence, json.loads(m.data)["frame_seq"])
               for _, c, m in reader.iter_messages()]
        (channel,) = reader.get_summary().channels.values()
    assert got == [(world, 10, 5, 1, 1), (world, 14, 6, 2, 3)]
    assert channel.metadata == {"venus.topic": "world", "venus.namespace": NS}


def test_chunks_close_by_time_so_a_cut_file_loses_little(tmp_path):
    path = tmp_path / "b.mcap"
    w = BagWriter(path, NS, chunk_s=0.5)
    key = keys.ROBOT_STATUS.key(NS, robot="blue-pink")
    t0 = time.monotonic()
    for i in range(30):
        w.write(key, 1000 + i, wire.encode(keys.ROBOT_STATUS.type(stamp_ns=1 + i, robot="blue-pink")))
        w.tick(now=t0 + i * 0.1)  # 3 s of messages, 10 a second
    size = w.size_bytes
    cut = path.read_bytes()[:size]  # what the disk held before close(): the recorder killed here
    w.close()
    (tmp_path / "cut.mcap").write_bytes(cut)
    bag = open_bag(tmp_path / "cut.mcap")
    assert not bag.complete and bag.chunk_count >= 5
    assert bag.message_count >= 25  # all but the open chunk's last half second
    whole = open_bag(path)
    assert whole.complete and whole.message_count == 30
    assert whole.by_key()[key].rate_hz == pytest.approx(1e9 / 1)  # log times 1 ns apart here


def test_an_existing_file_is_kept_unless_overwrite(tmp_path):
    path = tmp_path / "c.mcap"
    path.write_bytes(b"precious")
    with pytest.raises(RecordError, match="--overwrite"):
        BagWriter(path, NS)
    assert path.read_bytes() == b"precious"
    BagWriter(path, NS, overwrite=True).close()
    assert open_bag(path).complete
    with pytest.raises(RecordError, match="compression"):
        BagWriter(tmp_path / "d.mcap", NS, compression="brotli")

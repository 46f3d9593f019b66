"""The rate-limited log every service uses for bad input."""
from __future__ import annotations

import logging

from venus import logs


def test_one_line_per_key_per_interval_and_the_held_back_count(caplog, monkeypatch):
    clock = [100.0]
    monkeypatch.setattr(logs.time, "monotonic", lambda: clock[0])
    log = logs.RateLimitedLog(logging.getLogger("t"), interval_s=5.0)
    with caplog.at_level(logging.WARNING):
        assert log.warning("k1", "bad %s", 1)
        assert not log.warning("k1", "bad %s", 2)
        assert not log.warning("k1", "bad %s", 3)
        assert log.warning("k2", "other")  # another key is not held back
        clock[0] += 5.1
        assert log.warning("k1", "bad %s", 4)
    lines = [r.getMessage() for r in caplog.records]
    assert lines == ["bad 1", "other", "bad 4 (2 more like it in the last 5 s)"]

"""Logging set-up and rate-limited warnings, shared by every service."""
from __future__ import annotations

import logging
import os
import sys
import threading
import time


def setup_logging(level: str | None = None) -> None:
    """One line per record on stderr: time, level, logger name, message."""
    level = (level or os.environ.get("VENUS_LOG", "INFO")).upper()
    root = logging.getLogger()
    if not root.handlers:
        handler = logging.StreamHandler(sys.stderr)
        handler.setFormatter(logging.Formatter("%(asctime)s %(levelname).1s %(name)s: %(message)s", "%H:%M:%S"))
        root.addHandler(handler)
    root.setLevel(level)


class RateLimitedLog:
    """Log a message at most once per `interval_s` for each key; says how many were held back.

    Bad input arrives at the rate of its sender: logging every instance would bury the log and
    slow the service, logging none would hide it.
    """

    def __init__(self, logger: logging.Logger, interval_s: float = 5.0) -> None:
        self._logger = logger
        self._interval = interval_s
        self._last: dict[str, float] = {}
        self._held: dict[str, int] = {}
        self._lock = threading.Lock()

    def warning(self, key: str, msg: str, *args: object) -> bool:
        """Returns True if this call was logged."""
        now = time.monotonic()
        with self._lock:
            last = self._last.get(key)
            if last is not None and now - last < self._interval:
                self._held[key] = self._held.get(key, 0) + 1
                return False
            held = self._held.pop(key, 0)
            self._last[key] = now
        if held:
            msg = f"{msg} ({held} more like it in the last {self._interval:g} s)"
        self._logger.warning(msg, *args)
        return True

"""The match across a restart of the simulator: the referee's state kept in a file per namespace.

The launcher restarts a simulator that dies; the score, the match clock and who kicks off must
not go back to 0-0 with it. The simulator writes its referee's state (referee.Referee.state) to
`<state dir>/referee.json` (default /tmp/venus-sim/<namespace>/, beside the boards' ports) at
every change of phase or score and once a second, atomically (write, then rename), and a new
simulator in the same namespace takes the match back up from it (Referee.take_up) when it is
recent (`RESUME_WITHIN_S`) and neither finished nor before its start.

Why a file, not the last Referee on the bus: nothing on the bus keeps a sample once its publisher
is gone (there is no storage in a Venus deployment), and a simulator restarted with no other
process running would still start from 0-0; the file needs nothing else, survives a crash (it
is never half-written), and is per namespace, so two deployments side by side keep their own
matches. `--new-match` (or a reset / start order) begins afresh.
"""
from __future__ import annotations

import json
import logging
import os
import time
from pathlib import Path

log = logging.getLogger("venus.sim.match")

FILE_NAME = "referee.json"
RESUME_WITHIN_S = 120.0  # an older saved match is not taken up (a restart is seconds, not minutes)
SAVE_EVERY_S = 1.0  # the clock is saved this often; changes of phase or score at once


def default_dir(namespace: str) -> Path:
    return Path("/tmp/venus-sim") / namespace.replace("/", "-")


class MatchStore:
    def __init__(self, folder: str | Path) -> None:
        self.path = Path(folder) / FILE_NAME
        self._next = 0.0
        self._last_key: tuple | None = None

    def load(self, now_wall: float | None = None, within_s: float = RESUME_WITHIN_S) -> dict | None:
        """The saved referee state, if there is one recent enough; None otherwise (and why is logged)."""
        now_wall = time.time() if now_wall is None else now_wall
        try:
            data = json.loads(self.path.read_text())
            saved = float(data["saved_unix_s"])
            state = dict(data["referee"])
        except FileNotFoundError:
            return None
        except (OSError, ValueError, KeyError, TypeError) as exc:
            log.warning("match state %s unreadable (%r): starting afresh", self.path, exc)
            return None
        age = now_wall - saved
        if not 0 <= age <= within_s:
            log.info("match state %s is %.0f s old: starting afresh", self.path, age)
            return None
        return state

    def save(self, state: dict, now_wall: float | None = None) -> None:
        now_wall = time.time() if now_wall is None else now_wall
        tmp = self.path.with_suffix(".tmp")
        try:
            self.path.parent.mkdir(parents=True, exist_ok=True)
            tmp.write_text(json.dumps({"saved_unix_s": now_wall, "referee": state}))
            os.replace(tmp, self.path)
        except OSError as exc:
            log.warning("match state %s not saved: %r", self.path, exc)

    def keep(self, state: dict, now: float) -> bool:
        """Save when the phase, score or kick-off changed, else once every SAVE_EVERY_S (`now`
        monotonic); returns whether it saved."""
        key = tuple(state.get(k) for k in ("phase", "score_yellow", "score_blue", "kickoff_team", "resumes"))
        if key == self._last_key and now < self._next:
            return False
        self._last_key, self._next = key, now + SAVE_EVERY_S
        self.save(state)
        return True

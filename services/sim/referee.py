"""The referee: goals, score, match time and the phase of play, in simulated time.

Phases (schemas.messages.Referee): pre_game -> kickoff -> play -> goal -> kickoff -> ... -> ended;
`paused` stops the clock. After a goal the team that conceded kicks off. The caller (engine.py)
places the ball and robots when `update` reports "kickoff". `state()` / `take_up()` carry a match
across a restart of the simulator (services/sim/matchstate.py keeps it per namespace).

Lack of progress (as a lab's human referee calls it, after RoboCup Junior Soccer's rule): when
the ball has stayed within PROGRESS_M of one place for NO_PROGRESS_S of play (pinned between
robots, stuck on a wall, or resting where the camera does not see it and no strategy can find
it), `update` reports "no_progress" and the caller moves the ball to the nearest unoccupied
neutral spot (engine.py); play goes on and the clock keeps running.
"""
from __future__ import annotations

from dataclasses import dataclass

from schemas.messages import Pitch, Referee as RefereeMsg

MATCH_S = 600.0  # ten minutes: about what one battery pack lasted
GOAL_PAUSE_S = 2.0  # the ball sits in the net this long before the kick-off
KICKOFF_S = 1.0  # robots stand at their kick-off places this long before play
NO_PROGRESS_S = 10.0  # the ball this long within PROGRESS_M of one place in play: lack of progress
PROGRESS_M = 0.10


@dataclass
class Referee:
    match_s: float = MATCH_S
    goal_pause_s: float = GOAL_PAUSE_S
    kickoff_s: float = KICKOFF_S
    left_team: str = "yellow"  # the team defending the left goal (x < 0)
    phase: str = "pre_game"
    score_yellow: int = 0
    score_blue: int = 0
    match_time_s: float = 0.0
    kickoff_team: str = "yellow"
    last_goal_team: str | None = None
    resumes: int = 0  # times this match was taken back up by a restarted simulator
    no_progress_s: float = NO_PROGRESS_S
    no_progress_calls: int = 0  # lack of progress called in this match
    _phase_s: float = 0.0
    _still_at: tuple[float, float] | None = None  # where the ball has stayed, and for how long
    _still_s: float = 0.0
    _before_pause: str = "play"

    @property
    def right_team(self) -> str:
        return "blue" if self.left_team == "yellow" else "yellow"

    def defending(self, team: str) -> str:
        """'left' or 'right': the goal `team` defends."""
        return "left" if team == self.left_team else "right"

    def start(self, kickoff_team: str | None = None) -> str:
        """Start (or restart) the match from a kick-off; returns the event 'kickoff'."""
        self.score_yellow = self.score_blue = 0
        self.match_time_s = 0.0
        self.last_goal_team = None
        self.resumes = 0
        self.kickoff_team = kickoff_team or self.kickoff_team
        self._enter("kickoff")
        return "kickoff"

    def kickoff(self, team: str | None = None) -> str:
        self.kickoff_team = team or self.kickoff_team
        self._enter("kickoff")
        return "kickoff"

    def pause(self) -> None:
        if self.phase not in ("paused", "ended"):
            self._before_pause = self.phase
            self.phase = "paused"

    def resume(self) -> None:
        if self.phase == "paused":
            self.phase = self._before_pause

    def _enter(self, phase: str) -> None:
        self.phase = phase
        self._phase_s = 0.0
        self._still_at, self._still_s = None, 0.0

    def update(self, dt: float, ball_in_goal: str | None, ball_xy: tuple[float, float] | None = None) -> str | None:
        """Advance the clock by dt; `ball_in_goal` is 'left', 'right' or None; `ball_xy` the
        ball's position [m] (without it, lack of progress is never called).

        Returns the event of this step: 'goal', 'kickoff', 'play', 'ended', 'no_progress' or None."""
        if self.phase in ("pre_game", "paused", "ended"):
            return None
        self._phase_s += dt
        if self.phase in ("play", "kickoff"):
            self.match_time_s = min(self.match_s, self.match_time_s + dt)
            if self.match_time_s >= self.match_s:
                self._enter("ended")
                return "ended"
        if self.phase == "kickoff" and self._phase_s >= self.kickoff_s:
            self._enter("play")
            return "play"
        if self.phase in ("play", "kickoff") and ball_in_goal is not None:
            scorer = self.right_team if ball_in_goal == "left" else self.left_team
            if scorer == "yellow":
                self.score_yellow += 1
            else:
                self.score_blue += 1
            self.last_goal_team = scorer
            self.kickoff_team = "blue" if scorer == "yellow" else "yellow"
            self._enter("goal")
            return "goal"
        if self.phase == "goal" and self._phase_s >= self.goal_pause_s:
            self._enter("kickoff")
            return "kickoff"
        if self.phase == "play" and ball_xy is not None:
            return self._progress(dt, ball_xy)
        return None

    def _progress(self, dt: float, ball_xy: tuple[float, float]) -> str | None:
        at = self._still_at
        if at is None or (ball_xy[0] - at[0]) ** 2 + (ball_xy[1] - at[1]) ** 2 > PROGRESS_M ** 2:
            self._still_at, self._still_s = (float(ball_xy[0]), float(ball_xy[1])), 0.0
            return None
        self._still_s += dt
        if self._still_s < self.no_progress_s:
            return None
        self._still_at, self._still_s = None, 0.0
        self.no_progress_calls += 1
        return "no_progress"

    # ------------------------------------------------------------------ surviving a restart

    KEPT = ("match_s", "left_team", "phase", "score_yellow", "score_blue", "match_time_s", "kickoff_team",
            "last_goal_team", "resumes")

    def state(self) -> dict:
        """What a restarted simulator needs to take the match back up (services/sim/matchstate.py)."""
        out = {k: getattr(self, k) for k in self.KEPT}
        out["before_pause"] = self._before_pause
        return out

    def take_up(self, state: dict) -> bool:
        """Take a match back up from `state()` of a simulator that stopped: score, clock and who
        kicks off as they were; play goes on from a kick-off (the ball and robots were lost with
        the old process), a paused match stays paused. A match that had not started or had ended,
        or was for another match length or side, is not taken up. Returns whether it was."""
        if state.get("phase") in (None, "pre_game", "ended") or state.get("match_s") != self.match_s \
                or state.get("left_team") != self.left_team:
            return False
        self.score_yellow, self.score_blue = int(state["score_yellow"]), int(state["score_blue"])
        self.match_time_s = min(float(state["match_time_s"]), self.match_s)
        self.kickoff_team = state["kickoff_team"]
        self.last_goal_team = state.get("last_goal_team")
        self.resumes = int(state.get("resumes", 0)) + 1
        if state["phase"] == "paused":
            self.phase, self._before_pause = "paused", "kickoff"
        else:
            self._enter("kickoff")
        return True

    @property
    def remaining_s(self) -> float:
        return max(0.0, self.match_s - self.match_time_s)

    def attacks(self, team: str) -> str:
        """'left' or 'right': the goal `team` scores in (the other end from the one it defends)."""
        return "right" if self.defending(team) == "left" else "left"

    def message(self, stamp_ns: int = 0, pitch: Pitch | None = None) -> RefereeMsg:
        """The Referee message; `pitch` is the geometry it carries (a Pitch of zeros if not given)."""
        return RefereeMsg(stamp_ns=stamp_ns, phase=self.phase, score_yellow=self.score_yellow,
                          score_blue=self.score_blue, match_time_s=self.match_time_s,
                          remaining_s=self.remaining_s, kickoff_team=self.kickoff_team,
                          last_goal_team=self.last_goal_team, yellow_attacks=self.attacks("yellow"),
                          blue_attacks=self.attacks("blue"), pitch=pitch or Pitch(), resumes=self.resumes)

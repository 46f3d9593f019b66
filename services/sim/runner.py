"""Pacing: the simulation stepped against the wall clock (real time, or `speed` times faster),
with the boards' side channels serviced around every physics step."""
from __future__ import annotations

import time
from collections import deque
from typing import Callable

from services.sim.engine import Simulation

MAX_CATCH_UP_S = 0.1  # when the host falls further behind than this, drop the lag


class Runner:
    def __init__(self, sim: Simulation, boards=None, speed: float = 1.0) -> None:
        self.sim = sim
        self.boards = boards
        self.speed = speed
        self.steps = 0
        self.dropped_s = 0.0  # wall time given up because the host could not keep up
        self._wall0 = time.monotonic()
        self._sim0 = sim.time_s
        self.events: deque[tuple[float, str]] = deque(maxlen=256)  # the latest referee events

    def rebase(self) -> None:
        self._wall0, self._sim0 = time.monotonic(), self.sim.time_s

    def step(self) -> None:
        if self.boards is not None:
            self.boards.before_step()
        ev = self.sim.step()
        if ev:
            self.events.append((self.sim.time_s, ev))
        if self.boards is not None:
            self.boards.after_step()
        self.steps += 1

    def due_s(self) -> float:
        """Simulated seconds the simulation is behind the (scaled) wall clock."""
        return self._sim0 + (time.monotonic() - self._wall0) * self.speed - self.sim.time_s

    def tick(self, idle: Callable[[float], None] | None = None) -> int:
        """Step until caught up with the wall clock, then wait (via `idle(seconds)` or sleep) for
        the next step to fall due. Returns the number of steps taken."""
        dt = self.sim.config.dt
        behind = self.due_s()
        if behind > MAX_CATCH_UP_S * self.speed:
            self.dropped_s += behind - dt
            self._sim0 += -(behind - dt)
            behind = dt
        n = 0
        while behind >= dt:
            self.step()
            n += 1
            behind -= dt
        wait = (dt - behind) / self.speed
        (idle or time.sleep)(max(0.0, wait))
        return n

    def run_for(self, wall_s: float, each: Callable[[Simulation], None] | None = None) -> None:
        """Run paced for `wall_s` of wall time, calling `each(sim)` after every tick."""
        end = time.monotonic() + wall_s
        while time.monotonic() < end:
            self.tick()
            if each is not None:
                each(self.sim)

"""One simulated robot driven by the real gateway core, link and serial driver through its real
firmware (the host build or the AVR image in simavr) behind a pty, in one thread of one process.

No Zenoh (the bus is tested elsewhere): commands go straight to `Gateway.offer` with their wall
clock, as the shell hands them in. Each turn of the loop steps the physics when due
(services.sim.runner.Runner, at real time: the firmware's clock is the wall's) and pumps the
serial driver (which steps the gateway core) while it waits for the next step.

    rig = SimRig("host")
    rig.wait_link()
    rig.command(speed=0.3)            # one MotionCommand from source "strategy", the next seq
    rig.run(0.5, every=rig.repeat)    # wall seconds; `every` is called each turn
    rig.robot.x, rig.gw.status()
    rig.close()
"""
from __future__ import annotations

import tempfile
import time
from pathlib import Path
from typing import Callable

import msgspec

from schemas.messages import MotionCommand, now_ns
from services.arduino_gateway.core import Arrival, Gateway
from services.arduino_gateway.link import Link
from services.arduino_gateway.primitives import Calibration
from services.arduino_gateway.serial_link import SerialDriver
from services.sim.boards import Boards, BoardSpec
from services.sim.engine import ROBOT_IDS, SimConfig, Simulation
from services.sim.runner import MAX_CATCH_UP_S, Runner

RID = ROBOT_IDS[0]
TICK_S = 0.001  # the serial driver's longest wait for a byte


class SimRig:
    def __init__(self, kind: str = "host", seed: int = 1, pose=(-0.3, -0.2, 0.0), cal: Calibration | None = None,
                 config: SimConfig | None = None) -> None:
        self.sim = Simulation(config or SimConfig(seed=seed))
        for rid in self.sim.robot_ids:
            if rid != RID:
                self.sim.lift(rid)
        self.sim.place_ball(1.2, 0.9)
        self.sim.place_robot(RID, *pose)
        self._dir = tempfile.TemporaryDirectory(prefix="venus-simrig-")
        self.boards = Boards(self.sim, BoardSpec(kind=kind), link_dir=self._dir.name)
        self.boards.boards = {RID: self.boards.boards[RID]}
        self.boards.start()
        self.link = Link(firmware="venus")
        self.gw = Gateway(RID, cal or Calibration.for_robot(RID)[0], self.link)
        self.driver = SerialDriver(self.link, str(Path(self._dir.name) / RID), tick=self.gw.step, tick_s=TICK_S)
        self.runner = Runner(self.sim, self.boards)
        self.seq = 0
        self.last: MotionCommand | None = None
        self.behind_s = 0.0  # the most the physics was behind the wall clock (a loaded host)

    @property
    def robot(self):
        return self.sim.robot(RID)

    def _pump(self, wait_s: float) -> None:
        deadline = time.monotonic() + wait_s
        while True:
            self.driver.turn()
            if time.monotonic() >= deadline:
                return

    def run(self, wall_s: float, every: Callable[[], object] | None = None,
            until: Callable[[], bool] | None = None) -> bool:
        """Run for `wall_s` (or until `until()` holds: returns whether it did). The serial side
        is pumped between every two physics steps, also while the physics catches up with the
        wall clock on a loaded host, so a line is never held back for a burst of steps."""
        end = time.monotonic() + wall_s
        dt = self.sim.config.dt
        while time.monotonic() < end:
            behind = self.runner.due_s()
            if behind > MAX_CATCH_UP_S:  # as Runner.tick: give up what cannot be caught up
                self.runner.dropped_s += behind - dt
                self.runner._sim0 -= behind - dt
                behind = dt
            self.behind_s = max(self.behind_s, behind)
            if behind >= dt:
                self.runner.step()
                self.driver.tick_s = 0.0  # a turn that does not wait
                self.driver.turn()
                self.driver.tick_s = TICK_S
            else:
                self._pump(dt - behind)
                continue
            if every is not None:
                every()
            if until is not None and until():
                return True
        return until is None

    def wait_link(self, timeout_s: float = 10.0) -> None:
        assert self.run(timeout_s, until=lambda: self.link.up), "the link did not come up"
        self.runner.rebase()

    def command(self, source: str = "strategy", **kw) -> MotionCommand:
        """Offer one MotionCommand (the next seq unless given), stamped now."""
        if "seq" not in kw:
            self.seq += 1
            kw["seq"] = self.seq
        cmd = MotionCommand(source=source, stamp_ns=now_ns(), **kw)
        why = self.gw.offer(cmd, time.monotonic(), Arrival(time.time_ns()))
        assert why is None, why
        self.last = cmd
        return cmd

    def repeat(self) -> None:
        """Send the last command again, freshly stamped (same seq), at most at 30 Hz."""
        now = time.monotonic()
        if self.last is not None and now - getattr(self, "_sent", 0.0) >= 1 / 30:
            self._sent = now
            cmd = msgspec.structs.replace(self.last, stamp_ns=now_ns())
            self.gw.offer(cmd, now, Arrival(time.time_ns()))

    def close(self) -> None:
        self.driver.close(time.monotonic(), "test over")
        self.boards.stop()
        self._dir.cleanup()

"""Rigid-body physics of the pitch: four holonomic robots, the ball, walls, goals, grabbers.

Units: metres, seconds, radians, in the pitch frame (field.py). Plain Python floats: with five
bodies, scalar maths beats numpy's per-call overhead by a wide margin.

- A robot is a square chassis (ROBOT_SIZE across) moved kinematically by its wheels (motors.py);
  walls and other robots push it back: robots collide as equal discs (each overlap split evenly,
  so a pushing pair keeps its common momentum), walls hold the square's extent, solved over
  passes until nothing overlaps (a pile against a wall included).
- The ball rolls with constant rolling-friction deceleration, bounces off walls (restitution
  BALL_WALL_E) and off robots (BALL_ROBOT_E, relative to the robot's surface velocity); robots
  are far heavier than the ball, so a free ball never moves a robot, but a pinned one (against
  a wall or between robots) stops the robot driving into it. If that robot cannot give way
  either (a wall or a pile behind it), the ball is squeezed out of it and the robots on its
  other side give way instead: the ball is never left inside a robot, even crushed into a corner.
- A squeezed ball (touching two bodies in one step: two robots, a robot and a wall) does not
  bounce between them: from its second body on a step's contacts are inelastic (the ball takes
  the surface's normal speed), and it leaves no faster than the fastest surface that squeezed
  it. (Bouncing elastically between two closing surfaces 5 ms apart, a ball pinched between
  two robots at full power once gained ~0.1 m/s a step and shot out at 3-4 m/s.)
- The grabber (motor 4) sits at the front. Closed, its arms are a solid box in front of the
  chassis; open, the ball can reach the chassis's front face. Closing with the ball's centre in
  the mouth holds the ball (where it was caught, drawn in to HOLD_X; a robot that runs into a
  held ball shares the push with its holder, a wall stops the holder); opening releases it with the velocity of the point where it sat
  (so opening while spinning is the spin kick).
- A lifted robot takes no part in anything until it is put back.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field as dc_field

from services.sim.field import Field
from services.sim.motors import WHEEL_BASE_M, WHEEL_DIRS, Drive

ROBOT_SIZE = 0.20  # chassis side [m]
ROBOT_HALF = ROBOT_SIZE / 2
ROBOT_RADIUS = 0.11  # disc used for robot-robot contact [m]
ROBOT_CORNER = ROBOT_HALF * math.sqrt(2)  # centre to a chassis corner [m]
ROBOT_HEIGHT = 0.16  # plate height above the pitch, for the camera [m]
BALL_RADIUS = 0.025
BALL_MASS = 0.045  # [kg]
BALL_FRICTION = 0.35  # rolling-friction deceleration on carpet [m/s^2]
BALL_WALL_E = 0.6
NET_E = 0.05  # the goal's net
BALL_ROBOT_E = 0.35
BALL_MAX_SPEED = 6.0
ARM_LENGTH = 0.07  # grabber arms reach this far in front of the chassis [m]
MOUTH_HALF = 0.045  # half the inner width between the closed arms [m]
GRAB_CLOSED = 0.35  # grabber position (0 closed .. 1 open) below which it holds / blocks
HOLD_X = ROBOT_HALF + BALL_RADIUS + 0.008  # where a held ball sits, robot frame [m]
KICK_BOOST = 1.3  # the claw's push on release, on top of the point velocity
HOLD_RATE = 0.5  # how fast closed arms draw a caught ball in to HOLD_X [m/s]
CONTACT_PASSES = 32  # robot contact solving: passes at most per step
CONTACT_SLOP = 3e-4  # overlap left unsolved [m]
BALL_GIVES_WAY_PASS = 3  # from this pass on, a pinned ball a robot cannot leave is squeezed out of it
CONTACT_SOR = 1.6  # passes after the first push an overlapping pair apart by this much more (over-relaxation)
BALL_REACH = ROBOT_HALF + BALL_RADIUS + ARM_LENGTH  # a touching ball's centre: within this on both axes of the robot [m]
CHASSIS_BOX = (-ROBOT_HALF, ROBOT_HALF, -ROBOT_HALF, ROBOT_HALF)  # solid parts, robot frame: x0, x1, y0, y1 [m]
GRABBER_BOX = (ROBOT_HALF, ROBOT_HALF + ARM_LENGTH, -MOUTH_HALF - 0.015, MOUTH_HALF + 0.015)  # the closed arms
_OPEN_BOXES = (CHASSIS_BOX,)
_CLOSED_BOXES = (CHASSIS_BOX, GRABBER_BOX)
_NO_CONTACT = (0.0, 0.0, 0.0)
_BALL_FAR = 1.42 * BALL_REACH  # beyond this in x or y a ball touches the robot at no heading
_MOUTH_FAR = 0.25  # ... and is nowhere near its mouth
(_U0X, _U0Y), (_U1X, _U1Y), (_U2X, _U2Y), (_U3X, _U3Y) = WHEEL_DIRS
_TWIST_W = 4 * WHEEL_BASE_M


@dataclass
class Ball:
    x: float = 0.0
    y: float = 0.0
    vx: float = 0.0
    vy: float = 0.0
    held_by: str | None = None
    hold_lx: float = HOLD_X  # where a held ball sits in its holder's frame [m]
    hold_ly: float = 0.0

    @property
    def speed(self) -> float:
        return math.hypot(self.vx, self.vy)

    def energy(self) -> float:
        return 0.5 * BALL_MASS * (self.vx * self.vx + self.vy * self.vy)


@dataclass
class Robot:
    robot_id: str
    team: str
    marker: str
    drive: Drive
    x: float = 0.0
    y: float = 0.0
    heading: float = 0.0
    vx: float = 0.0  # actual velocity after contacts, world frame [m/s]
    vy: float = 0.0
    omega: float = 0.0
    lifted: bool = False
    _h = math.nan  # (not a field) the heading World's per-step pose cache is for

    def to_local(self, x: float, y: float) -> tuple[float, float]:
        c, s = math.cos(self.heading), math.sin(self.heading)
        dx, dy = x - self.x, y - self.y
        return c * dx + s * dy, -s * dx + c * dy

    def to_world(self, lx: float, ly: float) -> tuple[float, float]:
        c, s = math.cos(self.heading), math.sin(self.heading)
        return self.x + c * lx - s * ly, self.y + s * lx + c * ly

    def point_velocity(self, x: float, y: float) -> tuple[float, float]:
        return self.vx - self.omega * (y - self.y), self.vy + self.omega * (x - self.x)

    @property
    def grabber_closed(self) -> bool:
        return self.drive.grabber < GRAB_CLOSED

    def in_mouth(self, x: float, y: float, reach: float = 0.0) -> bool:
        """The ball's centre between the arms (`reach`: that much further out in front)."""
        lx, ly = self.to_local(x, y)
        return ROBOT_HALF - 0.01 <= lx <= ROBOT_HALF + ARM_LENGTH + reach and abs(ly) <= MOUTH_HALF + reach


def _pose_cache(r: Robot) -> None:
    """Per-step constants of a robot's pose (valid until its heading or grabber changes)."""
    c, s = math.cos(r.heading), math.sin(r.heading)
    r._h, r._c, r._s = r.heading, c, s
    r._ext = ROBOT_HALF * (abs(c) + abs(s))  # half its extent along x or y at this heading
    r._closed = r.drive.grabber < GRAB_CLOSED
    r._boxes = _CLOSED_BOXES if r._closed else _OPEN_BOXES


def _overlap(r: Robot, x: float, y: float) -> tuple[float, float, float]:
    """World.ball_overlap over the robot's cached pose (_pose_cache)."""
    dx, dy = x - r.x, y - r.y
    if dx > _BALL_FAR or dx < -_BALL_FAR or dy > _BALL_FAR or dy < -_BALL_FAR:  # out of reach at any heading
        return _NO_CONTACT
    c, s = r._c, r._s
    lx, ly = c * dx + s * dy, -s * dx + c * dy
    reach = BALL_REACH
    if abs(lx) > reach or abs(ly) > reach:
        return _NO_CONTACT
    best = _NO_CONTACT
    for x0, x1, y0, y1 in r._boxes:
        cx = x1 if lx > x1 else (x0 if lx < x0 else lx)  # the nearest point of the box
        cy = y1 if ly > y1 else (y0 if ly < y0 else ly)
        ex, ey = lx - cx, ly - cy
        d = math.hypot(ex, ey)
        if d >= BALL_RADIUS:
            continue
        if d < 1e-9:
            faces = ((lx - x0, -1.0, 0.0), (x1 - lx, 1.0, 0.0), (ly - y0, 0.0, -1.0), (y1 - ly, 0.0, 1.0))
            inner, ex, ey = min(faces)
            depth = inner + BALL_RADIUS
        else:
            ex, ey, depth = ex / d, ey / d, BALL_RADIUS - d
        if depth > best[0]:
            best = (depth, c * ex - s * ey, s * ex + c * ey)
    return best


@dataclass
class World:
    field: Field = dc_field(default_factory=Field)
    robots: list[Robot] = dc_field(default_factory=list)
    ball: Ball = dc_field(default_factory=Ball)
    time_s: float = 0.0

    def __post_init__(self) -> None:
        hl = self.field.half_length
        # the goal boxes are nets: they swallow the ball's speed instead of bouncing it out
        self._walls = [(x0, y0, x1, y1, NET_E if max(abs(x0), abs(x1)) > hl + 1e-9 else BALL_WALL_E)
                       for x0, y0, x1, y1 in self.field.walls()]
        f = self.field
        self._hl, self._hw = f.half_length, f.half_width
        self._robot_clear_x = f.half_length - ROBOT_CORNER  # a chassis centre nearer the middle touches no wall
        self._robot_clear_y = f.half_width - ROBOT_CORNER
        self._ball_clear_x = f.half_length - BALL_RADIUS - 1e-6  # a ball centre nearer the middle neither
        self._ball_clear_y = f.half_width - BALL_RADIUS - 1e-6
        m = BALL_RADIUS + 1e-6  # each wall's box grown by that: a ball centre outside it does not touch the wall
        self._wall_reach = [(min(x0, x1) - m, max(x0, x1) + m, min(y0, y1) - m, max(y0, y1) + m)
                            for x0, y0, x1, y1, _ in self._walls]
        self._goal_x, self._goal_half = f.half_length + f.goal_depth, f.goal_half
        self._pairs_key: tuple[int, ...] = ()
        self._pairs: list[tuple[Robot, Robot]] = []
        # the bodies the ball touched this step -> their surface speed at the ball [m/s] (walls 0)
        self._touched: dict[object, float] = {}
        self.squeezed_steps = 0  # steps in which the ball was squeezed (touched two bodies)

    def robot(self, robot_id: str) -> Robot:
        for r in self.robots:
            if r.robot_id == robot_id:
                return r
        raise KeyError(robot_id)

    # ------------------------------------------------------------------ stepping
    #
    # Speed: a step is ~200 of these per simulated second, so the hot paths below work on plain
    # floats with the per-step constants cached: each robot's cos/sin of its heading, its extent
    # towards the walls and its solid boxes (`_pose_cache`, valid for the rest of the step: contacts
    # move robots but never turn them), and cheap bounding tests before any exact one (a pair of
    # robots, a ball and a robot, the ball and the walls). Every skipped test is one that would
    # have found nothing, so the results are exactly those of the plain loops.

    def step(self, dt: float) -> None:
        """Advance by dt seconds (keep dt <= 10 ms; the ball is sub-stepped when fast)."""
        active = [r for r in self.robots if not r.lifted]
        if self._touched:
            self._touched = {}
        for r in self.robots:
            r.drive.step(dt)
        for r in active:
            self._move_robot(r, dt)
        self._robot_contacts(active)
        self._grabbers(active)
        b = self.ball
        if b.held_by is not None:
            self._carry_ball(dt)
        else:
            n = max(1, int(math.ceil(b.speed * dt / (0.4 * BALL_RADIUS))))
            for _ in range(n):
                self._move_ball(dt / n, active)
        self._ball_pushes_back(active)
        if len(self._touched) > 1 and b.held_by is None:  # squeezed: no faster than what squeezed it
            self.squeezed_steps += 1
            cap = max(self._touched.values())
            sp = b.speed
            if sp > cap:
                b.vx *= cap / sp
                b.vy *= cap / sp
        for r in active:
            r.vx, r.vy = (r.x - r._x0) / dt, (r.y - r._y0) / dt  # what the robot actually did
        self.time_s += dt

    def _move_robot(self, r: Robot, dt: float) -> None:
        s0, s1, s2, s3 = r.drive.speed  # body_twist, unrolled
        fx = 0.5 * (((0.0 + s0 * _U0X) + s1 * _U1X) + s2 * _U2X + s3 * _U3X)
        fy = 0.5 * (((0.0 + s0 * _U0Y) + s1 * _U1Y) + s2 * _U2Y + s3 * _U3Y)
        w = ((((0 + s0) + s1) + s2) + s3) / _TWIST_W
        if r.heading == r._h:  # not turned since the last step's cache
            c, s = r._c, r._s
        else:
            c, s = math.cos(r.heading), math.sin(r.heading)
        r.vx, r.vy, r.omega = c * fx - s * fy, s * fx + c * fy, w
        r._x0, r._y0 = r.x, r.y
        r.x += r.vx * dt
        r.y += r.vy * dt
        h = r.heading = (r.heading + w * dt + math.pi) % (2 * math.pi) - math.pi
        c, s = math.cos(h), math.sin(h)  # _pose_cache(r), inline
        r._h, r._c, r._s = h, c, s
        r._ext = ROBOT_HALF * (abs(c) + abs(s))
        r._closed = closed = r.drive.grabber < GRAB_CLOSED
        r._boxes = _CLOSED_BOXES if closed else _OPEN_BOXES

    def _robot_contacts(self, active: list[Robot], with_ball: bool = False) -> bool:
        """Robots as equal discs: every overlap is split evenly between the two (equal and
        opposite pushes, so a pair keeps its common motion), walls hold each chassis inside;
        repeated until nothing overlaps, so a robot pinned against a wall or in a pile pushes
        back with everything behind it. `with_ball`: the ball, which has already moved, is an
        obstacle too (see _ball_pushes_back). Returns whether it settled (False: a jam, still
        overlapping after CONTACT_PASSES).

        The first pass splits each overlap exactly; later ones push a pair CONTACT_SOR times
        further (successive over-relaxation): in a pile pressed against a wall each exact pass
        only undoes part of the last one's wall push, and the over-relaxed passes settle it in
        about half as many passes. A lone pushing pair is solved exactly by the first pass."""
        b = self.ball
        holder = None
        if with_ball and b.held_by is not None:
            holder = next((r for r in active if r.robot_id == b.held_by), None)
        key = tuple(map(id, active))
        if key != self._pairs_key:  # the robots on the pitch have changed
            n = len(active)
            self._pairs_key, self._pairs = key, [(active[i], active[j]) for i in range(n) for j in range(i + 1, n)]
        pairs = self._pairs
        dd = 2 * ROBOT_RADIUS
        hl, hw, wx, wy = self._hl, self._hw, self._robot_clear_x, self._robot_clear_y
        share = 0.5  # of an overlap, each robot of the pair; over-relaxed after the first pass
        for k in range(CONTACT_PASSES):
            worst = walls = 0.0
            for a, c in pairs:
                dx = c.x - a.x
                if dx >= dd or dx <= -dd:
                    continue
                dy = c.y - a.y
                if dy >= dd or dy <= -dd:
                    continue
                d = math.hypot(dx, dy)
                if d < dd:
                    if d < 1e-9:
                        dx, dy, d = 1.0, 0.0, 1.0
                    push = (dd - d) / 2
                    if push > worst:
                        worst = push
                    push = (dd - d) * share
                    nx, ny = dx / d, dy / d
                    a.x -= nx * push
                    a.y -= ny * push
                    c.x += nx * push
                    c.y += ny * push
            if with_ball:
                worst = max(worst, self._robots_off_ball(active, holder))
            for r in active:  # the walls hold the chassis's extent at its heading
                x, y = r.x, r.y
                if -wx < x < wx and -wy < y < wy:
                    continue  # clear of every wall at any heading
                ext = r._ext  # clamp to [-hl + ext, hl - ext] and [-hw + ext, hw - ext]
                cx = hl - ext if x > hl - ext else (-hl + ext if x < -hl + ext else x)
                cy = hw - ext if y > hw - ext else (-hw + ext if y < -hw + ext else y)
                moved = abs(cx - x) + abs(cy - y)
                r.x, r.y = cx, cy
                if moved > walls:
                    walls = moved
            if holder is not None:
                self._carry_ball(holder=holder)
            elif with_ball and k >= BALL_GIVES_WAY_PASS:
                worst = max(worst, self._ball_gives_way(active))
            if max(worst, walls) < CONTACT_SLOP:  # a pass that moved nothing
                return True
            share = 0.5 * CONTACT_SOR
        return False

    def _robots_off_ball(self, active: list[Robot], holder: Robot | None) -> float:
        """One pass of robots giving way to the ball; returns the deepest overlap found."""
        b, worst = self.ball, 0.0
        for r in active:
            if r is holder:
                continue
            dx, dy = b.x - r.x, b.y - r.y
            if dx > _BALL_FAR or dx < -_BALL_FAR or dy > _BALL_FAR or dy < -_BALL_FAR:
                continue  # out of reach at any heading
            depth, nx, ny = _overlap(r, b.x, b.y)
            if depth <= CONTACT_SLOP:
                continue
            worst = max(worst, depth)
            if holder is None:
                r.x -= nx * depth
                r.y -= ny * depth
            else:  # the held ball is part of its holder: both give way
                r.x -= nx * depth / 2
                r.y -= ny * depth / 2
                holder.x += nx * depth / 2
                holder.y += ny * depth / 2
                self._carry_ball(holder=holder)
        if holder is not None:  # a held ball carried into a wall: the holder stops short
            depth, nx, ny = self._ball_wall_overlap()
            if depth > CONTACT_SLOP:
                worst = max(worst, depth)
                holder.x += nx * depth
                holder.y += ny * depth
                self._carry_ball(holder=holder)
        return worst

    def _ball_gives_way(self, active: list[Robot]) -> float:
        """A pinned ball that a robot still overlaps after a pass (walls or other robots held it
        back) is squeezed out of the deepest such robot, and kept inside the walls: whatever is
        on its other side gives way to it in the next pass. Returns how far it moved."""
        b = self.ball
        best, deepest = _NO_CONTACT, None
        for r in active:
            dx, dy = b.x - r.x, b.y - r.y
            if dx > _BALL_FAR or dx < -_BALL_FAR or dy > _BALL_FAR or dy < -_BALL_FAR:
                continue
            contact = _overlap(r, b.x, b.y)
            if contact[0] > best[0]:
                best, deepest = contact, r
        if deepest is None or best[0] <= CONTACT_SLOP:
            return 0.0
        depth, nx, ny = best
        x0, y0 = b.x, b.y
        b.x += nx * depth
        b.y += ny * depth
        self._touch(deepest, deepest.robot_id, b.x, b.y)
        wd, wx, wy = self._ball_wall_overlap()
        if wd > 0.0:
            b.x += wx * wd
            b.y += wy * wd
            self._touched.setdefault("wall", 0.0)
        self._contain()
        return abs(b.x - x0) + abs(b.y - y0)

    def _ball_pushes_back(self, active: list[Robot]) -> None:
        """The ball is light and never moves a robot, unless it cannot give way. After its own
        step it is out of every robot unless pinned (against a wall, or between robots): then
        it stops what drives into it, and the robots give way (contacts solved again with the
        ball as an obstacle). A held ball is part of its holder: a robot that runs into it
        shares the push with the holder, and a wall stops the holder short."""
        b = self.ball
        holder = None if b.held_by is None else next((r for r in active if r.robot_id == b.held_by), None)
        bx, by = b.x, b.y
        touching = False
        for r in active:
            if r is not holder and _overlap(r, bx, by)[0] > CONTACT_SLOP:
                touching = True
                break
        if touching or (holder is not None and self._ball_wall_overlap()[0] > CONTACT_SLOP):
            if not self._robot_contacts(active, with_ball=True):
                self._robot_contacts(active)  # in a jam with no room for all, robots keep apart
            if holder is not None:
                self._carry_ball(holder=holder)

    def ball_overlap(self, r: Robot, x: float, y: float) -> tuple[float, float, float]:
        """How deep a ball at (x, y) is in the robot's solid parts (the chassis, and the closed
        grabber's box), with the world-frame normal out of the robot; depth <= 0: no contact."""
        _pose_cache(r)
        return _overlap(r, x, y)

    @staticmethod
    def _boxes(r: Robot) -> tuple[tuple[float, float, float, float], ...]:
        """The robot's solid parts in its own frame: the chassis, plus the closed grabber."""
        return _CLOSED_BOXES if r.grabber_closed else _OPEN_BOXES

    def _ball_wall_overlap(self, x: float | None = None, y: float | None = None) -> tuple[float, float, float]:
        """How far a ball at (x, y) (default: the ball) reaches past the walls, with the normal
        back into the pitch."""
        bx = self.ball.x if x is None else x
        by = self.ball.y if y is None else y
        if -self._ball_clear_x < bx < self._ball_clear_x and -self._ball_clear_y < by < self._ball_clear_y:
            return _NO_CONTACT  # farther than its radius from every wall
        best = _NO_CONTACT
        for x0, y0, x1, y1, _ in self._walls:
            dx, dy = x1 - x0, y1 - y0
            den = dx * dx + dy * dy
            t = max(0.0, min(1.0, ((bx - x0) * dx + (by - y0) * dy) / den))
            ex, ey = bx - (x0 + t * dx), by - (y0 + t * dy)
            d = math.hypot(ex, ey)
            if d >= BALL_RADIUS or d < 1e-9:
                continue
            nx, ny = ex / d, ey / d
            if not self._inside(bx + nx * 1e-3, by + ny * 1e-3):
                nx, ny, depth = -nx, -ny, BALL_RADIUS + d
            else:
                depth = BALL_RADIUS - d
            if depth > best[0]:
                best = (depth, nx, ny)
        if best[0] == 0.0 and not self._inside(bx, by):  # right through: back the shortest way
            f = self.field
            cx = max(-f.half_length + BALL_RADIUS, min(f.half_length - BALL_RADIUS, bx))
            cy = max(-f.half_width + BALL_RADIUS, min(f.half_width - BALL_RADIUS, by))
            d = math.hypot(cx - bx, cy - by)
            if d > 0:
                best = (d, (cx - bx) / d, (cy - by) / d)
        return best

    def _grabbers(self, active: list[Robot]) -> None:
        b = self.ball
        if b.held_by is not None:
            holder = next((r for r in active if r.robot_id == b.held_by), None)
            if holder is None or not holder.grabber_closed:
                self._release(holder)
            return
        bx, by = b.x, b.y
        for r in active:
            # closing arms sweep in a ball just beyond their tips; it is held where it was caught
            # and drawn in to HOLD_X (no jump into whatever is in front of the mouth)
            if not r._closed:
                continue
            dx, dy = bx - r.x, by - r.y
            if dx > _MOUTH_FAR or dx < -_MOUTH_FAR or dy > _MOUTH_FAR or dy < -_MOUTH_FAR:
                continue  # nowhere near the mouth at any heading
            reach = BALL_RADIUS if r.drive.power[4] < 0 else 0.0
            c, s = r._c, r._s
            lx, ly = c * dx + s * dy, -s * dx + c * dy
            if ROBOT_HALF - 0.01 <= lx <= ROBOT_HALF + ARM_LENGTH + reach and abs(ly) <= MOUTH_HALF + reach:
                b.hold_lx = max(HOLD_X, min(ROBOT_HALF + ARM_LENGTH, lx))
                b.hold_ly = max(-MOUTH_HALF, min(MOUTH_HALF, ly))
                b.held_by = r.robot_id
                return

    def _release(self, r: Robot | None) -> None:
        b = self.ball
        b.held_by = None
        if r is None:  # its robot was lifted: the ball drops where it was
            b.vx = b.vy = 0.0
            return
        vx, vy = r.point_velocity(b.x, b.y)
        # the claw pushes along the spin: boost the part of the velocity due to the rotation
        tx, ty = vx - r.vx, vy - r.vy
        b.vx, b.vy = r.vx + KICK_BOOST * tx, r.vy + KICK_BOOST * ty
        self._clamp_ball_speed()

    def _carry_ball(self, dt: float = 0.0, holder: Robot | None = None) -> None:
        """A held ball moves with its holder, drawn in towards HOLD_X at HOLD_RATE."""
        b = self.ball
        r = holder if holder is not None else self.robot(b.held_by)
        if dt > 0.0:
            step = HOLD_RATE * dt
            b.hold_lx = max(HOLD_X, b.hold_lx - step)
            b.hold_ly = 0.0 if abs(b.hold_ly) <= step else b.hold_ly - math.copysign(step, b.hold_ly)
        c, s, lx, ly = r._c, r._s, b.hold_lx, b.hold_ly
        x, y = r.x + c * lx - s * ly, r.y + s * lx + c * ly  # r.to_world(lx, ly)
        b.x, b.y = x, y
        b.vx, b.vy = r.vx - r.omega * (y - r.y), r.vy + r.omega * (x - r.x)  # r.point_velocity(x, y)

    def _clamp_ball_speed(self) -> None:
        b = self.ball
        sp = b.speed
        if sp > BALL_MAX_SPEED:
            b.vx *= BALL_MAX_SPEED / sp
            b.vy *= BALL_MAX_SPEED / sp

    def _move_ball(self, dt: float, active: list[Robot]) -> None:
        b = self.ball
        sp = b.speed
        if sp > 0.0:
            dv = BALL_FRICTION * dt
            k = 0.0 if dv >= sp else (sp - dv) / sp
            b.vx *= k
            b.vy *= k
            b.x += b.vx * dt
            b.y += b.vy * dt
        for r in active:
            dx, dy = b.x - r.x, b.y - r.y
            if dx > _BALL_FAR or dx < -_BALL_FAR or dy > _BALL_FAR or dy < -_BALL_FAR:
                continue  # out of reach at any heading
            self._ball_robot(r)
        self._ball_walls()

    def _touch(self, r: Robot | None, key: object, x: float, y: float) -> float:
        """Note a body the ball touches this step; returns the restitution of this contact: the
        robot's (or a wall's `e`) for the first body, 0 once it has touched another (squeezed)."""
        touched = self._touched
        if r is None:
            speed = 0.0
        else:
            pvx, pvy = r.vx - r.omega * (y - r.y), r.vy + r.omega * (x - r.x)
            speed = math.sqrt(pvx * pvx + pvy * pvy)
        if touched.get(key, -1.0) < speed:
            touched[key] = speed
        return len(touched) > 1

    def _ball_robot(self, r: Robot) -> None:
        b = self.ball
        c, s = r._c, r._s
        dx, dy = b.x - r.x, b.y - r.y
        lx, ly = c * dx + s * dy, -s * dx + c * dy  # r.to_local(b.x, b.y)
        reach = BALL_REACH
        if abs(lx) > reach or abs(ly) > reach:
            return
        for x0, x1, y0, y1 in r._boxes:  # the chassis, and the closed grabber in front
            cx = x1 if lx > x1 else (x0 if lx < x0 else lx)  # the nearest point of the box
            cy = y1 if ly > y1 else (y0 if ly < y0 else ly)
            ex, ey = lx - cx, ly - cy
            d = math.hypot(ex, ey)
            if d >= BALL_RADIUS:
                continue
            if d < 1e-9:  # centre inside the box: leave by the nearest face
                faces = ((lx - x0, -1.0, 0.0), (x1 - lx, 1.0, 0.0), (ly - y0, 0.0, -1.0), (y1 - ly, 0.0, 1.0))
                depth, ex, ey = min(faces)
                d, pen = 1.0, depth + BALL_RADIUS
            else:
                ex, ey, pen = ex / d, ey / d, BALL_RADIUS - d
                d = 1.0
            nx, ny = c * ex - s * ey, s * ex + c * ey  # normal in the world frame
            b.x += nx * pen
            b.y += ny * pen
            squeezed = self._touch(r, r.robot_id, b.x, b.y)
            pvx, pvy = r.vx - r.omega * (b.y - r.y), r.vy + r.omega * (b.x - r.x)  # r.point_velocity
            rel = (b.vx - pvx) * nx + (b.vy - pvy) * ny
            if rel < 0.0:
                k = 1.0 if squeezed else 1.0 + BALL_ROBOT_E
                b.vx -= k * rel * nx
                b.vy -= k * rel * ny
                self._clamp_ball_speed()
            dx, dy = b.x - r.x, b.y - r.y
            lx, ly = c * dx + s * dy, -s * dx + c * dy

    def _ball_walls(self) -> None:
        b = self.ball
        if -self._ball_clear_x < b.x < self._ball_clear_x and -self._ball_clear_y < b.y < self._ball_clear_y:
            return  # farther than its radius from every wall, and inside
        for (x0, y0, x1, y1, e), (lox, hix, loy, hiy) in zip(self._walls, self._wall_reach):
            if b.x < lox or b.x > hix or b.y < loy or b.y > hiy:
                continue  # farther than its radius from this wall
            dx, dy = x1 - x0, y1 - y0
            den = dx * dx + dy * dy
            t = max(0.0, min(1.0, ((b.x - x0) * dx + (b.y - y0) * dy) / den))
            ex, ey = b.x - (x0 + t * dx), b.y - (y0 + t * dy)
            d2 = ex * ex + ey * ey
            if d2 >= BALL_RADIUS * BALL_RADIUS:
                continue
            d = math.sqrt(d2)
            if d < 1e-9:
                ex, ey, d = -dy, dx, math.sqrt(den)
            nx, ny = ex / d, ey / d
            # the side of the wall the ball belongs on: towards the pitch's (or goal's) inside
            if not self._inside(b.x + nx * 1e-3, b.y + ny * 1e-3):
                nx, ny = -nx, -ny
            pen = BALL_RADIUS - d if d < BALL_RADIUS else 0.0
            b.x += nx * pen
            b.y += ny * pen
            squeezed = self._touch(None, "wall", b.x, b.y)
            rel = b.vx * nx + b.vy * ny
            if rel < 0.0:
                k = 1.0 if squeezed else 1.0 + e
                b.vx -= k * rel * nx
                b.vy -= k * rel * ny
        self._contain()

    def _inside(self, x: float, y: float) -> bool:
        if -self._hl <= x <= self._hl and -self._hw <= y <= self._hw:
            return True
        return -self._goal_x <= x <= self._goal_x and -self._goal_half <= y <= self._goal_half

    def _contain(self) -> None:
        """Last line of defence: a ball squeezed out of the pitch comes back to the nearest point."""
        b, f = self.ball, self.field
        if self._inside(b.x, b.y):
            return
        if abs(b.y) <= f.goal_half and abs(b.x) > f.half_length:
            b.x = math.copysign(min(abs(b.x), f.half_length + f.goal_depth - BALL_RADIUS), b.x)
        else:
            b.x = max(-f.half_length + BALL_RADIUS, min(f.half_length - BALL_RADIUS, b.x))
            b.y = max(-f.half_width + BALL_RADIUS, min(f.half_width - BALL_RADIUS, b.y))
        b.vx = b.vy = 0.0

    # ------------------------------------------------------------------ queries

    def ball_in_goal(self) -> str | None:
        """'left' or 'right' once the whole ball is past the goal line inside a goal, else None."""
        b = self.ball
        if -self._goal_half < b.y < self._goal_half and abs(b.x) > self._hl + BALL_RADIUS:
            return "right" if b.x > 0 else "left"
        return None

    def on_pitch(self, x: float, y: float) -> bool:
        """Inside the walls: the playing area or a goal box."""
        return self._inside(x, y)

    def ball_in_grabber(self, r: Robot) -> bool:
        """What the light sensor sees: the ball in the mouth (held or not)."""
        b = self.ball
        return b.held_by == r.robot_id or (not r.lifted and r.in_mouth(b.x, b.y))

    def sensor_on_line(self, r: Robot) -> bool:
        sx, sy = r.to_world(ROBOT_HALF + 0.02, 0.0)
        return self.field.on_line(sx, sy)

    def energy(self) -> float:
        """Kinetic energy of the ball [J] (robots are driven, not free bodies)."""
        return self.ball.energy()

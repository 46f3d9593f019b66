"""Robots from spots: grouping into plates, the three filters, identity blocking, pose.

All geometry here is in pitch metres at the plate's height (spot centres already undistorted
and cut with the plate's plane), so spacings and angles are the same everywhere on the pitch.

Plate layout (robot frame, +x the robot's front, +y its left): the team spot at the centre;
the lone corner (the other marker colour) at bearing `lone_bearing` (front-left, +45 degrees);
the three marker corners at +90, +180, +270 degrees from it; each `corner_m` from the centre.

Grouping (instead of the original's K-means): every corner spot joins the nearest team spot
within reach, unless that team spot has its corners at odd distances (a stray blob beside a
plate whose centre is hidden); corner spots left over join each other by single linkage (plates
whose centre is hidden). Groups are taken in descending area through filters 1, 2 and 3 of the
specification, groups of two spots last, identities and places being blocked as they are found.
The pose is the least-squares rigid fit of the layout to every spot of the group, started from
the two-spot method (centre and lone corner) or the three-spot method (the three marker
corners); a spot far from where the fit puts it is dropped and the plate fitted again.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

TEAMS = ("yellow", "blue")
MARKERS = ("green", "pink")
OTHER = {"green": "pink", "pink": "green", "yellow": "blue", "blue": "yellow"}
IDENTITIES = (("yellow", "green"), ("yellow", "pink"), ("blue", "green"), ("blue", "pink"))


@dataclass(frozen=True)
class PlateLayout:
    corner_m: float = 0.045 * math.sqrt(2.0)  # centre to corner spot, metres
    lone_bearing: float = math.pi / 4  # bearing of the lone corner from the heading, rad
    tolerance: float = 0.45  # relative tolerance on spacings
    block_m: float = 0.14  # no two robots closer than this, metres


@dataclass
class PlateSpot:
    colour: str
    x: float  # pitch metres at plate height
    y: float
    area: float  # pixels
    index: int  # into the frame's Spots


@dataclass
class Group:
    spots: list[PlateSpot] = field(default_factory=list)
    _counts: tuple[int, dict[str, int]] | None = field(default=None, repr=False, compare=False)

    def count(self, colour: str) -> int:
        key = len(self.spots)  # groups only grow while they are built; counted once after that
        if self._counts is None or self._counts[0] != key:
            counts: dict[str, int] = {}
            for s in self.spots:
                counts[s.colour] = counts.get(s.colour, 0) + 1
            self._counts = (key, counts)
        return self._counts[1].get(colour, 0)

    @property
    def area(self) -> float:
        return sum(s.area for s in self.spots)

    def centre(self) -> tuple[float, float]:
        return (sum(s.x for s in self.spots) / len(self.spots), sum(s.y for s in self.spots) / len(self.spots))


@dataclass
class PlateFit:
    team: str
    marker: str
    x: float
    y: float
    heading: float
    spacing: float  # observed / expected centre-corner distance (1: plate at its height)
    filter: int
    spots: list[PlateSpot]
    cost: float = 0.0  # fit_identity's: weighted squared residuals in noise units, plus penalties
    told: bool = True  # the spots alone tell the heading (else it came from the prior)
    strong: bool = False  # the spots alone tell identity and heading: centre, lone and a marker


def group_spots(spots: list[PlateSpot], layout: PlateLayout) -> list[Group]:
    """Plates as groups of spots, in descending total area."""
    reach = layout.corner_m * (1 + layout.tolerance)
    centres = sorted([s for s in spots if s.colour in TEAMS], key=lambda s: -s.area)
    groups = [Group([c]) for c in centres]
    loose: list[PlateSpot] = []
    for s in spots:
        if s.colour in TEAMS:
            continue
        best, best_d = None, reach
        for g in groups:
            c = g.spots[0]
            d = math.hypot(s.x - c.x, s.y - c.y)
            if d < best_d:
                best, best_d = g, d
        (best.spots.append(s) if best is not None else loose.append(s))
    # a team-coloured blob beside a plate whose own centre is hidden takes some of its corners
    # at odd distances (a true centre has them all at about one distance): let them go
    for g in groups:
        if len(g.spots) >= 3:
            c = g.spots[0]
            d = [math.hypot(s.x - c.x, s.y - c.y) for s in g.spots[1:]]
            if min(d) < 0.6 * max(d):
                loose.extend(g.spots[1:])
                del g.spots[1:]
    link = layout.corner_m * math.sqrt(2.0) * (1 + layout.tolerance)
    while loose:
        g = Group([loose.pop(0)])
        grew = True
        while grew:
            grew = False
            for s in list(loose):
                if any(math.hypot(s.x - t.x, s.y - t.y) < link for t in g.spots):
                    g.spots.append(s)
                    loose.remove(s)
                    grew = True
        groups.append(g)
    # a lone team spot with nothing around it is no plate (a blue ball by the wall, a sticker)
    groups = [g for g in groups if len(g.spots) >= 2]
    return sorted(groups, key=lambda g: -g.area)


def passes(g: Group, team: str, marker: str, level: int) -> bool:
    """Filters 1-3 of the specification for the identity (team, marker); level 4 is what filters
    2 and 3 let through from a group of only two spots, tried after every better-seen group (two
    spots are also what a stray blob beside a plate and one of its corners look like)."""
    n_team, n_other_team = g.count(team), g.count(OTHER[team])
    n_major, n_minor = g.count(marker), g.count(OTHER[marker])
    if n_major + n_minor == 0:
        return False
    if level == 1:
        return n_team == 1 and n_other_team == 0 and n_major == 3 and n_minor <= 1
    relaxed = n_major > 1 or n_minor < 2
    weak = len(g.spots) < 3
    if level == 2:
        return not weak and n_team >= 1 and n_other_team == 0 and relaxed
    return (weak == (level == 4)) and n_other_team == 0 and relaxed and (n_major > 0 or n_team > 0)


def identify(groups: list[Group], layout: PlateLayout,
             last: dict[tuple[str, str], tuple[float, float]] | None = None) -> list[PlateFit]:
    """Assign identities to groups through the filters, blocking identities and places."""
    last = last or {}
    found: list[PlateFit] = []
    free = list(range(len(groups)))
    todo = list(IDENTITIES)
    for level in (1, 2, 3, 4):
        pairs = []
        for gi in free:
            g = groups[gi]
            cx, cy = g.centre()
            for ident in todo:
                if passes(g, *ident, level):
                    lx, ly = last.get(ident, (cx, cy))
                    pairs.append((-g.area if level != 3 else 0.0, math.hypot(cx - lx, cy - ly), gi, ident))
        pairs.sort()
        for _, _, gi, ident in pairs:
            if gi not in free or ident not in todo:
                continue
            fit = fit_plate(groups[gi], *ident, layout)
            if fit is None or any(math.hypot(fit.x - f.x, fit.y - f.y) < layout.block_m for f in found):
                continue
            fit.filter = level
            found.append(fit)
            free.remove(gi)
            todo.remove(ident)
    return found


def _slots(team: str, marker: str, layout: PlateLayout) -> list[tuple[str, float, float]]:
    """(colour, x, y) of the layout's five spots in the robot frame."""
    out = [(team, 0.0, 0.0)]
    for k in range(4):
        b = layout.lone_bearing + k * math.pi / 2
        out.append((OTHER[marker] if k == 0 else marker, layout.corner_m * math.cos(b), layout.corner_m * math.sin(b)))
    return out


def _initial_heading(g: Group, team: str, marker: str, layout: PlateLayout) -> float | None:
    centre = [s for s in g.spots if s.colour == team]
    lone = [s for s in g.spots if s.colour == OTHER[marker]]
    major = [s for s in g.spots if s.colour == marker]
    if centre and lone:  # the two-spot method
        c, o = centre[0], lone[0]
        return math.atan2(o.y - c.y, o.x - c.x) - layout.lone_bearing
    if len(major) >= 3:  # the three-spot method
        a, b, c = major[:3]
        edges = [((a, b), c), ((b, c), a), ((a, c), b)]
        (p, q), r = max(edges, key=lambda e: math.hypot(e[0][0].x - e[0][1].x, e[0][0].y - e[0][1].y))
        mx, my = (p.x + q.x) / 2, (p.y + q.y) / 2
        return math.atan2(r.y - my, r.x - mx) - (layout.lone_bearing + math.pi)
    if centre and major:  # a marker corner alone: the nearest of its three slots is ambiguous
        return None
    return None


def fit_plate(g: Group, team: str, marker: str, layout: PlateLayout) -> PlateFit | None:
    """Pose (x, y, heading) of the plate from its spots; None when it cannot be told.

    A spot far from where the fitted layout (at its observed scale) puts it is no spot of this
    plate (a stray blob of a spot's colour beside it): the worst such is dropped and the plate
    fitted again from the rest."""
    fit, pairs = _fit_plate(g, team, marker, layout)
    if fit is None or len(g.spots) < 3:
        return fit
    c, s = math.cos(fit.heading), math.sin(fit.heading)
    k = fit.spacing
    worst, worst_r = None, 0.0
    for p, lx, ly in pairs:
        r = math.hypot(fit.x + k * (c * lx - s * ly) - p.x, fit.y + k * (s * lx + c * ly) - p.y)
        if r > worst_r:
            worst, worst_r = p, r
    if worst is None or worst_r < 0.4 * layout.corner_m * min(1.0, k):
        return fit
    rest = Group([p for p in g.spots if p is not worst])
    refit, _ = _fit_plate(rest, team, marker, layout)
    return refit if refit is not None else fit


def _fit_plate(g: Group, team: str, marker: str, layout: PlateLayout):
    """(PlateFit or None, the (spot, slot x, slot y) pairs of the last fit)."""
    theta = _initial_heading(g, team, marker, layout)
    slots = _slots(team, marker, layout)
    if theta is None:
        cands = [s for s in g.spots if s.colour in (team, marker, OTHER[marker])]
        if len(cands) == 1 or not any(s.colour == team for s in cands):
            if len(cands) < 2:
                return None, []
        theta = _best_rotation(g, slots, layout)
        if theta is None:
            return None, []
    for _ in range(2):
        pairs = _match(g, slots, theta)
        if not pairs:
            return None, []
        x, y, theta, spread = _rigid(pairs, theta)
    return PlateFit(team, marker, x, y, math.atan2(math.sin(theta), math.cos(theta)), spread, 0, list(g.spots)), pairs


def _match(g: Group, slots, theta: float) -> list[tuple[PlateSpot, float, float]]:
    """Each spot to the nearest free slot of its colour, with the group's centroid as origin."""
    c, s = math.cos(theta), math.sin(theta)
    team_spot = next((p for p in g.spots if p.colour == slots[0][0]), None)
    pairs = []
    used = set()
    if team_spot is not None:
        ox, oy = team_spot.x, team_spot.y
    else:  # centre from the corners seen, each pulled back along its own slot
        ox, oy = g.centre()
    for p in g.spots:
        best, best_d = None, 1e9
        for k, (col, lx, ly) in enumerate(slots):
            if col != p.colour or k in used:
                continue
            d = (ox + c * lx - s * ly - p.x) ** 2 + (oy + s * lx + c * ly - p.y) ** 2
            if d < best_d:
                best, best_d = k, d
        if best is not None:
            used.add(best)
            pairs.append((p, slots[best][1], slots[best][2]))
    if team_spot is None and pairs:
        # re-anchor: the centre implied by each matched corner
        ox = sum(p.x - (c * lx - s * ly) for p, lx, ly in pairs) / len(pairs)
        oy = sum(p.y - (s * lx + c * ly) for p, lx, ly in pairs) / len(pairs)
    return pairs


def _rigid(pairs, theta: float) -> tuple[float, float, float, float]:
    """Least-squares rotation and translation of layout points onto observed spots (2D Kabsch)."""
    n = len(pairs)
    if n == 1:
        p, lx, ly = pairs[0]
        c, s = math.cos(theta), math.sin(theta)
        return p.x - (c * lx - s * ly), p.y - (s * lx + c * ly), theta, 1.0
    px = sum(p.x for p, _, _ in pairs) / n
    py = sum(p.y for p, _, _ in pairs) / n
    qx = sum(lx for _, lx, _ in pairs) / n
    qy = sum(ly for _, _, ly in pairs) / n
    sxx = sxy = 0.0
    rq = rp = 0.0
    for p, lx, ly in pairs:
        ax, ay, bx, by = lx - qx, ly - qy, p.x - px, p.y - py
        sxx += ax * bx + ay * by
        sxy += ax * by - ay * bx
        rq += ax * ax + ay * ay
        rp += bx * bx + by * by
    th = math.atan2(sxy, sxx) if (sxx or sxy) else theta
    c, s = math.cos(th), math.sin(th)
    spread = math.sqrt(rp / rq) if rq > 1e-12 else 1.0
    return px - (c * qx - s * qy), py - (s * qx + c * qy), th, spread


def _best_rotation(g: Group, slots, layout: PlateLayout) -> float | None:
    """Heading for partial plates: every (spot, slot of its colour) hypothesis, best residual."""
    best, best_r = None, float("inf")
    for p in g.spots:
        for col, lx, ly in slots[1:]:
            if col != p.colour:
                continue
            ref = next((q for q in g.spots if q.colour == slots[0][0]), None)
            if ref is None:
                continue
            theta = math.atan2(p.y - ref.y, p.x - ref.x) - math.atan2(ly, lx)
            pairs = _match(g, slots, theta)
            if len(pairs) < len(g.spots):
                continue
            x, y, th, _ = _rigid(pairs, theta)
            c, s = math.cos(th), math.sin(th)
            r = sum((x + c * lx2 - s * ly2 - q.x) ** 2 + (y + s * lx2 + c * ly2 - q.y) ** 2 for q, lx2, ly2 in pairs)
            if r < best_r:
                best, best_r = th, r
    return best


# --------------------------------------------------------------------------- the weighted fit

SPOT_SIGMA_M = 0.004  # a spot centre's noise, metres (a pixel is ~4 mm; JPEG, combing, blur)
HEADING_SIGMA = 0.35  # how far the heading may turn from its prediction without cost, rad
FLIP_COST = 60.0  # a heading more than FLIP_RAD from the prediction, unless the spots tell it
FLIP_RAD = math.radians(50)


def _weighted_rigid(pairs: list, theta: float):
    """Weighted least-squares rotation and translation of layout points (qx, qy) onto observed
    (px, py), pairs of (px, py, qx, qy, w, ...); theta is kept when one pair cannot tell it."""
    sw = px = py = qx = qy = 0.0
    for p in pairs:
        w = p[4]
        sw += w
        px += p[0] * w
        py += p[1] * w
        qx += p[2] * w
        qy += p[3] * w
    px, py, qx, qy = px / sw, py / sw, qx / sw, qy / sw
    sxx = sxy = rq = rp = 0.0
    for p in pairs:
        w = p[4]
        ax, ay, bx, by = p[2] - qx, p[3] - qy, p[0] - px, p[1] - py
        sxx += w * (ax * bx + ay * by)
        sxy += w * (ax * by - ay * bx)
        rq += w * (ax * ax + ay * ay)
        rp += w * (bx * bx + by * by)
    if len(pairs) >= 2 and rq > 1e-10:
        theta = math.atan2(sxy, sxx)
    c, s = math.cos(theta), math.sin(theta)
    spread = math.sqrt(rp / rq) if rq > 1e-10 else 1.0
    return px - (c * qx - s * qy), py - (s * qx + c * qy), theta, spread


def fit_identity(spots: list[PlateSpot], team: str, marker: str, layout: PlateLayout,
                 prior: tuple[float, float, float] | None = None, weights: list[float] | None = None
                 ) -> PlateFit | None:
    """The pose of plate (team, marker) from every spot it shows, each weighted by how well it
    is seen (`weights`, 0..1: its area against a full spot's, say).

    Heading hypotheses are the right-angle turns of the `prior` heading (the track's prediction)
    and those the spots themselves suggest; for each, every spot goes to the nearest free slot
    of its colour and a weighted rigid fit (2D Kabsch) follows, twice. The cost is the weighted
    squared residuals in units of SPOT_SIGMA_M (a spot no slot takes costs as if at the gate),
    plus continuity: turning from the prior costs (dtheta / HEADING_SIGMA)^2, and more than
    FLIP_RAD costs FLIP_COST more unless the spots tell the heading alone (centre or a corner
    with the lone corner, and at least three spots). So a plate whose spots are symmetric (the
    lone corner unseen) keeps the heading it had, and a flip needs the spots to say so.
    None when no spot is of this plate's colours."""
    slots = _slots(team, marker, layout)
    colours = {team, marker, OTHER[marker]}
    pts = [(p, (weights[i] if weights is not None else 1.0)) for i, p in enumerate(spots) if p.colour in colours]
    if not pts:
        return None
    pts.sort(key=lambda t: -t[1])
    gate = 0.4 * layout.corner_m
    gate2 = (gate / SPOT_SIGMA_M) ** 2
    centre = next((p for p, _ in pts if p.colour == team), None)
    # the fast path: the prior's heading, from the centre spot (or where the prior puts it),
    # every spot taken close to its slot
    if prior is not None:
        origin = (centre.x, centre.y) if centre is not None else (prior[0], prior[1])
        fit = _fit_hypothesis(pts, slots, prior[2], origin, gate, gate2)
        if fit is not None and _settled(fit, pts, slots, gate):
            return _as_fit(team, marker, fit, prior)
    # heading hypotheses: the prior's right-angle turns, and what pairs of spots suggest; each
    # from the centre spot and from the prior's place (the "centre" may be a stray)
    hyps: list[float] = []
    if prior is not None:
        hyps.extend(prior[2] + k * math.pi / 2 for k in range(4))
    for i, (a, _) in enumerate(pts):
        for b, _ in pts[i + 1:]:
            for sa in slots:
                if sa[0] != a.colour:
                    continue
                for sb in slots:
                    if sb[0] != b.colour or sb is sa:
                        continue
                    obs = math.atan2(b.y - a.y, b.x - a.x)
                    lay = math.atan2(sb[2] - sa[2], sb[1] - sa[1])
                    hyps.append(obs - lay)
    if not hyps:  # one spot and no prior: no heading to tell
        return None
    uniq: list[float] = []
    bins: set[int] = set()
    for h in hyps:  # one hypothesis per 10 degrees
        h = _wrap(h)
        b = int(round(h / 0.17)) % 37
        if b not in bins:
            bins.add(b)
            uniq.append(h)
    origins = []
    if centre is not None:
        origins.append((centre.x, centre.y))
    if prior is not None:
        origins.append((prior[0], prior[1]))
    if not origins:
        origins.append((sum(p.x for p, _ in pts) / len(pts), sum(p.y for p, _ in pts) / len(pts)))
    best = None
    for theta in uniq:
        for origin in origins:
            fit = _fit_hypothesis(pts, slots, theta, origin, gate, gate2)
            if fit is None:
                continue
            cost = fit[0]
            if prior is not None:
                d = abs(_wrap(fit[3] - prior[2]))
                cost += (d / HEADING_SIGMA) ** 2
                if d > FLIP_RAD and not fit[7]:
                    cost += FLIP_COST
            if best is None or cost < best[0]:
                best = (cost, fit)
    if best is None:
        return None
    return _as_fit(team, marker, best[1], None, best[0])


def _settled(fit, pts, slots, gate: float) -> bool:
    """Whether a hypothesis needs no other: every spot it took sits close to its slot, and
    every spot it left is off the plate (beyond its corners' circle), so no turn of the plate
    can explain more of them."""
    cost, x, y, _, _, used, _, _ = fit
    left = len(pts) - len(used)
    if cost - left * (gate / SPOT_SIGMA_M) ** 2 > 2.0 * len(used):
        return False
    if not left:
        return True
    taken = {id(p) for p in used}
    r2 = (math.hypot(slots[1][1], slots[1][2]) + gate) ** 2
    return all((x - p.x) ** 2 + (y - p.y) ** 2 > r2 for p, _ in pts if id(p) not in taken)


def _as_fit(team: str, marker: str, fit, prior, cost: float | None = None) -> PlateFit:
    c, x, y, theta, spread, used, strong, told = fit
    if prior is not None:
        c += (abs(_wrap(theta - prior[2])) / HEADING_SIGMA) ** 2
    return PlateFit(team, marker, x, y, _wrap(theta), spread, 0, used, cost=c if cost is None else cost,
                    told=told, strong=strong)


def contradicted(f: PlateFit, spots: list[PlateSpot], layout: PlateLayout) -> bool:
    """Whether spots of the wrong colour sit where the fitted plate has its spots: the other
    team's colour on its centre, or two corners of the wrong marker colour (another robot's
    plate, taken for this one by the corners they share)."""
    slots = _slots(f.team, f.marker, layout)
    c, s = math.cos(f.heading), math.sin(f.heading)
    gate2 = (0.4 * layout.corner_m) ** 2
    used = {id(p) for p in f.spots}
    wrong_corners = 0
    for p in spots:
        if id(p) in used:
            continue
        for k, (col, lx, ly) in enumerate(slots):
            if (f.x + c * lx - s * ly - p.x) ** 2 + (f.y + s * lx + c * ly - p.y) ** 2 > gate2 or col == p.colour:
                continue
            if k == 0 and p.colour == OTHER[f.team]:
                return True
            if k > 0 and p.colour in MARKERS:
                wrong_corners += 1
    return wrong_corners >= 2


def _fit_hypothesis(pts, slots, theta: float, origin: tuple[float, float], gate: float, gate2: float):
    """(cost, x, y, heading, spread, spots used, strong, told) of one hypothesis: the heading
    theta and the plate's centre at `origin`, refined by assignment and fit, twice.
    `pts` are (spot, weight), best-seen first."""
    x, y = origin
    g2 = gate * gate
    pairs: list = []
    spread = 1.0
    for _ in range(2):
        c, s = math.cos(theta), math.sin(theta)
        taken = 0
        pairs = []
        for p, w in pts:
            best, best_d = -1, g2
            for k, (col, lx, ly) in enumerate(slots):
                if col != p.colour or taken >> k & 1:
                    continue
                dx = x + c * lx - s * ly - p.x
                dy = y + s * lx + c * ly - p.y
                d = dx * dx + dy * dy
                if d < best_d:
                    best, best_d = k, d
            if best >= 0:
                taken |= 1 << best
                pairs.append((p.x, p.y, slots[best][1], slots[best][2], w, p, best))
        if not pairs:
            return None
        x, y, theta, spread = _weighted_rigid(pairs, theta)
    c, s = math.cos(theta), math.sin(theta)
    k2 = 1.0 / (SPOT_SIGMA_M * SPOT_SIGMA_M)
    cost = 0.0
    wsum = 0.0
    for ox_, oy_, lx, ly, w, p, _ in pairs:
        r2 = ((x + c * lx - s * ly - ox_) ** 2 + (y + s * lx + c * ly - oy_) ** 2) * k2
        cost += w * min(r2, gate2)
        wsum += w
    cost += (sum(w for _, w in pts) - wsum) * gate2  # the spots no slot took
    roles = {q[6] for q in pairs}
    # the heading is told by the spots when no right-angle turn maps them onto slots of their
    # colours: the lone corner is among them, or all three marker corners are
    told = len(pairs) >= 2 and (1 in roles or len(roles & {2, 3, 4}) == 3)
    strong = told and len(pairs) >= 3
    return cost, x, y, theta, spread, [q[5] for q in pairs], strong, told


def _wrap(a: float) -> float:
    return math.atan2(math.sin(a), math.cos(a))

"""Choosing topics on the command line: registry names, relative keys or full keys."""
from __future__ import annotations

import difflib

from schemas import keys
from schemas.keys import Topic

# Raw camera frames are left out of a recording unless asked for (--all, or by name): at 30 Hz
# they are most of the bytes, and vision's annotated feed is recorded anyway.
NOT_BY_DEFAULT: tuple[Topic, ...] = (keys.CAMERA_FRAME,)

# Topics that move robots or change running services: `venus play` leaves them out unless asked
# for (--commands, or by name in --topics), so a replay cannot drive a live robot.
COMMANDS: tuple[Topic, ...] = (keys.ROBOT_CMD, keys.SIM_CONTROL, keys.VISION_CONTROL)


class TopicError(ValueError):
    """A topic the registry does not know: the message says which, and what is close."""


def unknown(name: str) -> TopicError:
    names = [t.name for t in keys.TOPICS]
    close = difflib.get_close_matches(name, names, n=3)
    hint = f" (did you mean {', '.join(close)}?)" if close else ""
    return TopicError(f"unknown topic {name!r}{hint}; the registry's topics: {', '.join(names)} "
                      f"(or a key such as {keys.ROBOT_CMD.short_rel.format(robot='blue-pink')})")


def resolve_subscriptions(namespace: str, names: list[str], all_topics: bool,
                          exclude: list[str] | None = None) -> tuple[list[tuple[Topic, str]], set[str]]:
    """(topic, key expression) pairs to subscribe to, and the concrete keys to leave out of them;
    raises TopicError for a name that is not in the registry."""
    ns = keys.check_namespace(namespace)
    if names:
        chosen = []
        for name in names:
            found = keys.resolve(ns, name)
            if found is None:
                raise unknown(name)
            chosen.append((found[0], found[1]))
        if all_topics:
            chosen += [(t, t.pattern(ns)) for t in NOT_BY_DEFAULT]
    else:
        chosen = [(t, t.pattern(ns)) for t in keys.TOPICS if all_topics or t not in NOT_BY_DEFAULT]
    skip_keys: set[str] = set()
    for name in exclude or []:
        found = keys.resolve(ns, name)
        if found is None:
            raise unknown(name)
        topic, key_expr, _ = found
        if key_expr == topic.pattern(ns):
            chosen = [(t, k) for t, k in chosen if t is not topic]
        else:
            skip_keys.add(key_expr)
    out: list[tuple[Topic, str]] = []
    whole = {t.name for t, k in chosen if k == t.pattern(ns)}
    for t, k in chosen:
        covered = t.name in whole and k != t.pattern(ns)  # one instance of a topic taken whole
        if not covered and all(k != k2 for _, k2 in out):
            out.append((t, k))
    return out, skip_keys

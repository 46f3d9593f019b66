"""`python -m schemas export|check|keys`: the JSON Schema files and the key registry."""
from __future__ import annotations

import argparse
import sys

from schemas import jsonschema
from schemas.keys import TOPICS, alive_pattern, default_namespace


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m schemas", description=__doc__)
    sub = parser.add_subparsers(dest="verb", required=True)
    sub.add_parser("export", help="write one JSON Schema file per message into schemas/json/")
    sub.add_parser("check", help="exit 1 if schemas/json/ is out of date")
    keys = sub.add_parser("keys", help="print the key registry")
    keys.add_argument("--namespace", default=default_namespace())
    args = parser.parse_args(argv)

    if args.verb == "export":
        for path in jsonschema.export():
            print(path)
        return 0
    if args.verb == "check":
        stale = jsonschema.out_of_date()
        if stale:
            print("out of date (run `python -m schemas export`): " + ", ".join(stale), file=sys.stderr)
            return 1
        return 0
    for t in TOPICS:
        rate = f"{t.rate_hz:g} Hz" if t.rate_hz else "events"
        print(f"{t.pattern(args.namespace):45} {t.type.__name__:15} {rate:8} {t.publisher}")
    print(f"{alive_pattern(args.namespace):45} {'(liveliness)':15} {'token':8} every service")
    return 0


if __name__ == "__main__":
    sys.exit(main())

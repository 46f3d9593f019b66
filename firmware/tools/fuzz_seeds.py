#!/usr/bin/env python3
"""Write fuzz seeds (fuzz/fuzz_core.cpp's chunk format) from schemas/protocol/vectors.json.

    fuzz_seeds.py OUTDIR     one seed file per vector case
"""
import json
import os
import sys

ROOT = os.path.normpath(os.path.join(os.path.dirname(__file__), "..", ".."))


def chunk_serial(data: bytes) -> bytes:
    out = bytearray()
    for k in range(0, len(data), 63):
        part = data[k:k + 63]
        out.append(len(part) << 2)
        out += part
    return bytes(out)


def seed(case) -> bytes:
    out = bytearray()
    for s in case["steps"]:
        if "send" in s:
            out += chunk_serial(s["send"].encode("latin-1"))
        elif "wait_ms" in s:
            left = s["wait_ms"] // 7
            while left > 0:
                n = min(left, 63)
                out.append(n << 2 | 1)
                left -= n
        elif "enc" in s:
            for _ in range(4):   # counts above 127 spread over several chunks
                out.append(2)
                out += bytes((max(-128, min(127, c // 4)) & 0xFF) for c in s["enc"])
        elif "light" in s:
            out += bytes([3, s["light"]])
    return bytes(out)


def main(argv):
    if len(argv) != 2:
        raise SystemExit(__doc__)
    with open(os.path.join(ROOT, "schemas", "protocol", "vectors.json")) as f:
        cases = json.load(f)["cases"]
    os.makedirs(argv[1], exist_ok=True)
    for c in cases:
        with open(os.path.join(argv[1], c["name"]), "wb") as f:
            f.write(seed(c))
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))

"""Per-deployment files owned by their run: a folder is claimed by one live process at a time.

    claim = claim_folder("/tmp/venus-sim/venus-pitch0", "sim")   # raises Owned if another holds it
    ...                                                          # held until the process exits

The claim is an advisory lock (flock(2)) on `<folder>/.owner`, which also records the owner's
pid and what it is; the kernel drops the lock when the process ends, however it ends, so a crashed
run never blocks the next one. scripts/run.sh takes the same kind of lock (flock(1)) on its
deployment's folder.
"""
from __future__ import annotations

import fcntl
import os
from pathlib import Path

OWNER_FILE = ".owner"


class Owned(RuntimeError):
    """The folder belongs to another live process."""

    def __init__(self, folder: Path, pid: int | None, what: str) -> None:
        self.folder, self.pid, self.what = folder, pid, what
        who = f"{what} (pid {pid})" if pid else what
        super().__init__(f"{folder} is in use by another {who}")


def owner_pid(folder: str | Path) -> int | None:
    """The pid recorded by the folder's owner, if any (whether or not it still runs)."""
    try:
        first = (Path(folder) / OWNER_FILE).read_text().split()
        return int(first[0]) if first else None
    except (OSError, ValueError):
        return None


def claim_folder(folder: str | Path, what: str):
    """Create `folder` if needed and hold it for this process; returns the open lock file (keep
    a reference to it: the claim lasts as long as it is open)."""
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    f = open(folder / OWNER_FILE, "a+")
    try:
        fcntl.flock(f, fcntl.LOCK_EX | fcntl.LOCK_NB)
    except BlockingIOError:
        f.close()
        raise Owned(folder, owner_pid(folder), what) from None
    f.seek(0)
    f.truncate()
    f.write(f"{os.getpid()} {what}\n")
    f.flush()
    return f

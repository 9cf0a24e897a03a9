"""A folder of finished sweep points, one file each, written atomically: the basis of resuming.

``DIR/points/L0003-P00012.pkl`` holds lane 3's point 12: its table row and its end state (the next
point's start). A sweep killed at any moment (Ctrl-C, kill -9) leaves only whole files, so rerunning
the same command picks up each lane after its last finished point. The folder also keeps the sweep's
identity (``identity.json``): resuming a different sweep into it is an error, not a silent mix (so
every check of a sweep's input runs before its store is opened). Temporaries left by a killed
writer are removed when a store is opened.
Point files are pickles: the store is gaitshift's own scratch space, not an exchange format (the
table is ``sweep.csv``).
"""
from __future__ import annotations

import json
import os
import pickle
import re
from pathlib import Path
from typing import Any

from ..errors import GaitshiftError
from ..output.files import atomic_path, clean_stale, ensure_dir

_NAME = re.compile(r"L(\d{4})-P(\d{5})\.pkl$")


STORE_FORMAT = 3
"""What a store's points mean beyond the sweep's identity, recorded beside it: 3, touchdowns per
stride counted over strides cut half a stride from each foot's landings, and a point's end state
carries the start ramp's progress; 2, a lane that fell or diverged restarts from its own random
stream (1: from a fixed seed, and a diverged reduced lane carried its non-finite state on). A store
of another format is refused, not mixed."""


def _identity_text(identity: dict[str, Any]) -> str:
    """identity.json's text: the sweep's identity, the store's format and, for information only (a
    release that keeps the format resumes its stores), the gaitshift that wrote it."""
    import gaitshift
    return json.dumps({**identity, "store": {"format": STORE_FORMAT, "gaitshift": gaitshift.__version__}},
                      sort_keys=True, default=str)


def _compared(text: str | None) -> tuple[Any, int | None]:
    """(the sweep's identity, the store's format) read from identity.json's text; (None, None) where
    it is unreadable; format 1 where it records none (stores written before the format was)."""
    try:
        stored = json.loads(text or "")
    except ValueError:
        return None, None
    if not isinstance(stored, dict):
        return None, None
    store = stored.pop("store", None)
    return stored, store.get("format") if isinstance(store, dict) else 1


class PointStore:
    def __init__(self, root: str | os.PathLike, identity: dict[str, Any]) -> None:
        PointStore.check(root, identity)
        self.root = ensure_dir(root)
        self.points = ensure_dir(self.root / "points")
        ident = self.root / "identity.json"
        clean_stale(self.root)
        clean_stale(self.points)
        if not ident.exists():
            with atomic_path(ident) as tmp:
                tmp.write_text(_identity_text(identity))

    @staticmethod
    def check(root: str | os.PathLike, identity: dict[str, Any]) -> None:
        """Refuse a folder that holds another sweep's points, creating nothing: a command with
        several sweeps checks every store before it runs any."""
        ident = Path(root) / "identity.json"
        if not ident.exists():
            return
        try:
            old = ident.read_text()
        except (OSError, UnicodeDecodeError):
            old = None
        stored, fmt = _compared(old)
        given, _ = _compared(json.dumps(identity, sort_keys=True, default=str))  # (an identity.json's own text too)
        if stored != given:
            raise GaitshiftError(f"{root} holds points of a different sweep; use another --out "
                                 f"or delete {root} to start over")
        if fmt != STORE_FORMAT:
            raise GaitshiftError(f"{root} holds this sweep's points in store format {fmt} (an earlier gaitshift; this "
                                 f"one writes {STORE_FORMAT}), whose rows would not mix with today's; delete {root} to "
                                 "start over, or use another --out")

    def _path(self, lane: int, index: int) -> Path:
        return self.points / f"L{lane:04d}-P{index:05d}.pkl"

    def save(self, lane: int, index: int, row: dict[str, Any], end_state: Any) -> None:
        with atomic_path(self._path(lane, index)) as tmp:
            with open(tmp, "wb") as f:
                pickle.dump({"row": row, "end_state": end_state}, f, protocol=pickle.HIGHEST_PROTOCOL)

    def done(self) -> dict[int, int]:
        """For each lane with finished points, how many consecutive points from 0 are finished."""
        have: dict[int, set[int]] = {}
        for p in self.points.iterdir():
            m = _NAME.match(p.name)
            if m:
                have.setdefault(int(m.group(1)), set()).add(int(m.group(2)))
        out = {}
        for lane, idx in have.items():
            n = 0
            while n in idx:
                n += 1
            out[lane] = n
        return out

    def count(self) -> int:
        return sum(1 for p in self.points.iterdir() if _NAME.match(p.name))

    def load(self, lane: int, index: int) -> dict[str, Any]:
        with open(self._path(lane, index), "rb") as f:
            return pickle.load(f)

    def rows(self) -> list[dict[str, Any]]:
        """Every finished row, ordered by lane and point."""
        done = self.done()
        return [self.load(lane, j)["row"] for lane in sorted(done) for j in range(done[lane])]

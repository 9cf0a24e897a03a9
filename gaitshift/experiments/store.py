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


STORE_FORMAT = 2
"""What a store's points mean beyond the sweep's identity, recorded beside it: 2, a lane that fell
or diverged restarts from its own random stream (1: from a fixed seed, and a diverged reduced
lane carried its non-finite state on). A store of another format is refused, not mixed."""


def _identity_text(identity: dict[str, Any]) -> str:
    import gaitshift
    return json.dumps({**identity, "store": {"format": STORE_FORMAT, "gaitshift": gaitshift.__version__}},
                      sort_keys=True, default=str)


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
        if old != _identity_text(identity):
            try:
                stored = json.loads(old or "")
                same_sweep = {k: v for k, v in stored.items() if k != "store"} == json.loads(
                    json.dumps(identity, default=str))
            except (ValueError, AttributeError):
                same_sweep = False
            if same_sweep:
                by = stored.get("store", {"format": 1})
                raise GaitshiftError(f"{root} holds this sweep's points from gaitshift {by.get('gaitshift', 'before 0.1.0')} "
                                     f"(store format {by.get('format', 1)}; this one writes {STORE_FORMAT}), which would "
                                     f"mix with today's; delete {root} to start over, or use another --out")
            raise GaitshiftError(f"{root} holds points of a different sweep; use another --out "
                                 f"or delete {root} to start over")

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

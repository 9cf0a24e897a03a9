"""Writing outputs safely: a temporary name in the target folder, then an atomic rename.

A crash or a Ctrl-C never leaves a half-written file under the final name.
"""
from __future__ import annotations

import contextlib
import dataclasses
import functools
import csv
import json
import os
import tempfile
from importlib import metadata
from pathlib import Path
from typing import Any, Iterator, Sequence

from ..errors import GaitshiftError


def ensure_dir(path: str | os.PathLike) -> Path:
    """Create an output folder, or fail with one line that says why."""
    p = Path(path)
    try:
        p.mkdir(parents=True, exist_ok=True)
    except OSError as e:
        raise GaitshiftError(f"cannot create output folder {p}: {e.strerror}") from None
    if not os.access(p, os.W_OK):
        raise GaitshiftError(f"output folder {p} is not writable")
    return p


@contextlib.contextmanager
def atomic_path(path: str | os.PathLike) -> Iterator[Path]:
    """Yield a temporary path beside ``path``; rename it onto ``path`` only if the block succeeds."""
    final = Path(path)
    ensure_dir(final.parent if str(final.parent) else ".")
    try:
        fd, tmp = tempfile.mkstemp(prefix=f".{final.name}.", suffix=".tmp" + final.suffix,
                                   dir=final.parent)
    except OSError as e:
        raise GaitshiftError(f"cannot write {final}: {e.strerror}") from None
    os.close(fd)
    make_public(tmp)
    try:
        yield Path(tmp)
        os.replace(tmp, final)
    finally:
        if os.path.exists(tmp):
            os.unlink(tmp)


def make_public(path: str | os.PathLike) -> None:
    """Give a mkstemp file (private, 0600) the permissions of an ordinary new file."""
    umask = os.umask(0)
    os.umask(umask)
    os.chmod(path, 0o666 & ~umask)


def write_json(path: str | os.PathLike, obj: Any) -> None:
    with atomic_path(path) as tmp:
        tmp.write_text(json.dumps(obj, indent=2, default=_jsonable) + "\n")


def write_csv(path: str | os.PathLike, rows: Sequence[dict[str, Any]]) -> None:
    """A tidy table: the union of the rows' keys as columns, in first-seen order."""
    columns: list[str] = []
    for r in rows:
        columns.extend(k for k in r if k not in columns)
    with atomic_path(path) as tmp, open(tmp, "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=columns)
        w.writeheader()
        w.writerows(rows)


def write_text(path: str | os.PathLike, text: str) -> None:
    with atomic_path(path) as tmp:
        tmp.write_text(text)


def read_csv(path: str | os.PathLike) -> list[dict[str, str]]:
    with open(path, newline="") as f:
        return list(csv.DictReader(f))


def _jsonable(x: Any) -> Any:
    if hasattr(x, "tolist"):  # numpy scalars and arrays
        return x.tolist()
    if dataclasses.is_dataclass(x):
        return dataclasses.asdict(x)
    return str(x)


@functools.lru_cache(maxsize=1)
def _versions() -> tuple[tuple[str, str], ...]:
    out = []
    for pkg in ("gaitshift", "numpy", "numba", "scipy", "mujoco", "rerun-sdk", "matplotlib"):
        try:
            out.append((pkg, metadata.version(pkg)))
        except metadata.PackageNotFoundError:
            out.append((pkg, "not installed"))
    return tuple(out)


def versions() -> dict[str, str]:
    """Versions of gaitshift and the packages whose numbers it reports (no imports needed).

    Read once per process: the metadata look-up costs ~40 ms, more than a short episode.
    """
    return dict(_versions())

"""Writing outputs safely: a temporary name in the target folder, then an atomic rename.

A crash or a Ctrl-C never leaves a half-written file under the final name.
"""
from __future__ import annotations

import contextlib
import dataclasses
import functools
import csv
import json
import math
import os
import re
import secrets
import socket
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
        raise GaitshiftError(f"cannot create output folder {p}: {e.strerror}; choose another path") from None
    if not os.access(p, os.W_OK):
        raise GaitshiftError(f"output folder {p} is not writable; choose another path")
    return p


def check_creatable(path: str | os.PathLike, what: str = "output folder") -> Path:
    """Fail (one line) unless ``path`` is, or could be created as, a writable folder -- without
    creating anything: the nearest existing ancestor must be a writable folder. An empty path (a
    script's unset variable) is refused: Path("") is the current folder."""
    if not str(path).strip():
        raise GaitshiftError(f"the {what} is an empty path ({str(path)!r}); name a folder, e.g. --out runs/x")
    p = Path(path)
    if p.exists():
        if not p.is_dir():
            raise GaitshiftError(f"{what} {p} exists and is not a folder; choose another path")
        if not os.access(p, os.W_OK | os.X_OK):
            raise GaitshiftError(f"{what} {p} is not writable; choose another path")
        _takes_files(p, f"{what} {p}")
        return p
    q = p.absolute()
    while not q.exists():
        if q.parent == q:
            break
        q = q.parent
    if not q.is_dir():
        raise GaitshiftError(f"cannot create {what} {p}: {q} is a file, not a folder; choose another path")
    if not os.access(q, os.W_OK | os.X_OK):
        raise GaitshiftError(f"cannot create {what} {p}: {q} is not writable; choose another path")
    _takes_files(q, f"cannot create {what} {p}: {q}")
    return p


OUTPUT_MARKERS = {"run": ("trajectory.npz",), "sweep": ("sweep.json", "store/identity.json"),
                  "compare": ("summary.json",), "fit": ("fit_identity.json", "fit.json"),
                  "reproduce": ("reproduce.json",)}
"""The files that say which command wrote a folder (a sweep's store is there before its table)."""


def check_out_folder(path: str | os.PathLike, kind: str) -> Path:
    """``check_creatable``, and a folder another command wrote (``OUTPUT_MARKERS``) is refused, so
    ``kind``'s files never mix with its (`run --force` too: it replaces a run's folder only)."""
    p = check_creatable(path)
    for other, markers in OUTPUT_MARKERS.items():
        found = next((m for m in markers if (p / m).exists()), None)
        if other != kind and found:
            raise GaitshiftError(f"{p} holds a {other}'s output ({found}); give {kind} another --out")
    return p


def _takes_files(folder: Path, what: str) -> None:
    """A folder that passes os.access can still refuse new files (root, where access always
    answers yes; /proc, a read-only mount): open an unnamed temporary there (Linux O_TMPFILE: no
    name ever appears; elsewhere a name removed at once)."""
    import tempfile
    try:
        with tempfile.TemporaryFile(dir=folder):
            pass
    except OSError:
        raise GaitshiftError(f"{what} does not take new files; choose another path") from None


def check_file_target(path: str | os.PathLike, suffixes: Sequence[str], what: str) -> Path:
    """Fail (one line) unless ``path`` has one of ``suffixes``, is not a folder, and its folder is
    (or could be created as) writable; creates nothing."""
    p = Path(path)
    if p.suffix.lower() not in suffixes:
        raise GaitshiftError(f"{what} {p}: unsupported suffix {p.suffix.lower()!r}; use one of {', '.join(suffixes)}")
    if p.is_dir():
        raise GaitshiftError(f"{what} {p} is a folder; give a file name ending in {suffixes[0]}")
    check_creatable(p.parent if str(p.parent) else ".", f"folder of {what}")
    return p


# -- temporaries ------------------------------------------------------------------------------
# A temporary is named ``.{final name}.{host}.{pid}-{random}.partial{suffix}`` beside its target:
# a kill -9 can leave one behind, and the next writer into that folder removes those whose
# process (on this host) is gone. Dask workers on other hosts are never touched.

_HOST = re.sub(r"[^A-Za-z0-9-]", "-", socket.gethostname())[:40] or "host"
_TEMP = re.compile(r"^\..+\.(?P<host>[A-Za-z0-9-]+)\.(?P<pid>\d+)-[0-9a-f]{8}\.partial(\.[A-Za-z0-9]+)?$")


_CLEANED: set[str] = set()


def _alive(pid: int) -> bool:
    if pid == os.getpid():
        return True
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True
    return True


def is_temporary(name: str) -> bool:
    return _TEMP.match(name) is not None


def clean_stale(folder: str | os.PathLike) -> list[Path]:
    """Remove the temporaries in ``folder`` left by gaitshift processes on this host that are
    gone (killed mid-write); returns what was removed."""
    removed = []
    try:
        entries = list(os.scandir(folder))
    except OSError:
        return removed
    for e in entries:
        m = _TEMP.match(e.name)
        if m and m.group("host") == _HOST and not _alive(int(m.group("pid"))):
            try:
                os.unlink(e.path)
                removed.append(Path(e.path))
            except OSError:
                pass
    return removed


def temporary_sibling(path: str | os.PathLike) -> Path:
    """Create (empty, ordinary permissions) and return a temporary file beside ``path``; stale
    temporaries of dead processes in that folder are removed first."""
    final = Path(path)
    folder = final.parent if str(final.parent) else Path(".")
    key = os.path.abspath(folder)
    if key not in _CLEANED:  # once per folder and process: a sweep writes thousands of points
        _CLEANED.add(key)
        clean_stale(folder)
    name = f".{final.name}.{_HOST}.{os.getpid()}-{secrets.token_hex(4)}.partial{final.suffix}"
    tmp = folder / name
    try:
        fd = os.open(tmp, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o666)
    except OSError as e:
        raise GaitshiftError(f"cannot write {final}: {e.strerror}; choose a writable folder") from None
    os.close(fd)
    return tmp


@contextlib.contextmanager
def atomic_path(path: str | os.PathLike) -> Iterator[Path]:
    """Yield a temporary path beside ``path``; rename it onto ``path`` only if the block succeeds."""
    final = Path(path)
    ensure_dir(final.parent if str(final.parent) else ".")
    tmp = temporary_sibling(final)
    try:
        yield tmp
        os.replace(tmp, final)
    finally:
        if os.path.exists(tmp):
            os.unlink(tmp)


def json_safe(x: Any) -> Any:
    """``x`` with numpy values as Python ones, dataclasses as dicts, and NaN/inf as None
    (strict JSON has no NaN)."""
    if isinstance(x, dict):
        return {str(k) if not isinstance(k, (str, int, float, bool)) or k is None else k: json_safe(v)
                for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [json_safe(v) for v in x]
    if isinstance(x, bool) or x is None or isinstance(x, (str, int)):
        return x
    if isinstance(x, float):
        return x if math.isfinite(x) else None
    if hasattr(x, "tolist"):  # numpy scalars and arrays
        return json_safe(x.tolist())
    if dataclasses.is_dataclass(x) and not isinstance(x, type):
        return json_safe(dataclasses.asdict(x))
    if isinstance(x, complex):
        return [json_safe(x.real), json_safe(x.imag)]
    return str(x)


def dumps(obj: Any, **kwargs: Any) -> str:
    """Strict JSON (non-finite floats become null; never NaN or Infinity)."""
    return json.dumps(json_safe(obj), allow_nan=False, **kwargs)


def write_json(path: str | os.PathLike, obj: Any) -> None:
    with atomic_path(path) as tmp:
        tmp.write_text(dumps(obj, indent=2) + "\n")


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

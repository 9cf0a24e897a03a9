"""Before/after check of a change that must not move a number (issue 8): run the README's jobs on
two revisions and diff every output they write.

    python tools/diff_outputs.py                      # HEAD against the working tree, short jobs
    python tools/diff_outputs.py --before v1 --after HEAD --full --keep /tmp/diff

Each side is a throwaway snapshot under a temporary folder: a git revision is exported with
``git archive`` (the repository itself is not touched: no worktree, no branch), the working tree is
copied as git sees it (tracked and untracked files, ignored ones left out). Each side runs with its
own copy first on ``PYTHONPATH`` and its own numba cache, with this interpreter (so both sides share
the installed dependencies; the script checks that each side imports its own gaitshift).

The short jobs (default, a few minutes on 2 cores) are the README's jobs on small grids and short
holds; ``--full`` runs them as the README gives them (videos and recordings left out: they are not
numbers). Compared: every CSV, JSON, NPZ, Markdown, XML and captured stdout, cell by cell, key by key,
array by array, exactly. Ignored: fields that legitimately differ between two runs of the same code
(versions, wall-clock times, timestamps, Optuna's datetimes) and each side's own folder in paths,
which is replaced by a placeholder. Figures (PNG), SQLite studies and the point stores' pickles are
not compared (their bytes carry timestamps or library state; their numbers are in the tables).

Prints one line per file (``identical`` / ``differs: <first differing key>`` / ``only in ...``;
``--every-key`` lists every differing key of a JSON file) and exits 1 on any difference, 2 when a
job fails on one side.
"""
from __future__ import annotations

import argparse
import csv
import fnmatch
import json
import os
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Any, Iterator

import numpy as np

REPO = Path(__file__).resolve().parent.parent
WORKTREE = "WORKTREE"
"""The --after (or --before) value that names the working tree as it is now."""
COMPARED = (".csv", ".json", ".npz", ".md", ".xml", ".txt")
SKIPPED_DIRS = ("points",)
"""Point-store folders: pickled rows and end states (the rows are in sweep.csv)."""
IGNORED_KEYS = ("versions", "version", "*wall*", "*timestamp*", "datetime_*", "elapsed*")
"""Keys (JSON) and columns (CSV) whose values differ between two runs of the same code: versions
(they carry the git state) and clocks."""
PLACEHOLDER = "<SIDE>"

# (name, argv): the output folder (or file) and the command; each job's stdout is compared too.
SHORT_JOBS: list[tuple[str, list[str]]] = [
    ("run_quadruped", ["run", "quadruped", "--omega", "1.5", "--duration", "4", "--out", "run_quadruped"]),
    ("ramp_biped", ["run", "biped", "--omega-ramp", "1.2:3.2:1", "--duration", "25", "--out", "ramp_biped"]),
    ("reduced_quadruped", ["reduced", "quadruped", "--omega", "1.5", "--json"]),
    ("stability_biped", ["stability", "biped", "--json"]),
    ("sweep_reduced", ["sweep", "reduced-quadruped", "--param", "omega", "--from", "0.5", "--to", "4.5", "--step",
                       "0.25", "--both-directions", "--out", "sweep_reduced"]),
    ("sweep_map", ["sweep", "reduced-quadruped", "--param", "omega", "--from", "0.5", "--to", "4", "--step", "0.5",
                   "--both-directions", "--map-param", "gamma_x", "--map-from", "0.5", "--map-to", "5",
                   "--map-step", "1.5", "--out", "sweep_map"]),
    ("sweep_embodied", ["sweep", "embodied-quadruped", "--param", "omega", "--from", "0.6", "--to", "3", "--step",
                        "1.2", "--both-directions", "--duration", "3", "--slow-duration", "3", "--workers", "2",
                        "--out", "sweep_embodied"]),
    ("compare_quadruped", ["compare", "quadruped", "--from", "1", "--to", "3", "--step", "1", "--both-directions",
                           "--duration", "3", "--slow-duration", "3", "--t-transient", "20", "--t-measure", "30",
                           "--workers", "2", "--out", "compare_quadruped"]),
    ("compare_biped", ["compare", "biped", "--from", "1", "--to", "3", "--step", "1", "--both-directions",
                       "--duration", "3", "--slow-duration", "3", "--t-transient", "20", "--t-measure", "30",
                       "--workers", "2", "--out", "compare_biped"]),
    ("fit_quadruped", ["fit", "quadruped", "--trials", "2", "--from", "1", "--to", "2", "--step", "1",
                       "--replicates", "1", "--duration", "2", "--slow-duration", "2", "--out", "fit_quadruped"]),
    ("reproduce", ["reproduce", "--quick", "--out", "reproduce"]),
]
FULL_JOBS: list[tuple[str, list[str]]] = [
    ("run_quadruped", ["run", "quadruped", "--omega", "1.5", "--duration", "20", "--out", "run_quadruped"]),
    ("ramp_biped", ["run", "biped", "--omega-ramp", "0.8:3.6:0.4", "--duration", "150", "--out", "ramp_biped"]),
    ("reduced_quadruped", ["reduced", "quadruped", "--omega", "1.5", "--json"]),
    ("stability_biped", ["stability", "biped", "--json"]),
    ("sweep_reduced", ["sweep", "reduced-quadruped", "--param", "omega", "--from", "0.5", "--to", "4.5", "--step",
                       "0.05", "--both-directions", "--out", "sweep_reduced"]),
    ("sweep_map", ["sweep", "reduced-quadruped", "--param", "omega", "--from", "0.5", "--to", "4", "--step", "0.1",
                   "--both-directions", "--map-param", "gamma_x", "--map-from", "0.5", "--map-to", "5",
                   "--map-step", "0.25", "--out", "sweep_map"]),
    ("sweep_embodied", ["sweep", "embodied-quadruped", "--param", "omega", "--from", "0.2", "--to", "5", "--step",
                        "0.2", "--both-directions", "--out", "sweep_embodied"]),
    ("compare_quadruped", ["compare", "quadruped", "--param", "omega", "--from", "0.2", "--to", "5", "--step", "0.2",
                           "--both-directions", "--out", "compare_quadruped"]),
    ("compare_biped", ["compare", "biped", "--from", "0.4", "--to", "3.8", "--step", "0.2", "--both-directions",
                       "--out", "compare_biped"]),
    ("fit_quadruped", ["fit", "quadruped", "--out", "fit_quadruped", "--trials", "60"]),
    ("reproduce", ["reproduce", "--out", "reproduce"]),
]


# ---------------------------------------------------------------------------------------------
# The two sides


def snapshot(rev: str, dest: Path) -> None:
    """The sources of ``rev`` (a git revision, or WORKTREE) copied into ``dest``."""
    dest.mkdir(parents=True)
    if rev == WORKTREE:
        names = subprocess.run(["git", "ls-files", "-z", "--cached", "--others", "--exclude-standard"],
                               cwd=REPO, check=True, capture_output=True).stdout.split(b"\0")
        for raw in names:
            if not raw:
                continue
            src = REPO / os.fsdecode(raw)
            if src.is_file():  # a file deleted but not yet staged is listed and absent
                (dest / src.relative_to(REPO)).parent.mkdir(parents=True, exist_ok=True)
                shutil.copy2(src, dest / src.relative_to(REPO))
        return
    archive = subprocess.run(["git", "archive", "--format=tar", rev], cwd=REPO, capture_output=True)
    if archive.returncode:
        sys.exit(f"diff_outputs: git archive {rev!r} failed: {archive.stderr.decode().strip()}")
    subprocess.run(["tar", "-x", "-C", str(dest)], input=archive.stdout, check=True)


def side_env(src: Path, cache: Path) -> dict[str, str]:
    env = dict(os.environ)
    env["PYTHONPATH"] = str(src) + (os.pathsep + env["PYTHONPATH"] if env.get("PYTHONPATH") else "")
    env["NUMBA_CACHE_DIR"] = str(cache)
    env.pop("MUJOCO_GL", None)  # both sides choose the GL backend the same way (none is needed here)
    return env


def check_import(src: Path, env: dict[str, str]) -> None:
    """Each side must import its own gaitshift, not the installed (editable) one."""
    out = subprocess.run([sys.executable, "-c", "import gaitshift; print(gaitshift.__file__)"], env=env,
                         cwd=src, capture_output=True, text=True)
    path = Path(out.stdout.strip() or "?").resolve()
    if out.returncode or src.resolve() not in path.parents:
        sys.exit(f"diff_outputs: the side in {src} imports gaitshift from {path}, not its own copy "
                 f"({out.stderr.strip()[-300:]})")


def run_side(label: str, src: Path, out: Path, jobs: list[tuple[str, list[str]]], env: dict[str, str],
             verbose: bool) -> dict[str, str]:
    """Run every job in ``out``; returns {job: error} for the jobs that failed."""
    out.mkdir(parents=True)
    failed = {}
    for name, argv in jobs:
        t0 = time.perf_counter()
        p = subprocess.run([sys.executable, "-m", "gaitshift.cli", *argv, *(["--no-progress"] if _bar(argv) else [])],
                           cwd=out, env=env, capture_output=True, text=True)
        (out / f"{name}.stdout.txt").write_text(p.stdout)
        if p.returncode:
            failed[name] = (p.stderr.strip().splitlines() or ["exit %d" % p.returncode])[-1]
        if verbose:
            print(f"  {label}: {name} {time.perf_counter() - t0:.1f} s"
                  + (f"  FAILED: {failed[name]}" if name in failed else ""), file=sys.stderr)
    return failed


def _bar(argv: list[str]) -> bool:
    return argv[0] in ("run", "sweep", "compare", "fit", "reproduce")


# ---------------------------------------------------------------------------------------------
# Comparing


def _ignored(key: str) -> bool:
    return any(fnmatch.fnmatch(key.lower(), pat) for pat in IGNORED_KEYS)


def _norm(value: Any, roots: tuple[str, ...]) -> Any:
    if isinstance(value, str):
        for root in roots:
            value = value.replace(root, PLACEHOLDER)
    return value


def diff_json(a: Any, b: Any, path: str, ra: tuple[str, ...], rb: tuple[str, ...]) -> str | None:
    """The first differing key (dotted path) with both values, or None."""
    found = json_differences(a, b, path, ra, rb, first=True)
    return found[0] if found else None


def json_differences(a: Any, b: Any, path: str, ra: tuple[str, ...], rb: tuple[str, ...], *,
                     first: bool = False) -> list[str]:
    """Every differing key (or only the first, with ``first``), each with both values."""
    out: list[str] = []
    if isinstance(a, dict) and isinstance(b, dict):
        for k in sorted(set(a) | set(b), key=str):
            if _ignored(str(k)):
                continue
            if k not in a or k not in b:
                out.append(f"{path}{k} (only in {'after' if k not in a else 'before'})")
            else:
                out += json_differences(a[k], b[k], f"{path}{k}.", ra, rb, first=first)
            if first and out:
                break
        return out
    if isinstance(a, list) and isinstance(b, list):
        if len(a) != len(b):
            return [f"{path.rstrip('.')} (length {len(a)} vs {len(b)})"]
        for i, (x, y) in enumerate(zip(a, b)):
            out += json_differences(x, y, f"{path}{i}.", ra, rb, first=first)
            if first and out:
                break
        return out
    x, y = _norm(a, ra), _norm(b, rb)
    # bit for bit: 1 and 1.0 differ in a file, and so does -0.0 from 0.0 (repr compares both)
    if type(x) is not type(y) or repr(x) != repr(y):
        return [f"{path.rstrip('.')}: {_short(a)} vs {_short(b)}"]
    return []


def diff_csv(pa: Path, pb: Path, ra: tuple[str, ...], rb: tuple[str, ...]) -> str | None:
    with open(pa, newline="") as fa, open(pb, newline="") as fb:
        A, B = list(csv.reader(fa)), list(csv.reader(fb))
    if not A or not B:
        return None if A == B else "one file is empty"
    ha, hb = A[0], B[0]
    keep_a = [i for i, h in enumerate(ha) if not _ignored(h)]
    keep_b = [i for i, h in enumerate(hb) if not _ignored(h)]
    if [ha[i] for i in keep_a] != [hb[i] for i in keep_b]:
        extra = sorted(set(ha) ^ set(hb))
        return f"header ({', '.join(extra[:3]) if extra else 'column order'})"
    if len(A) != len(B):
        return f"rows ({len(A) - 1} vs {len(B) - 1})"
    for r, (x, y) in enumerate(zip(A[1:], B[1:]), start=1):
        for i, j in zip(keep_a, keep_b):
            u, v = (_norm(x[i], ra) if i < len(x) else None), (_norm(y[j], rb) if j < len(y) else None)
            if u != v:
                return f"row {r} column {ha[i]}: {_short(u)} vs {_short(v)}"
    return None


def diff_npz(pa: Path, pb: Path) -> str | None:
    with np.load(pa, allow_pickle=False) as za, np.load(pb, allow_pickle=False) as zb:
        if set(za.files) != set(zb.files):
            return f"arrays ({', '.join(sorted(set(za.files) ^ set(zb.files))[:3])})"
        for k in sorted(za.files):
            x, y = za[k], zb[k]
            if x.dtype != y.dtype or x.shape != y.shape:
                return f"{k}: {x.dtype}{x.shape} vs {y.dtype}{y.shape}"
            if x.tobytes() != y.tobytes():  # bytes: NaN equals NaN, -0.0 differs from 0.0
                flat_x, flat_y = x.reshape(-1), y.reshape(-1)
                i = next(i for i in range(flat_x.size) if flat_x[i:i + 1].tobytes() != flat_y[i:i + 1].tobytes())
                idx = np.unravel_index(i, x.shape) if x.ndim else ()
                return f"{k}[{', '.join(map(str, idx))}]: {_short(flat_x[i])} vs {_short(flat_y[i])}"
    return None


def diff_text(pa: Path, pb: Path, ra: tuple[str, ...], rb: tuple[str, ...]) -> str | None:
    A, B = pa.read_text().splitlines(), pb.read_text().splitlines()
    for i, (x, y) in enumerate(zip(A, B), start=1):
        if _norm(x, ra) != _norm(y, rb):
            return f"line {i}: {_short(x)} vs {_short(y)}"
    return None if len(A) == len(B) else f"lines ({len(A)} vs {len(B)})"


def _short(v: Any, n: int = 60) -> str:
    s = repr(v)
    return s if len(s) <= n else s[: n - 3] + "..."


def compare_file(pa: Path, pb: Path, ra: tuple[str, ...], rb: tuple[str, ...], every_key: bool = False) -> str | None:
    suffix = pa.suffix.lower()
    try:
        if suffix == ".json":
            found = json_differences(json.loads(pa.read_text()), json.loads(pb.read_text()), "", ra, rb,
                                     first=not every_key)
            return "; ".join(found) if found else None
        if suffix == ".csv":
            return diff_csv(pa, pb, ra, rb)
        if suffix == ".npz":
            return diff_npz(pa, pb)
        return diff_text(pa, pb, ra, rb)
    except (ValueError, OSError, UnicodeDecodeError) as e:
        return f"unreadable ({type(e).__name__}: {e})"


def outputs(root: Path) -> Iterator[Path]:
    for p in sorted(root.rglob("*")):
        if p.is_file() and p.suffix.lower() in COMPARED and not set(p.relative_to(root).parts) & set(SKIPPED_DIRS):
            yield p.relative_to(root)


def compare_trees(a: Path, b: Path, ra: tuple[str, ...], rb: tuple[str, ...],
                  every_key: bool = False) -> list[tuple[str, str | None]]:
    """(file, None if identical else the first difference) for every output of either side."""
    fa, fb = set(outputs(a)), set(outputs(b))
    out = []
    for rel in sorted(fa | fb):
        if rel not in fb:
            out.append((str(rel), "only in before"))
        elif rel not in fa:
            out.append((str(rel), "only in after"))
        else:
            out.append((str(rel), compare_file(a / rel, b / rel, ra, rb, every_key)))
    return out


# ---------------------------------------------------------------------------------------------


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0], formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--before", default="HEAD", help=f"git revision, or {WORKTREE} (default: HEAD)")
    p.add_argument("--after", default=WORKTREE, help=f"git revision, or {WORKTREE} (default: the working tree)")
    p.add_argument("--full", action="store_true", help="the README's jobs as given (hours on 2 cores), not the short ones")
    p.add_argument("--only", action="append", default=[], metavar="JOB",
                   help="run only this job (repeatable): " + ", ".join(n for n, _ in SHORT_JOBS))
    p.add_argument("--keep", metavar="DIR", help="work in DIR (created, must not exist) and keep it")
    p.add_argument("--every-key", action="store_true",
                   help="list every differing key of a JSON file, not only the first")
    p.add_argument("--quiet", action="store_true", help="no per-job timings on stderr")
    args = p.parse_args(argv)
    jobs = FULL_JOBS if args.full else SHORT_JOBS
    if args.only:
        unknown = sorted(set(args.only) - {n for n, _ in jobs})
        if unknown:
            p.error(f"unknown job {unknown[0]!r}; valid: {', '.join(n for n, _ in jobs)}")
        jobs = [j for j in jobs if j[0] in args.only]
    if args.keep and Path(args.keep).exists():
        p.error(f"--keep {args.keep} exists; give a new folder")
    work = Path(args.keep).resolve() if args.keep else Path(tempfile.mkdtemp(prefix="gaitshift-diff-"))
    work.mkdir(parents=True, exist_ok=True)
    try:
        sides = {}
        for label, rev in (("before", args.before), ("after", args.after)):
            src = work / label / "src"
            snapshot(rev, src)
            env = side_env(src, work / label / "numba_cache")
            check_import(src, env)
            sides[label] = (src, work / label / "out", env)
        failed = {}
        for label, (src, out, env) in sides.items():
            t0 = time.perf_counter()
            failed[label] = run_side(label, src, out, jobs, env, not args.quiet)
            if not args.quiet:
                print(f"{label} ({args.before if label == 'before' else args.after}): "
                      f"{time.perf_counter() - t0:.0f} s", file=sys.stderr)
        # each side's own folders as they may appear in paths and messages
        roots = {label: (str(out), str(src), str(work / label)) for label, (src, out, _) in sides.items()}
        rows = compare_trees(sides["before"][1], sides["after"][1], roots["before"], roots["after"], args.every_key)
        width = max((len(r) for r, _ in rows), default=0)
        for rel, d in rows:
            print(f"{rel:<{width}}  {'identical' if d is None else 'differs: ' + d}")
        for label in ("before", "after"):
            for name, err in failed[label].items():
                print(f"job {name} failed {label}: {err}")
        n_diff = sum(d is not None for _, d in rows)
        print(f"{len(rows)} files, {len(rows) - n_diff} identical, {n_diff} differ "
              f"({args.before} vs {args.after}{', full jobs' if args.full else ''})")
        if failed["before"] or failed["after"]:
            return 2
        return 1 if n_diff else 0
    finally:
        if not args.keep:
            shutil.rmtree(work, ignore_errors=True)


if __name__ == "__main__":
    sys.exit(main())

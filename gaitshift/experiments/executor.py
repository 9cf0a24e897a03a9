"""Running a sweep's lanes in parallel: in this process, in local worker processes, or on Dask.

Continuation is sequential along the swept parameter, so the unit of parallel work is a *group of
lanes* (directions, values of a second parameter, seeds). Workers save every finished point into the
sweep's ``PointStore`` themselves, so an interrupted sweep resumes from the store whatever ran it.
Local workers start by ``spawn``: forking a process that holds an EGL context or numba's threads
can hang. With Dask the ``--out`` folder must be reachable by the workers (a shared filesystem).
"""
from __future__ import annotations

import multiprocessing
import os
import time
from concurrent.futures import FIRST_EXCEPTION, ProcessPoolExecutor, wait
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Protocol, Sequence

from tqdm import tqdm

from ..errors import GaitshiftError
from .store import PointStore
from .sweep import Lane, PointRunner, continuation

EXECUTORS = ("serial", "local", "dask")


class RunnerSpec(Protocol):
    """A small picklable recipe that builds a ``PointRunner`` inside a worker."""

    def build(self) -> PointRunner: ...


@dataclass(frozen=True)
class SweepJob:
    spec: Any
    """A ``RunnerSpec``."""
    param: str
    seed: int
    perturbation: float
    store_dir: str
    identity: dict[str, Any]


def run_group(job: SweepJob, lanes: Sequence[Lane]) -> int:
    """Worker entry point: run these lanes to the end, saving each point; returns points run."""
    store = PointStore(job.store_dir, job.identity)
    before = store.count()
    continuation(job.spec.build(), job.param, lanes, seed=job.seed, perturbation=job.perturbation,
                 progress=False, store=store)
    return store.count() - before


def split(lanes: Sequence[Lane], groups: int) -> list[list[Lane]]:
    """Round-robin groups of lanes (up and down of one map row land in different groups)."""
    groups = max(1, min(groups, len(lanes)))
    return [list(lanes[i::groups]) for i in range(groups)]


def run_sweep(job: SweepJob, lanes: Sequence[Lane], *, executor: str = "local", workers: int | None = None,
              scheduler: str | None = None, progress: bool = True) -> list[dict[str, Any]]:
    """Run every lane (resuming from the store) and return the full table, ordered by lane and point."""
    if executor not in EXECUTORS:
        raise GaitshiftError(f"unknown executor {executor!r}; valid: {', '.join(EXECUTORS)}")
    store = PointStore(job.store_dir, job.identity)
    total = len(lanes) * (len(lanes[0].values) if lanes else 0)
    if executor == "serial":
        return continuation(job.spec.build(), job.param, lanes, seed=job.seed, perturbation=job.perturbation,
                            progress=progress, store=store)
    n = workers or os.cpu_count() or 1
    if n < 1:
        raise GaitshiftError(f"--workers must be at least 1, got {n}")
    groups = split(lanes, n)
    bar = tqdm(total=total, initial=store.count(), desc=f"sweep {job.param} ({executor}, {len(groups)} workers)",
               unit="pt", disable=not progress, leave=False)
    try:
        if executor == "local":
            ctx = multiprocessing.get_context("spawn")
            with ProcessPoolExecutor(max_workers=len(groups), mp_context=ctx) as pool:
                futures = [pool.submit(run_group, job, g) for g in groups]
                _watch(futures, store, bar, lambda fs: wait(fs, timeout=0.5, return_when=FIRST_EXCEPTION))
        else:
            _run_dask(job, groups, scheduler, store, bar)
    finally:
        bar.close()
    return store.rows()


def _watch(futures: list[Any], store: PointStore, bar: tqdm, waiter: Any) -> None:
    while True:
        done, pending = waiter(futures)
        bar.n = store.count()
        bar.refresh()
        for f in done:
            if f.exception() is not None:
                raise f.exception()
        if not pending:
            return


def _run_dask(job: SweepJob, groups: list[list[Lane]], scheduler: str | None, store: PointStore, bar: tqdm) -> None:
    if not scheduler:
        raise GaitshiftError("--executor dask needs --scheduler ADDRESS (e.g. tcp://127.0.0.1:8786)")
    try:
        from distributed import Client
        from distributed import wait as dask_wait
    except ImportError:
        raise GaitshiftError("--executor dask needs dask.distributed: pip install 'dask[distributed]'") from None
    try:
        client = Client(scheduler, timeout=10)
    except (OSError, TimeoutError) as e:
        raise GaitshiftError(f"cannot reach the Dask scheduler at {scheduler}: {e}") from None
    with client:
        futures = [client.submit(run_group, job, g, pure=False) for g in groups]

        def waiter(fs: list[Any]) -> tuple[set[Any], set[Any]]:
            try:
                dask_wait(fs, timeout=0.5)
            except TimeoutError:
                pass
            done = {f for f in fs if f.done()}
            return done, set(fs) - done
        _watch(futures, store, bar, waiter)


def store_path(out: str | os.PathLike) -> str:
    return str(Path(out) / "store")

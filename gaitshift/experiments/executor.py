"""Running a sweep's lanes in parallel: in this process, in local worker processes, or on Dask.

Continuation is sequential along the swept parameter, so the unit of parallel work is a *group of
lanes* (directions, values of a second parameter, seeds). Workers save every finished point into the
sweep's ``PointStore`` themselves, so an interrupted sweep resumes from the store whatever ran it.
Local workers start by ``spawn``: forking a process that holds an EGL context or numba's threads
can hang. With Dask the ``--out`` folder must be reachable by the workers (a shared filesystem).

Local workers die with their parent, whatever ends it: each one asks Linux for SIGKILL when its
parent dies (``prctl(PR_SET_PDEATHSIG)``) and also watches its parent's pid from a daemon thread
(for other systems, and for a parent that is replaced). Workers ignore SIGINT (a Ctrl-C at a
terminal reaches the whole process group): the parent handles it and kills them, so a Ctrl-C ends
the sweep at once; the points saved so far stay in the store.
"""
from __future__ import annotations

import ctypes
import math
import multiprocessing
import os
import signal
import sys
import threading
import time
from concurrent.futures import FIRST_EXCEPTION, ProcessPoolExecutor, wait
from concurrent.futures.process import BrokenProcessPool
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Callable, Protocol, Sequence

from tqdm import tqdm

from ..errors import GaitshiftError
from .store import PointStore
from .sweep import Lane, PointRunner, continuation, loop_units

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


PARENT_POLL_S = 0.25
"""How often a worker checks that its parent is still there."""


def die_with_parent(parent_pid: int) -> None:
    """End this process when ``parent_pid`` (its parent) is gone: PR_SET_PDEATHSIG on Linux, plus
    a daemon thread that polls ``os.getppid()``."""
    if sys.platform.startswith("linux"):
        try:
            libc = ctypes.CDLL(None, use_errno=True)
            libc.prctl(1, int(signal.SIGKILL), 0, 0, 0)  # PR_SET_PDEATHSIG = 1
        except (OSError, AttributeError):
            pass
    if os.getppid() != parent_pid:  # the parent died before the request took effect
        os._exit(1)

    def watch() -> None:
        while True:
            if os.getppid() != parent_pid:
                os._exit(1)
            time.sleep(PARENT_POLL_S)
    threading.Thread(target=watch, name="gaitshift-parent-watch", daemon=True).start()


def _worker_init(parent_pid: int) -> None:
    # tqdm would create a multiprocessing lock (a named semaphore) on first use; a killed worker
    # cannot release it, and the resource tracker then warns about it. Workers draw no bars.
    tqdm.set_lock(threading.RLock())
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    signal.pthread_sigmask(signal.SIG_UNBLOCK, {signal.SIGINT})
    die_with_parent(parent_pid)


def _kill_pool(pool: ProcessPoolExecutor) -> None:
    procs = list(getattr(pool, "_processes", {}).values())
    for p in procs:
        try:
            p.kill()
        except (OSError, ValueError):
            pass
    for p in procs:
        try:
            p.join(timeout=2.0)
        except (OSError, ValueError, AssertionError):
            pass


_QUIET_TRACKER = "ignore:resource_tracker:UserWarning"
"""After a kill -9 of the sweep, multiprocessing's resource tracker removes the pool's semaphores
(its job) and warns that it did; the tracker takes its warning filters from sys.warnoptions."""


def _spawn_pool(workers: int) -> ProcessPoolExecutor:
    """Local workers started by spawn, each dying with this process (``_worker_init``)."""
    if _QUIET_TRACKER not in sys.warnoptions:
        sys.warnoptions.append(_QUIET_TRACKER)
    return ProcessPoolExecutor(max_workers=max(1, workers), mp_context=multiprocessing.get_context("spawn"),
                               initializer=_worker_init, initargs=(os.getpid(),))


def _submit(pool: ProcessPoolExecutor, fn: Callable[..., Any], tasks: Sequence[tuple[Any, ...]]) -> list[Any]:
    """fn(*task) for each task submitted to ``pool``. Children inherit the signal mask: SIGINT stays
    blocked in them until their initializer has set it to SIG_IGN, so a Ctrl-C during start-up
    cannot print a child's traceback."""
    main_thread = threading.current_thread() is threading.main_thread()
    if main_thread:
        signal.pthread_sigmask(signal.SIG_BLOCK, {signal.SIGINT})
    try:
        return [pool.submit(fn, *task) for task in tasks]
    finally:
        if main_thread:
            signal.pthread_sigmask(signal.SIG_UNBLOCK, {signal.SIGINT})


def run_tasks(fn: Callable[..., Any], tasks: Sequence[tuple[Any, ...]], workers: int,
              on_done: Callable[[int], None] | None = None) -> list[Any]:
    """fn(*task) for each task, in the tasks' order. workers 1: here, one after another; more: in
    spawned local workers that die with their parent (a Ctrl-C kills them, as a sweep's).
    ``on_done`` hears each task's index as it finishes. fn must be importable by name."""
    if workers <= 1 or len(tasks) <= 1:
        out = []
        for i, task in enumerate(tasks):
            out.append(fn(*task))
            if on_done is not None:
                on_done(i)
        return out
    pool = _spawn_pool(min(workers, len(tasks)))
    try:
        try:
            futures = _submit(pool, fn, tasks)
            index = {f: i for i, f in enumerate(futures)}
            pending = set(futures)
            while pending:
                done, pending = wait(pending, timeout=0.5, return_when=FIRST_EXCEPTION)
                for f in done:
                    if f.exception() is not None:
                        raise f.exception()
                    if on_done is not None:
                        on_done(index[f])
        except BrokenProcessPool:
            raise GaitshiftError("a worker died (killed, or out of memory); rerun the command") from None
        return [f.result() for f in futures]
    except BaseException:
        _kill_pool(pool)
        raise
    finally:
        pool.shutdown(wait=True, cancel_futures=True)


def split(lanes: Sequence[Lane], groups: int) -> list[list[Lane]]:
    """Round-robin groups of lane chains (up and down of one map row land in different groups,
    unless the down lane follows the up lane: a loop runs in one group, in order)."""
    units = loop_units(lanes)
    groups = max(1, min(groups, len(units)))
    return [[lane for unit in units[i::groups] for lane in unit] for i in range(groups)]


def run_sweep(job: SweepJob, lanes: Sequence[Lane], *, executor: str = "local", workers: int | None = None,
              scheduler: str | None = None, progress: bool = True) -> list[dict[str, Any]]:
    """Run every lane (resuming from the store) and return the full table, ordered by lane and point."""
    return run_sweeps([(job, lanes)], executor=executor, workers=workers, scheduler=scheduler,
                      progress=progress)[0]


def run_sweeps(jobs: Sequence[tuple[SweepJob, Sequence[Lane]]], *, executor: str = "local",
               workers: int | None = None, scheduler: str | None = None, progress: bool = True
               ) -> list[list[dict[str, Any]]]:
    """Several sweeps (each a job and its lanes, e.g. one per seed) on one pool of workers, so the
    workers are shared among them: a hysteresis loop is one unit of work, and a compare of three
    seeds' loops would otherwise run one loop at a time however many cores there are. Each job's
    table is the one ``run_sweep`` gives it alone."""
    # every check before a store is opened: a refused sweep leaves no store behind
    if executor not in EXECUTORS:
        raise GaitshiftError(f"unknown executor {executor!r}; valid: {', '.join(EXECUTORS)}")
    n = workers if workers is not None else (os.cpu_count() or 1)
    if isinstance(n, bool) or not isinstance(n, int) or n < 1:
        raise GaitshiftError(f"--workers must be a whole number >= 1, got {n!r}")
    if executor == "dask" and not scheduler:
        raise GaitshiftError("--executor dask needs --scheduler ADDRESS (e.g. tcp://127.0.0.1:8786)")
    for job, _ in jobs:
        if not (isinstance(job.perturbation, (int, float)) and math.isfinite(job.perturbation)
                and job.perturbation >= 0):
            raise GaitshiftError(f"--perturbation must be a finite number >= 0, got {job.perturbation!r}")
        if isinstance(job.seed, bool) or not isinstance(job.seed, int) or job.seed < 0:
            raise GaitshiftError(f"--seed must be a whole number >= 0, got {job.seed!r}")
    if len({job.store_dir for job, _ in jobs}) != len(jobs):
        raise ValueError("each sweep of run_sweeps needs its own store")
    stores = [PointStore(job.store_dir, job.identity) for job, _ in jobs]
    if executor == "serial":
        return [continuation(job.spec.build(), job.param, lanes, seed=job.seed, perturbation=job.perturbation,
                             progress=progress, store=store) for (job, lanes), store in zip(jobs, stores)]
    tasks = [(job, group) for job, lanes in jobs for group in split(lanes, n)]
    total = sum(len(lanes) * (len(lanes[0].values) if lanes else 0) for _, lanes in jobs)

    def count() -> int:
        return sum(s.count() for s in stores)
    bar = tqdm(total=total, initial=count(), unit="pt", disable=not progress, leave=False,
               desc=f"sweep {jobs[0][0].param if jobs else ''} ({executor}, {min(n, len(tasks))} workers)")
    try:
        if executor == "local":
            _run_local(tasks, min(n, len(tasks)), count, bar)
        else:
            _run_dask(tasks, scheduler, count, bar)
    finally:
        bar.close()
    if count() < total:  # every task ended, yet points are missing: the workers wrote elsewhere
        where = ", ".join(sorted({str(Path(job.store_dir)) for job, _ in jobs}))
        raise GaitshiftError(f"the workers finished but {where} holds {count()} of {total} points: is the folder on a "
                             "filesystem every worker shares (and writes to)? Rerun the same command to resume")
    return [store.rows() for store in stores]


def _run_local(tasks: list[tuple[SweepJob, list[Lane]]], workers: int, count: Callable[[], int], bar: tqdm) -> None:
    pool = _spawn_pool(workers)
    try:
        try:
            futures = _submit(pool, run_group, tasks)
            _watch(futures, count, bar, lambda fs: wait(fs, timeout=0.5, return_when=FIRST_EXCEPTION))
        except BrokenProcessPool:
            raise GaitshiftError("a sweep worker died (killed, or out of memory); the points it saved are "
                                 "kept: rerun the same command to resume") from None
    except BaseException:
        _kill_pool(pool)
        raise
    finally:
        pool.shutdown(wait=True, cancel_futures=True)


def _watch(futures: list[Any], count: Callable[[], int], bar: tqdm, waiter: Any) -> None:
    while True:
        done, pending = waiter(futures)
        bar.n = count()
        bar.refresh()
        for f in done:
            if f.exception() is not None:
                raise f.exception()
        if not pending:
            return


def _run_dask(tasks: list[tuple[SweepJob, list[Lane]]], scheduler: str | None, count: Callable[[], int],
              bar: tqdm) -> None:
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
        futures = [client.submit(run_group, job, g, pure=False) for job, g in tasks]

        def waiter(fs: list[Any]) -> tuple[set[Any], set[Any]]:
            try:
                dask_wait(fs, timeout=0.5)
            except TimeoutError:
                pass
            done = {f for f in fs if f.done()}
            return done, set(fs) - done
        try:
            _watch(futures, count, bar, waiter)
        except BaseException:
            try:  # do not leave the cluster computing a sweep nobody waits for
                client.cancel(futures)
            except Exception:  # noqa: BLE001 - the connection may be gone already
                pass
            raise


def store_path(out: str | os.PathLike) -> str:
    """The sweep's store, absolute: a Dask worker runs in its own folder, where a relative path
    would put the points out of the sweep's reach."""
    return str(Path(out).resolve() / "store")


# -- sizes, checked before any work ------------------------------------------------------------

ALLOW_LARGE = "--allow-large"
LIMITS = {
    "memory_bytes": 4 * 2**30,
    "reduced_steps": 5e8,           # one reduced sweep, all lanes: ~3 min at ~2.8 M steps/s
    "reduced_run_steps": 1e8,       # one reduced run (one lane): ~1 min
    "sweep_points": 200_000,
    "embodied_sim_s": 50_000.0,     # one embodied sweep: ~7 min on 2 workers at ~60x real time
    "fit_sim_s": 500_000.0,         # one fit, all trials: ~1 h on 2 cores at ~120x real time each
    "episode_physics_steps": 2_000_000,  # one episode: 4000 s of body time at the 2 ms step, ~5 min
    "video_frames": 20_000,         # ~25 min of rendering at ~14 frames/s on a CPU
}
"""Work past these is refused unless --allow-large (memory past 80 % of the machine always is)."""
REDUCED_STEPS_PER_S = 2.5e6
EMBODIED_REALTIME = 60.0
"""Simulated seconds per wall second of one sweep worker (benchmarks/sweeps.py: 1040 s in 17 s,
with start-up); a bare episode runs ~100x real time."""


def human_bytes(n: float) -> str:
    for unit in ("B", "KiB", "MiB", "GiB", "TiB", "PiB"):
        if n < 1024 or unit == "PiB":
            return f"{n:.3g} {unit}"
        n /= 1024
    return f"{n:.3g} PiB"


def human_time(s: float) -> str:
    if s < 90:
        return f"{s:.0f} s"
    if s < 5400:
        return f"{s / 60:.0f} min"
    if s < 48 * 3600:
        return f"{s / 3600:.1f} h"
    return f"{s / 86400:.3g} days"


def physical_memory() -> int | None:
    try:
        return int(os.sysconf("SC_PAGE_SIZE") * os.sysconf("SC_PHYS_PAGES"))
    except (ValueError, OSError, AttributeError):
        return None


def count(x: float) -> str:
    """A count for a message: with thousands separators, or 3 digits past 1e12 (not the 300 digits
    of a --duration 1e300)."""
    return f"{x:,.0f}" if x < 1e12 else f"{x:.3g}"


def check_size(what: str, figure: float, limit_key: str, allow_large: bool, *, unit: str = "",
               eta_s: float | None = None) -> None:
    """Refuse (one line, with the figure and the flag that allows it) work past ``LIMITS[key]``."""
    limit = LIMITS[limit_key]
    if figure > limit and not allow_large:
        eta = f", about {human_time(eta_s)}" if eta_s is not None else ""
        raise GaitshiftError(f"{what} = {count(figure)}{unit}{eta}, past the limit of {limit:,.0f}{unit}; "
                             f"make it smaller, or pass {ALLOW_LARGE} to run it anyway")


def check_memory(what: str, nbytes: float, allow_large: bool) -> None:
    """Refuse work whose arrays would not fit: past 4 GiB unless --allow-large; past 80 % of this
    machine's memory always (it would die of a MemoryError, or swap)."""
    phys = physical_memory()
    if phys is not None and nbytes > 0.8 * phys:
        raise GaitshiftError(f"{what} needs about {human_bytes(nbytes)} of memory; this machine has "
                             f"{human_bytes(phys)}: make it smaller")
    if nbytes > LIMITS["memory_bytes"] and not allow_large:
        raise GaitshiftError(f"{what} needs about {human_bytes(nbytes)} of memory, past the limit of "
                             f"{human_bytes(LIMITS['memory_bytes'])}; make it smaller, or pass {ALLOW_LARGE}")


def check_reduced_cost(settings: Any, n_lanes: int, n_points: int, n_state: int, allow_large: bool,
                       what: str = "the sweep") -> None:
    """Steps, samples and memory of a reduced run or sweep (``settings``: a RunSettings)."""
    n_tr, n_me, every = settings.steps()
    steps = float(n_tr + n_me) * n_lanes * n_points
    key = "reduced_run_steps" if n_lanes * n_points == 1 else "reduced_steps"
    check_size(f"{what}: {count(n_lanes * n_points)} point(s) x {count(n_tr + n_me)} RK4 steps (dt {settings.dt:g})",
               steps, key, allow_large, unit=" steps", eta_s=steps / REDUCED_STEPS_PER_S)
    samples = -(-n_me // every)
    # samples + accumulator samples + converted copies, for one point's batch of lanes
    check_memory(what, 8.0 * samples * n_lanes * (3 * n_state + 8), allow_large)


def check_embodied_cost(spec: Any, lanes: Sequence[Lane], param: str, workers: int, allow_large: bool,
                        what: str = "the embodied sweep", sweeps: int = 1) -> None:
    """Points, simulated seconds and per-point steps of ``sweeps`` embodied sweeps of these lanes
    (one per seed, sharing the workers: ``run_sweeps``; ``spec``: an EmbodiedRunnerSpec). Every
    point's config is built and the longest one is preflighted (model file, control period), so a
    bad setting fails here, not in a worker."""
    points = sweeps * sum(len(l.values) for l in lanes)
    check_size(f"{what}: its points", points, "sweep_points", allow_large)
    runner = spec.build()
    worst = None
    for lane in lanes:
        for v in lane.values:
            # every point's config is built here, with its checks (a swept gain that a reflex needs
            # nonzero, a phase advance past the control period, a lift past its servos' range), so no
            # worker meets a refusal mid-sweep; the longest is kept to be preflighted
            c = runner.config_for({**lane.fixed, param: v}, 0)
            c.check_lift_reach()
            if worst is None or (c.duration, c.omega) > (worst.duration, worst.omega):
                worst = c
    base = {"omega": float(runner.base.omega), "sigma": float(runner.base.sigma)}
    sim_s = 0.0
    for lane in lanes:
        for v in lane.values:
            point = {**base, **lane.fixed, param: v}
            sim_s += sweeps * spec.seconds(float(point["omega"]), float(point["sigma"]))
    check_size(f"{what}: {points:,} points of body time", sim_s, "embodied_sim_s", allow_large, unit=" s",
               eta_s=sim_s / EMBODIED_REALTIME / max(1, min(workers, sweeps * len(loop_units(lanes)))))
    if worst is not None:
        sizes = worst.preflight()
        check_size(f"one point of {what}: {worst.duration:g} s at the {sizes['timestep']:g} s step",
                   sizes["physics_steps"], "episode_physics_steps", allow_large, unit=" physics steps")
        check_memory(f"one point of {what}", sizes["bytes"], allow_large)


def check_resolution(model: Any, params: Any, dt: float, what: str | None = "--dt") -> None:
    """The RK4 step of a reduced model must resolve its fastest rate (rate x dt <= 1): a huge
    omega, m, k or gamma is refused instead of integrating nonsense (or nothing)."""
    import dataclasses
    import math
    rates = []
    for f in dataclasses.fields(params):
        v = getattr(params, f.name)
        if f.name == "phase_offset" or isinstance(v, (str, bool)):
            continue
        rates.append((f.name, float(v), math.sqrt(abs(v)) if f.name.startswith("k") else abs(float(v))))
    if model.is_kik:
        rates += [("a/m", params.a / params.m, abs(params.a) / params.m),
                  ("b/m", params.b / params.m, abs(params.b) / params.m)]
    name, value, rate = max(rates, key=lambda r: r[2])
    if rate * dt > 1.0 and what is None:  # a fixed step: name the largest value it resolves
        top = 1.0 / dt
        top = top ** 2 if name.startswith("k") else top
        raise GaitshiftError(f"{name} = {value:g} is outside the range this analysis resolves; use {name} <= {top:g}")
    if rate * dt > 1.0:
        raise GaitshiftError(
            f"{name} = {value:g} is too fast for {what} {dt:g} (rate x dt = {rate * dt:.3g}; RK4 needs <= 1): "
            f"lower {name}, or use {what} <= {1.0 / rate:.3g}")

"""Sweeps at scale: worker processes, Dask, and resuming after kill -9 lose nothing and change nothing."""
import json
import os
import signal
import subprocess
import sys
import time

import pytest

from gaitshift.errors import GaitshiftError
from gaitshift.experiments.executor import SweepJob, run_sweep, run_sweeps, split
from gaitshift.experiments.store import PointStore
from gaitshift.experiments.sweep import grid, lanes_for
from gaitshift.reduced.models import get_model
from gaitshift.reduced.simulate import ReducedRunnerSpec, RunSettings

SETTINGS = RunSettings(t_transient=20.0, t_measure=20.0)


def _job(tmp, name="s", seed=3):
    m = get_model("quadruped")
    identity = {"test": "parallel", "settings": str(SETTINGS), "seed": seed}
    return SweepJob(ReducedRunnerSpec(m.name, m.make_params(), SETTINGS), "omega", seed, 0.01,
                    str(tmp / name), identity)


LANES = lanes_for(grid(1.0, 2.6, 0.4), True, ("gamma_x", (2.0, 3.0)))


def test_local_workers_give_the_serial_table(tmp_path):
    serial = run_sweep(_job(tmp_path, "a"), LANES, executor="serial", progress=False)
    local = run_sweep(_job(tmp_path, "b"), LANES, executor="local", workers=2, progress=False)
    assert len(serial) == len(LANES) * 5
    assert serial == local


def test_local_workers_run_a_loop_in_one_worker_in_order(tmp_path):
    """Each down lane follows its up lane: the pair is one unit of work, run in order."""
    loops = lanes_for(grid(1.0, 2.6, 0.4), True, ("gamma_x", (2.0, 3.0)), loop=True)
    groups = split(loops, 2)
    assert [[l.id for l in g] for g in groups] == [[0, 1], [2, 3]]
    serial = run_sweep(_job(tmp_path, "a"), loops, executor="serial", progress=False)
    local = run_sweep(_job(tmp_path, "b"), loops, executor="local", workers=2, progress=False)
    # json text: NaN (an unlocked leg's phase) reads equal to NaN, which == on floats does not
    assert json.dumps(serial) == json.dumps(local)
    fresh = run_sweep(_job(tmp_path, "c"), LANES, executor="serial", progress=False)
    assert json.dumps(serial[:5]) == json.dumps(fresh[:5]), "the up lanes are the same sweep"
    assert json.dumps(serial[5:10]) != json.dumps(fresh[5:10]), "the down lanes start elsewhere"


def test_sweeps_sharing_workers_give_each_its_own_table(tmp_path):
    """Two seeds' loops on one pool (compare's seeds): each table is the one its sweep gives alone,
    and the seeds differ (each job keeps its own seed and store)."""
    loops = lanes_for(grid(1.0, 2.6, 0.4), True, loop=True)
    alone = [run_sweep(_job(tmp_path, f"a{s}", s), loops, executor="serial", progress=False) for s in (3, 4)]
    shared = run_sweeps([(_job(tmp_path, f"b{s}", s), loops) for s in (3, 4)], executor="local", workers=2,
                        progress=False)
    assert json.dumps(shared) == json.dumps(alone)
    assert json.dumps(alone[0]) != json.dumps(alone[1])
    with pytest.raises(ValueError, match="its own store"):
        run_sweeps([(_job(tmp_path, "c", 3), loops), (_job(tmp_path, "c", 4), loops)], executor="serial")


def test_dask_local_cluster_gives_the_serial_table(tmp_path):
    distributed = pytest.importorskip("distributed")
    serial = run_sweep(_job(tmp_path, "a"), LANES, executor="serial", progress=False)
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                                  dashboard_address=None) as cluster:
        dask_rows = run_sweep(_job(tmp_path, "b"), LANES, executor="dask", workers=2,
                              scheduler=cluster.scheduler_address, progress=False)
    assert serial == dask_rows


def test_dask_without_scheduler_is_a_user_error(tmp_path):
    with pytest.raises(GaitshiftError, match="--scheduler"):
        run_sweep(_job(tmp_path), LANES, executor="dask", progress=False)


def test_store_refuses_a_different_sweep(tmp_path):
    PointStore(tmp_path, {"a": 1})
    with pytest.raises(GaitshiftError, match="different sweep"):
        PointStore(tmp_path, {"a": 2})


def _sweep_cmd(out):
    return [sys.executable, "-m", "gaitshift.cli", "sweep", "reduced-quadruped", "--from", "0.5", "--to", "4.5",
            "--step", "0.1", "--both-directions", "--t-transient", "50", "--t-measure", "150",
            "--no-progress", "--out", str(out)]


def test_killed_sweep_resumes_to_the_same_table(tmp_path):
    whole = tmp_path / "whole"
    assert subprocess.run(_sweep_cmd(whole), capture_output=True).returncode == 0
    cut = tmp_path / "cut"
    proc = subprocess.Popen(_sweep_cmd(cut), stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    points = cut / "store" / "points"
    deadline = time.time() + 60
    while time.time() < deadline:
        if points.exists() and len(os.listdir(points)) >= 12:
            break
        time.sleep(0.005)
    proc.send_signal(signal.SIGKILL)
    proc.wait()
    n_before = len([p for p in os.listdir(points) if p.endswith(".pkl")])
    assert 12 <= n_before < 82, "the kill must land part-way"
    assert not (cut / "sweep.csv").exists()
    assert subprocess.run(_sweep_cmd(cut), capture_output=True).returncode == 0
    assert (cut / "sweep.csv").read_text() == (whole / "sweep.csv").read_text()


def test_every_row_of_an_embodied_lane_names_its_fresh_start(tmp_path):
    """A continued point draws no randomness, so its row's seed is the seed of the fresh start its
    lane continues (it read 0 before), and the down lane of a loop continues the up lane's."""
    from gaitshift.experiments.embodied_runner import EmbodiedRunnerSpec
    spec = EmbodiedRunnerSpec("quadruped", segment_duration=2.0, slow_duration=2.0)
    loops = lanes_for(grid(1.0, 1.4, 0.4), True, loop=True)
    job = SweepJob(spec, "omega", 5, 0.01, str(tmp_path / "s"), {"test": "seed column"})
    rows = run_sweep(job, loops, executor="serial", progress=False)
    assert len(rows) == 4 and rows[0]["restarted"] and not any(r["restarted"] for r in rows[1:])
    assert {r["seed"] for r in rows} == {rows[0]["seed"]} and rows[0]["seed"] != 0

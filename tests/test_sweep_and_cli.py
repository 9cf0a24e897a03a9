"""Continuation sweeps and the command line as a user runs them."""
import csv
import json
import subprocess
import sys

import pytest

from gaitshift.cli import main
from gaitshift.errors import GaitshiftError
from gaitshift.experiments.sweep import Lane, continuation, grid, lanes_for
from gaitshift.reduced.models import get_model
from gaitshift.reduced.simulate import ReducedRunner, RunSettings


def test_grid():
    assert grid(0.5, 1.0, 0.25) == (0.5, 0.75, 1.0)
    assert grid(1.0, 0.5, -0.25) == (1.0, 0.75, 0.5)
    for bad in ((0, 1, 0), (0, 1, -0.1), (0, float("nan"), 0.1)):
        with pytest.raises(GaitshiftError):
            grid(*bad)


def test_sweep_shows_hysteresis_and_is_deterministic():
    model = get_model("quadruped")
    runner = ReducedRunner(model, settings=RunSettings(100.0, 60.0))
    lanes = lanes_for(grid(1.6, 2.6, 0.2), True)
    rows = continuation(runner, "omega", lanes, seed=1, progress=False)
    again = continuation(runner, "omega", lanes, seed=1, progress=False)
    assert rows == again
    up = {r["omega"]: r["gait"] for r in rows if r["direction"] == "up"}
    down = {r["omega"]: r["gait"] for r in rows if r["direction"] == "down"}
    assert up[1.6] == "trot" and up[2.6] == "bound"
    # bistability: coming down, the bound persists where going up was still a trot
    assert any(up[w] == "trot" and down[w] == "bound" for w in up)


def test_loop_down_sweep_continues_from_the_up_sweeps_end():
    """A hysteresis loop is one continuation up and back down: with no perturbation its rows are
    exactly those of a single lane over the up values followed by the down values."""
    runner = ReducedRunner(get_model("quadruped"), settings=RunSettings(40.0, 40.0))
    values = grid(1.6, 2.6, 0.5)
    loop = continuation(runner, "omega", lanes_for(values, True, loop=True), seed=4, perturbation=0.0,
                        progress=False)
    one = continuation(runner, "omega", [Lane(0, "up", values + tuple(reversed(values)))], seed=4,
                       perturbation=0.0, progress=False)
    assert [r["direction"] for r in loop] == ["up"] * 3 + ["down"] * 3
    strip = ("direction", "lane", "index")
    assert json.dumps([{k: v for k, v in r.items() if k not in strip} for r in loop]) == \
        json.dumps([{k: v for k, v in r.items() if k not in strip} for r in one])  # NaN-safe
    # the fresh-top protocol starts the down lane from its own random state: other numbers
    fresh = continuation(runner, "omega", lanes_for(values, True), seed=4, perturbation=0.0, progress=False)
    assert fresh[3]["v"] != loop[3]["v"]


def test_a_grid_from_the_top_sweeps_down_first_and_its_tables_say_so():
    """A lane's direction names which way omega moves: a loop given from the top is a down lane
    whose return lane ("up") continues from it, and the transitions read each lane in the order it
    ran: the reduced quadruped's bound, met coming down from 2.6, gives way to the trot coming down,
    and comes back only going up (before, the top-first lane was labelled "up" and read backwards)."""
    from gaitshift.analysis.transitions import in_sweep_order, transitions
    values = grid(2.6, 1.4, -0.4)
    lanes = lanes_for(values, True, loop=True)
    assert [(l.direction, l.values, l.follows) for l in lanes] == [
        ("down", (2.6, 2.2, 1.8, 1.4), None), ("up", (1.4, 1.8, 2.2, 2.6), 0)]
    runner = ReducedRunner(get_model("quadruped"), settings=RunSettings(100.0, 60.0))
    rows = continuation(runner, "omega", lanes, seed=1, progress=False)
    down = in_sweep_order(rows, "omega", "down")
    assert [r["omega"] for r in down] == [2.6, 2.2, 1.8, 1.4] and down[0]["gait"] == "bound"
    assert down[-1]["gait"] == "trot" and in_sweep_order(rows, "omega", "up")[-1]["gait"] == "bound"
    went_down = [(t.before, t.after) for t in transitions(rows, "omega", "down")]
    assert ("bound", "trot") in went_down


def test_a_folder_another_command_wrote_is_not_written_into(tmp_path, capsys):
    """A sweep's folder refuses a run, a compare and a fit (their files would mix with its table),
    a run's refuses a sweep, in one line, before any work; `run --force` as well (it replaces a run's folder only)."""
    sweep = tmp_path / "sweep"
    assert main(["sweep", "reduced-quadruped", "--from", "1", "--to", "2", "--step", "1", "--t-measure", "5",
                 "--out", str(sweep), "--no-progress"]) == 0
    before = sorted(p.name for p in sweep.iterdir())
    capsys.readouterr()
    for argv in (["run", "quadruped", "--duration", "0.5"], ["compare", "quadruped", "--from", "1", "--to", "2",
                                                             "--step", "1", "--duration", "0.5"],
                 ["fit", "quadruped", "--trials", "2"]):
        assert main(argv + ["--out", str(sweep)]) == 2, argv
        err = capsys.readouterr().err
        assert err.count("\n") == 1 and "holds a sweep's output (sweep.json)" in err, err
    assert sorted(p.name for p in sweep.iterdir()) == before
    run = tmp_path / "run"
    assert main(["run", "quadruped", "--duration", "0.5", "--out", str(run), "--no-progress"]) == 0
    capsys.readouterr()
    assert main(["sweep", "reduced-quadruped", "--from", "1", "--to", "2", "--step", "1", "--out", str(run)]) == 2
    assert "holds a run's output (trajectory.npz)" in capsys.readouterr().err
    # --force replaces a run's folder only: in a sweep's its files would stay beside the run's, and
    # the run's trajectory.npz would mark the folder a run's, so the sweep could not resume
    assert main(["run", "quadruped", "--duration", "0.5", "--out", str(sweep), "--force", "--no-progress"]) == 2
    assert "holds a sweep's output (sweep.json)" in capsys.readouterr().err
    assert sorted(p.name for p in sweep.iterdir()) == before


def test_json_stdout_version_and_map_tables(tmp_path, capsys):
    """`run --json` with a recording keeps stdout one JSON object (what was written goes to
    stderr); `--version` names the package's; a map prints one gait table per value of its
    second parameter, each under its value."""
    import gaitshift
    out = tmp_path / "run"
    assert main(["run", "quadruped", "--duration", "0.5", "--json", "--rrd", str(out / "r.rrd"), "--out", str(out),
                 "--no-progress"]) == 0
    cap = capsys.readouterr()
    assert json.loads(cap.out)["gait_cpg"] is not None and "recording:" in cap.err
    with pytest.raises(SystemExit) as stop:
        main(["--version"])
    assert stop.value.code == 0 and capsys.readouterr().out.strip() == f"gaitshift {gaitshift.__version__}"
    assert main(["sweep", "reduced-quadruped", "--from", "1", "--to", "2", "--step", "1", "--t-measure", "5",
                 "--map-param", "gamma_x", "--map-from", "1", "--map-to", "2", "--map-step", "1",
                 "--out", str(tmp_path / "map"), "--no-progress"]) == 0
    lines = capsys.readouterr().out.splitlines()
    heads = [i for i, line in enumerate(lines) if line.startswith("gamma_x = ")]
    assert [lines[i] for i in heads] == ["gamma_x = 1", "gamma_x = 2"]
    assert all(lines[i + 1].split()[0] == "omega" and lines[i + 2].split()[0] == "up" for i in heads)


def test_a_lane_cannot_follow_a_lane_outside_the_sweep():
    runner = ReducedRunner(get_model("quadruped"), settings=RunSettings(10.0, 10.0))
    with pytest.raises(ValueError, match="not in this sweep"):
        continuation(runner, "omega", [Lane(1, "down", (1.0,), follows=0)], progress=False)
    with pytest.raises(ValueError, match="cycle"):
        continuation(runner, "omega", [Lane(0, "up", (1.0,), follows=1), Lane(1, "down", (1.0,), follows=0)],
                     progress=False)


def test_loop_without_both_directions_is_refused_before_any_folder(tmp_path, capsys):
    for cmd in (["sweep", "reduced-quadruped"], ["compare", "quadruped"]):
        out = tmp_path / cmd[0]
        assert main([*cmd, "--from", "1", "--to", "2", "--step", "0.5", "--loop", "--out", str(out),
                     "--no-progress"]) == 2
        err = capsys.readouterr().err
        assert "needs --both-directions" in err and err.count("\n") == 1
        assert not out.exists()


def _run(*args):
    return subprocess.run([sys.executable, "-m", "gaitshift.cli", *args], capture_output=True, text=True)


def test_cli_reduced_json():
    p = _run("reduced", "quadruped", "--omega", "1.5", "--json")
    assert p.returncode == 0, p.stderr
    out = json.loads(p.stdout)
    assert out["gait"] == "trot" and out["v"] > 0 and out["stride_frequency"] > 0


def test_cli_sweep_writes_the_table(tmp_path):
    p = _run("sweep", "reduced-biped", "--param", "omega", "--from", "0.5", "--to", "1.5", "--step", "0.5",
             "--both-directions", "--out", str(tmp_path), "--no-progress", "--t-measure", "50")
    assert p.returncode == 0, p.stderr
    with open(tmp_path / "sweep.csv") as f:
        rows = list(csv.DictReader(f))
    assert len(rows) == 6
    assert {"model", "direction", "omega", "gait", "v", "stride_frequency"} <= set(rows[0])
    assert {r["direction"] for r in rows} == {"up", "down"}
    meta = json.loads((tmp_path / "sweep.json").read_text())
    assert meta["config"]["seed"] == 0 and "numpy" in meta["versions"]


def test_cli_stability_json():
    p = _run("stability", "biped", "--json")
    out = json.loads(p.stdout)
    assert out["threshold"] == pytest.approx(0.91018, abs=1e-4) and out["versions"]["scipy"]
    assert out["source_threshold"] == 1.0 and out["stable"]
    # the hop: a walk grows below its edge (Floquet), decays above it (the plain equations' check)
    hop = out["in_phase"]
    assert hop["gait"] == "hop" and hop["grows_below"] == "walk" and hop["threshold"] == pytest.approx(2.2157, abs=1e-3)
    assert hop["simulation"][0]["rate"] > 0 > hop["simulation"][1]["rate"]


def test_cli_stability_gaits_says_which_gait_is_not_there():
    """--gaits with m 6 (N0 = 3): the walk's start (omega 1.5) is below the legs' stall and the hop's
    (3.5) is unstable (its edge 3.55 is above it), so neither is followed; each says why in one line."""
    p = _run("stability", "biped", "--gaits", "--set", "m=6", "--json")
    gaits = json.loads(p.stdout)["gaits"]
    assert "leg 1 stops at omega = 1.5" in gaits["walk"]["absent"]
    assert "no stable hop at omega = 3.5" in gaits["hop"]["absent"]
    text = _run("stability", "biped", "--gaits", "--set", "m=6").stdout
    assert "walk: not followed (leg 1 stops at omega = 1.5: no walk to follow)" in text


@pytest.mark.parametrize("args,needle", [
    (["reduced", "hexapod"], "valid: reduced-quadruped"),
    (["reduced", "quadruped", "--set", "m=0"], "mass m must be positive"),
    (["reduced", "quadruped", "--set", "gamma_y=-1"], "damping gamma_y"),
    (["reduced", "quadruped", "--omega", "inf"], "finite"),
    (["reduced", "biped", "--set", "k_psi=1"], "valid: omega, m, gamma_x, k_x"),
    (["sweep", "reduced-kik", "--param", "k", "--from", "1", "--to", "2", "--step", "0", "--out", "x"], "zero"),
    (["sweep", "reduced-kik", "--param", "k", "--from", "1", "--to", "2", "--step", "-1", "--out", "x"], "flip"),
    (["sweep", "reduced-kik", "--param", "nope", "--from", "1", "--to", "2", "--step", "1", "--out", "x"], "valid"),
    # settings that would be ignored or collide, refused instead of one silently winning
    (["reduced", "quadruped", "--set", "m=1", "--set", "m=2"], "--set m is given twice"),
    (["reduced", "kik", "--set", "k=0.8", "--set", "k_x=1"], "give k alone, or k_x and k_y"),
    (["stability", "biped", "--set", "omega=5"], "give omega below 1"),
    (["run", "quadruped", "--set", "sigma=7", "--set", "sigma=8", "--out", "x"], "--set sigma is given twice"),
    (["run", "quadruped", "--out", ""], "empty path"),
    (["compare", "quadruped", "--from", "1", "--to", "2", "--step", "1", "--out", ""], "empty path"),
    (["reduced", "quadruped", "--set", "k=1", "--set", "k_x=2"], "unknown parameter 'k'"),
])
def test_bad_input_is_one_line_and_exit_2(args, needle, capsys):
    assert main(args) == 2
    err = capsys.readouterr().err
    assert needle in err and err.count("\n") == 1 and "Traceback" not in err


def test_unwritable_output_leaves_nothing(tmp_path):
    blocker = tmp_path / "file"
    blocker.write_text("x")
    assert main(["sweep", "reduced-biped", "--from", "1", "--to", "1.2", "--step", "0.1",
                 "--out", str(blocker / "sub"), "--no-progress"]) == 2
    assert sorted(p.name for p in tmp_path.iterdir()) == ["file"]


def test_reproduce_quick_reports_every_row(tmp_path):
    from gaitshift.experiments.reproduce import ReproduceConfig, reproduce
    lines = []
    rows = reproduce(tmp_path, ReproduceConfig(quick=True), progress=False, echo=lines.append)
    ids = [r.id for r in rows]
    assert ids == ["Q1", "Q2", "Q3", "Q4", "Q5", "Q6", "Q7", "B1", "B2", "K1", "K2", "K3", "K4"]
    verdicts = {r.id: r.verdict for r in rows}
    assert verdicts["B2"] == "refuted"  # the source's Eq. (6) conclusion, checked against numerics
    assert all(verdicts[i] == "reproduced" for i in ("Q1", "Q2", "Q3", "Q4", "K1"))
    assert set(verdicts.values()) <= {"reproduced", "not reproduced", "refuted"}
    measured = {r.id: r.measured for r in rows}
    assert "the pronk is linearly stable above ω = 4.030 (Floquet)" in measured["Q7"]
    assert "the hop is linearly stable above ω = 2.216 (Floquet)" in measured["B1"]
    report = (tmp_path / "report.md").read_text()
    assert all(f"| {i} |" in report for i in ids)
    assert (tmp_path / "fig4_quadruped_speed.png").stat().st_size > 10_000


def test_a_diverged_point_restarts_its_lane_fresh(tmp_path):
    """A point that diverges ends in a non-finite state, which is no start: its lane's next point
    starts fresh, drawn from the lane's own stream, and says so (``restarted``), so the divergence is
    that point's outcome and not every later one's (KIK at delta = 135 deg diverges at k 0.1 and 0.3;
    from a fresh start it stands at k >= 0.4; before, the lane read "diverged" to its end). A resumed
    sweep restarts the same way.""" 
    import math
    from gaitshift.experiments.store import PointStore
    kik = get_model("kik")
    runner = ReducedRunner(kik, kik.make_params(phase_offset=math.radians(135.0)))
    lanes = lanes_for(grid(0.1, 0.6, 0.1), False)
    rows = continuation(runner, "k", lanes, seed=0, progress=False)
    gaits = [r["gait"] for r in rows]
    assert gaits[0] == "diverged" and gaits[3:] == ["stand"] * 3
    for prev, row in zip(rows, rows[1:]):  # the flag follows each divergence, and only a divergence
        assert row.get("restarted", False) == (prev["gait"] == "diverged")
        assert math.isfinite(row["v"]) or row["gait"] == "diverged"
    # resumed after any point (right after a divergence: cuts 1 and 3), the rows are the same
    same = lambda a, b: json.dumps(a, sort_keys=True) == json.dumps(b, sort_keys=True)  # (NaN phases included)
    for cut in range(1, len(rows)):
        store = PointStore(tmp_path / f"store{cut}", {"test": 1})
        first = continuation(runner, "k", [Lane(0, "up", lanes[0].values[:cut])], seed=0, progress=False, store=store)
        resumed = continuation(runner, "k", lanes, seed=0, progress=False, store=store)
        assert same(first, rows[:cut]) and same(resumed, rows), cut


def test_a_store_of_another_format_is_refused_and_missing_points_are_an_error(tmp_path, monkeypatch):
    """A store whose identity.json records no format (written before restarts drew from the lane's
    stream) holds rows that would not mix with today's: refused, naming the format, while a store of
    today's format resumes whatever gaitshift version wrote it; and a sweep whose workers finish
    with points missing from the store (a Dask worker writing elsewhere) is an error, not a short
    table."""
    from gaitshift.experiments import executor
    from gaitshift.experiments.executor import SweepJob, run_sweep
    from gaitshift.experiments.store import STORE_FORMAT, PointStore
    old = tmp_path / "old"
    old.mkdir()
    (old / "identity.json").write_text(json.dumps({"sweep": 1}))
    with pytest.raises(GaitshiftError, match="store format 1"):
        PointStore(old, {"sweep": 1})
    other = tmp_path / "other"
    other.mkdir()
    (other / "identity.json").write_text(json.dumps({"sweep": 1, "store": {"format": STORE_FORMAT,
                                                                            "gaitshift": "99.0"}}))
    PointStore(other, {"sweep": 1})  # another release, the same format: resumes
    with pytest.raises(GaitshiftError, match="different sweep"):
        PointStore(other, {"sweep": 2})
    from gaitshift.reduced.simulate import ReducedRunnerSpec
    spec = ReducedRunnerSpec("biped", get_model("biped").params_cls(), RunSettings(t_transient=0.0, t_measure=5.0))
    job = SweepJob(spec, "omega", 0, 1e-2, executor.store_path(tmp_path / "s"), {"t": 1})
    monkeypatch.setattr(executor, "_run_local", lambda *a, **k: None)  # workers that wrote nothing here
    with pytest.raises(GaitshiftError, match="holds 0 of 2 points"):
        run_sweep(job, lanes_for((1.0, 1.5), False), executor="local", workers=1, progress=False)

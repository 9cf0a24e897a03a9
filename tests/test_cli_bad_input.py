"""Every bad input is refused the same way: exit 2, one line naming the value, no traceback, and
nothing written -- checked for every option of every command with generated values (Hypothesis),
then the cases that need a saved run or a look at what is printed."""
from __future__ import annotations

import contextlib
import io
import json
import math
import os
import tempfile

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from gaitshift.cli import FEEDBACK_CHOICES, main


def _call(argv: list[str], cwd: str) -> tuple[int, str, str]:
    out, err = io.StringIO(), io.StringIO()
    old = os.getcwd()
    os.chdir(cwd)
    try:
        with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
            rc = main(argv)
    finally:
        os.chdir(old)
    return rc, out.getvalue(), err.getvalue()


# -- generated bad values ---------------------------------------------------------------------

def _num(x: float) -> str:
    return repr(float(x))


NAN_INF = st.sampled_from(["nan", "inf", "-inf", "NaN"])
TEXT = st.text(alphabet="abcxyz_-", min_size=1, max_size=6).filter(lambda s: not s.startswith("-"))
NEGATIVE = st.floats(max_value=-1e-9, min_value=-1e300, allow_nan=False).map(_num)
NON_POSITIVE = st.one_of(st.just("0"), NEGATIVE)
HUGE = st.floats(min_value=1e7, max_value=1e300, allow_nan=False).map(_num)
NOT_NUMBER = st.one_of(NAN_INF, TEXT)
BAD_SEED = st.one_of(st.integers(max_value=-1, min_value=-10**30).map(str),
                     st.integers(min_value=2**63, max_value=10**40).map(str),
                     st.sampled_from(["1.5", "-0.5", "seed", "nan", "1e400"]))
BAD_FPS = st.one_of(st.floats(min_value=-1e300, max_value=0.999, allow_nan=False).map(_num),
                    st.floats(min_value=1000.001, max_value=1e300, allow_nan=False).map(_num), NOT_NUMBER)
BAD_SIZE = st.one_of(st.integers(max_value=0, min_value=-10**9).map(str), st.integers(min_value=16385, max_value=10**12).map(str),
                     st.sampled_from(["1.5", "wide", "nan"]))
BAD_SUFFIX = st.sampled_from(["v.avi", "v.txt", "v", "v.mp4.bak", "."])
BAD_PLOT = st.sampled_from(["p.txt", "p", ".", "p.jpg"])
UNKNOWN_NAME = st.sampled_from(["stiffness", "omegaa", "gamma", "x", "Omega"]).map(lambda k: f"{k}=1")

RUN = ["run", "quadruped", "--duration", "0.5", "--out", "o"]
REDUCED = ["reduced", "quadruped", "--t-measure", "5", "--t-transient", "0"]
SWEEP_E = ["sweep", "embodied-quadruped", "--from", "1", "--to", "1.5", "--step", "0.5", "--duration", "0.3",
           "--workers", "1", "--out", "o"]
SWEEP_R = ["sweep", "reduced-biped", "--from", "1", "--to", "1.5", "--step", "0.5", "--t-measure", "5",
           "--t-transient", "0", "--out", "o"]
COMPARE = ["compare", "quadruped", "--from", "1", "--to", "1.5", "--step", "0.5", "--duration", "0.3",
           "--workers", "1", "--out", "o"]

# (base command line, option, strategy of values that option must refuse)
CASES = [
    (RUN, "--omega", st.one_of(NEGATIVE, HUGE, NOT_NUMBER)),
    (RUN, "--duration", st.one_of(NON_POSITIVE, NOT_NUMBER,
                                  st.floats(min_value=5e3, max_value=1e300).map(_num))),
    (RUN, "--seed", BAD_SEED),
    (RUN, "--feedback", TEXT.filter(lambda s: s not in FEEDBACK_CHOICES)),
    (RUN, "--control-period", st.one_of(NON_POSITIVE, NOT_NUMBER, st.sampled_from(["0.003", "0.0031", "0.001"]),
                                        st.floats(min_value=0.06, max_value=1e300).map(_num))),
    (RUN, "--model-file", st.sampled_from(["/nonexistent/body.xml", "nothere.xml", "."])),
    (RUN + ["--video", "v.mp4"], "--fps", BAD_FPS),
    (RUN + ["--video", "v.mp4"], "--width", st.one_of(BAD_SIZE, st.sampled_from(["641", "3001", "1281"]))),
    (RUN + ["--video", "v.mp4"], "--height", st.one_of(BAD_SIZE, st.sampled_from(["479", "721", "2000"]))),
    (RUN + ["--video", "v.mp4"], "--camera", TEXT.filter(lambda s: s not in ("track", "side_fixed", "overview_fixed"))),
    (RUN, "--video", BAD_SUFFIX),
    (RUN, "--rrd", BAD_SUFFIX),
    (RUN, "--set", st.one_of(UNKNOWN_NAME, st.sampled_from(
        ["omega=2", "duration=3", "seed=1", "model=biped", "sigma=-1", "m=nan", "gain_roll=1e300",
         "hip_mode=sideways", "transient=1.5", "noequals", "=3", "record=maybe", "sigma=1e5",
         "lift_feedforward=1.5", "lift_feedforward=-0.1", "pitch_reflex=-1", "swing_clear_omega_ref=-1",
         "swing_clear_omega_ref=inf", "trot_stride=-0.5", "trot_stride_to=5", "trot_stride_from=nan",
         "pitch_filter_share=1.5", "pitch_filter_share=nan", "bound_swing_feedforward=1.5",
         "bound_swing_feedforward=-0.2", "bound_swing_to=nan", "roll_leveling=-0.04", "roll_leveling_tau=0",
         "roll_leveling_tau=inf", "roll_leveling_from=nan", "swing_hold=1.5", "swing_hold=-0.1",
         "swing_hold_to=nan"]))),
    (RUN, "--set", st.sampled_from(["bound_swing_to=10", "bound_swing_from=30", "roll_leveling_to=5",
                                    "roll_leveling_from=9"])),
    (RUN + ["--fps", "30", "--width", "320", "--height", "240", "--video"], "sub/dir/v.mp4 --camera", TEXT),
    (REDUCED, "--omega", st.one_of(NEGATIVE, HUGE, NOT_NUMBER)),
    (REDUCED, "--dt", st.one_of(NON_POSITIVE, NOT_NUMBER, st.sampled_from(["1e-9", "0.03", "0.007"]))),
    (REDUCED, "--t-measure", st.one_of(NON_POSITIVE, NOT_NUMBER, st.sampled_from(["1e12", "1e300", "5.005", "0.5"]))),
    (REDUCED, "--t-transient", st.one_of(NEGATIVE, NOT_NUMBER, st.sampled_from(["1e12", "0.123"]))),
    (REDUCED, "--seed", BAD_SEED),
    (REDUCED, "--plot", BAD_PLOT),
    (REDUCED, "--reference", TEXT.filter(lambda s: s not in ("LF", "RF", "LH", "RH"))),
    (REDUCED, "--set", st.one_of(UNKNOWN_NAME, st.sampled_from(["m=0", "m=-1", "gamma_y=-1", "k_x=1e300", "m=1e300",
                                                                "k_psi=inf"]))),
    (REDUCED + ["--omega", "2"], "--set", st.just("omega=3")),
    (REDUCED, "--json --set", st.sampled_from(["m=1e5", "gamma_x=1e9"])),
    (SWEEP_R, "--step", st.sampled_from(["0", "-0.5", "-1", "nan", "1e-7"])),
    (SWEEP_R, "--perturbation", st.one_of(NEGATIVE, NOT_NUMBER, st.sampled_from(["11", "1e300"]))),
    (SWEEP_R, "--seed", BAD_SEED),
    (SWEEP_R, "--param", st.one_of(TEXT, st.just("k_psi"))),
    (SWEEP_R, "--dt", st.one_of(NON_POSITIVE, st.sampled_from(["1e-9", "0.03"]))),
    (SWEEP_R, "--executor", st.one_of(TEXT, st.just("dask"))),
    (SWEEP_R + ["--executor", "local"], "--workers", st.one_of(st.integers(max_value=0, min_value=-99).map(str),
                                                              st.integers(min_value=100_000, max_value=10**9).map(str),
                                                              st.sampled_from(["1.5", "two"]))),
    (SWEEP_R, "--map-param", st.sampled_from(["gamma_x", "omega", "nope"])),
    (SWEEP_R + ["--map-param", "gamma_x", "--map-from", "0", "--map-to", "1"], "--map-step",
     st.sampled_from(["0", "-1", "nan", "1e-9"])),
    (SWEEP_R, "--set", st.one_of(UNKNOWN_NAME, st.sampled_from(["omega=2", "m=0", "m=1e300"]))),
    (SWEEP_E, "--duration", st.one_of(NON_POSITIVE, NOT_NUMBER, st.floats(min_value=5e3, max_value=1e300).map(_num))),
    (SWEEP_E, "--slow-duration", st.one_of(NON_POSITIVE, NOT_NUMBER)),
    (SWEEP_E, "--set", st.one_of(UNKNOWN_NAME, st.sampled_from(
        ["omega=3", "duration=5", "seed=2", "record=1", "model_file=/nope.xml", "control_period=0.003",
         "sigma=1e300", "sigma=1e4"]))),
    (SWEEP_E, "--step", st.sampled_from(["1e-6", "2e-6"])),
    (SWEEP_E + ["--slow-duration", "40", "--both-directions", "--from", "0.2"], "--step", st.just("0.0001")),
    (SWEEP_E, "--to", st.sampled_from(["1e300", "1e7"])),
    (COMPARE, "--set", st.one_of(UNKNOWN_NAME, st.sampled_from(
        ["omega=3", "duration=5", "seed=1", "control_period=0.003", "model_file=/nope.xml", "m=-1"]))),
    (COMPARE, "--seed", BAD_SEED),
    (COMPARE, "--model-file", st.sampled_from(["/nonexistent/body.xml", "nothere.xml", "."])),
    (COMPARE + ["--set", "model_file=x.xml"], "--model-file", st.just("y.xml")),  # given twice
    (SWEEP_E, "--model-file", st.sampled_from(["/nonexistent/body.xml", "nothere.xml", "."])),
    (SWEEP_R, "--model-file", st.just("gaitshift/models/quadruped.xml")),  # a reduced model has no body
    (COMPARE, "--seed 3 1", st.sampled_from(["3", "1", "-2"])),  # seeds repeat, or one is bad
    (COMPARE, "--duration", st.one_of(NON_POSITIVE, NOT_NUMBER)),
    (COMPARE, "--param", TEXT),
    (COMPARE, "--to", st.sampled_from(["1e300", "1e5"])),
    (["stability", "biped"], "--set", st.one_of(UNKNOWN_NAME, st.sampled_from(
        ["m=1e300", "m=0", "m=-2", "k_x=1e300", "gamma_x=-1", "omega=1e300"]))),
    (["stability", "quadruped"], "--set", st.sampled_from(["m=1e300", "gamma_y=1e200", "k_y=-1"])),
    (["stability", "quadruped", "--gaits"], "--workers", st.sampled_from(["0", "-1", "1.5", "two", "nan"])),
    (["reproduce", "--out", "o"], "--seed", BAD_SEED),
    (["render", "nothere", "--video", "v.mp4"], "--fps", BAD_FPS),
    (["render"], "--video v.mp4", st.sampled_from(["nothere", ".", "/nonexistent/run"])),
    (["modes", "quadruped"], "--method", TEXT),
    (["modes", "quadruped"], "--model-file", st.just("/nonexistent/body.xml")),
    (["modes", "quadruped"], "--set", st.one_of(UNKNOWN_NAME, st.sampled_from(
        ["pitch_reflex=-1", "lift_height=0", "sigma=nan", "model=biped", "model_file=x.xml", "omega=2",
         "swing_clear_omega_ref=5"]))),
    (["modes", "biped"], "--set", st.just("pitch_reflex=0.5")),
    # a malformed or silent Dask scheduler, before the output folder exists
    (SWEEP_E + ["--executor", "dask"], "--scheduler",
     st.sampled_from(["notanaddress", "foo:bar", "tcp://127.0.0.1:8786x", "tcp://127.0.0.1:1"])),
    # a folder that passes os.access but takes no files (as root), checked before the simulation
    (RUN, "--video", st.just("/proc/v.mp4")),
    (RUN, "--rrd", st.just("/proc/v.rrd")),
    (RUN + ["--duration", "6"], "--omega-ramp", st.sampled_from(["2:1:0.5", "1:2:0", "1:2:-1", "1:nan:1"])),
    (RUN + ["--duration", "6", "--omega-ramp", "1:2:0.5"], "--omega", st.sampled_from(["2", "0.5", "1.5"])),
    # options of the other kind of model, once silently ignored
    (SWEEP_R, "--duration", st.sampled_from(["2", "60", "20"])),  # 20: the default, given
    (SWEEP_R, "--slow-duration", st.just("5")),
    (SWEEP_R, "--config", st.just("config.json")),
    (SWEEP_E, "--t-transient", st.sampled_from(["5", "100"])),
    (SWEEP_E, "--dt", st.just("0.005")),
    (["run", "biped", "--duration", "1"], "--set", st.sampled_from(["trot_stride=0.5", "trot_stride_to=20",
                                                                  "pitch_filter_share=0.5",
                                                                  "bound_swing_feedforward=0.5"])),
    # a lift past the lift servos' ctrlrange (0.14 m up, 0.06 m down), which MuJoCo would clamp
    (RUN, "--set", st.sampled_from(["lift_height=0.5", "lift_height=0.15", "stance_push=0.9"])),
    (["modes", "quadruped"], "--set", st.sampled_from(["lift_height=5", "lift_height=0.2"])),
    # video options without --video, once silently ignored
    (RUN, "--fps", st.sampled_from(["10", "30"])),
    (RUN + ["--rrd", "r.rrd"], "--camera", st.just("track")),
    (RUN, "--width", st.just("320")),
    # a ramp whose step passes TO holds one omega_m
    (RUN + ["--duration", "10"], "--omega-ramp", st.sampled_from(["1:2:5", "0.5:0.6:0.3"])),
    # a grid whose step misses --to, a --dt that does not divide the samples' spacing, and workers
    # a reduced sweep on the serial executor has none of
    (SWEEP_R, "--to", st.sampled_from(["1.7", "1.25"])),
    (SWEEP_R, "--dt", st.sampled_from(["0.1", "0.07"])),
    (SWEEP_R, "--workers", st.sampled_from(["1", "2"])),
    (["stability", "quadruped"], "--workers", st.just("2")),  # for --gaits only
]


class _Ran(Exception):
    pass


@contextlib.contextmanager
def _no_work():
    """Any simulation or sweep started is a failure: bad input is refused before work."""
    import gaitshift.experiments.compare as compare
    import gaitshift.experiments.episode as episode
    import gaitshift.experiments.executor as executor
    import gaitshift.experiments.reproduce as reproduce
    import gaitshift.experiments.calibration as body
    import gaitshift.reduced.simulate as simulate

    def ran(*a, **k):
        raise _Ran("work started")
    targets = [(executor, "run_sweep"), (executor, "run_sweeps"), (compare, "run_sweep"), (compare, "run_sweeps"),
               (episode, "run_episode"),
               (simulate, "run_single"), (reproduce, "reproduce"), (body, "measure_modes"),
               (body, "calibrate_gains"), (body, "static_attitude")]
    saved = [(m, n, getattr(m, n)) for m, n in targets]
    for m, n in targets:
        setattr(m, n, ran)
    try:
        yield
    finally:
        for m, n, f in saved:
            setattr(m, n, f)


@settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(data=st.data())
def test_every_option_refuses_bad_values_cleanly(data):
    base, option, values = data.draw(st.sampled_from(CASES), label="case")
    value = data.draw(values, label="value")
    argv = list(base) + option.split() + [value]
    with tempfile.TemporaryDirectory() as d, _no_work():
        rc, out, err = _call(argv, d)
        left = sorted(os.listdir(d))
    assert rc == 2, (argv, out, err)
    assert err.count("\n") == 1 and err.startswith("gaitshift "), err
    assert "Traceback" not in err and "gaitshift: error: gaitshift" not in err
    assert out == ""
    assert left == [], (argv, left)  # not even the --out folder


# -- the messages ----------------------------------------------------------------------------

def test_usage_errors_print_once_and_point_to_help(tmp_path):
    rc, _, err = _call(["run", "quadruped", "--fps", "1e-6"], str(tmp_path))
    assert rc == 2
    assert err == "gaitshift run: error: argument --fps: must be a finite number from 1 to 1000, got '1e-6'; " \
                  "see gaitshift run --help\n"


def test_size_limits_show_the_figure_and_the_flag(tmp_path):
    rc, _, err = _call(["reduced", "quadruped", "--dt", "1e-9"], str(tmp_path))
    assert rc == 2 and "200,000,000,000" in err and "--allow-large" in err
    # past what this machine's memory holds, --allow-large does not help
    rc, _, err = _call(["reduced", "quadruped", "--t-measure", "1e12", "--allow-large"], str(tmp_path))
    assert rc == 2 and "this machine has" in err
    rc, _, err = _call(["sweep", "embodied-quadruped", "--from", "0.2", "--to", "5", "--step", "0.0001",
                        "--both-directions", "--out", "o"], str(tmp_path))
    assert rc == 2 and "96,002 points" in err and "--allow-large" in err
    # a figure past 1e12 in three digits, not the 300 of a --duration 1e300
    for argv in (["run", "quadruped", "--duration", "1e300", "--out", "o"], ["reduced", "quadruped", "--dt", "1e-300"],
                 ["fit", "quadruped", "--duration", "1e300", "--out", "o"]):
        rc, _, err = _call(argv, str(tmp_path))
        assert rc == 2 and err.count("\n") == 1 and len(err) < 400 and "e+30" in err, err
    assert list(tmp_path.iterdir()) == []


def test_empty_file_names_are_refused(tmp_path):
    """An empty --video, --rrd or --plot reads as "not given": it would write nothing, exit 0."""
    for argv in (["run", "quadruped", "--duration", "0.5", "--out", "o", "--video", ""],
                 ["run", "quadruped", "--duration", "0.5", "--out", "o", "--rrd", " "],
                 ["reduced", "quadruped", "--plot", ""]):
        rc, _, err = _call(argv, str(tmp_path))
        assert rc == 2 and err.count("\n") == 1 and "must name a file" in err, err
    assert list(tmp_path.iterdir()) == []


def test_a_refused_config_file_prints_its_error_only(tmp_path):
    """A --config file from before a setting (which prints a note) with a bad value: one line, the
    error; the note is printed only once the command has run."""
    path = tmp_path / "c.json"
    path.write_text(json.dumps({"config": {"omega": "fast"}}))
    rc, _, err = _call(["run", "quadruped", "--duration", "0.5", "--out", "o", "--config", str(path)], str(tmp_path))
    assert rc == 2 and err.count("\n") == 1 and "omega" in err and "note" not in err, err
    assert not (tmp_path / "o").exists()


def test_a_sweeps_every_point_is_checked_before_its_folder(tmp_path):
    """A swept gain_pitch through 0 with the pitch reflex on (which reads the pitch through it):
    the middle point is refused before the store is made, not by a worker after the first point."""
    rc, _, err = _call(["sweep", "embodied-quadruped", "--param", "gain_pitch", "--from", "-1", "--to", "1",
                        "--step", "1", "--duration", "0.5", "--set", "pitch_reflex=1", "--out", "o"], str(tmp_path))
    assert rc == 2 and err.count("\n") == 1 and "gain_pitch" in err, err
    assert list(tmp_path.iterdir()) == []


def test_stability_names_the_models_it_takes(tmp_path):
    for name in ("foo", "kik"):
        rc, _, err = _call(["stability", name], str(tmp_path))
        assert rc == 2 and "valid: quadruped, biped" in err and "kik" not in err.split("valid:")[1], err
    rc, _, err = _call(["stability", "quadruped", "--gaits", "--workers", "100000"], str(tmp_path))
    assert rc == 2 and "CPUs" in err


def test_help_shows_defaults_and_choices(capsys):
    from gaitshift.cli import SPEED_MEASURES
    from gaitshift.controllers.cpg import FEEDBACK_MODES
    from gaitshift.experiments.fit import SPEED_MEASURES as FIT_SPEED_MEASURES
    assert FEEDBACK_CHOICES == FEEDBACK_MODES and SPEED_MEASURES == FIT_SPEED_MEASURES
    with pytest.raises(SystemExit):
        main(["run", "--help"])
    text = " ".join(capsys.readouterr().out.split())
    assert "--feedback {trunk,tegotae}" in text and "(default: trunk)" in text
    assert "{quadruped,biped}" in text and "(default: 1.5)" in text and "(default: 30.0)" in text


# -- strict JSON -----------------------------------------------------------------------------

def _strict(text: str):
    def refuse(name):
        raise ValueError(f"not JSON: {name}")
    return json.loads(text, parse_constant=refuse)


def test_json_is_strict_null_never_nan(tmp_path, monkeypatch):
    from gaitshift.output.files import dumps, write_json
    obj = {"a": math.nan, "b": [np.float64("inf"), np.array([1.0, np.nan])], "c": {"d": -math.inf}, "e": 1.5}
    assert _strict(dumps(obj)) == {"a": None, "b": [None, [1.0, None]], "c": {"d": None}, "e": 1.5}
    write_json(tmp_path / "x.json", obj)
    assert _strict((tmp_path / "x.json").read_text())["a"] is None
    # and through the command line: a diverged run's NaN speed prints as null
    import gaitshift.reduced.simulate as sim
    real = sim.run_single

    def diverged(*a, **k):
        metrics, batch = real(*a, **k)
        return {**metrics, "v": math.nan, "stride_frequency": math.inf}, batch
    monkeypatch.setattr(sim, "run_single", diverged)
    rc, out, _ = _call(["reduced", "biped", "--t-measure", "5", "--t-transient", "0", "--json"], str(tmp_path))
    assert rc == 0
    parsed = _strict(out)
    assert parsed["v"] is None and parsed["stride_frequency"] is None


# -- saved runs ------------------------------------------------------------------------------

def test_run_folder_of_another_model_is_protected(tmp_path):
    d = str(tmp_path)
    assert _call(["run", "quadruped", "--duration", "0.3", "--out", "r"], d)[0] == 0
    before = {p.name: p.read_bytes() for p in (tmp_path / "r").iterdir()}
    rc, _, err = _call(["run", "biped", "--duration", "0.3", "--out", "r"], d)
    assert rc == 2 and "--force" in err and "model" in err
    rc, _, err = _call(["run", "quadruped", "--duration", "0.3", "--omega", "2", "--out", "r"], d)
    assert rc == 2 and "omega" in err
    assert {p.name: p.read_bytes() for p in (tmp_path / "r").iterdir()} == before
    assert _call(["run", "quadruped", "--duration", "0.3", "--out", "r"], d)[0] == 0  # the same run: fine
    assert _call(["run", "biped", "--duration", "0.3", "--out", "r", "--force"], d)[0] == 0
    assert json.loads((tmp_path / "r" / "config.json").read_text())["config"]["model"] == "biped"


def test_render_of_a_broken_run_folder_is_one_line(tmp_path):
    d = str(tmp_path)
    assert _call(["run", "biped", "--duration", "0.3", "--out", "r"], d)[0] == 0
    good = tmp_path / "r"
    for name, damage in (("config.json", b'{"config": '), ("config.json", b'{"config": {"model": "hexapod"}}'),
                         ("config.json", b"[1, 2]"), ("trajectory.npz", b"PK\x03\x04broken"),
                         ("trajectory.npz", b"")):
        bad = tmp_path / f"bad_{name}_{len(damage)}"
        bad.mkdir()
        for p in good.iterdir():
            (bad / p.name).write_bytes(p.read_bytes())
        (bad / name).write_bytes(damage)
        rc, _, err = _call(["render", str(bad), "--video", str(tmp_path / "v.gif")], d)
        assert rc == 2 and err.count("\n") == 1 and name in err, err
        assert not (tmp_path / "v.gif").exists()
    assert not [p for p in tmp_path.iterdir() if p.name.startswith(".")]


def test_refused_run_leaves_no_folder_and_no_simulation(tmp_path, monkeypatch):
    import gaitshift.experiments.episode as episode

    def never(*a, **k):
        raise AssertionError("simulated before the media options were checked")
    monkeypatch.setattr(episode, "run_episode", never)
    for extra in (["--width", "641"], ["--camera", "nosuch"], ["--width", "2000", "--height", "480"]):
        rc, _, err = _call(["run", "quadruped", "--out", "a/b", "--video", "c/d/v.mp4", *extra], str(tmp_path))
        assert rc == 2, err
    assert list(tmp_path.iterdir()) == []


def test_broken_pipe_is_quiet(tmp_path, monkeypatch):
    class Closed(io.StringIO):
        def write(self, s):
            raise BrokenPipeError(32, "Broken pipe")
    err = io.StringIO()
    monkeypatch.setattr("sys.stdout", Closed())
    with contextlib.redirect_stderr(err):
        rc = main(["reduced", "biped", "--t-measure", "5", "--t-transient", "0"])
    assert rc == 141 and err.getvalue() == ""

"""One complete typed config per body (issue 8): defaults in one place, --set by the field's type,
old config.json files with nulls still load."""
from __future__ import annotations

import dataclasses
import json
import math

import pytest

from gaitshift.cli import main
from gaitshift.controllers.cpg import ControllerParams
from gaitshift.errors import GaitshiftError
from gaitshift.experiments.episode import FIELD_TYPES, EpisodeConfig, make_config, parse_settings, per_body
from gaitshift.models.body import DEFAULT_GAINS, load_model
from gaitshift.models.names import SPECS, model_path

BODY_FIELDS = ("sigma", "gain_roll", "gain_pitch", "gain_twist", "hip_amplitude", "lift_height", "fore_push",
               "hip_mode", "lift_omega_ref")
"""The fields a config.json written before issue 8 left null (with amp_omega_ref and trunk_filter)."""


@pytest.mark.parametrize("body", list(SPECS))
def test_a_built_config_is_complete_and_typed(body):
    """Built directly or through make_config, every field holds a value of its own type; only
    model_file is None (its meaning: the packaged body)."""
    for cfg in (EpisodeConfig(model=body), make_config(model=body, omega=2, sigma=5)):
        for name, kind in FIELD_TYPES.items():
            v = getattr(cfg, name)
            if name == "model_file":
                assert v is None
            else:
                assert type(v) is kind, (name, v)
    assert make_config(model=body, sigma=5).sigma == 5.0 and type(make_config(model=body, omega=2).omega) is float


def test_body_defaults_are_the_bodies_own():
    q, b = EpisodeConfig(model="quadruped"), EpisodeConfig(model="biped")
    assert (q.sigma, q.hip_mode, q.fore_push, q.lift_omega_ref) == (7.913, "gated", 0.025, 0.0)
    assert (b.sigma, b.hip_mode, b.fore_push, b.lift_omega_ref) == (4.0, "hop_gated", 0.0, 9.12)
    assert (q.trunk_filter, b.trunk_filter, q.stance_push, b.stance_push) == ("roll+twist", "off", 0.370, 0.0)
    assert (q.lift_feedforward, b.lift_feedforward) == (0.014, 0.0)
    for cfg in (q, b):
        d = DEFAULT_GAINS[cfg.model]
        assert (cfg.gain_roll, cfg.gain_pitch, cfg.gain_twist) == (d.k_roll, d.k_pitch, d.k_twist)
    # a derived config keeps its values; it cannot change body (the base's defaults would come along)
    assert make_config(b, omega=3.0).sigma == 4.0
    with pytest.raises(GaitshiftError, match="cannot become"):
        make_config(q, model="biped")


def test_controller_takes_every_setting_from_the_config():
    cfg = make_config(model="quadruped", omega=2.0, sigma=5.0, hip_amplitude=0.07, lift_height=0.03, fore_push=0.01,
                      hip_mode="phase", amp_omega_ref=9.0, lift_omega_ref=8.0, m=1.5, feedback="tegotae",
                      stance_push=0.2, swing_clear=0.3, swing_clear_omega_ref=12.0, lift_feedforward=0.2,
                      trot_stride=0.4, trot_stride_from=6.0, trot_stride_to=11.0, bound_swing_feedforward=0.3,
                      bound_swing_from=5.0, bound_swing_to=20.0)
    model = load_model(model_path("quadruped"))
    p = cfg.controller_params(model, [4, 5, 6, 7])
    assert (p.omega_m, p.sigma, p.m, p.feedback, p.hip_amplitude, p.lift_height, p.fore_push, p.hip_mode,
            p.amp_omega_ref, p.lift_omega_ref, p.stance_push, p.swing_clear, p.swing_clear_omega_ref,
            p.trot_stride, p.trot_stride_from, p.trot_stride_to) == \
        (2.0, 5.0, 1.5, "tegotae", 0.07, 0.03, 0.01, "phase", 9.0, 8.0, 0.2, 0.3, 12.0, 0.4, 6.0, 11.0)
    assert make_config(model="quadruped").swing_clear_omega_ref == 0.0  # off in the packaged body
    assert make_config(model="biped").trot_stride == 0.0
    q = make_config(model="quadruped")  # the packaged trot's stride (docs/embodied.md 12.16, 12.25)
    assert (q.trot_stride, q.trot_stride_from, q.trot_stride_to) == (0.9, 9.50, 17.41)
    # the packaged roll leveling (12.22), off in the biped; passed on as set
    assert (q.roll_leveling, q.roll_leveling_tau, q.roll_leveling_from, q.roll_leveling_to) == (0.04, 4.0, 7.1, 7.9)
    assert make_config(model="biped").roll_leveling == 0.0
    # the loaded swing hold (12.27): off in both bodies, its quadruped schedule the slow strides
    assert (q.swing_hold, q.swing_hold_from, q.swing_hold_to) == (0.0, 7.1, 7.9)
    assert make_config(model="biped").swing_hold == 0.0
    hold = make_config(cfg, swing_hold=0.5, swing_hold_from=3.0, swing_hold_to=4.0).controller_params(model, [4, 5, 6, 7])
    assert (hold.swing_hold, hold.swing_hold_from, hold.swing_hold_to) == (0.5, 3.0, 4.0)
    lev = make_config(cfg, roll_leveling=0.02, roll_leveling_tau=1.5, roll_leveling_from=3.0,
                      roll_leveling_to=4.0).controller_params(model, [4, 5, 6, 7])
    assert (lev.roll_leveling, lev.roll_leveling_tau, lev.roll_leveling_from, lev.roll_leveling_to) == \
        (0.02, 1.5, 3.0, 4.0)
    # the body's default feed-forward: its fraction of each stiff suspension tendon's rows
    from gaitshift.models.body import suspension_rows
    rows = suspension_rows(model, [4, 5, 6, 7])
    assert len(p.lift_coupling) == len(rows) == 2
    for (c, b), (c0, b0) in zip(p.lift_coupling, rows):
        assert c == c0 and b == tuple(cfg.lift_feedforward * v for v in b0)
    assert (p.bound_swing_gain, p.bound_swing_from, p.bound_swing_to, p.feedforward_base) == (0.3 / 0.2 - 1.0, 5.0,
                                                                                            20.0, 1.0)
    # without the lift feed-forward the rows carry the bound's swing feed-forward alone, where it acts
    alone = make_config(cfg, lift_feedforward=0.0).controller_params(model, [4, 5, 6, 7])
    assert (alone.bound_swing_gain, alone.feedforward_base) == (1.0, 0.0)
    assert all(b == tuple(0.3 * v for v in b0) for (_, b), (_, b0) in zip(alone.lift_coupling, rows))
    for off in (dict(bound_swing_feedforward=0.0), dict(omega=4.0)):  # off, or above bound_swing_to (5 x 4 rad/s)
        assert make_config(cfg, lift_feedforward=0.0, **off).controller_params(model, [4, 5, 6, 7]).lift_coupling == ()
    # the pitch reflex: R rad of hip per rad of pitch, passed on per unit of g_y = K_pitch pitch (the
    # gain in force, scaled by the lift factor at this omega), so the hip offset is -R pitch; off by default
    assert (q0 := make_config(model="quadruped")).pitch_reflex == 0.0 and \
        q0.controller_params(model, [4, 5, 6, 7]).pitch_reflex == 0.0
    reflexed = make_config(cfg, pitch_reflex=1.5)
    assert reflexed.controller_params(model, [4, 5, 6, 7]).pitch_reflex * reflexed.gains().k_pitch == \
        pytest.approx(-1.5, rel=1e-12)
    with pytest.raises(GaitshiftError, match="gain_pitch"):
        make_config(cfg, pitch_reflex=1.5, gain_pitch=0.0)  # refused before any model loads
    with pytest.raises(GaitshiftError, match="no g_y"):
        make_config(model="biped", pitch_reflex=0.5)
    with pytest.raises(TypeError):  # no competing defaults to fall back on
        ControllerParams(omega_m=1.5)


@pytest.mark.parametrize("model, settings, message", [
    ("quadruped", dict(trot_stride_to=5.0), r"trot_stride_to \(5 rad/s\) must exceed trot_stride_from \(9.5"),
    ("quadruped", dict(trot_stride=-0.5), "trot_stride must be a finite number >= 0, got -0.5"),
    ("biped", dict(trot_stride=0.5), "does not apply to the biped"),
    ("quadruped", dict(roll_leveling_to=5.0), r"roll_leveling_to \(5 rad/s\) must exceed roll_leveling_from \(7.1"),
    ("quadruped", dict(roll_leveling=-0.04), "roll_leveling must be a finite number >= 0, got -0.04"),
    ("quadruped", dict(roll_leveling_tau=0.0), "roll_leveling_tau must be a finite number > 0, got 0"),
    ("biped", dict(roll_leveling=0.03), "roll_leveling = 0.03 does not apply to the biped"),
    ("quadruped", dict(swing_hold=1.0, swing_hold_to=5.0), r"swing_hold_to \(5 rad/s\) must exceed swing_hold_from \(7.1"),
    ("quadruped", dict(swing_hold=math.nan), r"swing_hold must be in \[0, 1\], got nan"),
    ("biped", dict(swing_hold=0.5), r"swing_hold_to \(0 rad/s\) must exceed swing_hold_from \(0 rad/s\).*set both"),
])
def test_the_reflexes_schedules_are_checked(model, settings, message):
    """A schedule that does not rise, a negative gain, a time constant of 0 and a trot's reflex on
    the biped are refused in one line; a reflex that is off leaves its schedule unchecked."""
    with pytest.raises(GaitshiftError, match=message):
        make_config(model=model, **settings)
    assert make_config(model="quadruped", trot_stride=0.0, trot_stride_to=5.0).trot_stride_to == 5.0
    assert make_config(model="quadruped", roll_leveling=0.0, roll_leveling_to=5.0).roll_leveling_to == 5.0
    assert make_config(model="quadruped", swing_hold=0.0, swing_hold_to=5.0).swing_hold_to == 5.0


def test_bound_swing_settings_are_checked():
    with pytest.raises(GaitshiftError, match=r"bound_swing_to \(10 rad/s\) must exceed bound_swing_from \(16"):
        make_config(model="quadruped", bound_swing_feedforward=0.5, bound_swing_to=10.0)
    with pytest.raises(GaitshiftError, match=r"bound_swing_feedforward must be in \[0, 1\], got 1.5"):
        make_config(model="quadruped", bound_swing_feedforward=1.5)
    for name in ("bound_swing_feedforward", "bound_swing_from", "bound_swing_to"):
        with pytest.raises(GaitshiftError, match=f"{name} = 0.5 does not apply to the biped \\(a biped does not bound"):
            make_config(model="biped", **{name: 0.5})
    with pytest.raises(GaitshiftError, match="lift_feedforward 1e-310 is too small for bound_swing_feedforward"):
        make_config(model="quadruped", lift_feedforward=1e-310)
    assert make_config(model="quadruped", lift_feedforward=1e-310, bound_swing_feedforward=0.0).lift_feedforward > 0
    # a config.json written before the field ran without it
    from gaitshift.experiments.episode import stored_settings
    assert stored_settings({"model": "quadruped"})["bound_swing_feedforward"] == 0.0
    assert stored_settings({"model": "quadruped", "bound_swing_feedforward": 0.4})["bound_swing_feedforward"] == 0.4
    off = make_config(model="quadruped", bound_swing_feedforward=0.0, bound_swing_to=10.0)  # references unread
    assert off.bound_swing_to == 10.0
    q = make_config(model="quadruped")
    assert (q.bound_swing_feedforward, q.bound_swing_from, q.bound_swing_to) == (0.5024, 16.0, 23.59)  # packaged
    assert make_config(model="biped").bound_swing_feedforward == 0.0


def test_a_per_body_default_names_every_body():
    with pytest.raises(TypeError, match="one value for each"):
        per_body(quadruped=1.0)


def test_set_converts_by_the_fields_type():
    got = parse_settings({"trunk_filter": "pitch", "record": "On", "sigma": "11", "seed": "3", "hip_mode": "phase",
                          "model_file": "body.xml"})
    assert got == {"trunk_filter": "pitch", "record": True, "sigma": 11.0, "seed": 3, "hip_mode": "phase",
                   "model_file": "body.xml"}
    assert type(got["seed"]) is int and type(got["sigma"]) is float
    for text, needle in ((("start_ramp", "abc"), "start_ramp must be a number"),
                         (("seed", "1.5"), "whole number"),
                         (("gamma_x", "1"), "unknown episode setting 'gamma_x'")):
        with pytest.raises(GaitshiftError, match=needle):
            parse_settings(dict([text]))


@pytest.mark.parametrize("setting, needle", [("start_ramp=abc", "start_ramp must be a number"),
                                             ("trunk_filter=maybe", "unknown trunk_filter 'maybe'"),
                                             ("hip_mode=sideways", "unknown hip_mode 'sideways'"),
                                             ("omega=2", "decided by --omega"),
                                             ("seed=x", "decided by --seed")])
def test_set_errors_are_one_line(tmp_path, capsys, setting, needle):
    assert main(["run", "quadruped", "--duration", "0.5", "--set", setting, "--out", str(tmp_path / "r")]) == 2
    err = capsys.readouterr().err
    assert needle in err and err.count("\n") == 1 and "Traceback" not in err
    assert not (tmp_path / "r").exists()


def test_trunk_filter_false_is_off(tmp_path):
    """The issue's bug: `--set trunk_filter=false` stored the text "false", which is truthy. The
    filter is now a choice of channels; the switch's words still read as all / off."""
    out = tmp_path / "r"
    assert main(["run", "quadruped", "--duration", "0.2", "--set", "trunk_filter=false", "--out", str(out),
                 "--no-progress"]) == 0
    assert json.loads((out / "config.json").read_text())["config"]["trunk_filter"] == "off"
    assert make_config(model="quadruped", trunk_filter=True).trunk_filter == "all"
    assert make_config(model="quadruped", trunk_filter="TRUE").trunk_filter == "all"


@pytest.mark.parametrize("name, packaged", [("trot_stride", 0.9), ("roll_leveling", 0.04)])
def test_a_config_json_from_before_a_reflex_runs_as_it_was_written(tmp_path, capsys, name, packaged):
    """A quadruped config.json without trot_stride or roll_leveling (written before it was packaged
    on) runs with it at 0, as its episodes ran, and says so; a new file keeps the packaged value."""
    new = tmp_path / "new"
    assert main(["run", "quadruped", "--duration", "0.2", "--out", str(new), "--no-progress"]) == 0
    stored = json.loads((new / "config.json").read_text())
    assert stored["config"][name] == packaged
    old = tmp_path / "old.json"
    old.write_text(json.dumps(dict(stored, config={k: v for k, v in stored["config"].items() if k != name})))
    capsys.readouterr()
    again = tmp_path / "again"
    assert main(["run", "quadruped", "--config", str(old), "--out", str(again), "--no-progress"]) == 0
    assert f"predates {name}" in capsys.readouterr().err
    assert json.loads((again / "config.json").read_text())["config"] == dict(stored["config"], **{name: 0.0})


def test_a_config_json_names_its_body_and_says_when_that_body_has_changed(tmp_path, capsys):
    """config.json carries the sha256 of the MJCF it ran; replayed after the packaged body changed, it
    runs with a note that its numbers will differ (not with --model-file, which names the body)."""
    import hashlib
    from gaitshift.models.names import model_path
    new = tmp_path / "new"
    assert main(["run", "quadruped", "--duration", "0.2", "--out", str(new), "--no-progress"]) == 0
    stored = json.loads((new / "config.json").read_text())
    assert stored["body_sha256"] == hashlib.sha256(model_path("quadruped").read_bytes()).hexdigest()
    capsys.readouterr()
    assert main(["run", "quadruped", "--config", str(new / "config.json"), "--out", str(tmp_path / "same"),
                 "--no-progress"]) == 0
    assert "another version" not in capsys.readouterr().err
    old = tmp_path / "old.json"
    old.write_text(json.dumps(dict(stored, body_sha256="0" * 64)))
    assert main(["run", "quadruped", "--config", str(old), "--out", str(tmp_path / "again"), "--no-progress"]) == 0
    err = capsys.readouterr().err
    assert "ran on another version of the packaged quadruped.xml (sha256 000000000000" in err
    mine = tmp_path / "mine.xml"
    mine.write_bytes(model_path("quadruped").read_bytes())
    assert main(["run", "quadruped", "--config", str(old), "--model-file", str(mine), "--out", str(tmp_path / "own"),
                 "--no-progress"]) == 0
    assert "another version" not in capsys.readouterr().err
    # a file from before outputs carried the digest: the packaged body's gains of then give it away
    older = tmp_path / "older.json"
    older.write_text(json.dumps({"config": dict(stored["config"], gain_twist=-7.309), "versions": stored["versions"],
                                 "seed": 0}))
    assert main(["run", "quadruped", "--config", str(older), "--out", str(tmp_path / "older"), "--no-progress"]) == 0
    assert "gain_twist -7.309, now -6.219" in capsys.readouterr().err
    # a body file that has gone: one line, before any folder
    (gone := tmp_path / "gone.json").write_text(json.dumps(dict(stored, config=dict(stored["config"],
                                                                                  model_file=str(tmp_path / "x.xml")))))
    assert main(["compare", "quadruped", "--config", str(gone), "--from", "1", "--to", "1.2", "--step", "0.2",
                 "--out", str(tmp_path / "cmp")]) == 2
    err = capsys.readouterr().err
    assert "ran on model_file" in err and err.count("\n") == 1 and not (tmp_path / "cmp").exists()


def test_an_old_config_json_with_nulls_loads_as_the_bodys_defaults(tmp_path, capsys):
    """A config.json written before issue 8 (body-dependent fields null) reruns to the same numbers
    as the body's defaults, renders, and a rerun into its folder is not refused as another run."""
    new = tmp_path / "new"
    assert main(["run", "biped", "--omega", "2", "--duration", "1", "--out", str(new), "--no-progress"]) == 0
    stored = json.loads((new / "config.json").read_text())
    old_fields = dict(stored["config"], **{k: None for k in BODY_FIELDS + ("amp_omega_ref", "trunk_filter")})
    old = tmp_path / "old"
    old.mkdir()
    (old / "config.json").write_text(json.dumps(dict(stored, config=old_fields)))
    again = tmp_path / "again"
    assert main(["run", "biped", "--config", str(old / "config.json"), "--out", str(again), "--no-progress"]) == 0
    assert json.loads((again / "config.json").read_text())["config"] == stored["config"]
    assert (json.loads((again / "metrics.json").read_text()) == json.loads((new / "metrics.json").read_text()))
    # the old folder (its config.json with nulls) takes the same run again without --force
    (old / "trajectory.npz").write_bytes((new / "trajectory.npz").read_bytes())
    assert main(["run", "biped", "--omega", "2", "--duration", "1", "--out", str(old), "--no-progress"]) == 0
    capsys.readouterr()
    # but another run into it is still refused
    assert main(["run", "biped", "--omega", "3", "--duration", "1", "--out", str(old), "--no-progress"]) == 2
    assert "--force" in capsys.readouterr().err



def test_the_run_options_default_to_the_configs_defaults():
    """`run`'s parser spells its defaults (so --help needs no mujoco import); they are the config's."""
    from gaitshift.cli import RUN_PARSER_DEFAULTS
    cfg = EpisodeConfig()
    assert RUN_PARSER_DEFAULTS == {k: getattr(cfg, k) for k in RUN_PARSER_DEFAULTS}


def test_an_option_given_beside_config_overrides_it_even_at_its_default(tmp_path, capsys):
    """`run --config C --omega 1.5` runs at 1.5 although C says 2.0: an option on the command line
    overrides the file whatever its value (main records what the line gave; the parser's default
    alone leaves the file's value). The same holds for a ramp's config: --omega runs one omega."""
    import json
    from gaitshift.cli import main
    first = tmp_path / "first"
    assert main(["run", "quadruped", "--omega", "2", "--duration", "0.5", "--out", str(first), "--no-progress"]) == 0
    cfg = first / "config.json"
    assert main(["run", "quadruped", "--config", str(cfg), "--out", str(tmp_path / "same"), "--no-progress"]) == 0
    assert json.loads((tmp_path / "same" / "config.json").read_text())["config"]["omega"] == 2.0
    assert main(["run", "quadruped", "--config", str(cfg), "--omega", "1.5", "--out", str(tmp_path / "given"),
                 "--no-progress"]) == 0
    assert json.loads((tmp_path / "given" / "config.json").read_text())["config"]["omega"] == 1.5
    ramp = tmp_path / "ramp"
    assert main(["run", "quadruped", "--omega-ramp", "1:1.5:0.5", "--duration", "6", "--out", str(ramp),
                 "--no-progress"]) == 0
    assert json.loads((ramp / "config.json").read_text())["omega_ramp"] == [1.0, 1.5, 1.0]
    again = tmp_path / "again"  # the ramp replayed from its file, bit for bit
    assert main(["run", "quadruped", "--config", str(ramp / "config.json"), "--out", str(again), "--no-progress"]) == 0
    assert json.loads((again / "config.json").read_text())["omega_ramp"] == [1.0, 1.5, 1.0]
    assert (again / "trajectory.npz").read_bytes() == (ramp / "trajectory.npz").read_bytes()
    assert main(["run", "quadruped", "--config", str(ramp / "config.json"), "--omega", "1.5", "--duration", "2",
                 "--out", str(tmp_path / "one"), "--no-progress"]) == 0
    assert "omega_ramp" not in json.loads((tmp_path / "one" / "config.json").read_text())
    capsys.readouterr()


@pytest.mark.parametrize("setting, needle", [("fore_push=0.1", "fore_push = 0.1 does not apply to the biped"),
                                             ("gain_pitch=-2", "gain_pitch = -2.0 does not apply"),
                                             ("trunk_filter=pitch", "trunk_filter = 'pitch' does not apply")])
def test_a_setting_the_body_lacks_is_refused(tmp_path, capsys, setting, needle):
    """Issue 8: a parameter that does not apply to the model is refused, in one line, before anything
    is made; the same settings are fine for the quadruped."""
    assert main(["run", "biped", "--duration", "0.5", "--set", setting, "--out", str(tmp_path / "r")]) == 2
    err = capsys.readouterr().err
    assert needle in err and err.count("\n") == 1
    assert not (tmp_path / "r").exists()
    name, value = setting.split("=")
    make_config(model="quadruped", **parse_settings({name: value}))
    make_config(model="biped", trunk_filter="roll")  # the biped's one channel may be filtered


def test_the_old_switch_reads_as_the_bodys_channels():
    assert make_config(model="biped", trunk_filter=True).trunk_filter == "roll"
    assert make_config(model="quadruped", trunk_filter="yes").trunk_filter == "all"
    assert make_config(model="biped", trunk_filter=False).trunk_filter == "off"


def test_a_sweep_store_knows_the_resolved_config_and_the_body_file(tmp_path):
    """A store made under other defaults or another MJCF is not resumed as if it were this one."""
    import hashlib
    from gaitshift.experiments.embodied_runner import EmbodiedRunnerSpec, spec_identity
    from gaitshift.models.names import model_path
    ident = spec_identity(EmbodiedRunnerSpec("quadruped"))
    assert ident["config"] == dataclasses.asdict(EpisodeConfig(model="quadruped"))
    assert ident["body_sha256"] == hashlib.sha256(model_path("quadruped").read_bytes()).hexdigest()
    copy = tmp_path / "q.xml"
    copy.write_text(model_path("quadruped").read_text() + "\n<!-- another body -->\n")
    other = spec_identity(EmbodiedRunnerSpec("quadruped", overrides={"model_file": str(copy)}))
    assert other["body_sha256"] != ident["body_sha256"]


def test_a_sweep_of_a_setting_the_body_lacks_is_refused(tmp_path, capsys):
    assert main(["sweep", "embodied-biped", "--param", "fore_push", "--from", "0", "--to", "0",
                 "--step", "0.1", "--out", str(tmp_path / "s")]) == 2
    err = capsys.readouterr().err
    assert "unknown parameter 'fore_push' for embodied-biped" in err and "fore_push," not in err.split("valid:")[1]
    assert not (tmp_path / "s").exists()


def test_sweep_and_compare_take_a_model_file(tmp_path, monkeypatch):
    """--model-file on sweep and compare is the body they run (as on run and fit): the store names
    the file's hash, and --config's body is replaced by it."""
    import hashlib
    import json
    import gaitshift.experiments.compare as compare
    from gaitshift.models.names import model_path
    copy = tmp_path / "q.xml"
    copy.write_text(model_path("quadruped").read_text() + "\n<!-- another body -->\n")
    out = tmp_path / "s"
    assert main(["sweep", "embodied-quadruped", "--model-file", str(copy), "--from", "1", "--to", "1", "--step", "1",
                 "--duration", "0.3", "--executor", "serial", "--workers", "1", "--no-progress", "--out", str(out)]) == 0
    spec = json.loads((out / "sweep.json").read_text())["config"]["spec"]
    assert spec["config"]["model_file"] == str(copy)
    assert spec["body_sha256"] == hashlib.sha256(copy.read_bytes()).hexdigest()
    seen = {}
    monkeypatch.setattr(compare, "run_compare", lambda out, cfg, **k: seen.setdefault("cfg", cfg))
    config = tmp_path / "config.json"
    config.write_text(json.dumps({"config": {"model": "quadruped", "model_file": "/elsewhere.xml", "sigma": 8.0}}))
    assert main(["compare", "quadruped", "--from", "1", "--to", "2", "--step", "1", "--config", str(config),
                 "--model-file", str(copy), "--out", str(tmp_path / "c")]) == 0
    assert seen["cfg"].overrides["model_file"] == str(copy) and seen["cfg"].overrides["sigma"] == 8.0


def test_compare_help_names_the_configs_fresh_start_defaults():
    """The parser leaves --fresh-starts and --fresh-duration unset (CompareConfig holds the
    defaults); their help names those defaults, so the two cannot drift apart unseen."""
    from gaitshift.cli import build_parser
    from gaitshift.experiments.compare import CompareConfig
    sub = next(a for a in build_parser()._actions if a.dest == "command").choices["compare"]
    helps = {a.dest: a for a in sub._actions}
    assert helps["fresh_starts"].default is None and helps["fresh_duration"].default is None
    assert helps["fresh_starts"].help.endswith(f"(default: {CompareConfig.fresh_starts})")
    assert helps["fresh_duration"].help.endswith(f"(default: {CompareConfig.fresh_duration:g})")

"""``gaitshift fit``: knobs reach the MJCF, gains are recalibrated per candidate, studies resume,
a user's MJCF that lacks a name is told which."""
import dataclasses
import hashlib
import json

import mujoco
import numpy as np
import pytest

from gaitshift.errors import GaitshiftError
from gaitshift.experiments import episode
from gaitshift.experiments.fit import FitConfig, Knob, body_xml, check_body, run_fit, score
from gaitshift.experiments.calibration import calibrate_gains
from gaitshift.models.body import load_model
from gaitshift.models.names import SPECS, model_path
from gaitshift.output.files import read_csv

TINY = dict(body="quadruped", start=1.0, stop=2.0, step=1.0, segment_duration=2.0, slow_duration=2.0, replicates=1,
            knobs=(Knob("config:lift_height", 0.04, 0.08), Knob("tendon:susp_roll:stiffness", 50.0, 300.0, log=True),
                   Knob("actuators:*_lift:kp", 2000.0, 4000.0)))


def test_knobs_reach_the_compiled_model():
    cfg = FitConfig(**TINY)
    m = mujoco.MjModel.from_xml_string(body_xml(cfg, {"config:lift_height": 0.05, "tendon:susp_roll:stiffness": 123.0,
                                                     "actuators:*_lift:kp": 3210.0}))
    roll = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_TENDON, "susp_roll")
    assert m.tendon_stiffness[roll] == 123.0
    lifts = [mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_ACTUATOR, f"{leg}_lift") for leg in SPECS["quadruped"].leg_names]
    hips = [mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_ACTUATOR, f"{leg}_hip") for leg in SPECS["quadruped"].leg_names]
    np.testing.assert_array_equal(m.actuator_gainprm[lifts, 0], 3210.0)
    np.testing.assert_array_equal(m.actuator_biasprm[lifts, 1], -3210.0)  # a position servo: bias -kp q
    packaged = load_model(model_path("quadruped"))
    # the pattern touched the lifts only
    assert np.all(m.actuator_gainprm[hips, 0] == packaged.actuator_gainprm[hips, 0])


@pytest.mark.parametrize("knob,match", [
    (Knob("tendon:nosuch:stiffness", 1.0, 2.0), "no tendon named 'nosuch'"),
    (Knob("actuators:*_knee:kp", 1.0, 2.0), "no actuator .* matches"),
])
def test_a_knob_the_model_lacks_is_named(knob, match):
    cfg = FitConfig(**dict(TINY, knobs=(knob,)))
    with pytest.raises(GaitshiftError, match=match):
        check_body(cfg)


@pytest.mark.parametrize("knob", [Knob("tendon:susp_roll", 1.0, 2.0), Knob("config:sigma", 2.0, 1.0),
                                  Knob("joint:twist:kp", 1.0, 2.0), Knob("config:sigma", 0.0, 2.0, log=True),
                                  Knob("config:sigma", 0.0, 2.0), Knob("config:stance_push", 0.2, 1.5),
                                  Knob("config:knee", 0.0, 1.0), Knob("config:hip_mode", 0.0, 1.0)])
def test_malformed_knobs_are_refused(knob):
    with pytest.raises(GaitshiftError, match="knob"):
        FitConfig(**dict(TINY, knobs=(knob,)))


def test_a_user_model_without_touch_sensors_is_told_what_it_lacks(tmp_path):
    xml = model_path("quadruped").read_text()
    start = xml.index("<sensor>")
    stripped = xml[:start] + xml[xml.index("</sensor>") + len("</sensor>"):]
    path = tmp_path / "mine.xml"
    path.write_text(stripped)
    with pytest.raises(GaitshiftError, match="lacks sensor .LF_touch."):
        check_body(FitConfig(**dict(TINY, model_file=str(path))))


def test_a_fit_config_refuses_an_unknown_speed_measure():
    with pytest.raises(GaitshiftError, match="--speed-measure must be one of mean, fastest, got 'median'"):
        FitConfig(**dict(TINY, speed_measure="median"))
    assert FitConfig(**TINY).speed_measure == "mean"  # a study from before the field scored the mean


def test_score_counts_falls_and_contacts():
    reduced = [{"direction": d, "omega": w, "gait": g} for d in ("up", "down") for w, g in ((1.0, "walk"), (2.0, "trot"))]
    body = [{"lane": 0 if d == "up" else 1, "direction": d, "omega": w, "gait": g, "gait_cpg": g, "gait_contacts": c}
            for d in ("up", "down") for w, g, c in ((1.0, "walk", "walk"), (2.0, "trot", "other"))]
    for r in body:  # feet that land once a stride and clear 3 cm
        r.update(touchdowns_per_stride_LF=1.0, swing_clearance_m_LF=0.03)
    s = score(reduced, body)
    assert s["feet_short"] == 0.0
    assert s["agreement_contacts"] == 0.5 and s["agreement_cpg"] == 1.0 and s["contacts_match_cpg"] == 0.5
    assert s["score"] == pytest.approx(0.5 + 0.25 * 0.5) and s["duty_outside"] == 0.0
    # a walk whose feet are down less than half the stride is a walk in name only
    body[0].update(duty_factor_contacts_LF=0.3, duty_factor_contacts_RF=0.7)
    body[2].update(duty_factor_contacts_LF=0.6, duty_factor_contacts_RF=0.7)
    s = score(reduced, body)
    assert s["duty_outside"] == 0.5 and s["score"] == pytest.approx(0.5 + 0.25 * 0.5 - 0.25 * 0.5)
    assert score(reduced, body, duty_weight=1.0)["score"] == pytest.approx(0.5 + 0.25 * 0.5 - 1.0 * 0.5)
    # a foot that shuffles (5 mm) in one of the four stepping cells, one that misses landings in another
    body[1]["swing_clearance_m_LF"] = 0.005
    assert score(reduced, body)["feet_short"] == 0.25
    body[3]["touchdowns_per_stride_LF"] = 0.5
    s2 = score(reduced, body)
    assert s2["feet_short"] == 0.5 and s2["score"] == pytest.approx(s["score"] - 0.25 * 0.5)
    assert score(reduced, body, clearance_weight=0.0)["score"] == pytest.approx(s["score"])
    body[1]["swing_clearance_m_LF"] = body[3]["touchdowns_per_stride_LF"] = 1.0
    body[0]["gait"] = "fell"
    assert score(reduced, body)["fall_fraction"] == 0.25
    # the trot's speed: unscored by default; weighted, its shortfall from 1 body length/s counts
    body[2].update(gait_contacts="trot", forward_speed_body_lengths_s=0.4)
    plain = score(reduced, body)
    assert plain["trot_speed_bl_s"] == pytest.approx(0.4)
    assert score(reduced, body, speed_weight=0.5)["score"] == pytest.approx(plain["score"] - 0.5 * 0.6)
    body[2]["forward_speed_body_lengths_s"] = 1.3
    assert score(reduced, body, speed_weight=0.5)["score"] == pytest.approx(score(reduced, body)["score"])
    # "fastest": each replicate's fastest trot cell, averaged. Replicate 0 (lanes 0, 1) trots at 0.4
    # and 1.3; replicate 1 (lanes 2, 3, a copy of it) at 0.9 in both cells
    body[2]["forward_speed_body_lengths_s"] = 0.4
    body[3].update(gait_contacts="trot", forward_speed_body_lengths_s=1.3)
    second = [dict(r, lane=r["lane"] + 2, forward_speed_body_lengths_s=0.9) for r in body]
    both = body + second
    fast = score(reduced, both, speed_measure="fastest")
    assert fast["fastest_trot_bl_s"] == pytest.approx((1.3 + 0.9) / 2)
    assert fast["trot_speed_bl_s"] == pytest.approx((0.4 + 1.3 + 0.9 + 0.9) / 4)
    # their average, 1.1, is past 1 body length/s: no shortfall
    assert score(reduced, both, speed_weight=0.5, speed_measure="fastest")["score"] == pytest.approx(fast["score"])
    assert score(reduced, both, speed_weight=0.5)["score"] == pytest.approx(
        fast["score"] - 0.5 * (1 - 3.5 / 4))  # the mean, 0.875, falls short by 0.125
    second = [dict(r, forward_speed_body_lengths_s=0.6) for r in second]
    assert score(reduced, body + second, speed_weight=0.5, speed_measure="fastest")["score"] == pytest.approx(
        fast["score"] - 0.5 * (1 - (1.3 + 0.6) / 2))  # the replicates' fastest average 0.95
    body[3].update(gait_contacts="other")
    del body[3]["forward_speed_body_lengths_s"]
    # feet that invert their phases (mean contact in stance 0.3) in one of the two named stepping cells
    # (body[0] fell, body[1] is "other"): reported, and scored only with a weight
    for r in body:
        r.update(contact_in_stance_LF=0.9, contact_in_stance_RF=0.9)
    body[3].update(gait_contacts="trot", contact_in_stance_LF=0.3, contact_in_stance_RF=0.3)
    base = score(reduced, body)
    assert base["feet_inverted"] == pytest.approx(0.5)
    assert score(reduced, body, inverted_weight=0.6)["score"] == pytest.approx(base["score"] - 0.6 * 0.5)


def test_a_candidate_that_cannot_be_built_is_a_refused_trial(tmp_path, monkeypatch):
    """A candidate body whose calibration fails (here the second one built) is a failed trial marked
    "refused", counted as done: the fit goes on with the others, and a resume does not ask again."""
    import optuna
    from gaitshift.experiments import fit as fit_mod
    real, calls = fit_mod.make_candidate, []

    def flaky(cfg, values, folder):
        calls.append(values)
        if len(calls) == 2:
            raise GaitshiftError("the body diverged under the calibration's roll lift pattern")
        return real(cfg, values, folder)
    monkeypatch.setattr(fit_mod, "make_candidate", flaky)
    cfg = FitConfig(**dict(TINY, trials=3, validate_top=1))
    out, lines = tmp_path / "fit", []
    run_fit(out, cfg, progress=False, echo=lines.append)
    assert any("trial 1 refused (the body diverged" in line for line in lines)
    assert [int(r["trial"]) for r in read_csv(out / "trials.csv")] == [0, 2]
    study = optuna.load_study(study_name="gaitshift-fit-quadruped", storage=f"sqlite:///{out / 'study.db'}")
    assert study.trials[1].state == optuna.trial.TrialState.FAIL and "refused" in study.trials[1].user_attrs
    run_fit(out, cfg, progress=False, echo=lambda s: None)  # resumed: 3 trials done, none asked again
    again = optuna.load_study(study_name="gaitshift-fit-quadruped", storage=f"sqlite:///{out / 'study.db'}")
    assert len(again.trials) == 3


def test_a_fit_grown_in_two_runs_proposes_what_one_run_does(tmp_path):
    """--trials 2 then --trials 4 in the same folder gives the trials of one --trials 4 run: the
    sampler is seeded each round from the seed and the trials done, not from where a run began."""
    cfg = FitConfig(**dict(TINY, trials=4, batch=2, validate_top=1))
    run_fit(tmp_path / "one", cfg, progress=False, echo=lambda s: None)
    run_fit(tmp_path / "two", dataclasses.replace(cfg, trials=2), progress=False, echo=lambda s: None)
    run_fit(tmp_path / "two", cfg, progress=False, echo=lambda s: None)
    one, two = (read_csv(tmp_path / d / "trials.csv") for d in ("one", "two"))
    keys = [k.path for k in cfg.space]
    assert [[r[k] for k in keys] for r in one] == [[r[k] for k in keys] for r in two]


def test_fit_writes_a_body_that_runs_and_resumes(tmp_path):
    cfg = FitConfig(**dict(TINY, trials=2))
    out = tmp_path / "fit"
    summary = run_fit(out, cfg, progress=False, echo=lambda s: None)
    assert len(read_csv(out / "trials.csv")) == 2
    # trial 0 is the packaged body: its knobs hold the packaged values
    first = read_csv(out / "trials.csv")[0]
    assert float(first["tendon:susp_roll:stiffness"]) == pytest.approx(75.0)
    best = json.loads((out / "best" / "config.json").read_text())
    stored = best["config"]
    config = episode.make_config(**stored)
    assert config.model_file == str(out / "best" / "body.xml")
    assert best["body_sha256"] == hashlib.sha256((out / "best" / "body.xml").read_bytes()).hexdigest()
    # the gains are the body's own calibration, not fitted
    gains = calibrate_gains(load_model(config.model_file), SPECS["quadruped"], lift_height=config.lift_height,
                            lift_feedforward=config.lift_feedforward, pitch_reflex=config.pitch_reflex)
    assert (config.gain_roll, config.gain_pitch, config.gain_twist) == (gains.k_roll, gains.k_pitch, gains.k_twist)
    result = episode.run_episode(dataclasses.replace(config, omega=2.0, duration=2.0))
    assert result.metrics["gait_cpg"] is not None
    assert set(summary["holdout"]) >= {"score", "agreement_contacts", "fall_fraction"}
    # the reported best is the validation's best of the (here both) best training trials, judged on
    # their own new replicates (a store of their own)
    val = summary["validation"]
    assert sorted(v["trial"] for v in val) == [0, 1]
    assert summary["best_trial"] == max(val, key=lambda v: (v["score"], v["train_score"]))["trial"]
    ids = [json.loads(p.read_text()) for p in (out / "validation").glob("*/store/identity.json")]
    assert [i["seed"] for i in ids] == [cfg.validation_seed]
    assert "1 validation replicate (seed" in (out / "report.md").read_text()
    # resuming with more trials runs only the new one; another grid in the same folder is refused
    run_fit(out, dataclasses.replace(cfg, trials=3), progress=False, echo=lambda s: None)
    rows = read_csv(out / "trials.csv")
    assert len(rows) == 3
    knobs = [k.path for k in cfg.space]
    assert [rows[2][k] for k in knobs] != [rows[1][k] for k in knobs]  # a new proposal, not trial 1 again
    # the validation may change on resume: other replicates, their own store; 1 = the training best
    lines: list[str] = []
    again = run_fit(out, dataclasses.replace(cfg, trials=3, validation_seed=2001), progress=False, echo=lines.append)
    assert sorted(v["trial"] for v in again["validation"]) == [0, 1, 2] and "validation replicates" in lines[0]
    ids = [json.loads(p.read_text())["seed"] for p in (out / "validation").glob("*/store/identity.json")]
    assert set(ids) == {cfg.validation_seed, 2001}
    # more replicates to judge by: the validation and the held-out judgement run that many (their own
    # stores), the trials keep theirs
    rounds = sorted(p.name for p in (out / "rounds").iterdir())
    before = read_csv(out / "trials.csv")
    more = run_fit(out, dataclasses.replace(cfg, trials=3, validation_replicates=2), progress=False,
                   echo=lambda s: None)
    assert sorted(p.name for p in (out / "rounds").iterdir()) == rounds and read_csv(out / "trials.csv") == before
    ids = [json.loads(p.read_text()) for p in (out / "validation").glob("*/store/identity.json")]
    assert sorted(i["replicates"] for i in ids) == [1, 1, 1, 2]  # the earlier three, and this one
    assert sorted({int(r["lane"]) for r in read_csv(out / "best" / "holdout_sweep.csv")}) == [0, 1, 2, 3]
    assert "2 new replicates" in (out / "report.md").read_text() and len(more["validation"]) == 3
    assert len(read_csv(out / "trials.csv")) == 3
    plain = run_fit(out, dataclasses.replace(cfg, trials=3, validate_top=1), progress=False, echo=lines.append)
    scores = {int(r["trial"]): float(r["score"]) for r in read_csv(out / "trials.csv")}
    assert plain["validation"] == [] and plain["best_trial"] == max(scores, key=lambda k: (scores[k], -k))
    assert "validation" not in lines[-1]
    with pytest.raises(GaitshiftError, match="different fit"):
        run_fit(out, dataclasses.replace(cfg, step=0.5), progress=False, echo=lambda s: None)
    with pytest.raises(GaitshiftError, match="different fit"):  # a loop sweeps its down lanes elsewhere
        run_fit(out, dataclasses.replace(cfg, loop=True), progress=False, echo=lambda s: None)
    with pytest.raises(GaitshiftError, match="different fit"):  # another reference judges every trial
        run_fit(out, dataclasses.replace(cfg, reference_draws=3), progress=False, echo=lambda s: None)
    assert "seeds 0–4" in (out / "report.md").read_text() and (out / "reference.csv").exists()
    # a folder from before the majority reference: its trials were judged against another one
    ident = json.loads((out / "fit_identity.json").read_text())
    del ident["reference_draws"]
    (out / "fit_identity.json").write_text(json.dumps(ident))
    with pytest.raises(GaitshiftError, match="before --reference-draws"):
        run_fit(out, cfg, progress=False, echo=lambda s: None)


@pytest.mark.parametrize("args,needle", [
    (["--trials", "0"], "--trials"),
    (["--model-file", "/no/such/body.xml"], "does not exist"),
    (["--holdout-seed", "0"], "--holdout-seed must differ"),
    (["--validation-seed", "1000"], "--validation-seed must differ"),
    (["--validate-top", "0"], "--validate-top"),
    (["--trials", "5000"], "--allow-large"),
    (["--step", "0"], "--step"),
    (["--inverted-weight", "-1"], "--inverted-weight"),
    (["--speed-measure", "median"], "--speed-measure"),
    (["--reference-draws", "0"], "--reference-draws"),
    (["--validation-replicates", "-1"], "--validation-replicates"),
    (["--knob", "foot:*_foot:halfwidth=0:0.04:lin"], "PATH=LOW:HIGH"),
    (["--knob", "foot:*_foot:halfwidth=a:b"], "must be numbers"),
    (["--knob", "foot:nosuch:halfwidth=0:0.04"], "no geom named 'nosuch'"),
    # no body has a negative stiffness, damping, servo gain or foot
    (["--knob", "joint:twist:stiffness=-300:-200"], "stiffness must be >= 0"),
    (["--knob", "actuators:*_lift:kp=-10:5"], "kp must be >= 0"),
    (["--knob", "foot:*_foot:halfwidth=-0.03:-0.01"], "halfwidth must be >= 0"),
    (["--knob", "config:sigma=8:10", "--knob", "config:sigma=8:9"], "each PATH once"),
    (["--knob", "config:omega=1:2"], "the grid sets omega"),
    (["--knob", "config:gain_roll=-4:-2"], "calibrated on its own body"),
    # a knob's end that the grid's top cannot take (the CPG phase per control update), not only at 1.5
    (["--from", "1", "--to", "5", "--step", "4", "--knob", "config:sigma=30:35"], "omega 5 (the grid's top)"),
    (["--model-file", "TIMESTEP3"], "not a whole multiple of the physics timestep"),
])
def test_fit_command_refuses_bad_input_before_any_work(tmp_path, capsys, args, needle):
    from gaitshift.cli import main
    out = tmp_path / "fit"
    if "TIMESTEP3" in args:  # a body whose physics step does not divide the 0.01 s control period
        body = tmp_path / "dt3.xml"
        body.write_text(model_path("quadruped").read_text().replace('timestep="0.002"', 'timestep="0.003"', 1))
        assert 'timestep="0.003"' in body.read_text()
        args = [str(body) if a == "TIMESTEP3" else a for a in args]
    assert main(["fit", "quadruped", "--out", str(out), *args]) == 2
    err = capsys.readouterr().err.strip()
    assert needle in err and "\n" not in err and "Traceback" not in err
    assert not out.exists()


def test_reference_is_the_majority_of_reduced_draws_the_same_in_every_fit():
    """The reference does not move with the fit's seed (scores compare across fits); one draw is
    seed 0's sweep; with five, every cell shows a gait at least as many draws show as any other,
    and on the 0.4 grid the draws do disagree at a transitional cell (so the majority matters)."""
    from collections import Counter
    from gaitshift.experiments.fit import reference_rows, replicate_lanes
    from gaitshift.experiments.sweep import continuation
    from gaitshift.reduced.models import get_model
    from gaitshift.reduced.simulate import ReducedRunner
    same = lambda a, b: json.dumps(a, sort_keys=True) == json.dumps(b, sort_keys=True)  # noqa: E731 (NaN phases)
    base = FitConfig(body="quadruped", step=0.4)
    runner = ReducedRunner(get_model("quadruped"))
    lanes = replicate_lanes(base.grid, 1, base.loop)
    draws = [continuation(runner, "omega", lanes, seed=s, progress=False) for s in range(5)]
    assert same(reference_rows(dataclasses.replace(base, reference_draws=1)), draws[0])
    ref = reference_rows(base)
    assert same(ref, reference_rows(dataclasses.replace(base, seed=141)))
    cell = lambda r: (r["direction"], round(float(r["omega"]), 6))  # noqa: E731
    per = {cell(r): Counter() for r in ref}
    for d in draws:
        for r in d:
            per[cell(r)][r["gait"]] += 1
    for r in ref:
        assert per[cell(r)][r["gait"]] == max(per[cell(r)].values())
    assert any(len(c) > 1 for c in per.values())


@pytest.mark.parametrize("loop", [False, True])
def test_candidates_swept_together_score_as_they_do_alone(tmp_path, loop):
    """A round: two candidates (other MJCF stiffness, gains recalibrated) stepping in the same
    batches, each on its own MjModel, give the rows and measures each gives alone; in a loop each
    candidate's down lanes follow its own up lanes."""
    from gaitshift.experiments.fit import candidate_lanes, evaluate, make_candidate, reference_rows
    cfg = FitConfig(**dict(TINY, trials=2, replicates=2, loop=loop))
    cands = [make_candidate(cfg, {"config:lift_height": 0.05, "tendon:susp_roll:stiffness": s,
                                  "actuators:*_lift:kp": 3000.0}, tmp_path / f"c{s:g}") for s in (120.0, 280.0)]
    lanes = candidate_lanes(cfg, cands)
    assert [l.follows for l in lanes] == ([None, 0, None, 2, None, 4, None, 6] if loop else [None] * 8)
    reduced = reference_rows(cfg)
    together = evaluate(cfg, cands, reduced, tmp_path / "round", 0, executor="serial", workers=2, scheduler=None)
    for j, cand in enumerate(cands):
        alone = evaluate(cfg, [cand], reduced, tmp_path / f"alone{j}", 0, executor="serial", workers=1, scheduler=None)[0]
        assert together[j][0] == alone[0]
        assert [r["lane"] for r in together[j][1]] == [r["lane"] for r in alone[1]]
        for a, b in zip(together[j][1], alone[1]):
            assert a == b
    assert together[0][1] != together[1][1]


def test_foot_knob_makes_bars_along_the_hip_axis():
    """``foot:*_foot:halfwidth`` turns the sphere feet and their touch sites into capsules of the
    same radius lying along y (the hip axis: the hip's swing does not tilt them), 2w + 2r wide;
    0 makes spheres. The packaged body's value is its bars' 0.0185; a sole's height is the radius
    above the floor at home whatever the width (a bar lying flat), so clearance is measured alike."""
    from gaitshift.experiments.fit import _default_value
    from gaitshift.models.body import Body, DEFAULT_GAINS
    knob = Knob("foot:*_foot:halfwidth", 0.0, 0.04)
    cfg = FitConfig(**dict(TINY, knobs=(knob,)))
    assert _default_value(cfg, knob) == pytest.approx(0.0185)  # the packaged bars
    m = mujoco.MjModel.from_xml_string(body_xml(cfg, {knob.path: 0.03}))
    d = mujoco.MjData(m)
    mujoco.mj_resetDataKeyframe(m, d, 0)
    mujoco.mj_forward(m, d)
    packaged = load_model(model_path("quadruped"))
    for leg in SPECS["quadruped"].leg_names:
        g = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_GEOM, f"{leg}_foot")
        s = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_SITE, f"{leg}_foot")
        g0 = mujoco.mj_name2id(packaged, mujoco.mjtObj.mjOBJ_GEOM, f"{leg}_foot")
        assert m.geom_type[g] == m.site_type[s] == mujoco.mjtGeom.mjGEOM_CAPSULE
        assert m.geom_size[g, 0] == packaged.geom_size[g0, 0] and m.geom_size[g, 1] == pytest.approx(0.03)
        np.testing.assert_allclose(np.abs(d.geom_xmat[g].reshape(3, 3)[:, 2]), [0, 1, 0], atol=1e-9)
        np.testing.assert_allclose(d.geom_xpos[g], d.site_xpos[s], atol=1e-12)
        assert m.body_mass[m.geom_bodyid[g]] == pytest.approx(packaged.body_mass[packaged.geom_bodyid[g0]])
    body = Body(m, d, SPECS["quadruped"], DEFAULT_GAINS["quadruped"])
    packaged_d = mujoco.MjData(packaged)
    mujoco.mj_resetDataKeyframe(packaged, packaged_d, 0)
    mujoco.mj_forward(packaged, packaged_d)
    sphere = Body(packaged, packaged_d, SPECS["quadruped"], DEFAULT_GAINS["quadruped"])
    np.testing.assert_allclose(body.sole_heights(), sphere.sole_heights(), atol=1e-9)
    back = mujoco.MjModel.from_xml_string(body_xml(cfg, {knob.path: 0.0}))
    bd = mujoco.MjData(back)
    mujoco.mj_resetDataKeyframe(back, bd, 0)
    mujoco.mj_forward(back, bd)
    g = mujoco.mj_name2id(back, mujoco.mjtObj.mjOBJ_GEOM, "LF_foot")
    assert back.geom_type[g] == mujoco.mjtGeom.mjGEOM_SPHERE
    np.testing.assert_allclose(bd.geom_xpos[g], packaged_d.geom_xpos[g], atol=1e-12)  # where the bar's centre was
    with pytest.raises(GaitshiftError, match="no geom named 'nosuch'"):
        body_xml(FitConfig(**dict(TINY, knobs=(Knob("foot:nosuch:halfwidth", 0.0, 0.04),))),
                 {"foot:nosuch:halfwidth": 0.02})


def test_candidates_with_other_feet_are_swept_in_their_own_batches(tmp_path):
    """Bodies whose feet differ cannot share one batch (the compiled period reads one foot shape):
    a round of two such candidates is swept as two groups, and each scores as it does alone."""
    from gaitshift.experiments.fit import evaluate, make_candidate, reference_rows
    knob = Knob("foot:*_foot:halfwidth", 0.0, 0.04)
    cfg = FitConfig(**dict(TINY, knobs=TINY["knobs"] + (knob,), trials=2))
    base = {"config:lift_height": 0.05, "tendon:susp_roll:stiffness": 150.0, "actuators:*_lift:kp": 3000.0}
    cands = [make_candidate(cfg, dict(base, **{knob.path: w}), tmp_path / f"c{w:g}") for w in (0.0, 0.03)]
    reduced = reference_rows(cfg)
    together = evaluate(cfg, cands, reduced, tmp_path / "round", 0, executor="serial", workers=2, scheduler=None)
    assert (tmp_path / "round" / "group1").is_dir()
    for j, cand in enumerate(cands):
        alone = evaluate(cfg, [cand], reduced, tmp_path / f"alone{j}", 0, executor="serial", workers=1, scheduler=None)[0]
        assert together[j][0] == alone[0]
        for a, b in zip(together[j][1], alone[1]):
            assert a == b


def test_fit_command_searches_the_knobs_it_is_given(tmp_path):
    """``--knob`` replaces the default space: the study's best values name exactly those knobs,
    each inside its range (a TINY fit: one trial, the packaged body)."""
    from gaitshift.cli import main
    out = tmp_path / "fit"
    assert main(["fit", "quadruped", "--out", str(out), "--trials", "1", "--validate-top", "1", "--from", "1",
                 "--to", "2", "--step", "1", "--duration", "2", "--slow-duration", "2", "--replicates", "1",
                 "--no-progress", "--knob", "foot:*_foot:halfwidth=0:0.04",
                 "--knob", "tendon:susp_roll:stiffness=50:200:log"]) == 0
    best = json.loads((out / "fit.json").read_text())["summary"]["values"]
    assert set(best) == {"foot:*_foot:halfwidth", "tendon:susp_roll:stiffness"}
    assert best["foot:*_foot:halfwidth"] == pytest.approx(0.0185) and best["tendon:susp_roll:stiffness"] == pytest.approx(75.0)


@pytest.mark.parametrize("body", ["quadruped", "biped"])
def test_default_space_holds_the_packaged_body(body):
    """Trial 0 of a default fit is the packaged body: every knob's packaged value lies strictly
    inside its range, so none is clipped to an end (a space left behind by a new body would start
    its study from somewhere else)."""
    from gaitshift.experiments.fit import _default_value
    cfg = FitConfig(body=body)
    for k in cfg.space:
        v = _default_value(cfg, k)
        assert k.low < v < k.high, (k.path, v, k.low, k.high)


def test_candidates_are_held_for_the_same_model_time(tmp_path):
    """sigma maps a model time unit to 1/sigma s: a candidate at half the default sigma is swept
    on points twice as long (the rows' simulated seconds), so each is judged over the same model
    time; a fit without a sigma knob runs the seconds it was given."""
    from gaitshift.experiments.fit import evaluate, make_candidate, reference_rows
    cfg = FitConfig(**dict(TINY, knobs=(Knob("config:sigma", 4.0, 9.0),)))
    ref = cfg.sigma_ref
    assert ref == episode.EpisodeConfig(model="quadruped").sigma
    assert cfg.slowest_sigma == 4.0
    # 2 lanes x 2 points x 2 s at the default sigma, held ref / 4 times as long at the slowest
    assert cfg.trial_seconds == pytest.approx(8.0 * ref / 4.0)
    half = make_candidate(cfg, {"config:sigma": ref / 2}, tmp_path / "half")
    rows = evaluate(cfg, [half], reference_rows(cfg), tmp_path / "round", 0, executor="serial", workers=1,
                    scheduler=None)[0][1]
    assert [float(r["sigma"]) for r in rows] == [pytest.approx(ref / 2)] * len(rows)
    # simulated_s is counted in whole control periods of 10 ms
    assert [float(r["simulated_s"]) for r in rows] == [pytest.approx(2 * cfg.segment_duration, abs=0.01)] * len(rows)
    assert FitConfig(**TINY).slowest_sigma == ref and FitConfig(**TINY).trial_seconds == pytest.approx(8.0)


@pytest.mark.parametrize("command", [["run", "quadruped", "--duration", "0.5"], ["modes", "quadruped"],
                                     ["fit", "quadruped", "--trials", "1"]])
def test_every_command_names_everything_a_user_model_lacks(tmp_path, capsys, command):
    """A user's MJCF without the twist joint and without the home keyframe: run, modes and fit each say
    both in one line (exit 2) before anything is made."""
    from gaitshift.cli import main
    xml = model_path("quadruped").read_text().replace('name="twist"', 'name="waist"')
    start = xml.index("<keyframe>")
    xml = xml[:start] + xml[xml.index("</keyframe>") + len("</keyframe>"):]
    path = tmp_path / "mine.xml"
    path.write_text(xml)
    out = tmp_path / "out"
    extra = [] if command[0] == "modes" else ["--out", str(out)]
    assert main([*command, "--model-file", str(path), *extra]) == 2
    err = capsys.readouterr().err
    assert "lacks joint 'twist', keyframe 'home'" in err and err.count("\n") == 1
    assert not out.exists()


def test_a_fits_lanes_name_omegas_direction():
    """A fit's replicate lanes are labelled as a sweep's (sweep_directions): a grid from the top
    is judged as a down sweep returning up, each return lane following its own first lane."""
    from gaitshift.experiments.fit import replicate_lanes
    up = replicate_lanes((1.0, 2.0), 2, loop=True)
    assert [(l.id, l.direction, l.follows) for l in up] == [(0, "up", None), (1, "down", 0), (2, "up", None),
                                                            (3, "down", 2)]
    top = replicate_lanes((2.0, 1.0), 1, loop=True)
    assert [(l.direction, l.values, l.follows) for l in top] == [("down", (2.0, 1.0), None), ("up", (1.0, 2.0), 0)]


@pytest.mark.parametrize("body", ["quadruped", "biped"])
def test_the_report_counts_in_words_and_a_biped_has_no_trot_columns(tmp_path, body):
    """Each table row has as many cells as the header; a biped's report names no trot speed (a biped
    does not trot, the columns read 0); one replicate is '1 replicate'."""
    from gaitshift.experiments.fit import _report
    cfg = FitConfig(**dict(TINY, body=body, knobs=()))
    m = {"score": 0.9, "agreement_contacts": 0.8, "agreement_contacts_min": 0.75, "agreement_cpg": 0.85,
         "contacts_match_cpg": 0.9, "duty_outside": 0.1, "feet_short": 0.2, "feet_inverted": 0.0,
         "trot_speed_bl_s": 0.5, "fastest_trot_bl_s": 1.01, "fall_fraction": 0.0}
    s = {"trials": 1, "best_trial": 0, "train": m, "holdout": m, "baseline_train": m, "baseline_holdout": None,
         "values": {}, "gains": {}}
    reduced = [{"omega": 1.0, "direction": "up", "gait": "walk"}, {"omega": 1.0, "direction": "down", "gait": "walk"}]
    _report(tmp_path, cfg, s, reduced)
    text = (tmp_path / "report.md").read_text()
    table = [ln for ln in text.splitlines() if ln.startswith("|")][:6]
    assert len({ln.count("|") for ln in table}) == 1, table
    assert ("trot speed" in text) == (body == "quadruped") and ("1.010" in text) == (body == "quadruped")
    assert "1 trial (" in text and "1 replicate," in text and "1 new replicate (" in text


def test_a_knob_corner_is_checked_as_a_trial_builds_its_points():
    """A sigma knob's top shortens each point (held sigma_ref / sigma as long): at sigma 16 a 0.2 s
    hold is under ten control periods, refused up front, not by the trial that draws it; at a
    sigma the body takes everywhere the same space is accepted."""
    with pytest.raises(GaitshiftError, match="config:sigma=16 and omega"):
        FitConfig(**dict(TINY, segment_duration=0.2, slow_duration=0.4, knobs=(Knob("config:sigma", 6.0, 16.0),)))
    FitConfig(**dict(TINY, segment_duration=0.2, slow_duration=0.4, knobs=(Knob("config:sigma", 6.0, 8.0),)))


def test_trial_0_names_a_baseline_clipped_into_the_knobs_ranges():
    """Trial 0 is the packaged body at its own values; where a knob's range leaves a value out it
    is clipped in, and the fit's report and its last line say so rather than call it the packaged
    body (the twist hinge is 150 N m/rad, docs/embodied.md 12.17)."""
    from gaitshift.experiments.fit import _default_value, baseline_label
    inside = FitConfig(**dict(TINY, knobs=(Knob("joint:twist:stiffness", 100.0, 200.0),)))
    outside = FitConfig(**dict(TINY, knobs=(Knob("joint:twist:stiffness", 100.0, 120.0),)))
    assert baseline_label(inside) == "the packaged body"
    assert _default_value(inside, inside.space[0]) == pytest.approx(150.0)
    assert baseline_label(outside) == ("the packaged body (clipped into the knobs' ranges: "
                                       "joint:twist:stiffness 150 -> 120)")
    assert baseline_label(outside, detail=False) == "the packaged body, clipped"  # the fit's last line
    assert _default_value(outside, outside.space[0]) == pytest.approx(120.0)

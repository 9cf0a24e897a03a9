"""The batched engine (mujoco.batch) against the plain single-MjData loop, bit for bit."""
import dataclasses

import numpy as np
import pytest

from gaitshift.experiments import episode as ep
from gaitshift.experiments.engine import run_batch


def _same(a: ep.EpisodeResult, b: ep.EpisodeResult) -> None:
    assert sorted(a.trajectory) == sorted(b.trajectory)
    for k in a.trajectory:
        np.testing.assert_array_equal(a.trajectory[k], b.trajectory[k], err_msg=k)
    assert a.metrics == b.metrics
    for f in dataclasses.fields(ep.EpisodeState):
        x, y = getattr(a.end_state, f.name), getattr(b.end_state, f.name)
        if isinstance(x, np.ndarray):
            np.testing.assert_array_equal(x, y, err_msg=f.name)
        else:
            assert x == y, f.name


CASES = [
    dict(model="quadruped", omega=1.5, duration=3.0, seed=0),
    dict(model="quadruped", omega=3.0, duration=2.0, seed=2, trunk_filter=True),
    dict(model="quadruped", omega=2.0, duration=2.0, seed=1, feedback="tegotae"),
    dict(model="biped", omega=3.0, duration=3.0, seed=0),
    dict(model="quadruped", omega=2.5, duration=6.0, seed=0, hip_amplitude=5.0, lift_height=0.5),  # falls
    dict(model="quadruped", omega=3.0, duration=2.0, seed=1, pitch_reflex=1.0),
    dict(model="quadruped", omega=3.4, duration=2.0, seed=2, pitch_filter_share=0.6),
    dict(model="quadruped", omega=2.4, duration=2.0, seed=0, bound_swing_feedforward=0.5),
    dict(model="quadruped", omega=1.5, duration=2.0, seed=1, roll_leveling=0.04, roll_leveling_from=5.0,
         roll_leveling_to=15.0),
]


@pytest.mark.parametrize("case", CASES, ids=lambda c: f"{c['model']}-{c['omega']}-{c.get('feedback', 'trunk')}"
                                                      f"{'-reflex' if c.get('pitch_reflex') else ''}"
                                                      f"{'-share' if c.get('pitch_filter_share') else ''}"
                                                      f"{'-bound' if c.get('bound_swing_feedforward') else ''}"
                                                      f"{'-level' if c.get('roll_leveling') else ''}")
def test_a_batch_of_one_is_the_plain_loop(case):
    """Fresh start, then a continued segment: every array, metric and end state is identical."""
    cfg = ep.make_config(**case)
    ref, got = ep.simulate_reference(cfg, None), run_batch([cfg], nthread=1)[0]
    _same(ref, got)
    if ref.metrics["fell"]:
        assert got.metrics["fall_time"] is not None
        return
    nxt = dataclasses.replace(cfg, omega=cfg.omega + 0.3, duration=1.5)
    _same(ep.simulate_reference(nxt, ref.end_state), run_batch([nxt], [got.end_state], nthread=1)[0])


def test_a_batch_of_n_gives_each_member_its_own_numbers():
    """Different omega, seeds, durations, feedback, a filter, a filter share, the pitch reflex, the
    bound's swing feed-forward, the roll leveling, a fall and a continuation stepped
    together on two threads: each equals the same episode alone. The fall stops that simulation
    only."""
    quad = [ep.make_config(**c) for c in CASES if c["model"] == "quadruped"]
    start = run_batch([quad[0]], nthread=1)[0].end_state
    configs = quad + [dataclasses.replace(quad[0], omega=2.2, duration=1.0)]
    states = [None] * len(quad) + [start]
    together = run_batch(configs, states, nthread=2)
    for cfg, st, res in zip(configs, states, together):
        _same(run_batch([cfg], [st], nthread=1)[0], res)
    assert [r.metrics["fell"] for r in together] == [False, False, False, True] + [False] * (len(configs) - 4)
    assert together[3].trajectory["time"][-1] == together[3].metrics["fall_time"] < 6.0


def test_a_batch_shares_one_body_and_control_period():
    a = ep.make_config(model="quadruped", duration=1.0)
    with pytest.raises(Exception, match="shares one body"):
        run_batch([a, dataclasses.replace(a, control_period=0.02)])


def test_a_ramp_is_one_continuous_episode():
    """run_ramp: segments continue one another (time strictly increasing, forward distance
    continuous), each row carries its omega_m, the first segment is the plain episode, and the
    captions name each segment's omega_m and gaits."""
    from gaitshift.experiments.episode import ramp_values, run_ramp
    assert ramp_values(1.0, 2.0, 0.5) == [1.0, 1.5, 2.0, 1.5, 1.0]
    cfg = ep.make_config(model="quadruped", omega=1.0, duration=6.0, seed=0)
    r = run_ramp(cfg, [1.0, 2.0, 3.0])
    t = r.trajectory["time"]
    assert np.all(np.diff(t) > 0) and t[-1] == pytest.approx(6.0)
    assert np.max(np.abs(np.diff(r.trajectory["forward_distance"]))) < 0.05  # no jump at a seam
    assert sorted(set(r.trajectory["omega_m"])) == [1.0, 2.0, 3.0]
    first = run_batch([dataclasses.replace(cfg, duration=2.0)], nthread=1)[0]
    n = first.trajectory["time"].size
    np.testing.assert_array_equal(r.trajectory["qpos"][:n], first.trajectory["qpos"])
    assert [s["omega_m"] for s in r.metrics["ramp"]] == [1.0, 2.0, 3.0]
    assert len(r.trajectory["caption_text"]) == 3 and "omega_m 2" in r.trajectory["caption_text"][1]
    # at each seam the row kept is the next segment's first, with its control update: the
    # previous segment's last (no update: ctrl all 0) is dropped, so only the ramp's final row is 0
    idle = np.flatnonzero(~np.any(r.trajectory["ctrl"] != 0.0, axis=1))
    assert list(idle) == [t.size - 1]


def test_a_caption_is_drawn_into_the_frame():
    from gaitshift.output.video import caption_at, draw_caption
    caps = [(0.0, "omega_m 1"), (2.0, "omega_m 2")]
    assert caption_at(caps, 1.9) == "omega_m 1" and caption_at(caps, 2.0) == "omega_m 2"
    frame = np.full((60, 160, 3), 128, np.uint8)
    draw_caption(frame, "omega_m 2")
    band = frame[:22, :80]
    assert (band == 0).any() and band.max() > 240 and (frame[40:] == 128).all()  # dark band, light text, rest untouched


def test_the_stance_boxes_sit_below_a_ramps_caption():
    """The overlays write_video draws (decorate_frame): a ramp's caption band lies within
    CAPTION_BAND rows and its stance boxes start below it (at 640x480 and 320x240 they used to
    overlap: the fore row was hidden); without captions the boxes keep the corner."""
    from gaitshift.output.video import CAPTION_BAND, decorate_frame, draw_caption
    text = "omega_m 1.6 (12.7 rad/s)  contacts trot  phases trot"
    green = np.array([40, 210, 90], np.uint8)
    for h, w in ((480, 640), (240, 320)):
        alone = np.full((h, w, 3), 128, np.uint8)
        draw_caption(alone, text)
        dark = np.flatnonzero((alone[:, :120] == 0).all(axis=2).any(axis=1))
        assert dark.size and dark.max() < CAPTION_BAND
        frame = np.full((h, w, 3), 128, np.uint8)
        decorate_frame(frame, np.ones(4, bool), text)
        rows = np.flatnonzero((frame == green).all(axis=2).any(axis=1))
        assert rows.min() == CAPTION_BAND > dark.max()
        plain = np.full((h, w, 3), 128, np.uint8)
        decorate_frame(plain, np.ones(4, bool), None)
        assert np.flatnonzero((plain == green).all(axis=2).any(axis=1)).min() == 8


def test_the_lift_shrinks_at_high_omega_and_the_gains_follow():
    """lift_factor = min(1, ref / omega); the read-out gains scale as 1 / lift (they were calibrated
    at the full lift), so the loop gain of Eq. (3)-(4) stays what the calibration made it."""
    from gaitshift.controllers.cpg import lift_factor
    from gaitshift.models.body import DEFAULT_GAINS
    assert lift_factor(0.0, 50.0) == 1.0 and lift_factor(11.4, 10.0) == 1.0
    assert lift_factor(11.4, 15.2) == pytest.approx(0.75)
    fast = ep.make_config(model="biped", omega=3.8)           # 15.2 rad/s, lift_omega_ref 9.12
    assert fast.gains().k_roll == pytest.approx(DEFAULT_GAINS["biped"].k_roll / (9.12 / 15.2))
    assert ep.make_config(model="biped", omega=2.0).gains() == DEFAULT_GAINS["biped"]
    assert ep.make_config(model="quadruped", omega=4.0).gains() == DEFAULT_GAINS["quadruped"]  # off


@pytest.mark.parametrize("case", CASES[:4], ids=lambda c: f"{c['model']}-{c['omega']}-{c.get('feedback', 'trunk')}")
def test_stepping_in_c_is_stepping_from_python(case):
    """The control period run as MuJoCo's control callback (one Batch.step for hundreds of
    periods) against the same period called from Python between Batch.step calls: fresh and
    continued, bit for bit."""
    cfg = ep.make_config(**case)
    c, py = run_batch([cfg], nthread=1, stepping="c")[0], run_batch([cfg], nthread=1, stepping="python")[0]
    _same(c, py)
    nxt = dataclasses.replace(cfg, omega=cfg.omega + 0.3, duration=1.5)
    _same(run_batch([nxt], [c.end_state], stepping="c")[0], run_batch([nxt], [py.end_state], stepping="python")[0])


def test_a_divergence_is_that_simulations_outcome(tmp_path, monkeypatch):
    """One member starts from a state MuJoCo calls unstable (a vertical speed of 1e12 m/s): it is
    reported diverged, with the trajectory and end state the plain loop gives, while its batch
    mates run their whole episodes with the numbers they give alone; both steppings agree."""
    monkeypatch.chdir(tmp_path)  # MuJoCo's warnings also go to MUJOCO_LOG.TXT in the working folder
    cfg = ep.make_config(model="quadruped", omega=1.5, duration=1.0, seed=0)
    start = run_batch([cfg], nthread=1)[0].end_state
    broken = dataclasses.replace(start, qvel=start.qvel.copy())
    broken.qvel[2] = 1e12
    nxt = dataclasses.replace(cfg, duration=2.0)
    ref = ep.simulate_reference(nxt, broken)
    alone = run_batch([nxt], [start], nthread=1)[0]
    for stepping in ("c", "python"):
        bad, good = run_batch([nxt, nxt], [broken, start], nthread=2, stepping=stepping)
        assert bad.metrics["diverged"] and not bad.metrics["fell"] and not good.metrics["diverged"]
        for k in ref.trajectory:
            np.testing.assert_array_equal(bad.trajectory[k], ref.trajectory[k], err_msg=k)
        np.testing.assert_array_equal(bad.end_state.qpos, ref.end_state.qpos)
        _same(good, alone)
        assert good.trajectory["time"][-1] == pytest.approx(3.0)
    c, py = (run_batch([nxt], [broken], stepping=s)[0] for s in ("c", "python"))
    _same(c, py)


def test_the_callback_leaves_other_simulations_alone():
    """Installed once, the control callback stays in MuJoCo; an MjData that is no batch member
    (the plain loop, here after a batch has run) steps as if it were absent."""
    import mujoco
    cfg = ep.make_config(model="quadruped", omega=2.0, duration=1.0, seed=3)
    got = run_batch([cfg])[0]
    assert mujoco.get_mjcb_control() is not None
    _same(ep.simulate_reference(cfg, None), got)


def test_the_callbacks_struct_offsets_are_this_mujocos():
    """The byte offsets written into the callback agree with MuJoCo's own struct description, read
    back on a live MjData; a wrong one is named, so the engine would step from Python instead."""
    from gaitshift.experiments import engine, mjlayout
    assert mjlayout.check(engine._DATA_OFFSETS, engine._MODEL_OFFSETS) == ""
    assert engine.c_stepping_unavailable() == ""
    wrong = dict(engine._DATA_OFFSETS, act=engine._DATA_OFFSETS["act"] + 8)
    assert "act" in mjlayout.check(wrong, engine._MODEL_OFFSETS)
    with pytest.raises(Exception, match="stepping 'fast'"):
        run_batch([ep.make_config(model="quadruped", duration=0.1)], stepping="fast")


def test_bodies_with_other_parameters_step_together(tmp_path):
    """A fit's candidates: one body with another tendon stiffness and hip gain (its own MjModel,
    Batch.set_models) beside the packaged one, on two threads: each gives the numbers it gives
    alone, and the changed body really moves differently. A body of another mass is refused."""
    import mujoco
    from gaitshift.models.names import model_path
    spec = mujoco.MjSpec.from_file(str(model_path("quadruped")))
    spec.tendons[0].stiffness = spec.tendons[0].stiffness * 2.0
    for a in spec.actuators:
        if "hip" in a.name:
            a.gainprm[0] *= 1.5
            a.biasprm[1] = -a.gainprm[0]
    stiff = tmp_path / "stiff.xml"
    stiff.write_text(spec.to_xml())
    base = ep.make_config(model="quadruped", omega=2.0, duration=2.0, seed=1)
    other = dataclasses.replace(base, model_file=str(stiff))
    together = run_batch([base, other], nthread=2)
    _same(together[0], run_batch([base], nthread=1)[0])
    _same(together[1], run_batch([other], nthread=1)[0])
    assert not np.array_equal(together[0].trajectory["qpos"], together[1].trajectory["qpos"])
    spec.geoms[1].mass = spec.geoms[1].mass + 1.0  # the fore trunk
    heavy = tmp_path / "heavy.xml"
    heavy.write_text(spec.to_xml())
    with pytest.raises(Exception, match="one body with other parameters"):
        run_batch([base, dataclasses.replace(base, model_file=str(heavy))])


def test_a_stale_compiled_cache_is_refused():
    """The engine's cached compiled code freezes a stamp of the kernel, oscillator and body sources
    it inlines: sources edited since (a stamp that no longer matches) are refused with the fix."""
    from gaitshift.errors import GaitshiftError
    from gaitshift.experiments import engine

    engine.check_compiled_sources()              # today's sources: the compiled stamp matches
    engine.check_compiled_sources.cache_clear()
    with pytest.MonkeyPatch.context() as mp:
        mp.setattr(engine, "_source_stamp", lambda: engine._compiled_stamp() + 1)
        with pytest.raises(GaitshiftError, match="delete its cache files"):
            engine.check_compiled_sources()
    engine.check_compiled_sources.cache_clear()
    engine.check_compiled_sources()

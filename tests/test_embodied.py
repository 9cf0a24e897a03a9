"""Embodied bodies, controller and episodes: model hygiene, standing, the controller against the
reduced equation, determinism, continuation, a trot, a detected fall, saving and bad input."""
from __future__ import annotations

import dataclasses
import json
import math
import xml.etree.ElementTree as ET

import mujoco
import numpy as np
import pytest
from numpy.testing import assert_array_equal
from scipy.integrate import solve_ivp

from gaitshift.analysis import gait as gait_mod
from gaitshift.controllers.cpg import CPGController
from gaitshift.errors import GaitshiftError
from gaitshift.experiments.episode import (EpisodeConfig, control_substeps, run_episode,
                                           make_config, run_segment, save)
from gaitshift.models.body import load_model
from gaitshift.models.names import QUADRUPED, SPECS, model_path
from gaitshift.reduced.quadruped import QuadrupedParams, loads as reduced_loads

NAMED_TAGS = {"body", "joint", "freejoint", "geom", "site", "camera", "light", "position", "motor",
              "touch", "fixed", "key", "material", "texture"}


# --- model hygiene --------------------------------------------------------------------------
@pytest.mark.parametrize("kind", sorted(SPECS))
def test_every_element_named_and_cameras_present(kind):
    root = ET.parse(model_path(kind)).getroot()
    # elements inside <default> are class templates, not model elements
    templates = {id(e) for d in root.iter("default") for e in d.iter() if e is not d}
    # <joint joint=.. coef=..> inside a fixed tendon is a tendon term, not a joint
    templates |= {id(e) for f in root.iter("fixed") for e in f}
    unnamed = [e.tag for e in root.iter() if e.tag in NAMED_TAGS and id(e) not in templates
               and not e.get("name")]
    assert unnamed == []
    model = mujoco.MjModel.from_xml_path(str(model_path(kind)))
    modes = [int(model.cam_mode[i]) for i in range(model.ncam)]
    assert int(mujoco.mjtCamLight.mjCAMLIGHT_TRACKCOM) in modes, "tracking camera"
    assert int(mujoco.mjtCamLight.mjCAMLIGHT_FIXED) in modes, "fixed camera"
    assert model.vis.global_.offwidth >= 1280 and model.vis.global_.offheight >= 720
    assert mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_KEY, "home") >= 0
    assert model.opt.timestep == 0.002


# --- standing -------------------------------------------------------------------------------
@pytest.mark.parametrize("kind", sorted(SPECS))
def test_stands_still_at_zero_omega(kind):
    """omega = 0 for 5 s: no fall, and over the last 2 s the body moves < 1 mm and its speed
    is < 1 mm/s (a settled load-feedback fixed point; the first ~0.5 s is the start ramp). The
    quadruped from seed 1: seeds 1, 4, 5 settle on all four feet, 0, 2, 3 in the three-legged stand
    of the next test."""
    r = run_episode(EpisodeConfig(model=kind, omega=0.0, duration=5.0, seed={"quadruped": 1}.get(kind, 0)))
    m, tr = r.metrics, r.trajectory
    assert not m["fell"] and not m["diverged"]
    last = tr["time"] >= tr["time"][-1] - 2.0
    xyz = tr["qpos"][last, :3]
    assert np.max(np.linalg.norm(xyz - xyz[-1], axis=1)) < 1e-3
    assert np.max(np.abs(tr["qvel"][-1])) < 1e-3
    assert m["gait_cpg"] == "stand"
    assert np.all(tr["contact"][-1])  # every foot down (test_three_legged_stand: not every seed)
    # the stance push extends each standing leg (sin theta = -1) by stance_push x H, so the body
    # stands that much above its spec's height, less the servos' sag (measured: the quadruped at
    # 0.2872 m against 0.2622 + 0.370 x 0.0771 = 0.2907, the biped, with no push, at its height)
    c = r.config
    assert abs(tr["qpos"][-1, 2] - (SPECS[kind].standing_height + c.stance_push * c.lift_height)) < 0.01


def test_three_legged_stand_at_zero_omega_is_the_reduced_models_too():
    """At omega = 0 a leg whose phase sits at pi/2 (sin 1, lift H) while the others stand at 3 pi/2 is
    a stable equilibrium of Eq. (1)-(2): the springs settle at g = F/k = (1/2, -1/8, -1/2) for LF
    up, so N_LF = 1/2 - 1/2 - 1/8 - 1/2 = -5/8 < 0, which makes pi/2 attracting (d(theta)/dt =
    -N cos theta). The body has it too: from some seeded starts one leg's phase settles there with
    its measured N < 0 (seed 3: RF). Its trunk then rocks onto the shortened leg like a table with
    one short leg, and the diagonal foot is the one in the air."""
    from gaitshift.reduced.quadruped import QuadrupedParams, loads, rhs
    p = QuadrupedParams(omega=0.0)
    x = np.zeros(10)
    x[:4] = [np.pi / 2 + 0.05, 1.5 * np.pi + 0.05, 1.5 * np.pi - 0.03, 1.5 * np.pi]
    sol = solve_ivp(lambda t, s: rhs(s, p), (0.0, 200.0), x, rtol=1e-10, atol=1e-12)
    end = sol.y[:, -1]
    np.testing.assert_allclose(np.sin(end[:4]), [1, -1, -1, -1], atol=1e-6)
    np.testing.assert_allclose(end[4:10:2], [0.5, -0.125, -0.5], atol=1e-6)
    assert loads(end, p)[0] == pytest.approx(-0.625, abs=1e-6)
    r = run_episode(EpisodeConfig(model="quadruped", omega=0.0, duration=5.0, seed=3))
    tr = r.trajectory
    assert not r.metrics["fell"]
    up = np.flatnonzero(tr["sin_theta"][-1] > 0.999)
    np.testing.assert_allclose(np.delete(tr["sin_theta"][-1], up), -1.0, atol=1e-3)
    assert up.tolist() == [1] and tr["model_loads"][-1, 1] < 0  # RF held up, its load negative
    diagonal = 2  # LH, RF's diagonal partner: the foot off the floor (sole > 3 cm), RF's down
    assert tr["sole_height"][-1, diagonal] > 0.03 and not tr["contact"][-1, diagonal] and tr["contact"][-1, 1]


# --- controller vs the reduced equation -----------------------------------------------------
def _inputs(t):
    return 0.3 * math.sin(2.0 * t), 0.1 * math.cos(3.0 * t), 0.2 * math.sin(1.3 * t + 0.5)


def _params(**settings):
    """Controller parameters as an episode builds them (the config holds their defaults)."""
    cfg = EpisodeConfig(**settings)
    return cfg.controller_params(load_model(model_path(cfg.model)), [4, 5, 6, 7][:SPECS[cfg.model].n_legs])


def _controller(sigma, theta0):
    p = _params(omega=1.5, sigma=sigma)
    return CPGController(QUADRUPED, p, list(theta0), weight=100.0)


def _reduced_theta(theta0, t_end, g_of_t):
    """Eq. (1) with prescribed g_x, g_y, psi, N_i from the reduced module's own loads()."""
    p = QuadrupedParams(omega=1.5)

    def f(t, th):
        gx, gy, ps = g_of_t(t)
        state = np.concatenate([th, [gx, 0.0, gy, 0.0, ps, 0.0]])
        return p.omega - reduced_loads(state, p) * np.cos(th)

    return f


def test_controller_matches_reduced_equation_zoh():
    """Fed inputs held over each control period, the controller's RK4 phases equal an accurate
    solve_ivp of Eq. (1) with the same held inputs to 1e-6 rad (RK4 error at dt = 0.01 is
    ~1e-9 per step; the bound leaves room for 2000 steps)."""
    theta0 = [0.3, 2.0, 4.0, 5.5]
    dt, n = 0.01, 2000
    c = _controller(1.0, theta0)
    th = np.array(theta0)
    for k in range(n):
        g = _inputs(k * dt)
        c.advance_phases(c.model_loads(*g, [0.0] * 4), dt)
        sol = solve_ivp(_reduced_theta(None, None, lambda t, g=g: g), (0.0, dt), th,
                        rtol=1e-12, atol=1e-12)
        th = sol.y[:, -1]
    np.testing.assert_allclose(c.theta, th, atol=1e-6)


def test_controller_time_mapping_and_convergence():
    """With sigma = 10.5 in seconds, theta(t) is the reduced theta at tau = sigma t; against a
    continuous-input solve_ivp the zero-order-hold error is first order in the control period:
    it halves with the period, and at 10 ms (0.105 model time units) it is 0.23 rad after 21 model
    time units (measured; bound 0.3). The hold delays each input by half a period; with
    |dN/dtau| <= 1.2 here that is <= 0.06 in N per step, and the stance attractor keeps it from
    adding up."""
    theta0 = [0.3, 2.0, 4.0, 5.5]
    sigma, t_end = 10.5, 2.0            # 2 s = 21 model time units
    ref = solve_ivp(_reduced_theta(None, None, _inputs), (0.0, sigma * t_end), theta0,
                    rtol=1e-10, atol=1e-10).y[:, -1]
    errs = []
    for dt in (0.01, 0.005):
        c = _controller(sigma, theta0)
        for k in range(int(round(t_end / dt))):
            c.advance_phases(c.model_loads(*_inputs(sigma * k * dt), [0.0] * 4), dt)
        errs.append(float(np.max(np.abs(np.array(c.theta) - ref))))
    assert errs[0] < 0.3
    assert 1.6 < errs[0] / errs[1] < 2.5


def test_tegotae_loads_are_measured_foot_loads():
    p = _params(omega=1.0, feedback="tegotae")
    c = CPGController(QUADRUPED, p, [0.0] * 4, weight=100.0)
    # N_i = m F_i / (M g): standing evenly gives m/4 per leg
    assert c.model_loads(0.9, 0.9, 0.9, [25.0] * 4) == pytest.approx([0.5] * 4)
    assert c.model_loads(0.0, 0.0, 0.0, [50.0, 0.0, 50.0, 0.0]) == pytest.approx([1.0, 0, 1.0, 0])


# --- episodes -------------------------------------------------------------------------------
def test_determinism_same_seed_identical_arrays():
    cfg = EpisodeConfig(omega=1.5, duration=3.0, seed=7)
    a, b = run_episode(cfg), run_episode(cfg)
    assert a.trajectory.keys() == b.trajectory.keys()
    for k in a.trajectory:
        assert_array_equal(a.trajectory[k], b.trajectory[k])
    c = run_episode(dataclasses.replace(cfg, seed=8))
    assert not np.array_equal(a.trajectory["theta"][0], c.trajectory["theta"][0])


@pytest.mark.parametrize("leveling", [0.0, 0.04])
def test_continuation_equals_one_run(leveling):
    """run_segment(end state of 2 s) for 2 s more is bit-identical to one 4 s episode (with the roll
    leveling too: its low-pass state goes with the end state)."""
    cfg = EpisodeConfig(omega=2.5, duration=4.0, seed=1, roll_leveling=leveling, roll_leveling_from=5.0,
                        roll_leveling_to=15.0)
    whole = run_episode(cfg)
    s1, _ = run_segment(None, dataclasses.replace(cfg, duration=2.0))
    s2, _ = run_segment(s1, dataclasses.replace(cfg, duration=2.0))
    assert s2.time == pytest.approx(whole.end_state.time, abs=1e-12)
    assert_array_equal(s2.qpos, whole.end_state.qpos)
    assert s2.theta == whole.end_state.theta
    assert s2.roll_leveling == whole.end_state.roll_leveling and (s2.roll_leveling != 0.0) == (leveling > 0.0)


@pytest.mark.parametrize("stepping", ["c", "python"])
def test_a_continuation_inside_the_start_ramp_resumes_it(stepping):
    """A 2 s start ramp cut at 1 s: the second segment goes on ramping the lift from where the first
    stopped (EpisodeState.start_ramp), so 1 s + 1 s is bit-identical to one 2 s run, in the single
    loop and the batch; after the ramp a state carries none. (Before, the continuation jumped to
    the full lift: end qpos 0.24 off.)"""
    from gaitshift.experiments.engine import run_batch
    cfg = EpisodeConfig(omega=1.5, duration=2.0, seed=1, start_ramp=2.0)
    whole = run_episode(cfg)
    half = dataclasses.replace(cfg, duration=1.0)
    s1, _ = run_segment(None, half)
    assert s1.start_ramp == pytest.approx((1.0, 2.0))
    s2, _ = run_segment(s1, half)
    assert_array_equal(s2.qpos, whole.end_state.qpos)
    assert s2.theta == whole.end_state.theta and s2.start_ramp == (0.0, 0.0) == whole.end_state.start_ramp
    # at another control period the ramp goes on in seconds: 1 s at 10 ms, then 1 s at 20 ms, ends it
    s2b, _ = run_segment(s1, dataclasses.replace(half, control_period=0.02))
    assert s2b.start_ramp == (0.0, 0.0)
    b1 = run_batch([half], nthread=1, stepping=stepping)[0].end_state
    b2 = run_batch([half], [b1], nthread=1, stepping=stepping)[0].end_state
    assert b1.start_ramp == s1.start_ramp
    assert_array_equal(b2.qpos, whole.end_state.qpos)


def test_a_model_with_a_delay_history_is_refused(tmp_path):
    """A continued segment restores EpisodeState, which holds no actuator or sensor delay history
    (MuJoCo's nsample=): a body with one would restart it empty at every continuation, so it is
    refused, naming the actuator."""
    xml = model_path("quadruped").read_text()
    i = xml.index("<position", xml.index("<actuator>"))
    xml = xml[:i] + '<position delay="0.006" nsample="4"' + xml[i + len("<position"):]
    path = tmp_path / "delayed.xml"
    path.write_text(xml)
    with pytest.raises(GaitshiftError, match="keeps a delay history .* remove those attributes") as e:
        run_episode(EpisodeConfig(model_file=str(path), duration=0.1))
    assert "\n" not in str(e.value)


def test_trot_range_shows_diagonal_pairing():
    """The README's main job (omega_m 1.5, 20 s, seed 0) is a trot by its CPG phases and by its real
    foot contacts (LF with RH, RF with LH, pairs in antiphase, the classifier's 0.1 cycle), every
    foot lands once per stride and clears the floor by >= 1 cm, the contact duty factors lie in the animal trot range 0.35-0.6
    (issue 13; measured 0.55-0.58) and it moves forward (measured 0.35 m/s)."""
    r = run_episode(EpisodeConfig(omega=1.5, duration=20.0, seed=0))
    m = r.metrics
    assert not m["fell"]
    assert m["gait_cpg"] == "trot" and m["gait_contacts"] == "trot"
    d = gait_mod.circular_distance
    for detail in (m["gait_cpg_detail"], m["gait_contacts_detail"]):
        rel = detail["relative_phase"]
        assert d(rel[3], 0.0) < 0.1 and d(rel[1], 0.5) < 0.1 and d(rel[2], 0.5) < 0.1
    strides = m["gait_cpg_detail"]["onset_counts"][0]
    assert all(abs(c - strides) <= 1 for c in m["gait_contacts_detail"]["onset_counts"])
    assert all(0.35 <= f <= 0.6 for f in m["duty_factor_contacts"])
    assert m["forward_speed_m_s"] > 0.15
    # issue 13: every foot lands once a stride and clears the floor by >= 1 cm in swing
    # (measured: 1.0 touchdowns per stride, medians of the swing peaks 5.6-8.3 cm)
    assert all(0.9 <= v <= 1.1 for v in m["touchdowns_per_stride"])
    assert all(v >= 0.01 for v in m["swing_clearance_m"])
    # and each foot's ground time lies in its phase's stance (measured 0.85-0.92 of it; a foot
    # unrelated to its phase gives 0.5, and the slow bound's feet, inverted, 0.20-0.43: docs 12.12)
    assert all(v > 0.75 for v in m["contact_in_stance"])
    # the twist the diagonal pairs force has the shape of Eq. (2)'s psi spring driven by the same
    # phases (measured correlation 0.92), at under half its size (0.41: docs/embodied.md 12.8)
    assert m["springs_correlation"]["psi"] > 0.8
    assert 0.1 < m["springs_rms_ratio"]["psi"] < 1.0


def test_standstill_threshold_follows_the_stance_push():
    """At the standstill every leg is in stance, where the lift map extends a leg by stance_push x H
    sin(theta) against H sin(theta) in swing, so the body's springs are forced stance_push times as
    hard as Eq. (2)'s, and its standstill should lose stability earlier the larger the push, as the
    linearisation with that stance forcing does (docs/embodied.md 12.7): up to the fold at
    m/4 = 0.5 with no push, above 0.373 at 0.6 (the plain model: 0.312). At omega_m 0.44 (>= 0.035
    from each) the body stands with no push and steps with 0.6 (40 s, seed 0; the CPG phases
    decide). Measured (seeds 0, 1, the packaged sigma 8.1): 0.44-0.48 with no push, 0.40-0.44 at
    0.6 (at sigma 8.61: 0.42-0.46 and 0.30-0.32; the body's own modes do not scale with sigma, so
    its thresholds in model units move with it)."""
    from gaitshift.reduced import stability
    from gaitshift.reduced.models import get_model
    model = get_model("quadruped")
    p = model.make_params(omega=0.1)
    lo, hi = (stability.standstill_threshold(model, p, stance_forcing=c) for c in (0.6, 0.0))
    omega = 0.44
    assert lo + 0.035 <= omega <= hi - 0.035
    gaits = {}
    for push in (0.0, 0.6):
        m = run_episode(EpisodeConfig(omega=omega, duration=40.0, seed=0, stance_push=push)).metrics
        assert not m["fell"]
        gaits[push] = m["gait_cpg"]
    assert gaits[0.0] == "stand" and gaits[0.6] != "stand", gaits


def test_absurd_gains_fall_is_detected_and_reported(tmp_path):
    """A 5 rad hip sweep and 0.5 m lift (servos saturate at their ranges) topples the body: the
    episode ends early with fell = True, no exception, and the outputs still save."""
    cfg = EpisodeConfig(omega=2.5, duration=10.0, hip_amplitude=5.0, lift_height=0.5)
    r = run_episode(cfg)
    assert r.metrics["fell"] is True
    assert r.metrics["fall_time"] < 10.0
    assert r.trajectory["time"][-1] < 10.0
    save(r, tmp_path)
    assert json.loads((tmp_path / "metrics.json").read_text())["fell"] is True


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_biped_walks_without_falling(seed):
    """The biped in its walk range (omega_m = 2, sigma = 4) for 30 s from a fresh seeded start:
    no fall, CPG walk (legs in antiphase), real stepping (each foot off the ground > 15 % of the
    time), forward motion. (Measured: 0 of 30 fresh seeds fall at omega_m 2, median 0.11 m/s;
    docs/embodied.md section 7.)"""
    r = run_episode(EpisodeConfig(model="biped", omega=2.0, duration=30.0, seed=seed, record=False))
    m = r.metrics
    assert not m["fell"] and not m["diverged"]
    assert m["gait_cpg"] == "walk"
    assert max(m["duty_factor_contacts"]) < 0.85
    assert m["forward_speed_m_s"] > 0.05


def _flight_fraction(result) -> float:
    """Fraction of the measured window (after the transient) with no foot in contact."""
    c = result.trajectory["contact"]
    w = slice(int(round(result.config.transient * c.shape[0])), c.shape[0])
    return float(np.mean(~c[w].any(axis=1)))


@pytest.mark.parametrize("seed", [0, 1])
def test_biped_hops_with_flight(seed):
    """omega_m 3.2, 20 s from a fresh start: no fall, both legs in phase (CPG hop) and both feet
    off the ground together for >= 10 % of the window (the issue's hop criterion, read directly
    from the contact array; median 0.18 at this omega_m in 30 fresh seeds, 0.17 for seeds 0-1)."""
    r = run_episode(EpisodeConfig(model="biped", omega=3.2, duration=20.0, seed=seed))
    m = r.metrics
    assert not m["fell"] and not m["diverged"]
    assert m["gait_cpg"] == "hop"
    assert _flight_fraction(r) >= 0.10


def test_biped_walk_to_hop_with_hysteresis():
    """Continuation at omega_m 2.0 -> 3.2 -> 2.4 -> 1.8 (20 s each, seed 1): walk, hop, still hop at
    2.4 going down (2.4 is a walk going up in the sweeps of seeds 0-2), walk again at 1.8; never a
    fall. (Seed 0 passes too; seed 2 is still locking, 'other', after 20 s at 1.8, and 15 s holds
    are too short for the walk to lock again: docs/embodied.md section 7.)"""
    state, gaits = None, []
    for om in (2.0, 3.2, 2.4, 1.8):
        state, m = run_segment(state, EpisodeConfig(model="biped", omega=om, duration=20.0, seed=1,
                                                    record=False))
        assert not m["fell"]
        gaits.append(m["gait_cpg"])
    assert gaits == ["walk", "hop", "hop", "walk"]


def test_biped_roll_mode_matches_the_reduced_spring():
    """The lift-step roll mode in model units (omega_n / sigma, sigma 4) is within 20 % of the
    reduced sqrt(k_x) = 2 and its damping ratio within 0.1 of gamma_x / (2 sqrt(k_x)) = 0.25 (the
    issue's targets; measured 1.99, 0.244)."""
    from gaitshift.experiments.calibration import measure_modes
    from gaitshift.models.body import load_model
    from gaitshift.reduced.biped import BipedParams

    p = BipedParams()
    mode = measure_modes(load_model(model_path("biped")), SPECS["biped"])["roll"]
    sigma = EpisodeConfig(model="biped").sigma
    assert mode.omega_n / sigma == pytest.approx(math.sqrt(p.k_x), rel=0.2)
    assert mode.zeta == pytest.approx(p.gamma_x / (2 * math.sqrt(p.k_x)), abs=0.1)


def test_lift_transmission_matches_the_suspension_algebra():
    """With the body in the air, a lift command c settles where the servos balance the tendons:
    (kp I + sum_t k_t c_t c_t^T) q = kp c. The simulated share of each mode's pattern equals that
    linear solve (numpy, from the model's own tendon coefficients and gains) to 1e-3 (the settle
    leaves < 1e-5 m of 0.02), and for the packaged body's orthogonal tendons it is kp / (kp + 4 k):
    roll 1372 / (1372 + 300) = 0.82, pitch 1372 / (1372 + 2880) = 0.32 (the bound's fore-hind lift
    difference keeps a third of its command), twist 1 (no twist stiffness: the trot's lifts whole)."""
    from gaitshift.experiments.calibration import _LIFT_PATTERNS, lift_transmission

    model = mujoco.MjModel.from_xml_path(str(model_path("quadruped")))
    legs = SPECS["quadruped"].leg_names
    joints = [mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, f"{leg}_lift") for leg in legs]
    kp = np.array([model.actuator_gainprm[mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_ACTUATOR, f"{leg}_lift"), 0]
                   for leg in legs])
    stiffness = np.diag(kp)
    for t in range(model.ntendon):
        c = np.zeros(len(legs))
        for w in range(model.tendon_adr[t], model.tendon_adr[t] + model.tendon_num[t]):
            c[joints.index(int(model.wrap_objid[w]))] += model.wrap_prm[w]
        stiffness += model.tendon_stiffness[t] * np.outer(c, c)
    for mode, pattern in _LIFT_PATTERNS["quadruped"].items():
        command = np.asarray(pattern, dtype=float)
        d = 2 * command - 1
        expected = d @ np.linalg.solve(stiffness, kp * command) / (d @ command)
        assert lift_transmission(model, SPECS["quadruped"], mode) == pytest.approx(expected, abs=1e-3)
    assert lift_transmission(model, SPECS["quadruped"], "pitch") == pytest.approx(1372 / (1372 + 4 * 720), abs=1e-3)
    assert lift_transmission(model, SPECS["quadruped"], "twist") == pytest.approx(1.0, abs=1e-3)


def test_biped_feet_fit_a_biped():
    """Each foot is no longer than half the leg and no wider than the hip spacing, the feet do
    not overlap, and standing, only the feet touch the floor (no hidden supports)."""
    model = mujoco.MjModel.from_xml_path(str(model_path("biped")))
    data = mujoco.MjData(model)
    mujoco.mj_resetDataKeyframe(model, data, 0)
    mujoco.mj_step(model, data, nstep=500)
    gid = {leg: mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_GEOM, f"{leg}_foot") for leg in "LR"}
    hip_y = {leg: data.xpos[mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, f"{leg}_thigh")][1]
             for leg in "LR"}
    spacing = hip_y["L"] - hip_y["R"]
    # the leg's own length, hip to sole with every joint at 0 (standing, the lift servo sags 3 mm)
    d0 = mujoco.MjData(model)
    mujoco.mj_forward(model, d0)
    hip_z = d0.xpos[mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, "L_thigh")][2]
    leg = hip_z - (d0.geom_xpos[gid["L"]][2] - model.geom_size[gid["L"]][2])
    assert leg == pytest.approx(0.40, abs=1e-9)
    for g in gid.values():
        length, width = 2 * model.geom_size[g][0], 2 * model.geom_size[g][1]
        assert length <= leg / 2 + 1e-9
        assert width <= spacing + 1e-9
    inner_l = data.geom_xpos[gid["L"]][1] - model.geom_size[gid["L"]][1]
    inner_r = data.geom_xpos[gid["R"]][1] + model.geom_size[gid["R"]][1]
    assert inner_l >= inner_r - 1e-6
    floor = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_GEOM, "floor")
    touching = {int(c.geom1) if int(c.geom2) == floor else int(c.geom2) for c in data.contact[:data.ncon]}
    assert touching == set(gid.values())


def test_hop_gated_hip_rule():
    """'hop_gated' (plain-Python reference): a loaded foot's hip target moves backward at
    r = 2 A omega / pi, an unloaded foot moves forward at hop_swing_rate r (2) while the other foot
    is loaded, and both hold while no foot is loaded; limits +-A. The quadruped's swing_rate is
    not used."""
    p = dataclasses.replace(_params(model="biped", omega=2.0, sigma=4.0, hip_amplitude=0.1, lift_height=0.05,
                                    amp_omega_ref=20.0),
                            swing_rate=7.0)
    spec = SPECS["biped"]
    c = CPGController(spec, p, [4.7, 1.6], weight=85.0)
    ctrl, dt = np.zeros(4), 0.01
    r = 2 * 0.1 * 8.0 / math.pi
    c.update_reference(0.0, 0.0, 0.0, [85.0, 0.0], dt, ctrl, [0, 1], [2, 3])
    assert c.hip == pytest.approx([-r * dt, 2 * r * dt], abs=1e-12)
    before = list(c.hip)
    c.update_reference(0.0, 0.0, 0.0, [0.0, 0.0], dt, ctrl, [0, 1], [2, 3])
    assert c.hip == before                       # flight: hold
    for _ in range(200):
        c.update_reference(0.0, 0.0, 0.0, [85.0, 0.0], dt, ctrl, [0, 1], [2, 3])
    assert c.hip == pytest.approx([-0.1, 0.1], abs=1e-12)


def test_save_writes_atomic_outputs(tmp_path):
    r = run_episode(EpisodeConfig(omega=1.0, duration=1.0, seed=2))
    out = save(r, tmp_path / "run")
    assert sorted(p.name for p in out.iterdir()) == ["config.json", "metrics.json", "trajectory.npz"]
    cfg = json.loads((out / "config.json").read_text())
    assert cfg["seed"] == 2 and cfg["config"]["omega"] == 1.0
    assert {"mujoco", "numpy", "gaitshift"} <= set(cfg["versions"])
    met = json.loads((out / "metrics.json").read_text())
    assert met["versions"]["mujoco"] == mujoco.__version__
    z = np.load(out / "trajectory.npz")
    for key in ("time", "qpos", "qvel", "theta", "sin_theta", "model_loads", "foot_loads", "g_x",
                "g_y", "psi", "contact", "forward_speed"):
        assert key in z.files
    assert_array_equal(z["qpos"], r.trajectory["qpos"])


# --- bad input ------------------------------------------------------------------------------
@pytest.mark.parametrize("kw", [
    {"model": "hexapod"}, {"omega": float("nan")}, {"omega": -1.0}, {"duration": float("inf")},
    {"duration": -2.0}, {"duration": 0.0}, {"control_period": 0.0}, {"feedback": "vision"},
    {"hip_mode": "wiggle"}, {"gain_roll": float("nan")},
])
def test_bad_config_raises_one_line_error(kw):
    with pytest.raises(GaitshiftError) as e:
        EpisodeConfig(**kw)
    assert "\n" not in str(e.value)


def test_control_period_must_be_multiple_of_timestep():
    assert control_substeps(0.01, 0.002) == 5
    with pytest.raises(GaitshiftError, match="multiple"):
        control_substeps(0.003, 0.002)
    with pytest.raises(GaitshiftError, match="multiple"):
        run_episode(EpisodeConfig(control_period=0.003, duration=0.1))


def test_missing_or_malformed_model_file(tmp_path):
    with pytest.raises(GaitshiftError, match="does not exist"):
        run_episode(EpisodeConfig(model_file=str(tmp_path / "nope.xml"), duration=0.1))
    bad = tmp_path / "bad.xml"
    bad.write_text("<mujoco><worldbody><bogus/></worldbody></mujoco>")
    with pytest.raises(GaitshiftError) as e:
        run_episode(EpisodeConfig(model_file=str(bad), duration=0.1))
    assert "\n" not in str(e.value) and "bogus" in str(e.value)
    # well-formed MJCF without the names a quadruped needs
    empty = tmp_path / "empty.xml"
    empty.write_text('<mujoco><worldbody><geom name="g" size=".1"/></worldbody>'
                     '<keyframe><key name="home"/></keyframe></mujoco>')
    with pytest.raises(GaitshiftError, match="lacks body 'fore', body 'hind', body 'LF_thigh'") as e:
        run_episode(EpisodeConfig(model_file=str(empty), duration=0.1))
    assert "joint 'twist'" in str(e.value) and "keyframe" not in str(e.value)  # the one it has is not named
    # a body that cannot walk: no free joint on its trunk, or no weight to share among its feet
    xml = model_path("quadruped").read_text()
    fixed = xml.replace("<freejoint", "<!-- ").replace('name="root"/>', '-->', 1)
    fixed = fixed.replace('qpos=".175 0 .26222 1 0 0 0  ', 'qpos="')  # the home pose without the free joint's 7
    for name, text, match in (("fixed.xml", fixed, "has no free joint"),
                              ("nograv.xml", xml.replace("<option", '<option gravity="0 0 0"', 1), "weight is 0 N")):
        path = tmp_path / name
        path.write_text(text)
        with pytest.raises(GaitshiftError, match=match) as e:
            run_episode(EpisodeConfig(model_file=str(path), duration=0.1))
        assert "\n" not in str(e.value)
    with pytest.raises(GaitshiftError, match="is a folder"):
        run_episode(EpisodeConfig(model_file=str(tmp_path), duration=0.1))


@pytest.mark.parametrize("feedback, hip_mode, push, clear, feedforward, reflex, clear_ref, stride, bound", [
    ("trunk", "gated", 0.0, 0.0, 0.0, 0.0, 0.0, 0.9, 0.0), ("tegotae", "gated", 0.0, 0.0, 0.0, 0.0, 0.0, 0.9, 0.0),
    ("trunk", "phase", 0.0, 0.0, 0.0, 0.0, 0.0, 0.9, 0.0), ("trunk", "hop_gated", 0.0, 0.0, 0.0, 0.0, 0.0, 0.9, 0.0),
    ("trunk", "gated", 0.3, 0.0, 0.0, 0.0, 0.0, 0.9, 0.0), ("trunk", "gated", 0.0, 0.4, 0.0, 0.0, 0.0, 0.9, 0.0),
    ("trunk", "gated", 0.2, 0.1, 0.0, 0.0, 0.0, 0.9, 0.0), ("trunk", "gated", 0.2, 0.1, 0.7, 0.0, 0.0, 0.9, 0.0),
    ("trunk", "gated", 0.2, 0.1, 0.0, 0.6, 0.0, 0.9, 0.0), ("trunk", "gated", 0.2, 0.4, 0.0, 0.0, 60.0, 0.9, 0.0),
    ("trunk", "gated", 0.2, 0.1, 0.0, 0.0, 0.0, 0.0, 0.0), ("trunk", "phase", 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0),
    ("trunk", "gated", 0.2, 0.1, 0.014, 0.0, 0.0, 0.9, 0.5), ("trunk", "gated", 0.2, 0.1, 0.0, 0.0, 0.0, 0.9, 0.5)])
def test_compiled_update_matches_python_reference(feedback, hip_mode, push, clear, feedforward, reflex, clear_ref,
                                                  stride, bound):
    """The numba kernel and the plain-Python update give the same phases, hip targets, contact
    flags and ctrl over 300 random control periods (1e-12: same operations, same order), with and
    without the stance push, the swing-clearance term (and its slow-stride reference, above this
    omega), the lift feed-forward, the pitch reflex, the trot's stride (0.9: the packaged
    value, 0.85 of it at this omega) and the bound's swing feed-forward (a share of it at this omega)."""
    rng = np.random.default_rng(5)
    p = dataclasses.replace(_params(omega=2.1, feedback=feedback, hip_mode=hip_mode, lift_feedforward=feedforward,
                                    trot_stride=stride, bound_swing_feedforward=bound, bound_swing_to=22.0),
                            stance_push=push, swing_clear=clear, pitch_reflex=reflex, swing_clear_omega_ref=clear_ref)
    assert bound == 0.0 or p.bound_swing_from < p.omega < p.bound_swing_to  # a share of it
    assert clear_ref == 0.0 or p.omega < clear_ref  # the reference case scales the term
    assert stride == 0.0 or p.trot_stride_from < p.omega < p.trot_stride_to  # a share of the stride
    assert bool(p.lift_coupling) == (feedforward > 0 or bound > 0)
    theta0 = list(rng.uniform(0, 2 * np.pi, 4))
    ref = CPGController(QUADRUPED, p, theta0, weight=104.0)
    fast = CPGController(QUADRUPED, p, theta0, weight=104.0)
    ctrl_ref, ctrl_fast, feet = np.zeros(8), np.zeros(8), np.zeros(4)
    hip_act, lift_act = [0, 1, 2, 3], [4, 5, 6, 7]
    fast.bind(ctrl_fast, feet, hip_act, lift_act)
    for k in range(300):
        g = rng.normal(0, 0.2, 3)
        feet[:] = rng.uniform(0, 60, 4)
        if hip_mode == "hop_gated" and k % 7 == 0:
            feet[:] = 0.0                        # all feet in the air: the hop-gated hip holds
        drop = rng.normal(0.005, 0.01, 4)          # some hips above their reach: no negative term
        ref.update_reference(*g, feet.tolist(), 0.01, ctrl_ref, hip_act, lift_act, drop.tolist())
        fast.step_bound(*g, 0.01, drop)
        np.testing.assert_allclose(ctrl_fast, ctrl_ref, rtol=0, atol=1e-12)
    fast.unbind()
    np.testing.assert_allclose(fast.theta, ref.theta, rtol=0, atol=1e-12)
    np.testing.assert_allclose(fast.hip, ref.hip, rtol=0, atol=1e-12)
    assert fast.contact == ref.contact
    np.testing.assert_allclose(fast.loads, ref.loads, rtol=0, atol=1e-12)


def test_pitch_reflex_moves_only_the_loaded_hips_against_the_pitch():
    """With the reflex R, a loaded leg's hip target is the reflex-off target - R pitch (pitch =
    g_y / K_pitch, here nose down, so the loaded feet move back); the unloaded legs' hips, every lift
    target and the phases are the reflex-off controller's."""
    cfg = EpisodeConfig(omega=2.0)
    model = load_model(model_path("quadruped"))
    r = 1.2
    k_pitch = cfg.gains().k_pitch
    off = cfg.controller_params(model, [4, 5, 6, 7])
    on = dataclasses.replace(cfg, pitch_reflex=r).controller_params(model, [4, 5, 6, 7])
    theta0, feet, g = [0.3, 2.0, 4.0, 5.5], [80.0, 0.0, 80.0, 0.0], (0.05, -0.1, -0.02)
    pitch = g[1] / k_pitch
    assert pitch > 0  # nose down
    ctrl, cpg = {}, {}
    for name, p in (("off", off), ("on", on)):
        cpg[name] = CPGController(QUADRUPED, p, list(theta0), weight=104.0)
        ctrl[name] = np.zeros(8)
        cpg[name].update_reference(*g, feet, 0.01, ctrl[name], [0, 1, 2, 3], [4, 5, 6, 7], [0.0] * 4)
    np.testing.assert_allclose(ctrl["on"][[0, 2]] - ctrl["off"][[0, 2]], -r * pitch, rtol=1e-12)
    assert_array_equal(ctrl["on"][[1, 3, 4, 5, 6, 7]], ctrl["off"][[1, 3, 4, 5, 6, 7]])
    assert cpg["on"].theta == cpg["off"].theta and cpg["on"].hip == cpg["off"].hip  # an offset, not a state


def test_swing_clearance_shrinks_in_slow_strides_only():
    """With swing_clear_omega_ref w, a swinging leg's clearance term is swing_clear x min(1, omega / w)
    x its hip's drop: at omega = w / 2 half the reference-off term, at omega >= w all of it; the
    stance legs' targets, the hips and the phases do not change."""
    from gaitshift.controllers.cpg import swing_clear_factor
    assert swing_clear_factor(0.0, 3.0) == 1.0 and swing_clear_factor(10.0, 12.0) == 1.0
    assert swing_clear_factor(10.0, 4.0) == 0.4
    model = load_model(model_path("quadruped"))
    theta0, feet, g = [0.3, 2.0, 4.0, 5.5], [0.0, 0.0, 80.0, 80.0], (0.05, -0.1, -0.02)  # LF, RF swing
    drop = [0.02, 0.03, 0.01, 0.01]
    for omega_m, share in ((1.0, 0.5), (2.5, 1.0)):
        cfg = EpisodeConfig(omega=omega_m, swing_clear=0.3, lift_feedforward=0.0,
                            bound_swing_feedforward=0.0)  # targets as commanded
        w = 2.0 * cfg.omega_rad_s if share < 1.0 else 0.5 * cfg.omega_rad_s
        ctrl, cpg = {}, {}
        for name, ref in (("off", 0.0), ("on", w), ("none", 0.0)):
            c = dataclasses.replace(cfg, swing_clear_omega_ref=ref, swing_clear=0.0 if name == "none" else 0.3)
            cpg[name] = CPGController(QUADRUPED, c.controller_params(model, [4, 5, 6, 7]), list(theta0), weight=104.0)
            ctrl[name] = np.zeros(8)
            cpg[name].update_reference(*g, feet, 0.01, ctrl[name], [0, 1, 2, 3], [4, 5, 6, 7], drop)
        term_off = ctrl["off"][[4, 5]] - ctrl["none"][[4, 5]]
        np.testing.assert_allclose(term_off, [0.3 * 0.02, 0.3 * 0.03], rtol=1e-12)
        np.testing.assert_allclose(ctrl["on"][[4, 5]] - ctrl["none"][[4, 5]], share * term_off, rtol=1e-12)
        assert_array_equal(ctrl["on"][[0, 1, 2, 3, 6, 7]], ctrl["off"][[0, 1, 2, 3, 6, 7]])
        assert cpg["on"].theta == cpg["off"].theta and cpg["on"].hip == cpg["off"].hip


def test_trot_stride_lengthens_the_sweep_in_a_trot_only():
    """c_trot is 1 in a trot's phases, 0 in a bound's, a pronk's and a pace's, 1/4 in a
    quarter-offset walk; the share rises linearly between the two references. In a trot, a loaded
    stance leg's hip moves back by (1 + k c_trot) times the stride-off step and passes the
    stride-off limit (the limits scale too); in a bound every target is the stride-off one, bit for
    bit; the phases never change."""
    from gaitshift.controllers.cpg import trot_stride_factor
    from gaitshift.controllers import kernel
    pi = np.pi
    for th, want in (((0, pi, pi, 0), 1.0), ((0, 0, pi, pi), 0.0), ((0, 0, 0, 0), 0.0), ((0, pi, 0, pi), 0.0),
                     ((0, pi, 1.5 * pi, 0.5 * pi), 0.25)):
        assert kernel.trot_coordination(*th) == pytest.approx(want, abs=1e-15)
    assert [trot_stride_factor(10.0, 18.0, w) for w in (5.0, 10.0, 14.0, 18.0, 30.0)] == [0.0, 0.0, 0.5, 1.0, 1.0]
    model = load_model(model_path("quadruped"))
    k, feet, g = 0.9, [80.0] * 4, (0.0, 0.0, 0.0)   # every foot loaded, equal loads
    cfg = EpisodeConfig(omega=2.5, lift_feedforward=0.0, bound_swing_feedforward=0.0)
    assert cfg.omega_rad_s > cfg.trot_stride_to  # the whole stride
    amp = cfg.hip_amplitude * min(1.0, cfg.amp_omega_ref / cfg.omega_rad_s)
    for name, theta0 in (("trot", [4.0, 4.0 - pi, 4.0 - pi, 4.0]), ("bound", [4.0, 4.0, 4.0 - pi, 4.0 - pi])):
        ctrl, cpg = {}, {}
        for stride in (0.0, k):
            p = dataclasses.replace(cfg, trot_stride=stride).controller_params(model, [4, 5, 6, 7])
            hip0 = [-1.5 * amp + 1e-4] * 4       # at the stride-off back limit (1.5 A), within one step
            cpg[stride] = CPGController(QUADRUPED, p, list(theta0), weight=104.0, hip0=hip0)
            ctrl[stride] = np.zeros(8)
            cpg[stride].update_reference(*g, feet, 0.01, ctrl[stride], [0, 1, 2, 3], [4, 5, 6, 7], [0.0] * 4)
        assert cpg[k].theta == cpg[0.0].theta
        th = np.asarray(cpg[k].theta)
        if name == "bound":
            assert_array_equal(ctrl[k], ctrl[0.0])
            continue
        # the legs in stance (sin < 0) step back; LF and RH share a phase, as do RF and LH
        stance = [i for i in range(4) if np.sin(th[i]) < 0]
        assert stance
        f = 1.0 + k * (1 + np.cos(th[0] - th[3])) * (1 + np.cos(th[1] - th[2])) * (1 - np.cos(th[0] - th[1])) / 8
        assert f > 1.8
        back = 2.0 * amp * cfg.omega_rad_s / pi * 0.01
        for i in stance:
            assert cpg[0.0].hip[i] == pytest.approx(-1.5 * amp, abs=1e-15)      # clipped at the old limit
            assert cpg[k].hip[i] == pytest.approx(-1.5 * amp + 1e-4 - f * back, rel=1e-12)  # past it
    with pytest.raises(GaitshiftError, match="four legs"):
        CPGController(SPECS["biped"], dataclasses.replace(_params(model="biped"), trot_stride=0.5), [0.0, 3.0],
                      weight=85.0)


def test_bound_swing_feedforward_raises_only_a_bounds_swinging_lifts():
    """c_bound is 1 in a bound's phases and 0 in a trot's, a pace's and a pronk's. In a bound's phases
    (fore pair swinging) below bound_swing_from, each swinging leg's lift target is its commanded
    lift plus f c_bound x sum over the suspension tendons of (k c_i / kp) (c . commanded lifts),
    computed here from the model's tendons, where lift_feedforward alone adds lift_feedforward x the
    same; the stance legs' targets, the hips and the phases are the reflex-off controller's. Between
    the two references a share of the raise (0.75 a quarter of the way); above bound_swing_to, and in
    a pronk's phases, every target is the reflex-off one, bit for bit. With lift_feedforward 0 the
    swinging legs get f c_bound x the same and the others nothing."""
    from gaitshift.controllers import kernel
    from gaitshift.controllers.cpg import bound_swing_factor
    from gaitshift.models.body import suspension_rows
    pi = np.pi
    for th, want in (((0, 0, pi, pi), 1.0), ((0, pi, pi, 0), 0.0), ((0, pi, 0, pi), 0.0), ((0, 0, 0, 0), 0.0)):
        assert kernel.bound_coordination(*th) == pytest.approx(want, abs=1e-15)
    assert [bound_swing_factor(16.0, 22.0, w) for w in (10.0, 16.0, 17.5, 22.0, 30.0)] == [1.0, 1.0, 0.75, 0.0, 0.0]
    model = load_model(model_path("quadruped"))
    lift_act, f = [4, 5, 6, 7], 0.5
    rows = suspension_rows(model, lift_act)
    assert rows  # the packaged body's roll and pitch tendons
    feet, g = [0.0, 0.0, 80.0, 80.0], (0.0, 0.0, 0.0)  # the fore pair in the air, no trunk motion
    bound, pronk = [1.2, 1.2, 1.2 + pi, 1.2 + pi], [1.2] * 4
    sigma = EpisodeConfig().sigma
    for ff in (0.014, 0.0):
        for w, share, theta0 in ((12.0, 1.0, bound), (17.5, 0.75, bound), (24.0, 0.0, bound), (12.0, 0.0, pronk)):
            cfg = EpisodeConfig(omega=w / sigma, lift_feedforward=ff, bound_swing_feedforward=0.0, bound_swing_to=22.0)
            ctrl, cpg = {}, {}
            for name, c in (("bare", dataclasses.replace(cfg, lift_feedforward=0.0)), ("off", cfg),
                            ("on", dataclasses.replace(cfg, bound_swing_feedforward=f))):
                cpg[name] = CPGController(QUADRUPED, c.controller_params(model, lift_act), list(theta0), weight=104.0)
                ctrl[name] = np.zeros(8)
                cpg[name].update_reference(*g, feet, 0.01, ctrl[name], [0, 1, 2, 3], lift_act, [0.0] * 4)
            assert cpg["on"].theta == cpg["off"].theta and cpg["on"].hip == cpg["off"].hip
            if share == 0.0:
                assert_array_equal(ctrl["on"], ctrl["off"])
                continue
            q = ctrl["bare"][4:]
            tendon = np.array([sum(k_c[i] * float(np.dot(c, q)) for c, k_c in rows) for i in range(4)])
            assert np.all(np.abs(tendon[:2]) > 1e-4)  # the bound's lift stretches the pitch tendon
            swing = np.sin(np.asarray(cpg["on"].theta)) > 0
            assert swing.tolist() == [True, True, False, False]
            np.testing.assert_allclose(ctrl["off"][4:] - q, ff * tendon, rtol=1e-9, atol=1e-15)
            c_bound = kernel.bound_coordination(*cpg["on"].theta)  # the phases after the update
            assert c_bound > 0.99
            want = np.where(swing, ff + share * (f - ff) * c_bound, ff) * tendon
            np.testing.assert_allclose(ctrl["on"][4:] - q, want, rtol=1e-6, atol=1e-15)
            assert_array_equal(ctrl["on"][:4], ctrl["off"][:4])
    with pytest.raises(GaitshiftError, match="four legs"):
        CPGController(SPECS["biped"], dataclasses.replace(_params(model="biped"), bound_swing_gain=1.0), [0.0, 3.0],
                      weight=85.0)


def test_roll_leveling_moves_every_lift_by_the_mean_roll_in_a_trot():
    """Held at g_x = G for k control periods from a fresh start, the roll leveling's low-pass holds
    G (1 - (1 - dt / tau)^k) (forward-Euler steps), and every lift target moves by c s c_trot that x
    a_x,i (s the schedule's share: 1, 1/2 midway, 0 below roll_leveling_from; c_trot of the phases at
    that period): with G > 0, which loads the right legs, the left legs extend and the right ones
    shorten. Hips and phases do not change; the compiled kernel and the plain-Python update agree to
    1e-12, and unbind carries the state. In a bound's phases (c_trot 0) no lift moves, and a biped
    refuses it."""
    from gaitshift.controllers.kernel import trot_coordination
    model = load_model(model_path("quadruped"))
    cfg = EpisodeConfig(omega=1.5, lift_feedforward=0.0, bound_swing_feedforward=0.0,  # targets as commanded
                        roll_leveling=0.0)
    w = cfg.omega_rad_s
    # near a trot's phases (LF with RH, RF with LH), so c_trot is well above 0
    theta0, feet, g, drop = [0.3, 3.5, 3.3, 0.5], [0.0, 80.0, 80.0, 0.0], (0.3, -0.1, 0.05), [0.02, 0.0, 0.0, 0.03]
    c, tau, dt, k = 0.04, 0.5, 0.01, 10
    held = 0.3 * (1.0 - (1.0 - dt / tau) ** k)  # forward-Euler steps of a first-order low-pass
    hip_act, lift_act = [0, 1, 2, 3], [4, 5, 6, 7]
    for share, (lo, hi) in ((1.0, (5.0, 10.0)), (0.5, (w - 2.0, w + 2.0)), (0.0, (w + 1.0, w + 5.0))):
        on = dataclasses.replace(cfg, roll_leveling=c, roll_leveling_tau=tau, roll_leveling_from=lo,
                                 roll_leveling_to=hi)
        ctrl = {name: np.zeros(8) for name in ("off", "on", "fast")}
        cpg = {"off": CPGController(QUADRUPED, cfg.controller_params(model, lift_act), list(theta0), weight=104.0)}
        for name in ("on", "fast"):
            cpg[name] = CPGController(QUADRUPED, on.controller_params(model, lift_act), list(theta0), weight=104.0)
        cpg["fast"].bind(ctrl["fast"], np.asarray(feet, dtype=float), hip_act, lift_act)
        for _ in range(k):
            for name in ("off", "on"):
                cpg[name].update_reference(*g, feet, dt, ctrl[name], hip_act, lift_act, drop)
            cpg["fast"].step_bound(*g, dt, np.asarray(drop))
            np.testing.assert_allclose(ctrl["fast"], ctrl["on"], rtol=0, atol=1e-12)
        a_x = np.array([-1.0, 1.0, -1.0, 1.0])  # LF RF LH RH: g_x > 0 loads the right legs
        c_trot = trot_coordination(*cpg["on"].theta)
        assert c_trot > 0.5
        np.testing.assert_allclose(ctrl["on"][4:] - ctrl["off"][4:], c * share * held * c_trot * a_x,
                                   rtol=1e-9, atol=1e-15)
        assert_array_equal(ctrl["on"][:4], ctrl["off"][:4])
        assert cpg["on"].theta == cpg["off"].theta and cpg["on"].hip == cpg["off"].hip
        cpg["fast"].unbind()
        assert cpg["fast"].leveling == pytest.approx(cpg["on"].leveling, abs=1e-12)
        assert cpg["on"].leveling == (pytest.approx(held, rel=1e-9) if share > 0.0 else 0.0)
    # a bound's phases (each pair in phase, the pairs half a cycle apart; g_x and psi 0 keep each pair's
    # loads equal, so the pairs stay in phase): c_trot is 0 and no lift moves, though the state is not
    on = dataclasses.replace(cfg, roll_leveling=c, roll_leveling_tau=tau, roll_leveling_from=5.0,
                             roll_leveling_to=10.0)
    bound = [0.3, 0.3, 0.3 + math.pi, 0.3 + math.pi]
    ctrl = {name: np.zeros(8) for name in ("off", "on")}
    for name, conf in (("off", cfg), ("on", on)):
        ctl = CPGController(QUADRUPED, conf.controller_params(model, lift_act), list(bound), weight=104.0,
                            leveling0=0.3)
        for _ in range(k):
            ctl.update_reference(0.0, -0.1, 0.0, feet, dt, ctrl[name], hip_act, lift_act, drop)
        assert trot_coordination(*ctl.theta) == 0.0
    assert ctl.leveling != 0.0
    assert_array_equal(ctrl["on"], ctrl["off"])
    with pytest.raises(GaitshiftError, match="roll_leveling 0.04 levels a trot read from four legs' phases"):
        CPGController(SPECS["biped"], dataclasses.replace(_params(model="biped"), roll_leveling=0.04),
                      [0.0, 3.0], weight=85.0)



def test_loaded_swing_hold_withholds_only_a_loaded_swinging_legs_lift():
    """With the loaded swing hold h at share s of its schedule (1 below swing_hold_from, 1/2 midway,
    0 from swing_hold_to), a leg whose phase swings while its foot is loaded (the contact test) gets
    (1 - h s) of the lift target it gets with the hold off; every other lift target, every hip
    target, the phases and the contact flags are the hold-off controller's, over 200 random control
    periods; the compiled kernel and the plain-Python update agree to 1e-12. Bad schedules are
    refused."""
    rng = np.random.default_rng(11)
    model = load_model(model_path("quadruped"))
    cfg = EpisodeConfig(omega=0.6, lift_feedforward=0.0, bound_swing_feedforward=0.0,  # targets as commanded
                        roll_leveling=0.0, swing_hold=0.0)
    w, h = cfg.omega_rad_s, 0.8
    hip_act, lift_act = [0, 1, 2, 3], [4, 5, 6, 7]
    seen = set()
    for share, (lo, hi) in ((1.0, (w + 1.0, w + 2.0)), (0.5, (w - 2.0, w + 2.0)), (0.0, (w - 3.0, w - 1.0))):
        on = dataclasses.replace(cfg, swing_hold=h, swing_hold_from=lo, swing_hold_to=hi)
        theta0 = list(rng.uniform(0, 2 * np.pi, 4))
        feet = np.zeros(4)
        ctrl = {name: np.zeros(8) for name in ("off", "on", "fast")}
        cpg = {"off": CPGController(QUADRUPED, cfg.controller_params(model, lift_act), list(theta0), weight=104.0)}
        for name in ("on", "fast"):
            cpg[name] = CPGController(QUADRUPED, on.controller_params(model, lift_act), list(theta0), weight=104.0)
        cpg["fast"].bind(ctrl["fast"], feet, hip_act, lift_act)
        for _ in range(200):
            g = rng.normal(0, 0.2, 3)
            feet[:] = rng.uniform(0, 60, 4)
            drop = rng.normal(0.005, 0.01, 4)
            for name in ("off", "on"):
                cpg[name].update_reference(*g, feet.tolist(), 0.01, ctrl[name], hip_act, lift_act, drop.tolist())
            cpg["fast"].step_bound(*g, 0.01, drop)
            np.testing.assert_allclose(ctrl["fast"], ctrl["on"], rtol=0, atol=1e-12)
            assert_array_equal(ctrl["on"][:4], ctrl["off"][:4])
            assert cpg["on"].theta == cpg["off"].theta and cpg["on"].contact == cpg["off"].contact
            for i, th in enumerate(cpg["on"].theta):
                held = math.sin(th) > 0.0 and cpg["on"].contact[i]
                want = (1.0 - h * share) * ctrl["off"][4 + i] if held else ctrl["off"][4 + i]
                assert ctrl["on"][4 + i] == pytest.approx(want, rel=1e-12, abs=1e-15)
                if held and ctrl["off"][4 + i] > 0.0:
                    seen.add(share)
        cpg["fast"].unbind()
    assert seen == {1.0, 0.5, 0.0}  # each share met loaded swinging legs
    with pytest.raises(GaitshiftError, match=r"swing_hold_to \(5 rad/s\) must exceed swing_hold_from"):
        make_config(cfg, swing_hold=1.0, swing_hold_from=7.1, swing_hold_to=5.0)
    with pytest.raises(GaitshiftError, match=r"swing_hold must be in \[0, 1\], got 1.5"):
        make_config(cfg, swing_hold=1.5)


def test_the_quadrupeds_look_changes_no_number(tmp_path):
    """The drawn-only geoms (class "look": head, tail, rounded trunk) have no mass and no contact: an
    episode of the packaged body equals, array for array, one of the same body without them."""
    import re
    xml = model_path("quadruped").read_text()
    looks = re.findall(r'^\s*<geom name="\w+" class="look".*/>\n', xml, flags=re.M)
    assert len(looks) >= 5  # head, neck, ears, tail, trunk shells
    bare = tmp_path / "bare.xml"
    bare.write_text(re.sub(r'^\s*<geom name="\w+" class="look".*/>\n', "", xml, flags=re.M))
    assert mujoco.MjModel.from_xml_path(str(bare)).ngeom == mujoco.MjModel.from_xml_path(
        str(model_path("quadruped"))).ngeom - len(looks)
    cfg = EpisodeConfig(model="quadruped", omega=2.5, duration=3.0, seed=2)
    a, b = run_episode(cfg), run_episode(dataclasses.replace(cfg, model_file=str(bare)))
    assert a.trajectory.keys() == b.trajectory.keys()
    for k in a.trajectory:
        assert_array_equal(a.trajectory[k], b.trajectory[k])
    assert a.metrics["gait_contacts"] == b.metrics["gait_contacts"]

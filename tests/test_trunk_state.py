"""Trunk-state reader: attitude conventions, read-out signs against spec section 1, foot loads."""
from __future__ import annotations

import math

import mujoco
import numpy as np
import pytest

from gaitshift.experiments.calibration import CALIBRATION_LIFT, calibrate_gains, static_attitude, static_response
from gaitshift.models.body import DEFAULT_GAINS, Body, TrunkGains, load_model
from gaitshift.experiments.episode import EpisodeConfig
from gaitshift.models.names import BIPED, QUADRUPED, model_path
from gaitshift.reduced.biped import BipedParams
from gaitshift.reduced.quadruped import A_PSI, A_X, A_Y, QuadrupedParams


@pytest.fixture(scope="module")
def quad():
    return load_model(model_path("quadruped"))


@pytest.fixture(scope="module")
def biped():
    return load_model(model_path("biped"))


def _posed(model, spec, quat, twist=0.0):
    data = mujoco.MjData(model)
    mujoco.mj_resetDataKeyframe(model, data, 0)
    data.qpos[3:7] = quat
    if spec.twist_joint:
        data.qpos[model.jnt_qposadr[mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, "twist")]] = twist
    mujoco.mj_forward(model, data)
    return Body(model, data, spec, TrunkGains(1.0, 1.0, 1.0))


def _quat(axis, angle):
    q = np.zeros(4)
    mujoco.mju_axisAngle2Quat(q, np.asarray(axis, float), angle)
    return q


def test_attitude_conventions_kinematic(quad):
    """roll > 0 = right side down, pitch > 0 = nose down, twist = the hinge angle (exact)."""
    b = _posed(quad, QUADRUPED, _quat([1, 0, 0], 0.1))
    assert b.roll() == pytest.approx(0.1, abs=1e-12)
    assert b.pitch() == pytest.approx(0.0, abs=1e-12)
    # right side down: the right hip (y < 0) is lower than the left
    rf = b.data.xpos[mujoco.mj_name2id(quad, mujoco.mjtObj.mjOBJ_BODY, "RF_thigh")][2]
    lf = b.data.xpos[mujoco.mj_name2id(quad, mujoco.mjtObj.mjOBJ_BODY, "LF_thigh")][2]
    assert rf < lf
    b = _posed(quad, QUADRUPED, _quat([0, 1, 0], 0.1))
    assert b.pitch() == pytest.approx(0.1, abs=1e-12)
    nose = b.data.xpos[mujoco.mj_name2id(quad, mujoco.mjtObj.mjOBJ_BODY, "LF_thigh")][2]
    tail = b.data.xpos[mujoco.mj_name2id(quad, mujoco.mjtObj.mjOBJ_BODY, "LH_thigh")][2]
    assert nose < tail
    b = _posed(quad, QUADRUPED, np.array([1.0, 0, 0, 0]), twist=0.2)
    assert b.twist() == 0.2
    # twist > 0 puts the LF and RH corners down relative to the RF and LH corners
    z = {leg: b.data.xpos[mujoco.mj_name2id(quad, mujoco.mjtObj.mjOBJ_BODY, f"{leg}_thigh")][2]
         for leg in QUADRUPED.leg_names}
    assert z["RH"] < z["LH"]
    # trunk roll is the mean of the halves: the hind half alone rolled by 0.2
    assert b.roll() == pytest.approx(0.1, abs=1e-9)


def _loads(g, spec_a):
    ax, ay, apsi = spec_a
    return 0.5 + ax * g[0] + ay * g[1] + apsi * g[2]


@pytest.mark.parametrize("pattern, unloaded", [
    ((1, 0, 1, 0), (0, 2)),   # lift the left legs: the right legs take the load (A_x)
    ((1, 1, 0, 0), (0, 1)),   # lift the fore legs: the hind legs take it (A_y)
    ((1, 0, 0, 1), (0, 3)),   # lift the LF-RH diagonal: the other diagonal takes it (A_psi)
])
def test_static_lift_signs_quadruped(quad, pattern, unloaded):
    """A static lift pattern unloads the lifted legs in N_i = m/4 + A g, as the reduced springs do."""
    a = 0.4  # 2.5 cm: twice the calibration lift, all feet still down
    c = EpisodeConfig(model="quadruped")  # the gains are calibrated at this H and feed-forward
    roll, pitch, twist = static_attitude(quad, QUADRUPED, [a * p for p in pattern], lift_height=c.lift_height,
                                         lift_feedforward=c.lift_feedforward, pitch_reflex=c.pitch_reflex)
    k = DEFAULT_GAINS["quadruped"]
    g = (k.k_roll * roll, k.k_pitch * pitch, k.k_twist * twist)
    n = _loads(g, (A_X, A_Y, A_PSI))
    lifted = [i for i in range(4) if pattern[i]]
    others = [i for i in range(4) if not pattern[i]]
    assert set(lifted) == set(unloaded)
    assert max(n[lifted]) < 0.5 < min(n[others])
    # and the size: the reduced springs' static answer g = F/k, F = sum(-A_i s_i); linear within
    # 15 % at twice the calibration lift (the body is not perfectly linear: contact, servo sag),
    # roll within 25 %: the bar feet hold the roll stiff while both ends of each bar touch, and tip
    # onto an edge between 0.1 and 0.6 H (roll per unit lift 0.133, 0.160, 0.192, 0.201 rad at
    # 0.1, 0.2, 0.4, 0.6 H: +20 % here against the calibration's 0.2 H)
    p = QuadrupedParams()
    s = np.asarray(pattern, float) * a
    g_ref = np.array([-(A_X @ s) / p.k_x, -(A_Y @ s) / p.k_y, -(A_PSI @ s) / p.k_psi])
    main = int(np.argmax(np.abs(g_ref)))
    assert g[main] == pytest.approx(g_ref[main], rel=0.25 if main == 0 else 0.15)


def test_calibration_reproduces_default_gains(quad, biped):
    """The stored gains are what calibrate_gains gives on the packaged bodies (to rounding)."""
    for model, spec in ((quad, QUADRUPED), (biped, BIPED)):
        c = EpisodeConfig(model=spec.kind)
        g = calibrate_gains(model, spec, lift_height=c.lift_height, lift_feedforward=c.lift_feedforward,
                            pitch_reflex=c.pitch_reflex)
        d = DEFAULT_GAINS[spec.kind]
        assert g.k_roll == pytest.approx(d.k_roll, abs=0.01)
        if spec.kind == "quadruped":
            assert g.k_pitch == pytest.approx(d.k_pitch, abs=0.01)
            assert g.k_twist == pytest.approx(d.k_twist, abs=0.01)
        assert d.k_roll < 0   # a trunk tilts toward a lifted leg: negative gains (notes section 1)


def test_static_response_shows_where_the_linear_calibration_holds(quad, biped):
    """static_response at the calibration's lift gives calibrate_gains' gains (the same hold and
    formula), and every foot stays down under every pattern there (CALIBRATION_LIFT's premise).
    Two physical facts of the packaged quadruped: the pitch pattern, carried by linear servos and
    tendons with every foot down, reads one gain from 0.1 to 1.0 H (within 1 %; a linear response);
    the twist pattern lifts its diagonal's feet off the floor before H (2 feet down), after which the
    angle stops answering the lift (it grows < 2 % from 0.8 H to H, where a linear response grows
    25 %), so no gain read there is a stance's."""
    held = {}
    for model, spec in ((quad, QUADRUPED), (biped, BIPED)):
        c = EpisodeConfig(model=spec.kind)
        kw = dict(lift_height=c.lift_height, lift_feedforward=c.lift_feedforward, pitch_reflex=c.pitch_reflex)
        rows = held[spec.kind] = static_response(model, spec, (0.1, CALIBRATION_LIFT, 0.8, 1.0), **kw)
        g = calibrate_gains(model, spec, **kw)
        at = {(r.mode, r.lift): r for r in rows}
        want = {"roll": g.k_roll, "pitch": g.k_pitch, "twist": g.k_twist}
        modes = {r.mode for r in rows}
        assert modes == ({"roll", "pitch", "twist"} if spec.kind == "quadruped" else {"roll"})
        for mode in modes:
            r = at[(mode, CALIBRATION_LIFT)]
            assert r.gain == want[mode]
            assert r.feet_down == spec.n_legs
    rows = held["quadruped"]
    pitch = [r.gain for r in rows if r.mode == "pitch"]
    assert max(pitch) - min(pitch) < 0.01 * abs(pitch[0])
    twist = {r.lift: r for r in rows if r.mode == "twist"}
    assert twist[1.0].feet_down == 2
    assert abs(twist[1.0].angle) < 1.02 * abs(twist[0.8].angle)


def test_biped_left_lift_loads_right(biped):
    """Lifting the left leg gives g_x > 0, i.e. N_R = m/2 + g_x > N_L (Eq. (3)-(4)); the real
    touch loads agree."""
    data = mujoco.MjData(biped)
    mujoco.mj_resetDataKeyframe(biped, data, 0)
    b = Body(biped, data, BIPED, DEFAULT_GAINS["biped"])
    data.ctrl[b.lift_act[0]] = 0.02
    mujoco.mj_step(biped, data, nstep=1500)
    g_x = b.trunk_state()[0]
    assert g_x > 0
    m = BipedParams().m
    assert m / 2 + g_x > m / 2 - g_x
    f = b.foot_loads()
    assert f[1] > f[0]


def test_foot_loads_carry_the_weight(quad, biped):
    """Standing still, the touch sensors sum to the body's weight (1 %) and share it evenly."""
    for model, spec in ((quad, QUADRUPED), (biped, BIPED)):
        data = mujoco.MjData(model)
        mujoco.mj_resetDataKeyframe(model, data, 0)
        mujoco.mj_step(model, data, nstep=1000)
        b = Body(model, data, spec, DEFAULT_GAINS[spec.kind])
        f = b.foot_loads()
        assert all(isinstance(v, float) for v in f)
        assert sum(f) == pytest.approx(b.weight, rel=0.01)
        assert max(f) - min(f) < 0.05 * b.weight / spec.n_legs
        # and the level trunk reads g = 0
        assert all(abs(v) < 1e-3 for v in b.trunk_state())
        assert math.isclose(b.upright(), 1.0, abs_tol=1e-4)


@pytest.mark.parametrize("kind", ["quadruped", "biped"])
def test_sole_heights_match_mujocos_geom_frames(quad, biped, kind):
    """Body.sole_heights (the engine's arithmetic, in Python) against the lowest point of each foot
    geom computed from MuJoCo's own geom_xpos / geom_xmat, on a rolled, pitched and yawed pose with
    every joint moved: bar (capsule) feet (quadruped) and tilted box feet (biped) to 1e-12 m."""
    model, spec = (quad, QUADRUPED) if kind == "quadruped" else (biped, BIPED)
    data = mujoco.MjData(model)
    mujoco.mj_resetDataKeyframe(model, data, 0)
    q = np.array([0.97, 0.12, 0.17, 0.06])
    data.qpos[3:7] = q / np.linalg.norm(q)
    data.qpos[7:] += 0.04
    mujoco.mj_forward(model, data)
    body = Body(model, data, spec, TrunkGains(1.0, 1.0, 1.0))
    for leg, h in zip(spec.leg_names, body.sole_heights()):
        g = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_GEOM, f"{leg}_foot")
        rot = data.geom_xmat[g].reshape(3, 3)
        size = model.geom_size[g]
        if model.geom_type[g] == mujoco.mjtGeom.mjGEOM_CAPSULE:
            # the lower of the two end spheres' centres (along the geom's z axis), less the radius
            ends = data.geom_xpos[g, 2] + np.array([-1.0, 1.0]) * size[1] * rot[2, 2]
            lowest = float(ends.min()) - size[0]
        else:
            half = size[0] if model.geom_type[g] == mujoco.mjtGeom.mjGEOM_SPHERE else float(np.abs(rot[2]) @ size)
            lowest = float(data.geom_xpos[g, 2]) - half
        assert h == pytest.approx(lowest, abs=1e-12)
    # standing on the floor: every sole within the contact margin of z = 0
    mujoco.mj_resetDataKeyframe(model, data, 0)
    mujoco.mj_step(model, data, nstep=500)
    assert np.all(np.abs(body.sole_heights()) < 5e-3)


def test_lift_feedforward_holds_the_commanded_pattern_against_the_suspension():
    """A bound's lift pattern (fore pair up 2 cm) stretches the pitch tendon (k 748), whose spring
    pushes the lifted legs back and pulls the others up. With the body held in the air and no
    gravity (only the servos and the tendons act on the lifts), the servo settles where kp e equals
    the tendon's force: (kp I + k c c^T) q = kp t, each leg 0.64 cm off its target here. With the
    full feed-forward the targets carry b (c . q) and the legs hold the pattern (to 1e-4 m)."""
    from gaitshift.controllers.cpg import coupled_targets
    from gaitshift.experiments.episode import lift_coupling
    from gaitshift.models.body import suspension_rows

    model = load_model(model_path("quadruped"))
    model.opt.gravity[:] = 0.0

    def held(fraction):
        data = mujoco.MjData(model)
        mujoco.mj_resetDataKeyframe(model, data, 0)
        data.qpos[2] += 1.0  # in the air: no foot touches
        body = Body(model, data, QUADRUPED, TrunkGains(1.0, 1.0, 1.0))
        targets = [0.02, 0.02, 0.0, 0.0]
        for a, q in zip(body.lift_act, coupled_targets(targets, lift_coupling(model, body.lift_act, fraction))):
            data.ctrl[a] = q
        mujoco.mj_step(model, data, nstep=2500)
        qpos = [float(data.qpos[model.jnt_qposadr[model.actuator_trnid[a, 0]]]) for a in body.lift_act]
        return np.array(qpos) - np.array(targets)

    rows = suspension_rows(model, [4, 5, 6, 7])
    assert [c for c, _ in rows] == [(1.0, -1.0, 1.0, -1.0), (1.0, 1.0, -1.0, -1.0)]  # roll, pitch: the stiff ones
    # (kp I + sum k c c^T) q = kp t; t = 0.01 (heave) + 0.01 (pitch pattern), and the pitch pattern
    # is an eigenvector of the tendons' stiffness (4 k_pitch; the roll pattern is orthogonal to it)
    pitch = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_TENDON, "susp_pitch")
    r = 4 * float(model.tendon_stiffness[pitch]) / float(model.actuator_gainprm[4, 0])  # the lift servos' kp
    expected = 0.01 * r / (1 + r)
    plain, fed = held(0.0), held(1.0)
    np.testing.assert_allclose(np.abs(plain), expected, rtol=0.05)
    assert np.max(np.abs(fed)) < 1e-4

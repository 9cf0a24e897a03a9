"""pitch_filter_share: g_y read as (1 - s) of the body's own pitch plus s of the pitch spring's
software filter (docs/embodied.md 12.19)."""
import dataclasses

import mujoco
import numpy as np
import pytest

from gaitshift.errors import GaitshiftError
from gaitshift.experiments import episode as ep
from gaitshift.experiments.engine import run_batch
from gaitshift.models.body import Body, load_model
from gaitshift.models.names import SPECS, model_path


def test_a_whole_share_is_the_trunk_filter_with_pitch():
    """Share 1 on a roll+twist filter reads exactly what trunk_filter 'all' reads."""
    a = ep.make_config(model="quadruped", omega=3.4, duration=1.5, seed=1, pitch_filter_share=1.0)
    b = dataclasses.replace(a, trunk_filter="all", pitch_filter_share=0.0)
    ra, rb = run_batch([a, b], nthread=1)
    for k in ("g_x", "g_y", "psi", "theta", "qpos"):
        np.testing.assert_array_equal(ra.trajectory[k], rb.trajectory[k], err_msg=k)


def test_the_pitch_read_is_the_blend_of_the_body_and_the_spring_filter():
    """Rebuilt from the recorded joint positions: the trunk's pitch times the gain is the measured
    g_y; an independent semi-implicit Euler of the spring g'' + gamma g' + k g = k g_measured (k_y,
    gamma_y mapped by sigma, one step per control period, started at rest on the first reading)
    gives the filtered one; the recorded g_y is (1 - s) measured + s filtered, to rounding."""
    s = 0.6
    cfg = ep.make_config(model="quadruped", omega=3.4, duration=1.5, seed=2, pitch_filter_share=s)
    r = ep.simulate_reference(cfg, None)
    model = load_model(str(model_path("quadruped")))
    data = mujoco.MjData(model)
    body = Body(model, data, SPECS["quadruped"], cfg.gains())
    measured = []
    for q in r.trajectory["qpos"]:
        data.qpos[:] = q
        mujoco.mj_kinematics(model, data)
        measured.append(cfg.gains().k_pitch * body.pitch())
    w2, c = ep.filter_coefficients(cfg)[0][1], ep.filter_coefficients(cfg)[1][1]
    assert w2 == pytest.approx(16.0 * cfg.sigma ** 2) and c == pytest.approx(4.0 * cfg.sigma)
    g, v, expected = measured[0], 0.0, []
    for u in measured:
        v += cfg.control_period * (-c * v + w2 * (u - g))
        g += cfg.control_period * v
        expected.append((1 - s) * u + s * g)
    got = r.trajectory["g_y"]
    assert len(got) == len(expected)
    np.testing.assert_allclose(got, expected, rtol=0, atol=1e-9)
    # the filter lags: the read differs from the body's own pitch by a visible amount
    assert np.max(np.abs(got - np.array(measured))) > 0.01


def test_a_share_alone_switches_the_filter_on_in_both_loops():
    """With trunk_filter off, a share runs the filter by itself: a segment continued from a
    filter-off end state reads the same in the compiled engine as in the Python reference."""
    off = ep.make_config(model="quadruped", omega=3.4, duration=1.0, seed=2, trunk_filter="off")
    start = ep.simulate_reference(off, None).end_state
    cfg = dataclasses.replace(off, pitch_filter_share=0.3, duration=1.5)
    ref, got = ep.simulate_reference(cfg, start), run_batch([cfg], [start], nthread=1)[0]
    for k in ("g_x", "g_y", "psi", "theta", "qpos"):
        np.testing.assert_array_equal(ref.trajectory[k], got.trajectory[k], err_msg=k)
    own = ep.simulate_reference(dataclasses.replace(cfg, pitch_filter_share=0.0), start).trajectory["g_y"]
    assert np.max(np.abs(ref.trajectory["g_y"] - own)) > 1e-3  # the share did switch the filter on


@pytest.mark.parametrize("kw, message", [
    (dict(model="quadruped", pitch_filter_share=1.5), r"pitch_filter_share must be in \[0, 1\], got 1.5"),
    (dict(model="quadruped", pitch_filter_share=-0.1), r"pitch_filter_share must be in \[0, 1\], got -0.1"),
    (dict(model="quadruped", pitch_filter_share=0.5, trunk_filter="all"), "already reads all of g_y"),
    (dict(model="biped", pitch_filter_share=0.5), "does not apply to the biped"),
])
def test_a_share_that_means_nothing_is_refused(kw, message):
    with pytest.raises(GaitshiftError, match=message):
        ep.make_config(**kw)

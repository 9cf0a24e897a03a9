"""The gait classifier on synthetic footfalls with known relative phases."""
import numpy as np
import pytest

from gaitshift.analysis import gait, metrics

T = np.linspace(0.0, 30.0, 6001)


def _onsets(offsets, period=1.5, jitter=0.0, seed=0):
    rng = np.random.default_rng(seed)
    out = []
    for o in offsets:
        theta = 2 * np.pi * (T / period - o) + np.pi + 1e-3 + jitter * rng.normal(size=T.size).cumsum() * 0
        out.append(gait.stance_onsets(T, theta))
    return out


@pytest.mark.parametrize("name", list(gait.QUADRUPED_TEMPLATES))
def test_templates_classify_as_themselves(name):
    cls = gait.classify(_onsets(gait.QUADRUPED_TEMPLATES[name]))
    assert cls.gait == name
    np.testing.assert_allclose(cls.relative_phase, np.array(gait.QUADRUPED_TEMPLATES[name]) % 1.0, atol=1e-6)
    np.testing.assert_allclose(cls.locking, 1.0, atol=1e-9)


@pytest.mark.parametrize("offsets", [(0, .5, .75, .25), (0, .5, .25, .75), (0, .6, .3, .85)])
def test_walks(offsets):
    assert gait.classify(_onsets(offsets)).gait == "walk"


def test_tolerance_edges():
    # trot with one leg 0.09 cycles late is still a trot; at 0.12 it is not
    assert gait.classify(_onsets((0, .5, .5, .09))).gait == "trot"
    assert gait.classify(_onsets((0, .5, .5, .12))).gait != "trot"


def test_stand_and_unlocked():
    assert gait.classify([np.array([])] * 4).gait == "stand"
    assert gait.classify([np.array([1.0, 2.0, 3.0])] + [np.array([])] * 3).gait == "other"
    # one leg at a different frequency: not 1:1 locked
    ons = _onsets((0, .5, .5, 0))
    ons[3] = gait.stance_onsets(T, 2 * np.pi * T / 1.2 + np.pi + 1e-3)
    assert gait.classify(ons).gait == "other"


def test_biped():
    assert gait.classify(_onsets((0, .5)), "biped").gait == "walk"
    assert gait.classify(_onsets((0, 0)), "biped").gait == "hop"
    with pytest.raises(ValueError):
        gait.classify(_onsets((0, .5)), "hexapod")


def test_stance_onsets_interpolate_crossings():
    t = np.linspace(0, 10, 101)
    theta = 2 * np.pi * t / 2.0  # crosses pi + 2 pi n at t = 1, 3, 5, 7, 9
    np.testing.assert_allclose(gait.stance_onsets(t, theta), [1, 3, 5, 7, 9], atol=1e-12)


def test_touchdowns_are_rising_edges():
    t = np.arange(8.0)
    c = np.array([0, 1, 1, 0, 0, 1, 0, 1], bool)
    np.testing.assert_array_equal(gait.touchdowns(t, c), [1.0, 5.0, 7.0])


def test_metrics():
    t = np.linspace(0, 10, 10001)
    theta = np.stack([2 * np.pi * 0.5 * t, 2 * np.pi * 0.5 * t + 1.0], axis=1)
    assert metrics.stride_frequency(t, theta) == pytest.approx(0.5)
    np.testing.assert_allclose(metrics.duty_factor(metrics.in_stance(theta)), 0.5, atol=2e-3)
    assert metrics.stride_frequency_from_onsets([np.array([1.0, 3.0, 5.0]), np.array([])]) == pytest.approx(0.25)


def test_transitions_hysteresis_and_agreement():
    from gaitshift.analysis import transitions as tr
    up = ["stand", "walk", "other", "trot", "trot", "bound"]
    down = ["stand", "walk", "trot", "bound", "bound", "bound"]
    xs = [0.0, 1.0, 2.0, 3.0, 4.0, 5.0]
    rows = [{"direction": "up", "w": x, "gait": g} for x, g in zip(xs, up)]
    rows += [{"direction": "down", "w": x, "gait": g} for x, g in zip(xs, down)]
    assert [(t.value, t.before, t.after) for t in tr.transitions(rows, "w", "up", skip=("other",))] == \
        [(1.0, "stand", "walk"), (3.0, "walk", "trot"), (5.0, "trot", "bound")]
    h = {(x.lower, x.upper): x for x in tr.hysteresis(rows, "w")}
    # sweeping down, the trot is first seen at 2.0: hysteresis width 3
    assert h[("trot", "bound")].up == 5.0 and h[("trot", "bound")].down == 2.0
    assert h[("trot", "bound")].width == 3.0
    assert h[("walk", "trot")].down == 1.0
    assert tr.differing(rows, "w") == [2.0, 3.0, 4.0]
    assert tr.agreement(rows, rows, "w", "w") == 1.0
    other = [dict(r, gait="pronk") if r["w"] == 5.0 else r for r in rows]
    assert tr.agreement(rows, other, "w", "w") == pytest.approx(10 / 12)  # both directions at w = 5

"""The source's table rows that are single facts (spec section 4), checked directly."""
import dataclasses

import numpy as np
import pytest

from gaitshift.errors import GaitshiftError
from gaitshift.reduced import stability
from gaitshift.reduced.models import get_model
from gaitshift.reduced.simulate import run_single


@pytest.mark.parametrize("omega,gait", [(0.6, "walk"), (1.5, "trot"), (3.0, "bound")])
@pytest.mark.parametrize("seed", [0, 1])
def test_quadruped_gaits_Q1_Q3(omega, gait, seed):
    m = get_model("quadruped")
    metrics, _ = run_single(m, m.make_params(omega=omega), seed=seed)
    assert metrics["gait"] == gait


def test_standstill_has_zero_speed_and_frequency():
    for name, omega in (("quadruped", 0.2), ("biped", 0.5)):
        m = get_model(name)
        metrics, _ = run_single(m, m.make_params(omega=omega))
        assert metrics["gait"] == "stand"
        assert abs(metrics["v"]) < 1e-9 and abs(metrics["stride_frequency"]) < 1e-9


def _antiphase_threshold(m: float, k: float, a: float = 1.0) -> float:
    """Derived by hand (README, "Biped standstill"): with c = 2 omega / m and s = -(m/2) sqrt(1 - c^2),
    the antiphase block [[s, 2c, 0], [0, 0, 1], [a c, -k, -gamma]] (a: the stance forcing, 1 in Eq. (5))
    has characteristic polynomial (lam - s)(lam^2 + gamma lam + k) - 2 a c^2, whose constant term
    -s k - 2 a c^2 vanishes at c^2 = u, a^2 u^2 + q u - q = 0, q = (m k / 4)^2. The Hurwitz condition
    a2 a1 - a0 = gamma k - s gamma^2 + s^2 gamma + 2 a c^2 > 0 always holds (s < 0), so this real
    crossing is the only loss of stability; it does not depend on gamma."""
    q = (m * k / 4.0) ** 2
    u = (-q + np.sqrt(q * q + 4 * a * a * q)) / (2.0 * a * a)
    return m / 2.0 * np.sqrt(u)


# gamma 0 too: an undamped spring is marginal as omega -> 0 (where the phases stop forcing it), which
# read as "unstable from omega 0" before; the threshold does not depend on gamma
@pytest.mark.parametrize("m,k,gamma", [(2.0, 4.0, 1.0), (3.0, 2.0, 0.5), (1.0, 9.0, 3.0), (2.0, 4.0, 0.0)])
def test_biped_threshold_matches_the_hand_derivation(m, k, gamma):
    model = get_model("biped")
    p = model.make_params(m=m, k_x=k, gamma_x=gamma, omega=0.1)
    thr = stability.standstill_threshold(model, p)
    assert thr == pytest.approx(_antiphase_threshold(m, k), abs=1e-7)
    assert thr < m / 2  # the source's claim (stable iff omega < m/2) is wrong for every m, k


@pytest.mark.parametrize("a", [0.24, 0.5, 0.8])
def test_weaker_stance_forcing_moves_the_biped_threshold_as_derived(a):
    """A stance leg that drives the spring a times as hard as Eq. (5) (a body's stance push)."""
    model = get_model("biped")
    p = model.make_params(omega=0.1)
    thr = stability.standstill_threshold(model, p, stance_forcing=a)
    assert thr == pytest.approx(_antiphase_threshold(p.m, p.k_x, a), abs=1e-7)
    assert stability.standstill_threshold(model, p) < thr < p.m / 2


def test_quadruped_threshold_rises_as_the_stance_forcing_weakens():
    """Eq. (1)-(2): c = 1 is the plain model (Q6's 0.312); the threshold rises monotonically towards
    the fold at m/4 = 0.5, which it reaches with no stance forcing (the springs never move)."""
    model = get_model("quadruped")
    p = model.make_params(omega=0.1)
    plain = stability.standstill_threshold(model, p)
    assert plain == pytest.approx(0.312, abs=5e-4)
    thr = [stability.standstill_threshold(model, p, stance_forcing=c) for c in (1.0, 0.8, 0.5, 0.24, 0.1)]
    assert all(b > a for a, b in zip(thr, thr[1:]))
    assert stability.standstill_threshold(model, p, stance_forcing=0.0) == pytest.approx(p.m / 4)
    with pytest.raises(GaitshiftError, match="stance_forcing"):
        stability.standstill_threshold(model, p, stance_forcing=-0.1)


def test_biped_in_phase_eigenvalue_is_the_sources_lambda1():
    model = get_model("biped")
    for omega in (0.2, 0.5, 0.8):
        p = model.make_params(omega=omega)
        eig = stability.standstill_eigenvalues(model, p)
        lam1 = stability.source_eigenvalues(p)[0]
        assert np.min(np.abs(eig - lam1)) < 1e-7
        # the antiphase block's roots solve the coupled cubic, not lam^2 + gamma lam + k
        c = 2 * omega / p.m
        s = -(p.m / 2) * np.sqrt(1 - c * c)
        cubic = np.roots(np.polymul([1, -s], [1, p.gamma_x, p.k_x]) - np.array([0, 0, 0, 2 * c * c]))
        others = [z for z in eig if abs(z - lam1) > 1e-7]
        for z in cubic:
            assert np.min(np.abs(np.array(others) - z)) < 1e-6


def test_simulation_confirms_the_threshold():
    model = get_model("biped")
    p = model.make_params(omega=0.1)
    thr = stability.standstill_threshold(model, p)
    below = stability.simulated_growth(model, dataclasses.replace(p, omega=0.97 * thr))
    above = stability.simulated_growth(model, dataclasses.replace(p, omega=1.03 * thr))
    assert below.outcome == "decays" and above.outcome == "grows"
    for g in (below, above):  # the fitted rate is the leading eigenvalue
        lead = stability.standstill_eigenvalues(model, dataclasses.replace(p, omega=g.omega))[0].real
        assert g.rate == pytest.approx(lead, abs=2e-3)


def test_kik_gait_is_sustained_antiphase_K1():
    m = get_model("kik")
    metrics, batch = run_single(m, m.make_params(), seed=0)
    assert metrics["gait"] == "walk"
    assert metrics["phase_R"] == pytest.approx(0.5, abs=0.01)
    assert metrics["X_amp"] > 0.3 and metrics["v"] > 0.05
    # sustained: the sway amplitude in the last and the first half of the window agree
    X = batch.states[0, :, 0]
    h = X.size // 2
    assert np.ptp(X[h:]) == pytest.approx(np.ptp(X[:h]), rel=0.02)


def test_k2_peak_moves_with_the_phase_offset():
    """K2 over the phase definitions (README, "K2"): at the default delta = -3 pi/4 v(k) peaks at
    k = 0.7; at delta = 165 deg (the edge of the sustained family, 160 deg diverges) it peaks within
    the source's tolerance of k = 1 (0.8-1.2); each leg's own phase sustains no gait at delta = 165 deg."""
    from gaitshift.experiments.sweep import continuation, grid, lanes_for
    from gaitshift.reduced.simulate import ReducedRunner
    model = get_model("kik")
    offsets = [np.radians(165.0), -0.75 * np.pi]
    rows = continuation(ReducedRunner(model), "k", lanes_for(grid(0.3, 2.0, 0.05), False, ("phase_offset", offsets)),
                        seed=0, progress=False)
    peaks = {}
    for off in offsets:
        rs = sorted((r for r in rows if r["phase_offset"] == off), key=lambda r: r["k"])
        assert all(r["gait"] == "walk" for r in rs)
        best = max(rs, key=lambda r: r["v"])
        assert rs[0]["k"] < best["k"] < rs[-1]["k"]
        peaks[off] = best["k"]
    assert peaks[-0.75 * np.pi] == pytest.approx(0.7, abs=0.051)
    assert 0.8 <= peaks[offsets[0]] <= 1.2
    leg = model.make_params(k=1.0, phase_source="leg", phase_offset=offsets[0])
    metrics, _ = run_single(model, leg, seed=0)
    assert metrics["gait"] != "walk" or metrics["X_amp"] < 0.05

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


def test_a_phase_that_wobbles_back_across_pi_enters_stance_once():
    t = np.arange(8.0)
    theta = np.array([3.0, 3.2, 3.1, 3.0, 3.2, 4.0, 5.0, 6.0])  # up across pi, back, up again
    onsets = gait.stance_onsets(t, theta)
    assert onsets.size == 1 and onsets[0] == pytest.approx((np.pi - 3.0) / 0.2)


def test_touchdowns_are_rising_edges():
    t = np.arange(8.0)
    c = np.array([0, 1, 1, 0, 0, 1, 0, 1], bool)
    np.testing.assert_array_equal(gait.touchdowns(t, c), [1.0, 5.0, 7.0])


def _jittered(offsets, jitter, rng, strides=30, period=1.0):
    """Onset times (k + offset + N(0, jitter)) * period: each footfall off its template by jitter."""
    k = np.arange(strides)[:, None]
    return [np.sort((k[:, 0] + o + jitter * rng.normal(size=strides)) * period) for o in offsets]


def _first_onset_phases(onsets, reference=0):
    """The estimator used before: the first onset of leg j in each reference stride (kept here only
    to show what it got wrong)."""
    ref = np.asarray(onsets[reference])
    out = []
    for ev in onsets:
        k = np.searchsorted(ev, ref[:-1])
        ok = k < ev.size
        inside = ev[k[ok]] < ref[1:][ok]
        frac = (ev[k[ok]][inside] - ref[:-1][ok][inside]) / np.diff(ref)[ok][inside]
        out.append(np.abs(np.exp(2j * np.pi * frac).sum()) / (ref.size - 1))
    return np.array(out)


@pytest.mark.parametrize("legs,name", [("quadruped", "trot"), ("quadruped", "bound"), ("quadruped", "pronk"),
                                       ("biped", "hop"), ("quadruped", "pace"), ("biped", "walk")])
def test_jittered_gaits_are_recognised(legs, name):
    """0.03-cycle jitter on every footfall (sd; 3 sigma = 0.09 < the 0.1 tolerance): the continuous-
    phase estimator names >= 95 % of 200 trials. Where a leg lands in phase with the reference (trot's
    RH, bound's RF, pronk, hop) the first-onset estimator miscounts strides: its locking falls below
    0.9 in most trials, so those gaits read 'other'."""
    rng = np.random.default_rng(1)
    offsets = gait.TEMPLATES[legs][name]
    hits, old_locked = 0, 0
    for _ in range(200):
        ons = _jittered(offsets, 0.03, rng)
        hits += gait.classify(ons, legs).gait == name
        old_locked += bool(np.all(_first_onset_phases(ons) >= gait.LOCKING_MIN))
    assert hits >= 190
    if any(o == 0.0 for o in offsets[1:]):
        assert old_locked < 20


def test_continuous_phase_counts_every_onset_once():
    # leg 1 lands exactly at the reference's onsets' midpoints; leg 2 twice per reference stride
    ref = np.arange(0.0, 20.0, 2.0)
    mid = ref[:-1] + 1.0
    double = np.arange(0.0, 20.0, 1.0) + 0.25
    phase, lock = gait.relative_phases([ref, mid, double])
    assert phase[1] == pytest.approx(0.5) and lock[1] == pytest.approx(1.0)
    # onsets at 0.25 and 0.75 of each stride cancel: no single phase, locking 0
    assert lock[2] == pytest.approx(0.0, abs=1e-12)
    assert gait.classify([ref, mid, double, mid]).gait == "other"  # 2:1 stepping is not locked


def test_phase_convention():
    assert gait.wrap_phase(-1e-17) == 0.0
    assert gait.wrap_phase(0.9999, 2) == 0.0
    assert gait.wrap_phase(1.25) == pytest.approx(0.25)
    assert gait.format_phase(0.998) == "0.00" and gait.format_phase(-0.5) == "0.50"
    assert gait.format_phase(float("nan")) == "nan"


def test_window_mean_of_a_periodic_signal_does_not_depend_on_the_start():
    """A periodic signal's mean over whole strides is its true mean wherever the record starts;
    over the fixed window it depends on the start (that jitter made the KIK v(k) curve zig-zag)."""
    period, true_mean = 1.7, 1.0
    means, fixed = [], []
    for start in np.linspace(0.0, period, 9):
        t = np.linspace(start, start + 10.0, 2001)  # 5.9 strides: a fraction is left over
        theta = 2 * np.pi * t / period
        y = true_mean + np.sin(theta) + 0.5 * np.cos(2 * theta) ** 2 - 0.25
        window = metrics.stride_window(gait.stance_onsets(t, theta), t[0], t[-1])
        means.append(float(metrics.window_mean(t, y, window)))
        fixed.append(float(np.mean(y)))
    # trapezoid error on 200 samples per stride: ~1e-4
    np.testing.assert_allclose(means, true_mean, atol=2e-4)
    assert np.ptp(fixed) > 0.01


def test_metrics():
    t = np.linspace(0, 10, 10001)
    theta = np.stack([2 * np.pi * 0.5 * t, 2 * np.pi * 0.5 * t + 1.0], axis=1)
    window = metrics.stride_window(gait.stance_onsets(t, theta[:, 0]), t[0], t[-1])
    assert window == pytest.approx((1.0, 9.0))  # onsets at 1, 3, 5, 7, 9
    assert metrics.stride_frequency(t, theta, window) == pytest.approx(0.5)
    np.testing.assert_allclose(metrics.duty_factor(t, metrics.in_stance(theta), window), 0.5, atol=1e-3)
    # two legs in phase, each in stance half the time: airborne the other half
    both = np.stack([theta[:, 0], theta[:, 0]], axis=1)
    assert metrics.flight_fraction(t, metrics.in_stance(both), window) == pytest.approx(0.5, abs=1e-3)
    assert metrics.flight_fraction(t, metrics.in_stance(theta), window) < 0.5
    assert metrics.stride_frequency_from_onsets([np.array([1.0, 3.0, 5.0]), np.array([])]) == pytest.approx(0.25)
    # a standing body: no stride, the whole window, frequency 0
    still = np.zeros((t.size, 2))
    w0 = metrics.stride_window(gait.stance_onsets(t, still[:, 0]), t[0], t[-1])
    assert w0 == (0.0, 10.0) and metrics.stride_frequency(t, still, w0) == 0.0


def test_debounce_merges_bounces_but_keeps_a_hops_flight():
    dt, period = 0.01, 1.0
    c = np.ones((300, 1), bool)
    c[50:53] = False     # 30 ms bounce (< 0.1 stride): merged
    c[100:115] = False   # 150 ms flight (0.15 stride): kept
    c[150:250] = False   # swing
    c[200:210] = True    # 100 ms scuff in swing (< 0.2 stride): dropped
    out = gait.footfall_contacts(c, dt, period)
    t = np.arange(300) * dt
    np.testing.assert_allclose(gait.touchdowns(t, out[:, 0]), [1.15, 2.5])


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
    # sweeping down, the trot is first seen at 2.0: the change lies between 3 and 2 (middle 2.5),
    # going up between 4 and 5 (4.5): width 2, not the first values' 5 - 2 = 3
    assert h[("trot", "bound")].up == 5.0 and h[("trot", "bound")].down == 2.0
    assert h[("trot", "bound")].width == 2.0
    # the 'other' at 2.0 going up is stepped over: walk -> trot between 1 and 3 (2.0); down 2 -> 1 (1.5)
    assert h[("walk", "trot")].down == 1.0 and h[("walk", "trot")].width == 0.5
    # no hysteresis at all: the same map both ways has loops of width 0
    same = [dict(r, direction="down") for r in rows if r["direction"] == "up"]
    same += [r for r in rows if r["direction"] == "up"]
    assert all(x.width == 0.0 for x in tr.hysteresis(same, "w"))
    assert tr.differing(rows, "w") == [2.0, 3.0, 4.0]
    assert tr.agreement(rows, rows, "w", "w") == 1.0
    other = [dict(r, gait="pronk") if r["w"] == 5.0 else r for r in rows]
    assert tr.agreement(rows, other, "w", "w") == pytest.approx(10 / 12)  # both directions at w = 5


def test_falls_are_stepped_over_and_a_flicker_keeps_the_paired_transition():
    from gaitshift.analysis.compare import transition_table, transitions_by_pair
    xs = [0.0, 1.0, 2.0, 3.0, 4.0, 5.0]
    up = ["trot", "fell", "trot", "bound", "trot", "bound"]  # a fall in the trot, a flicker in the bound
    down = ["trot", "trot", "bound", "bound", "bound", "bound"]
    rows = [{"direction": "up", "omega": x, "gait": g} for x, g in zip(xs, up)]
    rows += [{"direction": "down", "omega": x, "gait": g} for x, g in zip(xs, down)]
    table = transition_table(rows)
    assert all("fell" not in (t["lower"], t["upper"]) for t in table)
    # trot -> bound appears twice going up (3.0 and 5.0); only the first meets its return at 1.0
    assert [t["up"] for t in table if (t["lower"], t["upper"]) == ("trot", "bound")] == [3.0, 5.0]
    t = transitions_by_pair(table)[("trot", "bound")]
    assert (t["up"], t["down"], t["width"]) == (3.0, 1.0, 1.0)


def test_majority_gaits_reads_each_cell_as_most_draws_do():
    from gaitshift.analysis import transitions as tr
    draws = [["trot", "other", "bound", "pronk"],
             ["trot", "bound", "other", "pronk"],
             ["trot", "bound", "pronk", "other"]]
    tables = [[{"direction": "up", "w": float(x), "gait": g, "draw": k} for x, g in enumerate(d)]
              for k, d in enumerate(draws)]
    out = tr.majority_gaits(tables, "w")
    # 2 of 3 where two agree; at w = 2 three gaits tie: the first draw's
    assert [r["gait"] for r in out] == ["trot", "bound", "bound", "pronk"]
    # each cell is a draw's own row, the first that shows the majority gait
    assert [r["draw"] for r in out] == [0, 1, 0, 0]
    assert tr.majority_gaits(tables[:1], "w") == tables[0]
    with pytest.raises(ValueError, match="same"):
        tr.majority_gaits([tables[0], tables[1][:3]], "w")


def test_swing_clearance_and_touchdowns_per_stride():
    """Analytic: a foot in the air for the second half of each 1 s stride, its sole at
    h sin(pi (t - k - 0.5) / 0.5) then, peaks at h in each swing; swings cut by the window's ends do
    not count. A foot that never lifts has no clearance; a locked foot lands once a stride."""
    t = np.arange(0.0, 10.0, 0.001)
    phase = t % 1.0
    air = phase >= 0.5
    h = np.where(air, 0.03 * np.sin(np.pi * (phase - 0.5) / 0.5), 0.0)
    contact = np.stack([~air, np.ones_like(air)], axis=1)
    height = np.stack([h, np.zeros_like(h)], axis=1)
    clear = metrics.swing_clearance(t, contact, height, (0.2, 9.2))
    assert clear[0] == pytest.approx(0.03, abs=1e-6) and np.isnan(clear[1])
    td = gait.touchdowns(t, contact[:, 0])
    assert td.size == 9 and td[0] == pytest.approx(1.0)
    per = metrics.touchdowns_per_stride([td, np.array([])], 1.0, (1.0, 9.0))
    assert per[0] == pytest.approx(1.0) and per[1] == 0.0  # [1, 9): the touchdowns at 1 ... 8
    assert np.all(np.isnan(metrics.touchdowns_per_stride([td], 0.0, (1.0, 9.0))))


def test_touchdowns_per_stride_do_not_jitter_at_the_windows_ends():
    """A foot locked 1:1 whose landings sit at the reference leg's own onsets (the reference leg
    itself, or every leg in a pronk) lands once a stride whatever its jitter (sd 0.02 stride, 7
    strides): a window cut at those onsets counts 6, 7 or 8 (0.86-1.14). A foot that lands half a
    stride off, one that lands every other stride (0.5), and one that steps for the first 3 of 7
    strides only (3 touchdowns, 2 of the 6 counted strides: 1/3) are counted as they step."""
    rng = np.random.default_rng(0)
    ref = np.arange(8.0)
    for _ in range(200):
        at_ends = np.arange(-1.0, 10.0) + rng.normal(0.0, 0.02, 11)
        feet = [at_ends, at_ends + 0.5, np.arange(-1.0, 10.0, 2.0), np.arange(0.0, 3.0)]
        per = metrics.touchdowns_per_stride(feet, 1.0, (0.0, 7.0), [ref] * len(feet))
        np.testing.assert_allclose(per, [1.0, 1.0, 0.5, 1 / 3])
    # a missed landing counts wherever it falls: a foot locked at phase 0.2 that misses the first of
    # 10 strides (the span read 0.6 stride either side of the window) lands 9 times in 10; one that
    # lands 9 times in 10 strides at a drifting phase (not locked) is counted in the window: 0.9
    ten = np.arange(11.0)
    missed = metrics.touchdowns_per_stride([np.arange(1.0, 10.0) + 0.2], 1.0, (0.0, 10.0), [ten], (-0.6, 10.6))
    drift = metrics.touchdowns_per_stride([0.01 + np.arange(9) * 10 / 9], 1.0, (0.0, 10.0), [ten])
    assert missed[0] == pytest.approx(0.9) and drift[0] == pytest.approx(0.9)
    # the window cut at the onsets instead: the same feet jitter across its ends
    cut = [metrics.touchdowns_per_stride([np.arange(-1.0, 10.0) + rng.normal(0.0, 0.02, 11)], 1.0, (0.0, 7.0))[0]
           for _ in range(200)]
    assert min(cut) < 1.0 < max(cut)


def test_contact_in_stance_of_shifted_square_waves():
    """Analytic: against a stance of half of each 1 s stride, a contact of the same duty shifted by a
    fraction d of the stride lies in stance 1 - 2|d| of its time (|d| <= 0.5): 1 in phase, 0.5 a
    quarter stride off, 0 inverted; a short contact (a quarter stride) inside the stance gives 1, a
    foot that never lifts the stance duty 0.5, one never down NaN. Over a whole number of strides;
    tolerance 2e-3: the flags change on a 1 ms grid."""
    t = np.arange(0.0, 10.0, 0.001)
    ph = t % 1.0
    stance = np.stack([ph >= 0.5] * 6, axis=1)
    contact = np.stack([((t - d) % 1.0) >= 0.5 for d in (0.0, 0.25, 0.5, 0.1)]
                       + [(ph >= 0.6) & (ph < 0.85), np.ones_like(ph, dtype=bool)], axis=1)
    frac = metrics.contact_in_stance(t, contact, stance, (1.0, 9.0))
    assert frac == pytest.approx([1.0, 0.5, 0.0, 0.8, 1.0, 0.5], abs=2e-3)
    never = metrics.contact_in_stance(t, np.zeros((t.size, 1), dtype=bool), stance[:, :1], (1.0, 9.0))
    assert np.isnan(never[0])


def test_spring_response_is_the_analytic_steady_state():
    """A sinusoidal forcing sin(W tau) on g'' + c g' + k g = F settles to amplitude
    1 / sqrt((k - W^2)^2 + (c W)^2) and lag atan2(c W, k - W^2) (the textbook steady state); the
    body-time scaling tau = sigma t is exact. Tolerance 1e-4: the first-order hold is exact for a forcing linear
    between samples, and a 200-samples-a-period sinusoid departs from that by ~1e-5. The recursive
    filter equals lsim (a loop over the samples in Python, 2500 times slower) to 1e-9 once the
    start has decayed."""
    sigma, k, c, w = 9.05, 4.0, 3.0, 1.7
    t = np.arange(0.0, 12.0, 0.002)
    tau = sigma * t
    g = metrics.spring_response(t, np.sin(w * tau), k, c, sigma)
    amp = 1.0 / np.hypot(k - w * w, c * w)
    lag = np.arctan2(c * w, k - w * w)
    tail = tau > 40.0  # e^(-c/2 * 40): the start has decayed
    np.testing.assert_allclose(g[tail], amp * np.sin(w * tau[tail] - lag), atol=1e-4)
    # the filter against scipy's lsim (the slow path: a Python loop over the samples) after the start
    from scipy.signal import lsim
    _, slow, _ = lsim(([sigma * sigma], [1.0, c * sigma, k * sigma * sigma]), np.sin(w * tau), t)
    np.testing.assert_allclose(g[tail], slow[tail], atol=1e-9)
    # uneven samples (resampled) give the same answer as even ones: the fast path against the slow
    keep = np.sort(np.random.default_rng(0).choice(t.size, t.size // 2, replace=False))
    keep[0] = 0
    g2 = metrics.spring_response(t[keep], np.sin(w * tau[keep]), k, c, sigma)
    np.testing.assert_allclose(g2[tail[keep]], g[keep][tail[keep]], atol=2e-3)


def test_springs_echo_ratio_and_correlation():
    """The echo of a*s against s is (|a|, sign a); a quarter-period shift over whole periods is
    uncorrelated (cos 90 deg); a flat signal has no echo."""
    t = np.linspace(0.0, 10.0, 10001)
    s = np.sin(2 * np.pi * t)
    window = (0.0, 10.0)
    assert metrics.springs_echo(t, 0.5 * s + 3.0, s, window) == pytest.approx((0.5, 1.0))
    assert metrics.springs_echo(t, -2.0 * s, s, window) == pytest.approx((2.0, -1.0))
    r, c = metrics.springs_echo(t, np.cos(2 * np.pi * t), s, window)
    assert r == pytest.approx(1.0, abs=1e-3) and abs(c) < 1e-3
    assert all(np.isnan(metrics.springs_echo(t, np.zeros_like(t), s, window)))


@pytest.mark.parametrize("omega,channel", [(1.5, "psi"), (3.0, "g_y")])
def test_reduced_model_echoes_its_own_springs(omega, channel):
    """Eq. (1)-(2) integrated by solve_ivp: its own g, against spring_response driven by its own
    sin(theta) (sigma 1), is an echo of exactly 1 / +1 (trot: psi is the forced mode, bound: g_y).
    Tolerance 1e-3: solve_ivp's rtol 1e-9 and linear forcing between 0.01 samples."""
    from scipy.integrate import solve_ivp
    from gaitshift.reduced import quadruped as q

    p = q.QuadrupedParams(omega=omega)
    y0 = np.array([0.1, 2.9, 3.4, 0.4, 0, 0, 0, 0, 0, 0], dtype=float)
    t = np.arange(0.0, 200.0, 0.01)
    sol = solve_ivp(lambda _t, y: q.rhs(y, p), (0.0, t[-1]), y0, t_eval=t, rtol=1e-9, atol=1e-11)
    col = {"g_x": (4, q.FORCING_X, p.k_x, p.gamma_x), "g_y": (6, q.FORCING_Y, p.k_y, p.gamma_y),
           "psi": (8, q.FORCING_PSI, p.k_psi, p.gamma_psi)}[channel]
    springs = metrics.spring_response(t, np.sin(sol.y[:4].T) @ col[1], col[2], col[3], 1.0)
    ratio, corr = metrics.springs_echo(t, sol.y[col[0]], springs, (100.0, 200.0))
    assert ratio == pytest.approx(1.0, abs=1e-3) and corr == pytest.approx(1.0, abs=1e-3)

"""Edge cases of the analysis code, each expected value derived by hand from the construction.

Footfalls are built directly as onset times (period 1, so an onset at k + o sits at phase o of the
reference leg's stride k), not read back from the code under test. Thresholds are written out as
numbers (0.1 cycle, 0.9 locking), not read from the module, so a changed constant fails here.
"""
import math

import numpy as np
import pytest

from gaitshift.analysis import gait, metrics
from gaitshift.analysis import transitions as tr
from gaitshift.analysis.compare import contacts_match_cpg

N = 20
K = np.arange(float(N))


def _steps(*offsets, n=N):
    """One leg per offset: onsets at k + offset, k = 0 .. n-1 (leg 0 at offset 0 is the reference)."""
    return [np.arange(float(n)) + o for o in offsets]


# ---- 1. hysteresis pairs an up transition with the FIRST reverse transition met going down ----

def test_hysteresis_pairs_with_the_first_return_met_going_down():
    """Down sweep visits 6, 5, ..., 0 with gaits (by x) 0 trot, 1 trot, 2 bound, 3 trot, 4-6 bound:
    bound -> trot is met first at x = 3 (after 4, middle 3.5), then trot -> bound at 2, then
    bound -> trot again at x = 1 (after 2, middle 1.5). The up sweep (trot at 0-3, bound at 4-6)
    changes trot -> bound at 4 (after 3, middle 3.5). Paired with the first return: down = 3,
    width 3.5 - 3.5 = 0 (pairing with the last, x = 1, would give width 2)."""
    xs = [0.0, 1.0, 2.0, 3.0, 4.0, 5.0, 6.0]
    up = ["trot", "trot", "trot", "trot", "bound", "bound", "bound"]
    down = ["trot", "trot", "bound", "trot", "bound", "bound", "bound"]
    rows = [{"direction": "up", "w": x, "gait": g} for x, g in zip(xs, up)]
    rows += [{"direction": "down", "w": x, "gait": g} for x, g in zip(xs, down)]
    h = tr.hysteresis(rows, "w")
    paired = [x for x in h if (x.lower, x.upper) == ("trot", "bound")]
    assert len(paired) == 1
    p = paired[0]
    assert (p.up, p.down) == (4.0, 3.0)
    assert (p.up_mid, p.down_mid) == (3.5, 3.5)
    assert p.width == 0.0
    # the down sweep's trot -> bound at x = 2 (after 3, middle 2.5) has no up counterpart
    lone = [x for x in h if (x.lower, x.upper) == ("bound", "trot")]
    assert len(lone) == 1 and math.isnan(lone[0].up) and lone[0].down == 2.0 and lone[0].down_mid == 2.5


# ---- 2. onset counts: a leg must step 1:1 with the reference ----

def test_a_leg_double_stepping_close_together_is_other_despite_high_locking():
    """Trot, but RH lands twice a stride, at k and k + 0.04: inside the reference's span its phases
    are 0 and 0.04, mean resultant length |1 + e^{2 pi i 0.04}| / 2 = cos(0.04 pi) = 0.9921 >= 0.9 and
    mean phase 0.02 (within 0.1 of the trot's 0). Only its onset count, 2N against N, shows that it
    is not 1:1 locked: 'other'."""
    ons = _steps(0.0, 0.5, 0.5, 0.0)
    ons[3] = np.sort(np.concatenate([K, K + 0.04]))
    cls = gait.classify(ons)
    assert cls.locking[3] == pytest.approx(math.cos(0.04 * math.pi), abs=1e-9)
    assert cls.relative_phase[3] == pytest.approx(0.02, abs=1e-9)
    assert list(cls.onset_counts) == [N, N, N, 2 * N]
    assert cls.gait == "other"


@pytest.mark.parametrize("extra,expected", [(1, "trot"), (2, "other")])
def test_onset_counts_may_differ_by_one_but_not_two(extra, expected):
    """RH steps on past the reference's last onset (N - 1): its extra onsets at N, N + 1 lie outside
    the reference's span, so its phase (0) and locking (1) are those of a perfect trot. One extra
    onset (a stride cut by the window) is allowed; two are not 1:1 stepping."""
    ons = _steps(0.0, 0.5, 0.5, 0.0)
    ons[3] = np.arange(float(N + extra))
    cls = gait.classify(ons)
    assert cls.locking[3] == pytest.approx(1.0, abs=1e-12)
    assert cls.relative_phase[3] == pytest.approx(0.0, abs=1e-12)
    assert cls.gait == expected


# ---- 3. walk fallback needs every pair of legs apart ----

def test_two_legs_in_phase_matching_no_template_is_other_not_walk():
    """LF = RF = 0, LH 0.3, RH 0.7. Largest distance from each template: trot (0 .5 .5 0) 0.5,
    pace (0 .5 0 .5) 0.5, bound (0 0 .5 .5) 0.2, pronk 0.3; all > 0.1, no template. LF and RF are in
    phase (distance 0 <= 0.1), so it is not a walk (each leg at its own phase): 'other'."""
    cls = gait.classify(_steps(0.0, 0.0, 0.3, 0.7))
    np.testing.assert_allclose(cls.locking, 1.0, atol=1e-12)
    np.testing.assert_allclose(cls.relative_phase, [0.0, 0.0, 0.3, 0.7], atol=1e-9)
    assert cls.gait == "other"


def test_locked_pattern_with_all_legs_apart_is_walk():
    """LF 0, RF 0.25, LH 0.5, RH 0.75 (a lateral sequence): pairs 0.25 or 0.5 apart, no template
    within 0.1 (trot's and pace's RF at 0.5 are 0.25 off): 'walk'."""
    assert gait.classify(_steps(0.0, 0.25, 0.5, 0.75)).gait == "walk"


# ---- 4. the 0.1-cycle tolerance, exactly, and across the wrap ----

@pytest.mark.parametrize("rh,expected", [
    (0.095, "trot"),    # 0.095 from the trot's 0
    (0.105, "other"),   # 0.105: outside; RF = LH (0 apart), so no walk either
    (0.95, "trot"),     # across the wrap: 0.95 is 0.05 from 0
    (0.905, "trot"),    # 0.095 across the wrap
    (0.895, "other"),   # 0.105 across the wrap
])
def test_trot_tolerance_edge(rh, expected):
    cls = gait.classify(_steps(0.0, 0.5, 0.5, rh))
    assert cls.relative_phase[3] == pytest.approx(rh, abs=1e-9)
    assert cls.gait == expected


@pytest.mark.parametrize("lh,expected", [(0.095, "hop"), (0.105, "other"), (0.905, "hop"), (0.895, "other")])
def test_biped_hop_tolerance_edge(lh, expected):
    """Biped: R at lh against the hop's 0 (0.095 / 0.105 cycles off, either side of the wrap);
    the walk template (0.5) is at least 0.395 away, and a biped has no walk fallback."""
    assert gait.classify(_steps(0.0, lh), "biped").gait == expected


@pytest.mark.parametrize("lh,expected", [(0.605, "walk"), (0.595, "other")])
def test_walk_fallback_tolerance_edge(lh, expected):
    """LF 0, RF 0.5, LH lh, RH 0.25: no template (trot's and pace's RH / LH are >= 0.25 off, bound's
    and pronk's RF 0.5 off). The closest pair is RF-LH, |lh - 0.5|: 0.105 > 0.1 is a walk, 0.095 is
    two legs in phase, 'other'."""
    assert gait.classify(_steps(0.0, 0.5, lh, 0.25)).gait == expected


# ---- 5. swing clearance counts only whole swings inside the window ----

def _swings(peaks):
    """1 s strides on a 1 ms grid: foot down for phase < 0.5, in the air after, its sole at
    peaks[k] sin(pi (phase - 0.5) / 0.5) in stride k (top peaks[k] at phase 0.75, a sample)."""
    t = np.arange(0, 10000) * 1e-3
    k = np.arange(10000) // 1000
    phase = (np.arange(10000) % 1000) * 1e-3
    air = phase >= 0.5
    h = np.where(air, np.asarray(peaks)[k] * np.sin(np.pi * (phase - 0.5) / 0.5), 0.0)
    return t, ~air, h


PEAKS = [0.1, 0.1, 0.02, 0.03, 0.04, 0.1, 0.1, 0.1, 0.1, 0.1]


@pytest.mark.parametrize("window,expected", [
    # swings [k + .5, k + 1): in (2.2, 5.7) swings 2, 3, 4 whole (5 cut by the end): median 0.03
    ((2.2, 5.7), 0.03),
    # in (2.7, 5.2): swing 2 cut by the start, 3 and 4 whole: median of 0.03, 0.04
    ((2.7, 5.2), 0.035),
    # in (2.6, 3.9): swing 2 cut by the start, 3 cut by the end, none whole
    ((2.6, 3.9), math.nan),
])
def test_swing_clearance_counts_only_whole_swings_inside_the_window(window, expected):
    """Swings outside the window or cut by its ends peak at 0.1: counting any of them would move
    the median (all nine whole swings: median 0.1)."""
    t, contact, h = _swings(PEAKS)
    two = np.stack([contact, contact], axis=1)
    heights = np.stack([h, 0.5 * h], axis=1)
    clear = metrics.swing_clearance(t, two, heights, window)
    if math.isnan(expected):
        assert np.all(np.isnan(clear))
    else:
        np.testing.assert_allclose(clear, [expected, 0.5 * expected], atol=1e-9)


# ---- 6. debounce leaves runs at the array's ends alone ----

def test_debounce_merges_interior_runs_only():
    """min_air = min_contact = 5 samples. Column 0: air 0-1 (touches the start), contact 2-21, air
    22-23 (interior, short: filled), contact 24-43, air 44-63, contact 64-65 (touches the end).
    Expected: the two end runs stay, the interior gap is filled -> F F, T x 42, F x 20, T T.
    Column 1: contact 0-29, a 3-sample interior blip of contact 40-42 in air 30-65 (dropped), so
    air from 30 to the end."""
    c0 = np.array([0] * 2 + [1] * 20 + [0] * 2 + [1] * 20 + [0] * 20 + [1] * 2, bool)
    c1 = np.array([1] * 30 + [0] * 10 + [1] * 3 + [0] * 23, bool)
    out = gait.debounce(np.stack([c0, c1], axis=1), 5, 5)
    want0 = np.array([0] * 2 + [1] * 42 + [0] * 20 + [1] * 2, bool)
    want1 = np.array([1] * 30 + [0] * 36, bool)
    np.testing.assert_array_equal(out[:, 0], want0)
    np.testing.assert_array_equal(out[:, 1], want1)


def test_debounce_keeps_short_runs_at_both_ends_of_a_column():
    """A 2-sample contact at the start and a 3-sample air run at the end, both shorter than 5:
    not known to be short (the window cuts them), left alone; the input is unchanged."""
    c = np.array([1] * 2 + [0] * 10 + [1] * 10 + [0] * 3, bool)[:, None]
    np.testing.assert_array_equal(gait.debounce(c, 5, 5), c)


# ---- 7. contacts_match_cpg counts only cells where the CPG steps and the body is up ----

def _cell(gait_, cpg, contacts):
    return {"gait": gait_, "gait_cpg": cpg, "gait_contacts": contacts}


STEPPING = [_cell("trot", "trot", "trot"), _cell("bound", "bound", "trot"), _cell("other", "other", "other")]
"""Three stepping cells ('other' steps too), two whose contacts read the CPG's gait: 2 / 3."""


@pytest.mark.parametrize("extra", [
    _cell("stand", "stand", "stand"),   # the CPG stands
    _cell("fell", "trot", "trot"),      # the body fell
    _cell("diverged", "trot", "trot"),  # the simulation diverged
    _cell("other", None, None),         # no CPG gait recorded
    _cell("other", "", ""),             # empty CPG gait (a table read back)
    {"gait": "trot"},                   # no CPG or contact columns at all
], ids=["stand", "fell", "diverged", "none", "empty", "missing"])
def test_contacts_match_cpg_counts_only_stepping_cells(extra):
    """Each extra cell is not a stepping cell (its contacts equal its CPG gait, so counting it would
    add a 'same' too): the numbers stay 3 cells, 2 the same, 2 / 3."""
    out = contacts_match_cpg(STEPPING + [extra])
    assert out == {"cells": 3, "same": 2, "fraction": pytest.approx(2 / 3)}


def test_contacts_match_cpg_with_no_stepping_cell_is_nan():
    out = contacts_match_cpg([_cell("stand", "stand", "stand"), _cell("fell", "trot", "trot")])
    assert out["cells"] == 0 and out["same"] == 0 and math.isnan(out["fraction"])


# ---- templates with real jitter; an unlocked leg ----

SD = 0.02
STRIDES = 60


def _jittered(offsets, rng, strides=STRIDES, sd=SD):
    """Onsets (k + offset + N(0, sd)), period 1, every footfall off its template independently."""
    k = np.arange(float(strides))
    return [np.sort(k + o + sd * rng.normal(size=strides)) for o in offsets]


@pytest.mark.parametrize("legs,name", [(legs, name) for legs in gait.TEMPLATES for name in gait.TEMPLATES[legs]])
def test_every_template_is_recognised_with_jitter(legs, name):
    """sd 0.02 cycle on every onset, 60 strides, 20 seeded trials. A leg's phase against the
    reference's continuous phase is off by e_j - e_r (offset 0: sd 0.028) or e_j - (e_r + e_r')/2
    (offset 0.5: sd 0.024); its circular mean over ~59 onsets is off by sd <= 0.028 / sqrt(59) =
    0.0037, far inside the 0.1 tolerance (assert 0.02, > 5 sd), and its locking is about
    exp(-2 pi^2 sd^2) >= exp(-2 pi^2 0.028^2) = 0.985 (assert > 0.96 and < 1: really jittered)."""
    rng = np.random.default_rng(7)
    offsets = np.array(gait.TEMPLATES[legs][name]) % 1.0
    for _ in range(20):
        cls = gait.classify(_jittered(offsets, rng), legs)
        assert cls.gait == name
        d = np.abs(cls.relative_phase - offsets) % 1.0
        assert np.all(np.minimum(d, 1.0 - d) < 0.02)
        assert cls.locking[0] == pytest.approx(1.0)
        assert np.all((cls.locking[1:] > 0.96) & (cls.locking[1:] < 1.0 - 1e-6))


@pytest.mark.parametrize("offsets", [(0.0, 0.5, 0.75, 0.25), (0.0, 0.5, 0.25, 0.75)])
def test_walks_are_recognised_with_jitter(offsets):
    """Each leg at its own quarter (pairs >= 0.25 apart, nearest template leg 0.25 off): with the
    same jitter, still 'walk' in every trial."""
    rng = np.random.default_rng(11)
    for _ in range(20):
        assert gait.classify(_jittered(offsets, rng)).gait == "walk"


def test_a_detuned_leg_is_not_locked():
    """Reference at k = 0 .. 40, RH at m * 1.0125 (1.25 % slower): inside [0, 40) m = 0 .. 39 (n = 40,
    counts 41 and 40 differ by one), at reference phase 0.0125 m mod 1, drifting half a cycle over
    the window. Locking |sum e^{i m a}| / n = sin(n a / 2) / (n sin(a / 2)), a = 2 pi 0.0125, n a / 2 =
    pi / 2: 1 / (40 sin(pi / 80)) = 0.6368 < 0.9; phase the mean angle 0.0125 * 19.5 = 0.24375."""
    ref = np.arange(41.0)
    ons = [ref, ref + 0.5, ref + 0.5, np.arange(40.0) * 1.0125]
    cls = gait.classify(ons)
    want = 1.0 / (40 * math.sin(math.pi / 80))
    assert cls.locking[3] == pytest.approx(want, abs=1e-9)
    assert cls.locking[3] < 0.9
    assert cls.relative_phase[3] == pytest.approx(0.24375, abs=1e-9)
    assert cls.gait == "other"


def test_a_detuned_leg_with_jitter_is_not_locked():
    """Trot with sd 0.02 jitter, RH 2.5 % slower (m * 1.025, m = 0 .. 39 inside [0, 40)): its phase
    drifts one whole cycle over the window, locking sin(pi) / ... = 0 without jitter; jitter adds
    about 2 pi 0.028 / sqrt(40) = 0.03. Every one of 20 trials: RH locking < 0.15 (< 0.9), 'other',
    while the other legs stay locked (> 0.96)."""
    rng = np.random.default_rng(3)
    for _ in range(20):
        ons = _jittered((0.0, 0.5, 0.5), rng, strides=41)
        ons.append(np.sort(np.arange(40.0) * 1.025 + SD * rng.normal(size=40)))
        cls = gait.classify(ons)
        assert cls.locking[3] < 0.15
        assert np.all(cls.locking[:3] > 0.96)
        assert cls.gait == "other"

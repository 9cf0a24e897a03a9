"""Issue 13's measures, from hand-made sweep rows whose answers are known."""
from __future__ import annotations

import math

import pytest

from gaitshift.analysis import fidelity

LEGS = ("LF", "RF", "LH", "RH")


def _body(direction, omega, gait, *, duty=0.5, td=1.0, clear=0.03, v=0.5, froude=0.1, fell=False):
    r = {"direction": direction, "omega": omega, "gait": "fell" if fell else gait, "gait_cpg": gait,
         "gait_contacts": gait, "forward_speed_m_s": v, "forward_speed_body_lengths_s": v / 0.7, "froude": froude,
         "fell": fell}
    for leg in LEGS:
        r[f"duty_factor_contacts_{leg}"] = duty
        r[f"touchdowns_per_stride_{leg}"] = td
        r[f"swing_clearance_m_{leg}"] = clear
    return r


GRID = [0.2 * k for k in range(1, 26)]


def _reduced_gait(w, direction):
    # a reduced map with stand, walk, trot, bound, pronk bands of >= 3 points and two hysteresis
    # loops, trot-bound 2.4 up / 1.8 down and bound-pronk 4.6 / 3.6 (the first cells of the new gaits;
    # between the changes' middles, 2.3 - 1.9 = 0.4 and 4.5 - 3.7 = 0.8)
    if direction == "up":
        edges = ((0.7, "stand"), (1.3, "walk"), (2.3, "trot"), (4.5, "bound"), (9, "pronk"))
    else:
        edges = ((0.7, "stand"), (1.3, "walk"), (1.9, "trot"), (3.7, "bound"), (9, "pronk"))
    return next(g for top, g in edges if w < top)


def _rows(gait_of, **kw):
    return [_body(d, round(w, 6), gait_of(w, d), **kw) for d in ("up", "down") for w in (GRID if d == "up" else GRID[::-1])]


def _reduced():
    return [{"direction": r["direction"], "omega": r["omega"], "gait": r["gait"]} for r in _rows(_reduced_gait)]


def _by_name(ms):
    return {m["measure"]: m for m in ms}


def test_a_body_that_is_its_reduced_model_meets_every_measure_but_speed():
    """The same gait map, animal duty factors per gait, clear feet that land every stride: every
    point met; the trot at 0.5 / 0.7 BL/s is not fast enough."""
    def duty(g):
        return {"walk": 0.6, "trot": 0.5}.get(g, 0.4)
    body = [dict(r, **{f"duty_factor_contacts_{leg}": duty(r["gait"]) for leg in LEGS}) for r in _rows(_reduced_gait)]
    ms = _by_name(fidelity.measures(_reduced(), body))
    assert all(m["met"] for k, m in ms.items() if k not in ("trot speed", "fastest trot") and m["met"] is not None)
    assert ms["trot speed"]["met"] is False and "0.71-0.71" in ms["trot speed"]["measured"]
    assert ms["fastest trot"]["met"] is False and ms["fastest trot"]["measured"].startswith("0.714 BL/s")
    assert "trot 5/3" in ms["bands of ≥ 3 points, both directions"]["measured"]
    assert "(reduced: stand 3/3, walk 3/3, trot 5/3" in ms["bands of ≥ 3 points, both directions"]["measured"]
    # the reduced model's widths beside the body's, in each seed's own cell (seeds' reduced draws differ)
    assert ms["trot↔bound, bound↔pronk loops"]["measured"] == "0.4 and 0.8 (0.4 and 0.8)"
    assert "Froude number at walk→trot" in ms


def test_the_fastest_trot_is_judged_apart_from_the_slowest():
    """One trot cell at 1.05 BL/s passes the fastest-trot bar while the every-cell bar still fails;
    0.998 fails it and prints as 0.998, not as a rounded 1.00; a body with no trot has none."""
    body = _rows(_reduced_gait)
    k = next(i for i, r in enumerate(body) if r["gait"] == "trot" and r["direction"] == "down")
    for v, met in ((1.05, True), (0.998, False)):
        rows = [dict(r) for r in body]
        rows[k]["forward_speed_body_lengths_s"] = v
        ms = _by_name(fidelity.measures(_reduced(), rows))
        assert ms["fastest trot"]["met"] is met and ms["trot speed"]["met"] is False
        assert ms["fastest trot"]["measured"] == f"{v:.3f} BL/s (ω_m {rows[k]['omega']:.1f} down)"
    none = [dict(r, gait_contacts="bound") if r["gait_contacts"] == "trot" else r for r in body]
    ms = _by_name(fidelity.measures(_reduced(), none))
    assert ms["fastest trot"] == {"measure": "fastest trot", "wanted": ms["fastest trot"]["wanted"],
                                  "measured": "no trot", "met": False}


def test_each_failure_is_named():
    """A shuffling foot (clearance 5 mm), a missed landing, a duty outside the range, a fall, and a
    pronk that comes 0.4 early going up (4.2 against 4.6, -8.7 %: still within 10 %)."""
    def early(w, d):
        return "pronk" if d == "up" and w > 4.1 else _reduced_gait(w, d)
    body = _rows(early)
    body[3]["swing_clearance_m_LH"] = 0.005
    body[4]["touchdowns_per_stride_RF"] = 0.5
    body[10]["duty_factor_contacts_LF"] = 0.7      # a trot cell
    body[30] = dict(body[30], gait="fell", fell=True)
    ms = _by_name(fidelity.measures(_reduced(), body))
    assert ms["swing clearance"]["met"] is False and "0.5 cm" in ms["swing clearance"]["measured"]
    assert ms["every foot lands every stride"]["met"] is False
    assert f"not at ω_m {body[4]['omega']:g}" in ms["every foot lands every stride"]["measured"]
    assert ms["contact duty factors in animal ranges"]["met"] is False
    assert ms["no falls"]["measured"] == "1" and ms["no falls"]["met"] is False
    tr = ms["transitions near the reduced ones"]
    assert "bound→pronk up 4.2 (4.6, -9 %)" in tr["measured"] and tr["met"] is True


def test_a_foot_that_misses_one_stride_in_twenty_does_not_land_every_stride():
    """Issue 13's bar is >= 1 touchdown a stride: 0.95 (19 of 20 strides) fails, 1.0 passes, and a
    foot that lands twice (2.0) passes; a cell whose feet stand under a stepping CPG is no stepping
    gait for "forward": its -0.01 m/s (shuffling back) is not the slowest gait's speed."""
    body = _rows(_reduced_gait)
    ms = _by_name(fidelity.measures(_reduced(), body))
    assert ms["every foot lands every stride"]["met"] is True
    body[5]["touchdowns_per_stride_LH"] = 2.0
    assert _by_name(fidelity.measures(_reduced(), body))["every foot lands every stride"]["met"] is True
    body[5]["touchdowns_per_stride_LH"] = 0.95
    ms = _by_name(fidelity.measures(_reduced(), body))
    assert ms["every foot lands every stride"]["met"] is False
    i = next(k for k, r in enumerate(body) if r["gait"] == "trot")
    body[i] = dict(body[i], gait_contacts="stand", forward_speed_m_s=-0.01)
    fwd = _by_name(fidelity.measures(_reduced(), body))["forward in every stepping gait"]
    assert fwd["met"] is True and "0.500 m/s" in fwd["measured"]


def test_a_bipeds_duty_factors_are_read_too():
    """The duty measure reads a biped's two feet (L, R) as it reads a quadruped's four."""
    row = {"direction": "up", "omega": 1.0, "gait": "walk", "gait_contacts": "walk",
           "duty_factor_contacts_L": 0.2, "duty_factor_contacts_R": 0.7}
    assert fidelity.duty_outside([row]) == 1.0
    assert fidelity.duty_outside([dict(row, duty_factor_contacts_L=0.6)]) == 0.0


def test_froude_is_read_at_the_change_itself():
    """Walk at 0.2, stand at 0.4, trot from 0.6 going up: that is stand -> trot, not walk -> trot;
    'other' between two gaits is stepped over."""
    from gaitshift.analysis.fidelity import _froude_at
    rows = [{"direction": "up", "omega": w, "gait": g, "froude": w / 10}
            for w, g in ((0.2, "walk"), (0.4, "stand"), (0.6, "trot"), (0.8, "trot"))]
    assert math.isnan(_froude_at(rows, "omega", "walk", "trot", "upper")[0])
    assert _froude_at(rows, "omega", "stand", "trot", "upper") == (0.6, pytest.approx(0.06))
    rows[1]["gait"] = "other"
    assert _froude_at(rows, "omega", "walk", "trot", "lower") == (0.2, pytest.approx(0.02))


@pytest.mark.parametrize("gait, duty, inside", [("trot", 0.34, False), ("trot", 0.6, True), ("walk", 0.5, True),
                                                ("bound", 0.51, False), ("pronk", 0.3, True)])
def test_duty_ranges(gait, duty, inside):
    assert fidelity.duty_outside([_body("up", 1.0, gait, duty=duty)]) == (0.0 if inside else 1.0)


def test_longest_band_counts_consecutive_points_in_sweep_order():
    rows = [{"direction": "up", "omega": w, "gait": g}
            for w, g in ((0.2, "trot"), (0.4, "trot"), (0.6, "other"), (0.8, "trot"), (1.0, "trot"), (1.2, "trot"))]
    assert fidelity.longest_band(rows, "omega", "up", "trot") == 3
    assert fidelity.longest_band(rows, "omega", "up", "walk") == 0


def test_a_cpg_that_steps_while_the_feet_stay_down_counts_against_the_feet():
    """Issue 13's old body: the CPG trots, no foot leaves the ground (contact gait stand, no
    touchdowns, no swing): the cell is a stepping cell whose feet neither land nor clear."""
    body = [_body("up", 1.0, "trot"), _body("down", 1.0, "trot", td=0.0, clear=float("nan"))]
    body[1]["gait_contacts"] = "stand"
    assert len(fidelity.stepping_cells(body)) == 2
    assert fidelity.feet_short(body) == 0.5
    still = [dict(r, gait_cpg="stand", gait_contacts="stand") for r in body]
    assert fidelity.stepping_cells(still) == [] and fidelity.feet_short(still) == 0.0


def test_a_share_just_under_ninety_percent_does_not_read_as_ninety():
    """43 of 48 stepping cells (89.58 %) fail the 90 % and print 89.6 %, not a rounded 90 %; 44 of
    48 (91.7 %) print 92 %."""
    for same, shown, met in ((43, "43 of 48 (89.6 %)", False), (44, "44 of 48 (92 %)", True)):
        body = _rows(lambda w, d: "trot")[:48]  # every cell a stepping cell
        for r in body[same:]:
            r["gait_contacts"] = "other"
        m = _by_name(fidelity.measures(_reduced(), body))["contact gait = CPG gait"]
        assert (m["measured"], m["met"]) == (shown, met)


def test_bands_are_set_beside_the_reduced_models_own():
    """Where the reduced model itself walks at one grid point only (as on the 0.2 grid), a body that
    is that map fails the band point too, and the measure says the reduced model's bands."""
    def short_walk(w, d):
        g = _reduced_gait(w, d)
        return "trot" if g == "walk" and w > 0.9 else g
    red = [{"direction": r["direction"], "omega": r["omega"], "gait": r["gait"]} for r in _rows(short_walk)]
    m = _by_name(fidelity.measures(red, _rows(short_walk)))["bands of ≥ 3 points, both directions"]
    assert m["met"] is False
    assert "walk 1/1" in m["measured"].split("(reduced:")[0] and "(reduced: stand 3/3, walk 1/1," in m["measured"]
    assert m["measured"].endswith("; its own walk shorter than 3)")


def test_contact_in_stance_is_reported_per_named_gait():
    """The median, lowest and highest of the legs' mean contact in stance over each named gait's cells:
    a bound whose feet invert their phases (0.3) reads below 0.5 beside a trot at 0.9; cells without
    the column (sweeps made before it) are left out, and the row is a report (met None)."""
    body = _rows(_reduced_gait)
    for r in body:
        m = {"trot": 0.9, "bound": 0.3}.get(r["gait"])
        if m is not None:
            r.update({f"contact_in_stance_{leg}": m for leg in LEGS})
    body[12]["contact_in_stance_LF"] = 0.5   # one bound cell: mean over legs (0.5 + 3 x 0.3) / 4 = 0.35
    by = fidelity.contact_in_stance_by_gait(body)
    assert set(by) == {"trot", "bound"}
    assert by["trot"] == pytest.approx((0.9, 0.9, 0.9))
    assert by["bound"] == pytest.approx((0.3, 0.3, 0.35))
    row = _by_name(fidelity.measures(_reduced(), body))["feet down in their phases' stance"]
    assert row["met"] is None and "trot 0.90 (0.90-0.90), bound 0.30 (0.30-0.35)" in row["measured"]
    # rows stored before the measure existed say so instead of reading as no gait
    old = _by_name(fidelity.measures(_reduced(), _rows(_reduced_gait)))["feet down in their phases' stance"]
    assert old["measured"].startswith("not in these rows")


def test_duty_is_set_beside_the_reduced_models_own_stance_fractions():
    """The reduced model's phases' stance fractions (its rows' duty_* columns) are reported per gait
    beside the body's contact duty factors; only the body's decide the measure. Here the reduced
    model's slow trot keeps each phase in stance 0.66 of a stride (as its own does at omega 1.0) and
    the body's feet 0.5 (inside): met, and both ranges are named."""
    red = _reduced()
    for r in red:
        d = {"trot": 0.66, "walk": 0.72}.get(r["gait"], 0.5)
        r.update({f"duty_{leg}": d for leg in LEGS})
    red[0]["duty_LF"] = 0.9   # a stand cell: not a gait with an animal range, left out
    def duty(g):
        return {"walk": 0.6, "trot": 0.5}.get(g, 0.4)
    body = [dict(r, **{f"duty_factor_contacts_{leg}": duty(r["gait"]) for leg in LEGS}) for r in _rows(_reduced_gait)]
    row = _by_name(fidelity.measures(red, body))["contact duty factors in animal ranges"]
    assert row["met"] is True
    # the reduced model's own share inside: every named cell but its trots (0.66 > 0.6)
    named = [r["gait"] for r in red if r["gait"] in fidelity.ANIMAL_DUTY]
    share = round(100 * (1 - named.count("trot") / len(named)))
    assert 0 < share < 100
    assert row["measured"] == ("100 % of named contact cells inside (walk 0.60-0.60, trot 0.50-0.50, bound 0.40-0.40, "
                               f"pronk 0.40-0.40; reduced, by its phases: {share} % inside, walk 0.72-0.72, "
                               "trot 0.66-0.66, bound 0.50-0.50, pronk 0.50-0.50)")
    assert fidelity.duty_outside(red, fidelity.PHASE_DUTY) == pytest.approx(named.count("trot") / len(named))
    assert fidelity.duty_ranges(body, fidelity.CONTACT_DUTY)["trot"] == (0.5, 0.5)
    # a reduced table without duty columns (hand-made here) names no range rather than failing
    bare = _by_name(fidelity.measures(_reduced(), body))["contact duty factors in animal ranges"]
    assert bare["measured"].endswith("reduced, by its phases: —)")

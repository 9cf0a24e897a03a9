"""The embodied-vs-reduced comparison: its numbers come from its tables, and a model agrees with itself."""
import json

import pytest

from gaitshift.analysis.compare import cot_minima, summarize
from gaitshift.errors import GaitshiftError
from gaitshift.experiments.compare import CompareConfig, run_compare
from gaitshift.output.files import read_csv
from gaitshift.reduced.simulate import RunSettings


@pytest.fixture(scope="module")
def comparison(tmp_path_factory):
    out = tmp_path_factory.mktemp("cmp")
    cfg = CompareConfig(body="quadruped", start=1.0, stop=2.0, step=1.0, segment_duration=3.0, slow_duration=3.0,
                        recordings=1, recording_duration=2.0, seeds=(0, 4), fresh_starts=2, fresh_duration=2.0,
                        reduced_settings=RunSettings(t_transient=50.0, t_measure=50.0))
    summary = run_compare(out, cfg, executor="serial", progress=False, echo=lambda s: None)
    return out, summary


def test_report_numbers_are_recomputed_from_the_tables(comparison):
    out, summary = comparison
    reduced = read_csv(out / "reduced" / "sweep.csv")
    body = read_csv(out / "embodied" / "sweep.csv")
    assert len(reduced) == len(body) == 4
    again = summarize(reduced, body)
    stored = json.loads((out / "summary.json").read_text())["summary"]
    recordings = stored.pop("recordings")  # files, not numbers
    assert recordings and all((out / name).stat().st_size > 10_000 for name in recordings)
    diagrams = stored.pop("diagrams")
    assert diagrams and all((out / name).stat().st_size > 5_000 for name in diagrams)
    in_phase = stored.pop("in_phase")  # from the equations (Floquet), not the tables
    stored.pop("fresh_starts")  # episodes of their own, not the sweeps' tables (tested below)
    assert in_phase["gait"] == "pronk" and in_phase["grows_below"] == "bound"
    assert in_phase["stable_above"] == pytest.approx(4.0297, abs=1e-3)
    from rerun.chunk import RrdReader
    entities = {str(c.entity_path) for c in RrdReader(out / recordings[0]).stream()}
    assert {"/series/theta", "/reduced/theta", "/reduced/g_x", "/footfall/LF"} <= entities  # side by side
    assert json.dumps(again, sort_keys=True, default=str) == json.dumps(stored, sort_keys=True, default=str)
    report = (out / "report.md").read_text()
    assert f"**{stored['agreement']:.2f}**" in report and f"**{stored['agreement_contacts']:.2f}**" in report
    assert all(f"]({name})" in report for name in diagrams)
    assert "The reduced model's pronk (every leg in phase) is linearly stable above ω_m 4.030" in report
    for name in ("gaits.png", "speed.png", "phases.png", "stance.png", "cot.png"):
        assert (out / name).stat().st_size > 5000
    # every body cell carries each foot's contact in stance, a fraction of its ground time
    legs = ("LF", "RF", "LH", "RH")
    vals = [float(r[f"contact_in_stance_{leg}"]) for r in body for leg in legs if r[f"contact_in_stance_{leg}"] not in ("", "nan")]
    assert vals and all(0.0 <= v <= 1.0 for v in vals)
    assert "feet down in their phases' stance" in report and "](stance.png)" in report


def test_every_seed_has_its_tables_and_measures(comparison):
    """--seed 0 4: the second seed's sweeps land in seed4/, its own random starts (other numbers),
    and the report's measures table and summary.json's per-seed entries are recomputed from them."""
    from gaitshift.analysis.compare import seed_summary
    out, _ = comparison
    stored = json.loads((out / "summary.json").read_text())["seeds"]
    assert sorted(stored) == ["0", "4"]
    for seed, where in (("0", out), ("4", out / "seed4")):
        reduced = read_csv(where / "reduced" / "sweep.csv")
        body = read_csv(where / "embodied" / "sweep.csv")
        assert {int(r["seed"]) for r in body} != set() and len(body) == 4
        again = seed_summary(reduced, body)
        assert json.dumps(again, sort_keys=True, default=str) == json.dumps(stored[seed], sort_keys=True, default=str)
    first = read_csv(out / "embodied" / "sweep.csv")
    other = read_csv(out / "seed4" / "embodied" / "sweep.csv")
    assert [r["seed"] for r in first] != [r["seed"] for r in other]  # each lane's seed derives from its sweep's
    report = (out / "report.md").read_text()
    assert "## Issue 13's measures" in report and "| seeds met | seed 0 | seed 4 |" in report
    assert all(m["measure"] in report for m in stored["4"]["measures"])
    # the count column: how many of the seeds that judge a measure meet it (blank where none judges
    # it; a seed can leave one unjudged, e.g. the duty factors with no named contact cell)
    for i, m in enumerate(stored["0"]["measures"]):
        row = next(line for line in report.splitlines() if line.startswith(f"| {m['measure']} | {m['wanted']} |"))
        count = row.split(" | ")[2]
        judged = [stored[k]["measures"][i]["met"] for k in ("0", "4") if stored[k]["measures"][i]["met"] is not None]
        assert count == (f"{sum(judged)} of {len(judged)}" if judged else "")


def test_a_model_compared_with_itself_scores_one(comparison):
    out, _ = comparison
    reduced = read_csv(out / "reduced" / "sweep.csv")
    s = summarize(reduced, reduced)
    assert s["agreement"] == 1.0
    assert s["transitions"]["reduced"] == s["transitions"]["embodied"]


def test_cot_minimum_inside_a_gait():
    rows = [{"gait": "trot", "forward_speed_m_s": v, "cost_of_transport": c}
            for v, c in ((0.1, 3.0), (0.2, 2.0), (0.3, 2.5))]
    rows += [{"gait": "bound", "forward_speed_m_s": v, "cost_of_transport": c}
             for v, c in ((0.4, 3.0), (0.5, 2.0), (0.6, 1.5))]
    got = {c["gait"]: c for c in cot_minima(rows)}
    assert got["trot"]["interior"] is True and got["trot"]["min_speed"] == 0.2
    assert got["bound"]["interior"] is False


def test_compare_rejects_other_parameters():
    with pytest.raises(GaitshiftError, match="omega"):
        CompareConfig(param="gamma_x")


def test_agreement_judged_by_contacts():
    """The body's contact gait, not its CPG gait, decides the contact agreement; falls stay falls."""
    from gaitshift.analysis.compare import contacts_match_cpg
    reduced = [{"direction": "up", "omega": w, "gait": g} for w, g in ((1.0, "walk"), (2.0, "trot"), (3.0, "bound"))]
    body = [{"direction": "up", "omega": 1.0, "gait": "walk", "gait_cpg": "walk", "gait_contacts": "walk"},
            {"direction": "up", "omega": 2.0, "gait": "trot", "gait_cpg": "trot", "gait_contacts": "other"},
            {"direction": "up", "omega": 3.0, "gait": "fell", "gait_cpg": "bound", "gait_contacts": "bound"}]
    s = summarize(reduced, body)
    assert s["agreement"] == pytest.approx(2 / 3)
    assert s["agreement_contacts"] == pytest.approx(1 / 3)
    assert contacts_match_cpg(body) == {"cells": 2, "same": 1, "fraction": 0.5}


def test_body_points_hold_the_reduced_runs_model_time():
    """(t_transient + t_measure) / sigma seconds, at least 20 s (40 s below omega_m 0.9)."""
    from gaitshift.experiments.compare import matched_durations
    assert matched_durations("quadruped", {}, RunSettings()) == (round(200 / 7.913, 6), 40.0)  # 25.3 s
    assert matched_durations("quadruped", {"sigma": 10.5}, RunSettings()) == (20.0, 40.0)  # 19 s -> 20
    assert matched_durations("biped", {}, RunSettings()) == (50.0, 50.0)          # 200 / 4
    assert matched_durations("biped", {"sigma": 2.0}, RunSettings()) == (100.0, 100.0)
    assert matched_durations("quadruped", {}, RunSettings(t_transient=50.0, t_measure=50.0)) == (20.0, 40.0)


def test_springs_echo_by_gait_takes_medians_per_contact_gait():
    """The echo table: per contact gait the median over its cells of each channel's ratio and
    correlation; standing cells, falls and missing values are left out."""
    from gaitshift.analysis.compare import springs_echo_by_gait

    def row(gait, ratio, corr, fell=False):
        return {"gait_contacts": gait, "fell": str(fell), "springs_rms_ratio_psi": ratio, "springs_correlation_psi": corr,
                "springs_rms_ratio_g_x": "", "springs_correlation_g_x": ""}
    rows = [row("trot", 0.2, 0.9), row("trot", 0.4, 0.8), row("trot", 0.9, 0.1), row("stand", 5.0, 0.0),
            row("bound", 1.0, 1.0), row("bound", 9.0, -1.0, fell=True)]
    echo = {e["gait"]: e for e in springs_echo_by_gait(rows)}
    assert list(echo) == ["trot", "bound"]
    assert echo["trot"]["cells"] == 3 and echo["trot"]["rms_ratio"] == {"psi": 0.4}
    assert echo["trot"]["correlation"] == {"psi": 0.8}
    assert echo["bound"]["cells"] == 1 and echo["bound"]["rms_ratio"] == {"psi": 1.0}


def test_a_one_way_compare_reports_the_direction_it_swept(tmp_path):
    """Without both directions (here a grid stepping down) the compare finishes and says so: its
    one sweep is "down" in the tables, the direction it did not sweep prints "—", the overall
    agreement is that sweep's, and the measures that need both directions (agreement each way,
    bands, loops, transitions) are reported, not judged (a crash after the simulations, before
    this)."""
    cfg = CompareConfig(body="quadruped", start=2.0, stop=1.0, step=-1.0, both_directions=False,
                        segment_duration=3.0, slow_duration=3.0, recordings=0, seeds=(0, 1), fresh_starts=0,
                        reduced_settings=RunSettings(t_transient=50.0, t_measure=50.0))
    summary = run_compare(tmp_path, cfg, executor="serial", progress=False, echo=lambda s: None)
    body = read_csv(tmp_path / "embodied" / "sweep.csv")
    assert {r["direction"] for r in body} == {"down"} and len(body) == 2
    assert [float(r["omega"]) for r in body] == [2.0, 1.0]
    report = (tmp_path / "report.md").read_text()
    assert "down only (no return sweep)" in report and "(up only:" not in report
    assert f"**{summary['agreement_contacts']:.2f}**" in report
    seeds = json.loads((tmp_path / "summary.json").read_text())["seeds"]
    assert seeds["0"]["agreement_contacts"]["down"] == summary["agreement_contacts"]
    for k in ("0", "1"):
        assert seeds[k]["agreement_contacts"]["up"] is None  # NaN, stored as null
        rows = {m["measure"]: m for m in seeds[k]["measures"]}
        row = rows["agreement with the reduced model, by contacts"]
        assert row["met"] is None and "up —" in row["measured"]
        for name in ("bands of ≥ 3 points, both directions", "trot↔bound, bound↔pronk loops",
                     "transitions near the reduced ones"):
            assert rows[name]["met"] is None, name
        assert rows["transitions near the reduced ones"]["measured"].startswith("— (a one-way compare")
    line = next(x for x in report.splitlines() if x.startswith("- seed 1: "))
    assert line.startswith("- seed 1: — / ") and "; — / " in line


def test_a_store_of_another_compare_is_refused_before_any_sweep(tmp_path):
    """Every store in the folder is checked before the first sweep: a compare of another body setting
    into a folder whose reduced store it would resume (its points deleted here) is refused before
    that store's points are recomputed or its table rewritten (both happened, then the body's store
    refused)."""
    import os
    cfg = CompareConfig(body="quadruped", start=1.0, stop=1.0, step=1.0, both_directions=False,
                        segment_duration=2.0, slow_duration=2.0, recordings=0, fresh_starts=0,
                        reduced_settings=RunSettings(t_transient=20.0, t_measure=20.0))
    run_compare(tmp_path, cfg, executor="serial", progress=False, echo=lambda s: None)
    for p in (tmp_path / "reduced" / "store" / "points").iterdir():
        p.unlink()
    table = tmp_path / "reduced" / "sweep.csv"
    os.utime(table, (0, 0))
    other = CompareConfig(**{**cfg.__dict__, "overrides": {"sigma": 7.0}})
    with pytest.raises(GaitshiftError, match="embodied/store holds points of a different sweep"):
        run_compare(tmp_path, other, executor="serial", progress=False, echo=lambda s: None)
    assert not any((tmp_path / "reduced" / "store" / "points").iterdir()) and table.stat().st_mtime == 0


def test_a_body_that_diverges_is_reported_as_such(tmp_path, capsys):
    """A body whose simulation diverges at every point (lift servos of 1e9 N/m under explicit
    Euler) is an outcome, not a gait: `run` says it diverged instead of printing a speed of 0, and
    the compare report counts the divergences, names no peak speed (not "nan") and keeps them out
    of the cost-of-transport table."""
    from gaitshift.cli import main
    from gaitshift.models.names import model_path
    text = model_path("biped").read_text()
    stiff = text.replace('integrator="implicitfast"', 'integrator="Euler"', 1).replace(
        'kp="12000" kv="150" ctrlrange="0 0.08"', 'kp="1e9" kv="1e7" ctrlrange="0 0.08"', 1)
    assert stiff.count("1e9") == 1 and "Euler" in stiff
    body = tmp_path / "stiff.xml"
    body.write_text(stiff)
    assert main(["run", "biped", "--model-file", str(body), "--duration", "1", "--out", str(tmp_path / "r"),
                 "--no-progress"]) == 0
    line = capsys.readouterr().out
    assert "diverged within" in line and "v = " not in line
    out = tmp_path / "c"
    assert main(["compare", "biped", "--from", "1", "--to", "2", "--step", "1", "--both-directions",
                 "--duration", "2", "--slow-duration", "2", "--model-file", str(body), "--out", str(out),
                 "--fresh-starts", "1", "--fresh-duration", "1", "--no-progress"]) == 0
    report = (out / "report.md").read_text()
    assert "Body falls: 0. Diverged: 4." in report and "nan" not in report
    assert "the body has no speed: every point fell or diverged" in report
    assert "| diverged |" not in report
    fresh = json.loads((out / "summary.json").read_text())["summary"]["fresh_starts"]
    assert fresh["diverged"] == fresh["starts"] == 2 and fresh["fell"] == 0  # one seed at ω_m 1 and 2
    assert all(r["gaits_contacts"] == {"diverged": 1} for r in fresh["by_omega"])
    assert "- ω_m 1: diverged 1" in report
    # a ramp's diverged segments say so instead of a speed of 0
    assert main(["run", "biped", "--model-file", str(body), "--omega-ramp", "1:1.5:0.5", "--duration", "6",
                 "--out", str(tmp_path / "ramp"), "--no-progress"]) == 0
    assert capsys.readouterr().out.count("DIVERGED") == 1  # the ramp ends at its first diverged segment


def test_fresh_starts_are_counted_where_the_grid_spreads(comparison):
    """Fresh starts at five grid values spread over the grid (two on this two-value grid), each
    seed a start from the home pose: every start is counted, falls and divergences summed, and the
    report names them; the five values on the compare grid are the ones issue 13 names."""
    from gaitshift.experiments.compare import fresh_start_omegas
    from gaitshift.experiments.sweep import grid
    assert fresh_start_omegas(grid(0.2, 5.0, 0.2)) == pytest.approx((0.6, 1.6, 2.6, 3.6, 4.6))
    assert fresh_start_omegas((1.0, 2.0)) == (1.0, 2.0)
    out, summary = comparison
    f = summary["fresh_starts"]
    assert f["starts"] == 4 and f["seeds"] == [0, 1] and f["duration"] == 2.0
    assert [r["omega"] for r in f["by_omega"]] == [1.0, 2.0]
    assert all(sum(r["gaits_contacts"].values()) == r["starts"] == 2 for r in f["by_omega"])
    assert f["fell"] == sum(r["fell"] for r in f["by_omega"])
    report = (out / "report.md").read_text()
    assert f"**{f['fell']} of 4 fell**" in report and "seeds 0–1, 2 s each, at ω_m 1, 2" in report
    stored = json.loads((out / "summary.json").read_text())["summary"]["fresh_starts"]
    assert stored == json.loads(json.dumps(f))

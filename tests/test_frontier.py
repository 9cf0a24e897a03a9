"""tools/frontier.py: one point per compare folder, its numbers those of the folder's tables."""
import csv
import importlib.util
import json
from pathlib import Path

_spec = importlib.util.spec_from_file_location("frontier", Path(__file__).parent.parent / "tools" / "frontier.py")
frontier = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(frontier)


def _compare(folder: Path, overrides: dict, agreements: dict, trots: dict, same: float = 0.9) -> Path:
    """A compare folder as gaitshift compare writes it: summary.json, and each seed's embodied
    sweep.csv (the first seed's in embodied/, the others' in seed<N>/embodied/)."""
    seeds = list(agreements)
    (folder / "embodied").mkdir(parents=True)
    summary = {"config": {"body": "quadruped", "seeds": seeds, "overrides": overrides},
               "seeds": {str(s): {"agreement_contacts": dict(zip(("up", "down"), agreements[s])),
                                 "contacts_match_cpg": {"fraction": same}} for s in seeds}}
    (folder / "summary.json").write_text(json.dumps(summary))
    for i, s in enumerate(seeds):
        sub = folder / ("embodied" if i == 0 else f"seed{s}/embodied")
        sub.mkdir(parents=True, exist_ok=True)
        with (sub / "sweep.csv").open("w", newline="") as f:
            w = csv.DictWriter(f, ["gait_contacts", "fell", "forward_speed_body_lengths_s"])
            w.writeheader()
            for gait, fell, v in trots[s]:
                w.writerow({"gait_contacts": gait, "fell": fell, "forward_speed_body_lengths_s": v})
    return folder


def test_points_are_the_folders_numbers(tmp_path, capsys):
    a = _compare(tmp_path / "a", {"hip_amplitude": 0.25}, {0: (0.8, 0.6), 1: (0.7, 0.9)},
                 {0: [("trot", "False", 0.5), ("bound", "False", 2.0)], 1: [("trot", "False", 0.9), ("trot", "True", 3.0)]})
    b = _compare(tmp_path / "b", {}, {0: (0.84, 0.76)}, {0: [("trot", "False", 0.6)]}, same=0.75)
    out = tmp_path / "f.png"
    assert frontier.main([str(a), str(b), "--out", str(out)]) == 0
    table = capsys.readouterr().out
    # a: mean of 0.8, 0.6, 0.7, 0.9; the fastest standing trot (a bound and a fallen trot do not count)
    assert "| 0.25 | 0.75 (0.60-0.90) | 0.90 | 90 % | 2 |" in table
    # b set nothing: the packaged hip amplitude and sigma label it
    from gaitshift.experiments.episode import EpisodeConfig
    q = EpisodeConfig(model="quadruped")
    assert f"| {q.sigma:g} | {q.hip_amplitude:g} | 0.80 (0.76-0.84) | 0.60 | 75 % | 1 |" in table
    assert out.stat().st_size > 0 and not list(tmp_path.glob(".*tmp*"))


def test_bad_input_is_named(tmp_path, capsys):
    assert frontier.main([str(tmp_path), "--x", "knee", "--out", str(tmp_path / "f.png")]) == 2
    assert "'knee' is not an episode setting" in capsys.readouterr().err
    assert frontier.main([str(tmp_path), "--out", str(tmp_path / "f.png")]) == 2
    assert "has no summary.json; give folders written by gaitshift compare" in capsys.readouterr().err
    assert frontier.main([str(tmp_path), "--out", str(tmp_path / "no" / "f.png")]) == 2

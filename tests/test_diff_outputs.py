"""tools/diff_outputs.py finds the first difference in each kind of output, and only real ones."""
from __future__ import annotations

import importlib.util
import json
from pathlib import Path

import numpy as np

_spec = importlib.util.spec_from_file_location("diff_outputs", Path(__file__).parent.parent / "tools" / "diff_outputs.py")
diff_outputs = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(diff_outputs)

A, B = ("/tmp/a/out",), ("/tmp/b/out",)


def test_json_ignores_versions_clocks_and_each_sides_folder():
    a = {"versions": {"gaitshift": "1"}, "wall_s": 3.0, "out": "/tmp/a/out/x.csv", "m": {"v": [1.0, 2.0]}}
    b = {"versions": {"gaitshift": "2"}, "wall_s": 4.0, "out": "/tmp/b/out/x.csv", "m": {"v": [1.0, 2.0]}}
    assert diff_outputs.diff_json(a, b, "", A, B) is None
    assert diff_outputs.diff_json(a, dict(b, m={"v": [1.0, 2.5]}), "", A, B) == "m.v.1: 2.0 vs 2.5"
    assert diff_outputs.diff_json({"k": 1}, {"k": 1.0}, "", A, B) == "k: 1 vs 1.0"   # not the same file
    assert diff_outputs.diff_json({"k": None}, {}, "", A, B) == "k (only in before)"


def test_csv_names_the_row_and_column(tmp_path):
    (tmp_path / "a.csv").write_text("omega,gait,v\n1.0,trot,0.5\n2.0,bound,0.9\n")
    (tmp_path / "b.csv").write_text("omega,gait,v\n1.0,trot,0.5\n2.0,bound,0.91\n")
    assert diff_outputs.diff_csv(tmp_path / "a.csv", tmp_path / "a.csv", A, B) is None
    assert diff_outputs.diff_csv(tmp_path / "a.csv", tmp_path / "b.csv", A, B) == "row 2 column v: '0.9' vs '0.91'"


def test_npz_compares_bits(tmp_path):
    x = np.array([[0.0, np.nan], [1.0, 2.0]])
    np.savez(tmp_path / "a.npz", theta=x)
    np.savez(tmp_path / "b.npz", theta=x.copy())
    assert diff_outputs.diff_npz(tmp_path / "a.npz", tmp_path / "b.npz") is None  # NaN is NaN
    y = x.copy()
    y[1, 1] = np.nextafter(2.0, 3.0)
    np.savez(tmp_path / "c.npz", theta=y)
    assert diff_outputs.diff_npz(tmp_path / "a.npz", tmp_path / "c.npz").startswith("theta[1, 1]: ")
    np.savez(tmp_path / "d.npz", theta=np.where(x == 0.0, -0.0, x))
    assert diff_outputs.diff_npz(tmp_path / "a.npz", tmp_path / "d.npz").startswith("theta[0, 0]")


def test_trees_list_every_output_once(tmp_path):
    a, b = tmp_path / "a", tmp_path / "b"
    for d in (a, b):
        (d / "run" / "store" / "points").mkdir(parents=True)
        (d / "run" / "store" / "points" / "L0000-P00000.pkl").write_bytes(b"x")
        (d / "run" / "fig.png").write_bytes(b"png")
        (d / "run" / "metrics.json").write_text(json.dumps({"v": 1.0}))
    (b / "run" / "extra.csv").write_text("a\n1\n")
    rows = dict(diff_outputs.compare_trees(a, b, (str(a),), (str(b),)))
    assert rows == {"run/extra.csv": "only in after", "run/metrics.json": None}


def test_every_key_lists_all_differences():
    a, b = {"c": {"x": None, "y": 1.0, "z": "q"}}, {"c": {"x": 2.0, "y": 1.0, "z": "r"}}
    assert diff_outputs.json_differences(a, b, "", A, B) == ["c.x: None vs 2.0", "c.z: 'q' vs 'r'"]

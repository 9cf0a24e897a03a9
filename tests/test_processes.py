"""Processes and leftovers: a killed or interrupted sweep leaves no worker behind, Ctrl-C ends it
within seconds, and a temporary left by a killed writer is removed by the next one."""
from __future__ import annotations

import os
import signal
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import pytest

pytestmark = pytest.mark.skipif(not Path("/proc/self/stat").exists(), reason="reads /proc")


def _stat(pid: int) -> tuple[str, int] | None:
    try:
        text = Path(f"/proc/{pid}/stat").read_text()
    except OSError:
        return None
    fields = text.rsplit(")", 1)[1].split()
    return fields[0], int(fields[1])  # state, ppid


def _children(pid: int) -> list[int]:
    out = []
    for d in os.listdir("/proc"):
        if d.isdigit():
            s = _stat(int(d))
            if s is not None and s[1] == pid:
                out.append(int(d))
    return out


def _alive(pid: int) -> bool:
    s = _stat(pid)
    return s is not None and s[0] != "Z"


def _start_sweep(out: Path) -> subprocess.Popen:
    """An embodied sweep on 2 local workers, long enough to be killed mid-way: 11 x 2 lanes of 20 s,
    about 2 s of work per worker after its start-up (with 3 s points the batched engine finished the
    whole sweep within ~0.15 s of its first saved point, and the test could miss the window)."""
    cmd = [sys.executable, "-m", "gaitshift.cli", "sweep", "embodied-biped", "--from", "1", "--to", "3.5",
           "--step", "0.25", "--both-directions", "--executor", "local", "--workers", "2", "--duration", "20",
           "--out", str(out)]
    return subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, start_new_session=True)


def _wait_for_workers(p: subprocess.Popen, out: Path, timeout: float = 60.0) -> list[int]:
    """The sweep's processes (workers, resource tracker) once the first point is saved."""
    points = out / "store" / "points"
    t0 = time.monotonic()
    while time.monotonic() - t0 < timeout:
        if p.poll() is not None:
            pytest.fail(f"the sweep ended early: {p.returncode} {p.stderr.read()}")
        kids = _children(p.pid)
        # a whole point: a final name (a temporary being written is hidden, and ends in .pkl too)
        if len(kids) >= 3 and points.is_dir() and any(x.suffix == ".pkl" and not x.name.startswith(".")
                                                      for x in points.iterdir()):
            return kids
        time.sleep(0.05)
    p.kill()
    pytest.fail("the sweep's workers did not start")


def _survivors(pids: list[int], within: float) -> list[int]:
    t0 = time.monotonic()
    while time.monotonic() - t0 < within:
        left = [q for q in pids if _alive(q)]
        if not left:
            return []
        time.sleep(0.05)
    return [q for q in pids if _alive(q)]


def _only_whole_points(out: Path) -> None:
    """Under final names only whole points; a worker killed mid-write may leave a hidden
    temporary, which opening the store again (what a resumed sweep does) removes."""
    import json
    import pickle
    from gaitshift.experiments.store import PointStore
    from gaitshift.output.files import is_temporary
    points = out / "store" / "points"
    names = sorted(x.name for x in points.iterdir())
    final = [n for n in names if not n.startswith(".")]
    assert final and all(n.endswith(".pkl") for n in final), names
    assert all(is_temporary(n) for n in names if n.startswith(".")), names
    for n in final:
        assert "row" in pickle.loads((points / n).read_bytes())
    PointStore(out / "store", json.loads((out / "store" / "identity.json").read_text()))
    assert sorted(x.name for x in points.iterdir()) == final


@pytest.mark.parametrize("how", ["kill-9", "sigterm"])
def test_killed_sweep_leaves_no_process(tmp_path, how):
    out = tmp_path / "sweep"
    p = _start_sweep(out)
    kids = _wait_for_workers(p, out)
    os.kill(p.pid, signal.SIGKILL if how == "kill-9" else signal.SIGTERM)
    p.wait(timeout=10)
    left = _survivors(kids, within=5.0)
    for q in left:
        os.kill(q, signal.SIGKILL)
    assert left == [], f"survived the parent's {how}: {left}"
    err = p.stderr.read()
    assert "Traceback" not in err and "leaked" not in err, err
    if how == "sigterm":
        assert p.returncode == 143 and err.strip() == "gaitshift sweep: terminated"
    _only_whole_points(out)


@pytest.mark.parametrize("to", ["group", "parent"])
def test_ctrl_c_ends_everything_within_seconds(tmp_path, to):
    out = tmp_path / "sweep"
    p = _start_sweep(out)
    kids = _wait_for_workers(p, out)
    t0 = time.monotonic()
    if to == "group":
        os.killpg(p.pid, signal.SIGINT)  # what a terminal's Ctrl-C (or `timeout -s INT`) sends
    else:
        os.kill(p.pid, signal.SIGINT)  # the main process alone: it ends its workers
    try:
        p.wait(timeout=10)
    except subprocess.TimeoutExpired:
        p.kill()
        pytest.fail("the sweep hung after SIGINT")
    took = time.monotonic() - t0
    left = _survivors(kids, within=3.0)
    for q in left:
        os.kill(q, signal.SIGKILL)
    err = p.stderr.read()
    assert left == [] and p.returncode == 130 and took < 3.0, (left, p.returncode, took)
    assert err.strip() == "gaitshift sweep: interrupted", err
    _only_whole_points(out)


def test_temporary_of_a_killed_video_is_removed_by_the_next_write(tmp_path):
    # a writer killed with -9 mid-video leaves its hidden .partial.mp4 ...
    script = textwrap.dedent(f"""
        import os, signal
        import numpy as np
        from gaitshift.output.video import VideoWriter
        w = VideoWriter({str(tmp_path / 'v.mp4')!r}, fps=10, width=32, height=32)
        w.write(np.zeros((32, 32, 3), np.uint8))
        os.kill(os.getpid(), signal.SIGKILL)
    """)
    p = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True, timeout=60)
    assert p.returncode == -signal.SIGKILL
    stale = [x for x in tmp_path.iterdir() if ".partial" in x.name]
    assert len(stale) == 1 and stale[0].name.startswith(".v.mp4.")
    # ... which the next writer into that folder removes (its process is gone); a live one's stays
    import numpy as np
    from gaitshift.output.files import atomic_path
    from gaitshift.output.video import VideoWriter
    with atomic_path(tmp_path / "other.json") as mine:
        with VideoWriter(tmp_path / "w.gif", fps=10, width=32, height=32) as w:
            w.write(np.zeros((32, 32, 3), np.uint8))
        assert mine.exists()  # this process is alive: its temporary is not touched
    assert sorted(x.name for x in tmp_path.iterdir()) == ["other.json", "w.gif"]

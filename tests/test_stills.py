"""tools/stills.py: the frames it writes are the video's frames at the given seconds."""
import importlib.util
from pathlib import Path

import imageio.v2 as imageio
import numpy as np
import pytest

_spec = importlib.util.spec_from_file_location("stills", Path(__file__).parent.parent / "tools" / "stills.py")
stills = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(stills)


@pytest.fixture(scope="module")
def video(tmp_path_factory):
    """2 s at 10 fps: frame k is a flat grey of level 12 k (lossy coding keeps flat levels to a few counts)."""
    path = tmp_path_factory.mktemp("v") / "v.mp4"
    with imageio.get_writer(path, fps=10, codec="libx264", macro_block_size=16) as w:
        for k in range(20):
            w.append_data(np.full((64, 64, 3), 12 * k, dtype=np.uint8))
    return str(path)


def test_one_frame_is_written_as_it_is(video, tmp_path):
    out = tmp_path / "still.png"
    assert stills.main([video, "--at", "0.5", "--out", str(out)]) == 0
    frame = imageio.imread(out)
    assert frame.shape == (64, 64, 3)
    assert abs(float(frame.mean()) - 60.0) < 4.0  # frame 5 of 10 fps
    assert not list(tmp_path.glob("*.tmp.png"))


def test_a_labelled_grid_and_bad_times(video, tmp_path, capsys):
    out = tmp_path / "grid.png"
    assert stills.main([video, "--at", "0.2:first", "--at", "1.5:second", "--title", "t", "--out", str(out)]) == 0
    assert imageio.imread(out).shape[1] > 64
    with pytest.raises(SystemExit, match="no frame at 9 s"):
        stills.main([video, "--at", "9", "--out", str(tmp_path / "x.png")])
    with pytest.raises(SystemExit):
        stills.main([video, "--at", "1", "--out", str(tmp_path / "x.jpg")])
    assert "ending in .png" in capsys.readouterr().err
    assert not (tmp_path / "x.png").exists()

"""`gaitshift run` / `render` / embodied `sweep` as a user runs them: outputs, and bad input."""
import json
import subprocess
import sys

import imageio.v3 as iio
import pytest

from gaitshift.cli import main


def test_run_json_then_render_without_simulating(tmp_path):
    out = tmp_path / "run"
    p = subprocess.run([sys.executable, "-m", "gaitshift.cli", "run", "quadruped", "--omega", "1.5",
                        "--duration", "2", "--out", str(out), "--json"], capture_output=True, text=True)
    assert p.returncode == 0, p.stderr
    metrics = json.loads(p.stdout)
    assert {"gait_cpg", "gait_contacts", "forward_speed_m_s", "cost_of_transport", "fell"} <= set(metrics)
    assert sorted(x.name for x in out.iterdir()) == ["config.json", "metrics.json", "trajectory.npz"]
    video = tmp_path / "again.gif"
    assert main(["render", str(out), "--video", str(video), "--fps", "10", "--width", "160",
                 "--height", "120"]) == 0
    frames = iio.imread(video, index=None)
    # 2 s at 10 fps, one frame per 0.1 s of trajectory (Pillow may merge identical frames)
    assert 15 <= frames.shape[0] <= 21 and frames.shape[1:3] == (120, 160)


@pytest.mark.parametrize("args,needle", [
    (["run", "hexapod"], "valid: quadruped, biped"),
    (["run", "quadruped", "--omega", "-1"], "omega"),
    (["run", "quadruped", "--duration", "nan"], "finite"),
    (["run", "quadruped", "--control-period", "0.003"], "whole multiple"),
    (["run", "quadruped", "--model-file", "/nonexistent/body.xml"], "does not exist"),
    (["run", "quadruped", "--video", "x.mp4", "--fps", "0"], "--fps"),
    (["run", "quadruped", "--video", "x.mp4", "--width", "4000", "--height", "3000"], "offwidth"),
    (["run", "quadruped", "--rrd", "x.txt"], "suffix"),
    (["render", "/nonexistent", "--video", "x.mp4"], "not a gaitshift run folder"),
    (["sweep", "embodied-quadruped", "--param", "gamma_x", "--from", "1", "--to", "2", "--step", "1"], "valid"),
    (["run", "quadruped", "--set", "stiffness=3"], "unknown episode setting 'stiffness'"),
    (["sweep", "embodied-biped", "--from", "1", "--to", "2", "--step", "1", "--set", "foo=1"], "unknown episode setting"),
    (["compare", "quadruped", "--from", "1", "--to", "2", "--step", "1", "--set", "foo=1"], "unknown episode setting"),
    (["compare", "quadruped", "--from", "1", "--to", "2", "--step", "1", "--fresh-starts", "-1"], "--fresh-starts"),
    (["compare", "quadruped", "--from", "1", "--to", "2", "--step", "1", "--fresh-duration", "0"], "--fresh-duration"),
    (["compare", "quadruped", "--from", "1", "--to", "2", "--step", "1", "--duration", "1", "--fresh-duration",
      "0.05"], "the fresh starts (--fresh-duration 0.05)"),
])
def test_bad_input_one_line_exit_2_no_output(args, needle, tmp_path, capsys, monkeypatch):
    monkeypatch.chdir(tmp_path)
    argv = args + (["--out", str(tmp_path / "out")] if args[0] in ("run", "sweep", "compare") else [])
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert needle in err and err.count("\n") == 1 and "Traceback" not in err
    assert list(tmp_path.iterdir()) == []  # nothing written, not even the --out folder


def test_malformed_mjcf_gives_mujocos_message_on_one_line(tmp_path, capsys):
    bad = tmp_path / "bad.xml"
    bad.write_text("<mujoco><worldbody><geom type='sphere'/></worldbody>")
    assert main(["run", "quadruped", "--model-file", str(bad), "--out", str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err
    assert "XML" in err and err.count("\n") == 1


def test_modes_reports_the_body_beside_the_springs(capsys):
    assert main(["modes", "quadruped", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    # the body and the settings measured, and the versions, go with the numbers
    assert out["versions"]["mujoco"] and out["model_file"] is None and len(out["body_sha256"]) == 64
    assert out["settings"]["sigma"] == out["sigma"]
    modes = {m["mode"]: m for m in out["modes"]}
    assert set(modes) == {"roll", "pitch", "twist"}
    # the roll mode is the body's, 18.3 rad/s, read in model units through sigma; it sits near the
    # lateral spring's sqrt k = 2: 2.31 model units at the packaged sigma 7.913 (2.26 at 8.1, 2.12 at
    # 8.61; a lower sigma reads it higher), within 20 %, which holds for any sigma from 7.65 to 11, the
    # fits' (7.9-8.2 since 12.20) among them: sigma is fitted for the gait map, not for this mode, and
    # the roll read-out passes through the trunk filter, which supplies the spring's lag
    # (docs/embodied.md 12.10); damped (zeta 0.55); pitch, the reduced model's stiffest spring
    # (k_y = 16), is the body's stiffer mode too.
    assert modes["roll"]["omega_n_model"] == pytest.approx(modes["roll"]["omega_n_rad_s"] / out["sigma"], rel=1e-9)
    assert modes["roll"]["omega_n_model"] == pytest.approx(2.0, rel=0.2)
    assert 0.3 < modes["roll"]["zeta"] < 1.0
    assert modes["roll"]["fit_residual"] < 0.2
    assert modes["pitch"]["omega_n_model"] > 1.2 * modes["roll"]["omega_n_model"]
    # the pitch tendon, stiff in the bound's pattern, pushes its lifts back (the algebra: test_embodied)
    assert modes["pitch"]["lift_transmission"] < modes["roll"]["lift_transmission"] < modes["twist"]["lift_transmission"]
    # the gains calibrated on the packaged body are its defaults, stored to 3 decimals (half a unit
    # of the last one); the biped has Eq. (3)-(4)'s roll gain only (stored to 2 decimals)
    for body, tol in (("quadruped", 5e-4), ("biped", 5e-3)):
        if body == "biped":
            assert main(["modes", "biped", "--json"]) == 0
            out = json.loads(capsys.readouterr().out)
        gains = out["gains"]
        want = {"gain_roll", "gain_pitch", "gain_twist"} if body == "quadruped" else {"gain_roll"}
        assert set(gains["calibrated"]) == set(gains["config"]) == want
        for name, value in gains["calibrated"].items():
            assert value == pytest.approx(gains["config"][name], abs=tol), (body, name)


def test_modes_linearity_prints_the_static_response(capsys):
    """`modes --linearity` adds each calibration pattern held at 0.1-1.0 H; its rows at the
    calibration's lift are the gains it calibrates (to the 6 digits they are printed with)."""
    from gaitshift.experiments.calibration import CALIBRATION_LIFT, LINEARITY_LIFTS
    assert main(["modes", "quadruped", "--linearity", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    rows = out["static_response"]
    assert [(r["mode"], r["lift"]) for r in rows] == [(m, a) for m in ("roll", "pitch", "twist") for a in LINEARITY_LIFTS]
    at = {r["mode"]: r for r in rows if r["lift"] == CALIBRATION_LIFT}
    for mode in ("roll", "pitch", "twist"):
        assert at[mode]["gain"] == pytest.approx(out["gains"]["calibrated"][f"gain_{mode}"], rel=5e-6)
        assert at[mode]["feet_down"] == 4
    assert main(["modes", "quadruped"]) == 0
    assert "static response" not in capsys.readouterr().out


def test_modes_calibrates_the_gains_of_a_body_of_your_own(tmp_path, capsys):
    """`modes --model-file` gives the gains run / compare need for that body: those of
    calibrate_gains on it with the config's H, feed-forward and reflex (--set, here not the
    defaults), and a --set line that make_config reads back to exactly the values reported (6
    significant digits of the calibration: 5e-6 relative)."""
    import mujoco

    from gaitshift.experiments.calibration import calibrate_gains
    from gaitshift.experiments.episode import make_config, parse_settings
    from gaitshift.models.names import SPECS, model_path
    xml = model_path("quadruped").read_text()
    old = 'name="susp_pitch" stiffness="720"'
    assert xml.count(old) == 1
    body = tmp_path / "stiffer_pitch.xml"
    body.write_text(xml.replace(old, 'name="susp_pitch" stiffness="1500"'))
    assert main(["modes", "quadruped", "--model-file", str(body), "--set", "lift_feedforward=0",
                 "--set", "lift_height=0.06", "--json"]) == 0
    gains = json.loads(capsys.readouterr().out)["gains"]
    want = calibrate_gains(mujoco.MjModel.from_xml_path(str(body)), SPECS["quadruped"],
                           lift_height=0.06, lift_feedforward=0.0, pitch_reflex=0.0)
    got = gains["calibrated"]
    assert (got["gain_roll"], got["gain_pitch"], got["gain_twist"]) == pytest.approx(
        (want.k_roll, want.k_pitch, want.k_twist), rel=5e-6)
    # a stiffer pitch tendon turns the trunk less per lift: a larger pitch gain than the packaged one
    assert abs(got["gain_pitch"]) > 1.2 * abs(gains["config"]["gain_pitch"])
    words = gains["set"].split()
    cfg = make_config(**parse_settings(dict(w.split("=") for w in words[1::2])))
    assert (cfg.gain_roll, cfg.gain_pitch, cfg.gain_twist) == (got["gain_roll"], got["gain_pitch"], got["gain_twist"])


def test_config_json_loads_back_bit_for_bit(tmp_path, capsys):
    """`run --config runs/x/config.json` reproduces run x exactly (issue 8); options given beside it
    override it; a config of another body is refused before anything is written."""
    import numpy as np
    first, again, other = tmp_path / "x", tmp_path / "y", tmp_path / "z"
    assert main(["run", "quadruped", "--omega", "2", "--duration", "2", "--seed", "3", "--out", str(first),
                 "--set", "sigma=11", "--set", "trunk_filter=false", "--no-progress"]) == 0
    assert main(["run", "quadruped", "--config", str(first / "config.json"), "--out", str(again), "--no-progress"]) == 0
    a, b = (json.loads((d / "metrics.json").read_text()) for d in (first, again))
    assert a == b
    ta, tb = np.load(first / "trajectory.npz"), np.load(again / "trajectory.npz")
    assert all(np.array_equal(ta[k], tb[k]) for k in ta.files)
    assert main(["run", "quadruped", "--config", str(first / "config.json"), "--omega", "1", "--out", str(other),
                 "--no-progress"]) == 0
    z = json.loads((other / "config.json").read_text())["config"]
    assert z["omega"] == 1.0 and z["sigma"] == 11.0 and z["seed"] == 3
    capsys.readouterr()
    assert main(["run", "biped", "--config", str(first / "config.json"), "--out", str(tmp_path / "b")]) == 2
    assert "is a quadruped config" in capsys.readouterr().err
    assert not (tmp_path / "b").exists()


def test_a_relative_model_file_is_found_from_another_folder(tmp_path, capsys, monkeypatch):
    """A config.json keeps --model-file as typed (relative to where the run started); `run --config`
    and `render` started elsewhere find that file by its sha256 under the config's folders, and a
    body edited since is rendered with a note."""
    import shutil
    from gaitshift.models.names import model_path
    (tmp_path / "xml").mkdir()
    shutil.copy(model_path("biped"), tmp_path / "xml" / "b.xml")
    monkeypatch.chdir(tmp_path)
    assert main(["run", "biped", "--model-file", "xml/b.xml", "--duration", "1", "--out", "runs/x",
                 "--no-progress"]) == 0
    assert json.loads((tmp_path / "runs/x/config.json").read_text())["config"]["model_file"] == "xml/b.xml"
    (tmp_path / "elsewhere").mkdir()
    monkeypatch.chdir(tmp_path / "elsewhere")
    assert main(["run", "biped", "--config", "../runs/x/config.json", "--out", "y", "--no-progress"]) == 0
    a, b = (json.loads(p.read_text()) for p in (tmp_path / "runs/x/metrics.json", tmp_path / "elsewhere/y/metrics.json"))
    assert a == b
    capsys.readouterr()
    assert main(["render", "../runs/x", "--video", "v.gif", "--fps", "5", "--width", "160", "--height", "120"]) == 0
    assert (tmp_path / "elsewhere/v.gif").is_file() and "note:" not in capsys.readouterr().err
    xml = tmp_path / "xml" / "b.xml"
    xml.write_text(xml.read_text().replace("<mujoco", "<!-- edited -->\n<mujoco", 1))
    # edited since: found all the same from elsewhere, rendered with a note
    assert main(["render", "../runs/x", "--video", "w.gif", "--fps", "5", "--width", "160", "--height", "120"]) == 0
    assert "ran on another version of" in capsys.readouterr().err
    # a refused render prints its one line, not the note first
    assert main(["render", "../runs/x", "--video", "w.avi"]) == 2
    assert capsys.readouterr().err.count("\n") == 1
    monkeypatch.chdir(tmp_path)
    assert main(["render", "runs/x", "--video", "w.gif", "--fps", "5", "--width", "160", "--height", "120"]) == 0
    assert "ran on another version of xml/b.xml" in capsys.readouterr().err


def test_force_says_which_files_of_the_folder_it_leaves(tmp_path, capsys):
    """run --force replaces the run's own files and names the others it leaves (an earlier run's
    video), so a stale video is not taken for the new run's."""
    out = tmp_path / "x"
    assert main(["run", "biped", "--duration", "1", "--out", str(out), "--video", str(out / "v.gif"),
                 "--width", "160", "--height", "120", "--no-progress"]) == 0
    capsys.readouterr()
    # refused (a video suffix it cannot write): one line, no note before it
    assert main(["run", "quadruped", "--duration", "1", "--out", str(out), "--force", "--video", "v.avi"]) == 2
    assert capsys.readouterr().err.count("\n") == 1
    assert main(["run", "quadruped", "--duration", "1", "--out", str(out), "--force", "--no-progress"]) == 0
    err = capsys.readouterr().err
    assert "leaves v.gif untouched" in err
    assert json.loads((out / "config.json").read_text())["config"]["model"] == "quadruped"


def test_a_ramp_is_checked_at_its_own_omegas_and_is_another_run(tmp_path, capsys):
    """A ramp's episode is checked and recorded at its own omega_m, not at --omega's unused default
    1.5 (whose phase advance per 0.06 s update, 1.66 rad, passes the 1.5 rad limit where every
    segment of 0.2:0.6:0.2 stays under it); a ramp into a one-omega run's folder is another run,
    refused without --force."""
    ramp = tmp_path / "ramp"
    assert main(["run", "quadruped", "--omega-ramp", "0.2:0.6:0.2", "--control-period", "0.06", "--duration", "10",
                 "--out", str(ramp), "--no-progress"]) == 0
    stored = json.loads((ramp / "config.json").read_text())
    assert stored["config"]["omega"] == 0.2 and stored["omega_ramp"] == [0.2, 0.4, 0.6, 0.4, 0.2]
    # its own command again into its folder is the same run
    assert main(["run", "quadruped", "--omega-ramp", "0.2:0.6:0.2", "--control-period", "0.06", "--duration", "10",
                 "--out", str(ramp), "--no-progress"]) == 0
    one = tmp_path / "one"
    assert main(["run", "quadruped", "--duration", "2", "--out", str(one), "--no-progress"]) == 0
    before = (one / "metrics.json").read_bytes()
    capsys.readouterr()
    assert main(["run", "quadruped", "--omega-ramp", "1:1.5:0.5", "--duration", "6", "--out", str(one)]) == 2
    assert "omega_ramp" in capsys.readouterr().err and (one / "metrics.json").read_bytes() == before


def test_a_diverging_run_writes_nothing_outside_its_folder(tmp_path, monkeypatch):
    """MuJoCo's own warning handler appends to MUJOCO_LOG.TXT in the working folder; loading a body
    replaces it, and the episode counts the warnings in its metrics (a lift servo of kp 1e8 on a 2 ms
    step diverges within a few steps)."""
    from gaitshift.models.names import model_path
    body = tmp_path / "stiff.xml"
    body.write_text(model_path("quadruped").read_text().replace('<position kp="1372"', '<position kp="1e8"', 1))
    monkeypatch.chdir(tmp_path)
    assert main(["run", "quadruped", "--duration", "1", "--out", "o", "--model-file", str(body),
                 "--set", "lift_feedforward=0", "--no-progress"]) == 0
    m = json.loads((tmp_path / "o" / "metrics.json").read_text())
    assert m["diverged"] and m["mujoco_warnings"].get("mjWARN_BADQACC", 0) >= 1
    assert sorted(p.name for p in tmp_path.iterdir()) == ["o", "stiff.xml"]


def test_video_options_without_a_video_are_refused(tmp_path, capsys):
    """--fps, --width, --camera ... shape only the video: given without --video (a saved run
    rendered to a recording only) they would be ignored, so they are refused in one line."""
    out = tmp_path / "run"
    assert main(["run", "quadruped", "--duration", "0.5", "--out", str(out), "--no-progress"]) == 0
    capsys.readouterr()
    assert main(["render", str(out), "--rrd", str(tmp_path / "r.rrd"), "--fps", "10"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "--fps applies to --video" in err and not (tmp_path / "r.rrd").exists()

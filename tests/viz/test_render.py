"""ftqp render (ftqp.viz.render): offscreen MuJoCo frames of a run folder, headless (EGL)."""

from __future__ import annotations

import json
import math
import os
import shutil
import subprocess
import sys

import mujoco
import numpy as np
import pytest

from ftqp.cli.main import main
from ftqp.errors import InputError
from ftqp.experiment.run import run
from ftqp.viz import render as R
from ftqp.viz.render import RenderError, iter_frames, render_run
from tests.conftest import ROOT

W, H = 96, 72


@pytest.fixture(scope="module")
def runs(tmp_path_factory):
    """Two short fig5 runs (0.1 s and 0.2 s) and a copy of the first with a failure of q2 at 0.05 s."""
    base = tmp_path_factory.mktemp("render")
    short, longer = base / "short", base / "long"
    run(ROOT / "configs" / "fig5.yaml", short, horizon=0.1, progress=False, plots=False)
    run(ROOT / "configs" / "fig5.yaml", longer, horizon=0.2, progress=False, plots=False)
    failed = base / "failed"
    shutil.copytree(short, failed)
    s = json.loads((failed / "summary.json").read_text())
    s["failures"] = [{"joint": "q2", "at": 0.05, "mode": "free_swinging"}]
    s["controller"]["type"] = "minimum_norm"
    (failed / "summary.json").write_text(json.dumps(s))
    return {"short": short, "long": longer, "failed": failed, "base": base}


def _red(img: np.ndarray) -> int:
    """Red pixels above the time-stamp band (which is red after a failure too)."""
    top = img[: img.shape[0] - img.shape[0] // 14 - 10].astype(int)
    return int(np.sum((top[..., 0] > 150) & (top[..., 1] < 70) & (top[..., 2] < 70)))


def test_frames_are_not_blank_and_count_is_real_time(runs, tmp_path):
    out = tmp_path / "a.gif"
    res = render_run(runs["short"], out, fps=20, width=W, height=H)
    frames = list(iter_frames(out))
    t_end = json.loads((runs["short"] / "summary.json").read_text())["t_end"]
    assert res.frames == len(frames) == math.floor(t_end * 20 + 1e-9) + 1 == 3
    img = frames[0]
    assert img.shape == (H, W, 3)
    assert img.std() > 10.0
    # the background is light; the links and joint balls are dark: many pixels far from it
    colours, counts = np.unique(img.reshape(-1, 3), axis=0, return_counts=True)
    background = colours[np.argmax(counts)]
    assert background.min() > 150
    dark = np.sum(img.max(axis=2) < 110)
    assert dark > 0.005 * W * H
    assert _red(img) == 0  # no failure in this run: nothing red


def test_robot_pixels_come_from_the_robot(runs):
    """The same frame with the robot's geoms and joint balls hidden loses its dark pixels."""
    rd = R.load_run(runs["short"])
    p = R._Panel(rd, W, H, None)
    try:
        with_robot = p.frame(0).copy()
        p.m.geom_rgba[:, 3] = 0.0
        p.thick = 0.0  # the joint balls (scene geoms) with no size
        hidden = p.frame(0).copy()
    finally:
        p.close()
    dark = lambda img: int(np.sum(img.max(axis=2) < 110))  # noqa: E731
    assert dark(with_robot) > dark(hidden) + 0.003 * W * H


def test_beside_doubles_width_pads_shorter_and_titles(runs, tmp_path):
    out = tmp_path / "b.gif"
    res = render_run(runs["short"], out, beside=runs["long"], fps=20, width=W, height=H)
    frames = list(iter_frames(out))
    assert res.width == 2 * W and frames[0].shape == (H, 2 * W, 3)
    assert len(frames) == 5  # the longer run: 0.2 s at 20 fps
    left = [f[:, :W].astype(int) for f in frames]
    # the 0.1 s run holds its last frame while the 0.2 s one goes on
    assert np.abs(left[3] - left[4]).mean() < 3.0
    assert np.abs(left[2] - left[3]).mean() < 3.0
    # a title on each panel: dark text pixels in the top band of both halves
    for half in (frames[0][:, :W], frames[0][:, W:]):
        assert np.sum(half[: H // 6].max(axis=2) < 80) > 5


def test_failed_joint_is_red_from_the_failure_on(runs, tmp_path):
    out = tmp_path / "f.gif"
    render_run(runs["failed"], out, fps=40, width=W, height=H)
    frames = list(iter_frames(out))
    times = np.arange(len(frames)) / 40.0
    before = [_red(f) for f, t in zip(frames, times) if t < 0.05 - 1e-9]
    after = [_red(f) for f, t in zip(frames, times) if t >= 0.05 + 1e-9]
    assert before and after
    assert max(before) == 0
    assert min(after) > 0.002 * W * H


def test_fresh_process_without_mujoco_gl(runs, tmp_path):
    """MUJOCO_GL unset and mujoco imported before ftqp.viz.render: EGL is still used."""
    out = tmp_path / "fresh.gif"
    env = {k: v for k, v in os.environ.items() if k not in ("MUJOCO_GL", "PYOPENGL_PLATFORM")}
    env["PYTHONPATH"] = str(ROOT) + os.pathsep + env.get("PYTHONPATH", "")
    code = (
        "import mujoco, ftqp, sys\n"
        "from ftqp.viz.render import render_run\n"
        f"r = render_run({str(runs['short'])!r}, {str(out)!r}, width=48, height=36, max_frames=1)\n"
        "print(r.frames)\n"
    )
    done = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, done.stderr
    assert done.stdout.strip() == "1"
    assert next(iter_frames(out)).std() > 10.0


def test_qpos_columns_map_by_name_or_order(tmp_path):
    """A q_<qpos name> column per qpos entry (nq != nv): by name, else in order when there are nq."""
    m = mujoco.MjModel.from_xml_string(
        "<mujoco><worldbody><body name='b'><freejoint name='root'/><geom size='.1'/>"
        "<body pos='0 0 .3'><joint name='h' axis='0 1 0'/><geom size='.1'/></body></body></worldbody></mujoco>"
    )
    assert (m.nq, m.nv) == (8, 7)
    f = tmp_path / "trajectory.csv"
    names = [f"root_{k}" for k in range(7)] + ["h"]
    # columns out of qpos order: the hinge first
    f.write_text("t,q_h," + ",".join(f"q_{n}" for n in names[:7]) + ",qd_h\n0,0.5,1,2,3,1,0,0,0,9\n")
    _, q = R._read_trajectory(f, m)
    np.testing.assert_array_equal(q[0], [1, 2, 3, 1, 0, 0, 0, 0.5])
    f.write_text("t," + ",".join(f"q_x{k}" for k in range(8)) + "\n0,1,2,3,1,0,0,0,0.25\n")
    np.testing.assert_array_equal(R._read_trajectory(f, m)[1][0], [1, 2, 3, 1, 0, 0, 0, 0.25])
    f.write_text("t,q_h,q_nope\n0,1,2\n")
    with pytest.raises(InputError, match="q_nope"):
        R._read_trajectory(f, m)


def test_bad_inputs(runs, tmp_path):
    with pytest.raises(InputError, match="does not exist"):
        render_run(tmp_path / "missing", tmp_path / "x.gif")
    empty = tmp_path / "empty"
    empty.mkdir()
    with pytest.raises(InputError, match=r"not a run folder: no summary\.json and no trajectory\.csv"):
        render_run(empty, tmp_path / "x.gif")
    with pytest.raises(InputError, match=r"unknown camera 'top'.*cameras: default"):
        render_run(runs["short"], tmp_path / "x.gif", camera="top", max_frames=1)
    blocker = tmp_path / "file.txt"
    blocker.write_text("")
    with pytest.raises(InputError, match="cannot write it"):
        render_run(runs["short"], blocker / "x.gif", max_frames=1)
    with pytest.raises(InputError, match="does not exist"):
        render_run(runs["short"], tmp_path / "nowhere" / "x.gif", max_frames=1)
    with pytest.raises(InputError, match=r"\.gif or \.mp4"):
        render_run(runs["short"], tmp_path / "x.png", max_frames=1)
    with pytest.raises(InputError, match="--width"):
        render_run(runs["short"], tmp_path / "x.gif", width=4)
    assert not list(tmp_path.glob("x.*"))
    # a failed render leaves an existing movie alone and no partial file behind
    keep = tmp_path / "keep.gif"
    keep.write_bytes(b"old")
    with pytest.raises(InputError, match="unknown camera"):
        render_run(runs["short"], keep, camera="nope", max_frames=1)
    assert keep.read_bytes() == b"old"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["empty", "file.txt", "keep.gif"]


ARM_WITH_CAMERA = """<mujoco model="cam3"><option gravity="0 -9.81 0"/><worldbody>
  <camera name="close" pos="2 -1.9 1.5" xyaxes="1 0 0 0 1 0"/>
  <body name="l1"><joint name="q1" axis="0 0 1"/><geom type="capsule" fromto="0 0 0 1 0 0" size=".05" mass="1"/>
  <body name="l2" pos="1 0 0"><joint name="q2" axis="0 0 1"/><geom type="capsule" fromto="0 0 0 1 0 0" size=".05" mass="1"/>
  <body name="l3" pos="1 0 0"><joint name="q3" axis="0 0 1"/><geom type="capsule" fromto="0 0 0 1 0 0" size=".05" mass="1"/>
  <site name="ee" pos="1 0 0"/></body></body></body></worldbody></mujoco>"""


def test_named_camera(tmp_path):
    """--camera NAME renders from the model's camera (here close to the path's start), not the default."""
    (tmp_path / "arm.xml").write_text(ARM_WITH_CAMERA)
    (tmp_path / "cfg.yaml").write_text(
        f"name: cam\nrobot: arm.xml\ntask: {ROOT / 'tasks' / 'horizontal_line.yaml'}\ndt: 0.01\n"
        "initial: {q: [-0.37, -0.95, 0.71]}\nmeasure: {kind: torque, weights: normalized}\n"
        "controller: {type: qp, gain: 1.0, solver: daqp, rate_cap: none}\n"
    )
    run(tmp_path / "cfg.yaml", tmp_path / "run", horizon=0.05, progress=False, plots=False)
    render_run(tmp_path / "run", tmp_path / "d.gif", width=W, height=H, max_frames=1)
    render_run(tmp_path / "run", tmp_path / "c.gif", camera="close", width=W, height=H, max_frames=1)
    default, close = next(iter_frames(tmp_path / "d.gif")), next(iter_frames(tmp_path / "c.gif"))
    assert np.abs(default.astype(int) - close.astype(int)).mean() > 10.0
    with pytest.raises(InputError, match="cameras: default, close"):
        render_run(tmp_path / "run", tmp_path / "e.gif", camera="far", max_frames=1)


def test_mp4_without_imageio_is_a_clear_error(runs, tmp_path, monkeypatch):
    monkeypatch.setitem(sys.modules, "imageio", None)
    monkeypatch.setitem(sys.modules, "imageio.v2", None)
    with pytest.raises(RenderError, match=r"imageio-ffmpeg.*ftqp\[render\]"):
        render_run(runs["short"], tmp_path / "x.mp4", max_frames=1)
    assert not (tmp_path / "x.mp4").exists()


def test_cli_render(runs, tmp_path, capsys):
    out = tmp_path / "cli.gif"
    args = ["render", str(runs["short"]), "--out", str(out), "--width", "64", "--height", "48", "--fps", "20"]
    assert main([*args, "--beside", str(runs["failed"]), "--no-progress"]) == 0
    assert f"{out}: 3 frames, 128×48" in capsys.readouterr().out
    assert next(iter_frames(out)).shape == (48, 128, 3)
    assert main(["render", str(tmp_path / "missing")]) == 2
    assert "run folder" in capsys.readouterr().err
    assert main(["render", str(runs["short"]), "--camera", "nope", "--out", str(tmp_path / "y.gif")]) == 2
    assert "cameras: default" in capsys.readouterr().err

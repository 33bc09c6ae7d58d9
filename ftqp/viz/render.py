"""Offscreen MuJoCo rendering of a run folder written by ``ftqp run`` (``ftqp render``).

A run folder holds ``summary.json`` (``config``, ``joint_names``, ``controller``, and for a failure
run ``failures``: ``[{joint, at, ...}]``) and ``trajectory.csv`` (``t``, ``q_<name>``…). The robot is
loaded from the run's config and posed row by row; the scene adds a floor (perpendicular to
gravity), a light, the task's end-effector path (small spheres), the path the end effector has
traced so far (a line), and from a failure's time on the failed joint's body is drawn red.

The default camera frames everything the run visits: it looks across the plane of motion of a
planar arm (up against gravity), and at an oblique angle otherwise. Frames are taken every
``1/fps`` s of run time (real-time playback) and streamed to the writer one at a time, so memory
does not grow with the length of the run. GIF is written with Pillow; MP4 needs ``imageio`` and
``imageio-ffmpeg`` (``pip install 'ftqp[render]'``).

Headless: ``MUJOCO_GL=egl`` is used when ``MUJOCO_GL`` is unset (osmesa and glfw need libraries or a
display these machines lack), also when mujoco was imported before this module.
"""

from __future__ import annotations

import csv
import itertools
import json
import math
import os
import sys
import warnings
from collections.abc import Callable, Iterator
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ftqp.errors import FtqpError, InputError

__all__ = ["RenderError", "RenderResult", "RunData", "load_run", "render_run"]

#: default frame size (pixels) and playback rate (frames per second of run time)
DEFAULT_WIDTH, DEFAULT_HEIGHT, DEFAULT_FPS = 320, 240, 30.0
#: the largest number of task-path spheres and traced-path segments drawn per frame
MAX_PATH_MARKS, MAX_TRACE_SEGMENTS = 120, 400
FAILED_RGBA = (0.9, 0.1, 0.1, 1.0)
BACKGROUND = (255, 255, 255)


class RenderError(FtqpError, RuntimeError):
    """Rendering is impossible here (no OpenGL context, no video writer)."""


@dataclass
class RunData:
    """A run folder read back: its summary, robot, and the joint positions of every row."""

    path: Path
    summary: dict
    robot: object  # ftqp.model.robot.Robot
    t: np.ndarray  #: (N,) s
    qpos: np.ndarray  #: (N, model.nq), rows of the model's qpos (columns not in the CSV keep qpos0)
    title: str
    failures: list[dict] = field(default_factory=list)
    path_points: np.ndarray | None = None  #: (K, 3) the task's desired end-effector positions


@dataclass(frozen=True)
class RenderResult:
    out: Path
    frames: int
    width: int  #: of the whole frame (twice the panel width with ``beside``)
    height: int
    fps: float


# --------------------------------------------------------------------------------------------- input


def load_run(run_dir: str | Path) -> RunData:
    """Read a run folder (see the module docstring); InputError names what is missing."""
    from ftqp.experiment.build.robot import load_config_robot
    from ftqp.experiment.config import load_config

    run_dir = Path(run_dir)
    if not run_dir.exists():
        raise InputError(f"run folder {run_dir} does not exist")
    if not run_dir.is_dir():
        raise InputError(f"{run_dir} is not a folder (give a run folder written by ftqp run)")
    summary_path, csv_path = run_dir / "summary.json", run_dir / "trajectory.csv"
    missing = [p.name for p in (summary_path, csv_path) if not p.exists()]
    if missing:
        raise InputError(f"{run_dir} is not a run folder: no {' and no '.join(missing)} (make one with ftqp run)")
    try:
        summary = json.loads(summary_path.read_text())
    except (OSError, ValueError) as exc:
        raise InputError(f"{summary_path}: cannot read it as JSON ({exc})") from None
    if not isinstance(summary, dict) or not summary.get("config"):
        raise InputError(f"{summary_path} has no 'config' (not a summary written by ftqp run)")
    cfg = load_config(summary["config"])
    robot = load_config_robot(cfg)
    t, qpos = _read_trajectory(csv_path, robot.model)
    ctrl = summary.get("controller") or {}
    kind, name = ctrl.get("type"), summary.get("name") or run_dir.name
    title = f"{name}: {kind}" if kind else str(name)
    failures = [f for f in (summary.get("failures") or []) if isinstance(f, dict) and "joint" in f]
    return RunData(run_dir, summary, robot, t, qpos, title, failures, _task_path(cfg, t))


def _qpos_names(m) -> list[str]:
    """A name for every qpos entry: a hinge or slide joint's name; ``<joint>_<k>`` for the entries
    of a free or ball joint (also matched by the entry's joint name alone when it has one)."""
    import mujoco

    names = [""] * m.nq
    for j in range(m.njnt):
        jname = mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_JOINT, j) or f"joint{j}"
        adr = int(m.jnt_qposadr[j])
        width = {int(mujoco.mjtJoint.mjJNT_FREE): 7, int(mujoco.mjtJoint.mjJNT_BALL): 4}.get(int(m.jnt_type[j]), 1)
        for k in range(width):
            names[adr + k] = jname if width == 1 else f"{jname}_{k}"
    return names


def _read_trajectory(csv_path: Path, m) -> tuple[np.ndarray, np.ndarray]:
    """t and qpos rows of trajectory.csv. Its ``q_<name>`` columns are read in order and mapped by
    name onto the model's qpos; when some name is not in the model but there are exactly nq of them,
    they are taken in qpos order."""
    try:
        with csv_path.open(newline="") as fh:
            reader = csv.reader(fh)
            header = next(reader, None)
            if header is None or "t" not in header:
                raise InputError(f"{csv_path} has no 't' column (not a trajectory written by ftqp run)")
            qcols = [(k, h[2:]) for k, h in enumerate(header) if h.startswith("q_")]
            if not qcols:
                raise InputError(f"{csv_path} has no q_<joint> columns")
            names = _qpos_names(m)
            index = {n: i for i, n in enumerate(names)}
            if all(n in index for _, n in qcols):
                target = [index[n] for _, n in qcols]
            elif len(qcols) == m.nq:
                target = list(range(m.nq))
            else:
                unknown = [n for _, n in qcols if n not in index]
                raise InputError(
                    f"{csv_path}: columns {', '.join('q_' + n for n in unknown)} name no joint of the "
                    f"robot (its qpos: {', '.join(names)})"
                )
            it = header.index("t")
            ts, rows = [], []
            base = np.array(m.qpos0, dtype=float)
            src = [k for k, _ in qcols]
            for line in reader:
                if not line:
                    continue
                ts.append(float(line[it]))
                row = base.copy()
                row[target] = [float(line[k]) for k in src]
                rows.append(row)
    except (OSError, ValueError, IndexError) as exc:
        raise InputError(f"{csv_path}: cannot read the trajectory ({exc})") from None
    if not rows:
        raise InputError(f"{csv_path} has no rows")
    return np.array(ts), np.array(rows)


def _task_path(cfg, t: np.ndarray) -> np.ndarray | None:
    """The task's desired positions at up to MAX_PATH_MARKS times of the run (None without one)."""
    from ftqp.trajectory.paths import path_from_spec

    paths = [it.path for it in cfg.tasks if it.type == "frame" and it.hard and it.path is not None]
    if len(paths) != 1:  # a config without a single path task (e.g. several tasks): no path drawn
        return None
    path = path_from_spec(paths[0])
    times = np.linspace(float(t[0]), float(t[-1]), min(MAX_PATH_MARKS, len(t)))
    return np.array([path.sample(s)[0] for s in times])


# --------------------------------------------------------------------------------------------- GL


def _ensure_gl() -> None:
    """Use EGL when MUJOCO_GL is unset, also when mujoco was already imported (it picks its GL
    backend at import time: glfw by default, which needs a display)."""
    if os.environ.get("MUJOCO_GL"):
        return
    os.environ["MUJOCO_GL"] = "egl"
    os.environ.setdefault("PYOPENGL_PLATFORM", "egl")
    if sys.platform.startswith("linux"):
        try:
            from mujoco.egl import GLContext
            from mujoco.rendering.classic import gl_context
        except ImportError as exc:
            raise RenderError(
                f"no EGL for offscreen rendering ({exc}); set MUJOCO_GL to a backend that works"
            ) from None
        gl_context.GLContext = GLContext


def _renderer(model, height: int, width: int):
    import mujoco

    _ensure_gl()
    model.vis.global_.offwidth = max(int(model.vis.global_.offwidth), width)
    model.vis.global_.offheight = max(int(model.vis.global_.offheight), height)
    try:
        return mujoco.Renderer(model, height=height, width=width)
    except Exception as exc:  # GL errors come as several types
        raise RenderError(
            f"cannot open an offscreen OpenGL context (MUJOCO_GL={os.environ.get('MUJOCO_GL')}): {exc}"
        ) from None


# --------------------------------------------------------------------------------------------- scene


class _Panel:
    """One run drawn into frames of height × width."""

    def __init__(self, run: RunData, width: int, height: int, camera: str | None):
        import copy

        import mujoco

        self.run = run
        m = copy.deepcopy(run.robot.model)
        m.vis.headlight.ambient[:] = 0.35
        m.vis.headlight.diffuse[:] = 0.45
        m.vis.headlight.specular[:] = 0.1
        self.m, self.d = m, mujoco.MjData(m)
        cams = [mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_CAMERA, c) or f"#{c}" for c in range(m.ncam)]
        self.cam_id = -1
        if camera not in (None, "", "default"):
            if camera not in cams:
                raise InputError(
                    f"unknown camera '{camera}' for robot '{run.robot.name}'; cameras: " + ", ".join(["default", *cams])
                )
            self.cam_id = cams.index(camera)
        g = np.array(m.opt.gravity, dtype=float)
        self.up = -g / np.linalg.norm(g) if np.linalg.norm(g) > 0 else np.array([0.0, 0.0, 1.0])
        # geoms drawn by the model (groups 0-2, not transparent); none: capsules along the links
        vis = (m.geom_group <= 2) & (m.geom_rgba[:, 3] > 0) if m.ngeom else np.zeros(0, bool)
        self.stick = not bool(np.any(vis[m.geom_bodyid > 0])) if m.ngeom else True
        ee = run.robot.ee_frame
        self.ee = run.robot.frame(ee) if ee else None
        self.aspect = width / height
        self._frame_bodies(run)
        self.fail = []  # (time, body id) for each failure
        for f in run.failures:
            jid = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, str(f["joint"]))
            if jid >= 0:
                self.fail.append((float(f.get("at", 0.0) or 0.0), int(m.jnt_bodyid[jid])))
        self.renderer = _renderer(m, height, width)
        self.opt = mujoco.MjvOption()
        self.cam = mujoco.MjvCamera()
        if self.cam_id >= 0:
            self.cam.type = mujoco.mjtCamera.mjCAMERA_FIXED
            self.cam.fixedcamid = self.cam_id
        self.trace: list[np.ndarray] = []
        self._last_trace_t = -math.inf
        self._trace_dt = max((float(run.t[-1]) - float(run.t[0])) / MAX_TRACE_SEGMENTS, 0.0)

    def _pose(self, q: np.ndarray) -> None:
        import mujoco

        self.d.qpos[:] = q
        mujoco.mj_kinematics(self.m, self.d)
        mujoco.mj_comPos(self.m, self.d)
        mujoco.mj_camlight(self.m, self.d)

    def _ee_pos(self) -> np.ndarray | None:
        import mujoco

        if self.ee is None:
            return None
        kind, i = self.ee
        return np.array(self.d.site_xpos[i] if kind == mujoco.mjtObj.mjOBJ_SITE else self.d.xpos[i])

    def _frame_bodies(self, run: RunData) -> None:
        """Camera and floor from the bodies' (and the path's) positions over the run."""
        picks = np.unique(np.linspace(0, len(run.t) - 1, min(60, len(run.t))).round().astype(int))
        pts = []
        for k in picks:
            self._pose(run.qpos[k])
            pts.append(np.array(self.d.xpos[1:]))
            pts.append(np.array(self.d.geom_xpos))
            e = self._ee_pos()
            if e is not None:
                pts.append(e[None])
        if run.path_points is not None:
            pts.append(run.path_points)
        P = np.concatenate([p.reshape(-1, 3) for p in pts if p.size])
        P = np.concatenate([P, np.zeros((1, 3))])  # the base
        lo, hi = P.min(0), P.max(0)
        center = 0.5 * (lo + hi)
        radius = max(0.5 * float(np.linalg.norm(hi - lo)), 0.2)
        up = self.up
        # planar motion: look along the plane's normal (when it is not vertical); else obliquely
        X = P - P.mean(0)
        _, s, vt = np.linalg.svd(X, full_matrices=False)
        normal = vt[-1]
        if s[-1] <= 1e-3 * max(s[0], 1e-12) and abs(float(normal @ up)) < 0.9:
            normal = normal - (normal @ up) * up
            ref = np.array([0.0, 0.0, 1.0]) if abs(normal[2]) > 1e-6 else np.array([1.0, 1.0, 1.0])
            if normal @ ref < 0:  # seen from the +z side (x to the right for a y-up arm)
                normal = -normal
            fwd0 = -normal / np.linalg.norm(normal)
            azim = math.radians(15.0)
        else:
            side = np.cross(up, [1.0, 0.0, 0.0]) if abs(up[0]) < 0.9 else np.cross(up, [0.0, 1.0, 0.0])
            side /= np.linalg.norm(side)
            fwd0 = np.cross(side, up)
            azim = math.radians(45.0)
        # turn about up by azim, then look down by elev
        right0 = np.cross(fwd0, up)
        fwd = math.cos(azim) * fwd0 + math.sin(azim) * right0
        elev = math.radians(12.0)
        fwd = math.cos(elev) * fwd - math.sin(elev) * up
        fwd /= np.linalg.norm(fwd)
        cam_up = up - (up @ fwd) * fwd
        cam_up /= np.linalg.norm(cam_up)
        fovy = math.radians(float(self.m.vis.global_.fovy))
        right = np.cross(fwd, cam_up)
        half_w = float(np.max(np.abs((P - center) @ right)))
        half_h = float(np.max(np.abs((P - center) @ cam_up)))
        depth = float(np.max(np.abs((P - center) @ fwd)))
        tan = math.tan(0.5 * fovy)
        dist = 1.12 * max(half_h / tan, half_w / (tan * self.aspect), 0.2) + depth
        self.back = center + (depth + 2.0 * radius) * fwd
        self.view = (center - dist * fwd, fwd, cam_up)
        self.floor_height = float(np.min(P @ up)) - 0.02 * radius
        self.floor_center = center - ((center @ up) - self.floor_height) * up
        self.radius = radius
        self.mark = 0.01 * radius
        self.fwd = fwd
        self.thick = 0.02 * radius  # thinnest drawn link (a DH robot's capsules are 2 cm whatever its size)

    # ------------------------------------------------------------------------------------------ draw

    def _add(self, scn, gtype, size, pos, mat, rgba) -> None:
        import mujoco

        if scn.ngeom >= scn.maxgeom:
            return
        mujoco.mjv_initGeom(
            scn.geoms[scn.ngeom],
            gtype,
            np.asarray(size, dtype=float),
            np.asarray(pos, dtype=float),
            np.asarray(mat, dtype=float).reshape(9),
            np.asarray(rgba, dtype=np.float32),
        )
        scn.ngeom += 1

    def _connect(self, scn, gtype, width, a, b, rgba) -> None:
        import mujoco

        if scn.ngeom >= scn.maxgeom or np.linalg.norm(b - a) < 1e-9:
            return
        g = scn.geoms[scn.ngeom]
        mujoco.mjv_initGeom(g, gtype, np.zeros(3), np.zeros(3), np.eye(3).reshape(9), np.asarray(rgba, np.float32))
        mujoco.mjv_connector(g, gtype, width, np.asarray(a, float), np.asarray(b, float))
        scn.ngeom += 1

    def frame(self, k: int) -> np.ndarray:
        """The RGB image (height, width, 3) of row k."""
        import mujoco

        run, scn = self.run, self.renderer.scene
        t = float(run.t[k])
        self._pose(run.qpos[k])
        e = self._ee_pos()
        if e is not None and (t - self._last_trace_t >= self._trace_dt or not self.trace):
            self.trace.append(e)
            self._last_trace_t = t
        self.renderer.update_scene(self.d, camera=self.cam if self.cam_id >= 0 else -1, scene_option=self.opt)
        failed = {b for at, b in self.fail if t >= at}
        thin = (int(mujoco.mjtGeom.mjGEOM_CAPSULE), int(mujoco.mjtGeom.mjGEOM_CYLINDER))
        for i in range(scn.ngeom):
            g = scn.geoms[i]
            if g.objtype != int(mujoco.mjtObj.mjOBJ_GEOM):
                continue
            if int(g.type) in thin and g.size[0] < self.thick:
                g.size[0] = self.thick
            if int(self.m.geom_bodyid[g.objid]) in failed:
                g.rgba[:] = FAILED_RGBA
        # a backdrop behind everything (MuJoCo clears to black)
        bz = -self.fwd
        bx = np.cross(self.view[2], bz)
        self._add(scn, mujoco.mjtGeom.mjGEOM_PLANE, [20 * self.radius, 20 * self.radius, 1.0], self.back,
                  np.column_stack([bx, np.cross(bz, bx), bz]), (0.96, 0.96, 0.97, 1.0))  # fmt: skip
        for j in range(self.m.njnt):  # a dark ball on each joint
            b = int(self.m.jnt_bodyid[j])
            pos = self.d.xanchor[j]
            rgba = FAILED_RGBA if b in failed else (0.2, 0.2, 0.25, 1.0)
            self._add(scn, mujoco.mjtGeom.mjGEOM_SPHERE, [1.6 * self.thick] * 3, pos, np.eye(3), rgba)
        # floor: a plane perpendicular to gravity under everything the run visits
        z = self.up
        x = np.cross([0.0, 1.0, 0.0], z) if abs(z[1]) < 0.9 else np.cross([1.0, 0.0, 0.0], z)
        x /= np.linalg.norm(x)
        rot = np.column_stack([x, np.cross(z, x), z])
        self._add(scn, mujoco.mjtGeom.mjGEOM_PLANE, [2 * self.radius, 2 * self.radius, 0.1 * self.radius],
                  self.floor_center, rot, (0.78, 0.8, 0.84, 1.0))  # fmt: skip
        self._add(scn, mujoco.mjtGeom.mjGEOM_BOX, [0.04 * self.radius] * 3, np.zeros(3), np.eye(3), (0.3, 0.3, 0.35, 1))
        if self.stick:  # a meshless, geomless model: capsules from each body to its parent
            for b in range(1, self.m.nbody):
                rgba = FAILED_RGBA if b in failed else (0.45, 0.55, 0.75, 1.0)
                p = int(self.m.body_parentid[b])
                self._connect(
                    scn, mujoco.mjtGeom.mjGEOM_CAPSULE, 0.02 * self.radius, self.d.xpos[p], self.d.xpos[b], rgba
                )
        if run.path_points is not None:
            for p in run.path_points:
                self._add(scn, mujoco.mjtGeom.mjGEOM_SPHERE, [self.mark] * 3, p, np.eye(3), (0.1, 0.6, 0.2, 0.6))
        pts = [*self.trace, e] if e is not None else self.trace
        for a, b in itertools.pairwise(pts):
            self._connect(scn, mujoco.mjtGeom.mjGEOM_CAPSULE, 0.7 * self.thick, a, b, (0.95, 0.55, 0.05, 1.0))
        if self.cam_id < 0:
            pos, fwd, up = self.view
            for c in scn.camera:
                c.pos[:] = pos
                c.forward[:] = fwd
                c.up[:] = up
        if scn.nlight < len(scn.lights):  # a light from above, against gravity
            light = scn.lights[scn.nlight]
            light.type = mujoco.mjtLightType.mjLIGHT_DIRECTIONAL
            light.dir[:] = -self.up
            light.pos[:] = self.floor_center + 3 * self.radius * self.up
            light.diffuse[:] = 0.5
            light.ambient[:] = 0.0
            light.specular[:] = 0.2
            light.castshadow = False
            light.headlight = False
            scn.nlight += 1
        return self.renderer.render()

    def close(self) -> None:
        self.renderer.close()


# --------------------------------------------------------------------------------------------- output


def _label(img: np.ndarray, title: str, t: float, failed: bool):
    from PIL import Image, ImageDraw, ImageFont

    im = Image.fromarray(img)
    draw = ImageDraw.Draw(im)
    size = max(10, img.shape[0] // 14)
    try:
        font = ImageFont.load_default(size=size)
    except TypeError:  # Pillow < 10.1
        font = ImageFont.load_default()
    draw.text((8, 6), title, fill=(20, 20, 20), font=font)
    stamp = f"t = {t:5.2f} s" + ("  failed" if failed else "")
    draw.text((6, img.shape[0] - size - 6), stamp, fill=(180, 20, 20) if failed else (60, 60, 60), font=font)
    return im


class _GifWriter:
    """A GIF written frame by frame (Pillow's own writer keeps every frame until the end)."""

    def __init__(self, out: Path, fps: float):
        from PIL import GifImagePlugin

        self.gif = GifImagePlugin
        self.fh = out.open("wb")
        self.duration = max(2, round(100.0 / fps)) * 10  # ms, GIF counts hundredths of a second
        self.first = True

    def append(self, im) -> None:
        from PIL import Image

        p = im.convert("RGB").quantize(colors=128, method=Image.Quantize.MEDIANCUT, dither=Image.Dither.NONE)
        if self.first:
            for chunk in self.gif.getheader(p, info={"loop": 0, "duration": self.duration})[0]:
                self.fh.write(chunk)
            self.first = False
        for chunk in self.gif.getdata(p, duration=self.duration, disposal=1, include_color_table=True):
            self.fh.write(chunk)

    def close(self) -> None:
        self.fh.write(b";")
        self.fh.close()


def _mp4_modules():
    try:
        import imageio.v2 as imageio
        import imageio_ffmpeg  # noqa: F401 - the ffmpeg binary imageio uses
    except ImportError:
        raise RenderError(
            "MP4 output needs imageio and imageio-ffmpeg (pip install 'ftqp[render]'); or write a .gif"
        ) from None
    return imageio


class _Mp4Writer:
    def __init__(self, out: Path, fps: float):
        imageio = _mp4_modules()
        self.w = imageio.get_writer(str(out), fps=fps, codec="libx264", macro_block_size=2, quality=7)

    def append(self, im) -> None:
        self.w.append_data(np.asarray(im.convert("RGB")))

    def close(self) -> None:
        self.w.close()


def _check_out(out: Path) -> None:
    suffix = out.suffix.lower()
    if suffix not in (".gif", ".mp4"):
        raise InputError(f"--out {out}: give a .gif or .mp4 file")
    if out.exists() and out.is_dir():
        raise InputError(f"--out {out} is a folder; give a .gif or .mp4 file")
    if not out.parent.exists():
        raise InputError(f"--out {out}: folder {out.parent} does not exist")
    if suffix == ".mp4":
        _mp4_modules()  # before anything is written


def _partial(out: Path) -> Path:
    """Where the movie is written before it is complete (then renamed to `out`, which an error
    never touches)."""
    return out.with_name(f".{out.stem}.partial{out.suffix}")


def _writer(out: Path, fps: float):
    part = _partial(out)
    try:
        part.open("wb").close()
    except OSError as exc:
        raise InputError(f"--out {out}: cannot write it ({exc.strerror or exc})") from None
    return _GifWriter(part, fps) if out.suffix.lower() == ".gif" else _Mp4Writer(part, fps)


def frame_rows(t: np.ndarray, times: np.ndarray) -> np.ndarray:
    """For each frame time, the last row at or before it (the first row before the run starts)."""
    return np.clip(np.searchsorted(t, times + 1e-9, side="right") - 1, 0, len(t) - 1)


def render_run(
    run_dir: str | Path,
    out: str | Path,
    camera: str | None = None,
    beside: str | Path | None = None,
    *,
    fps: float = DEFAULT_FPS,
    width: int = DEFAULT_WIDTH,
    height: int = DEFAULT_HEIGHT,
    max_frames: int | None = None,
    progress: Callable[[int, int], None] | None = None,
) -> RenderResult:
    """Render the run in `run_dir` (and `beside` it a second run, same camera name) to `out`.

    One frame every ``1/fps`` s of run time (GIF: the nearest hundredth of a second), so the movie
    plays in real time; a run shorter than the other holds its last frame. `width` × `height` is one
    panel (``beside`` doubles the width). `max_frames` stops early (tests). `progress(done, total)`
    is called after each frame.
    """
    if not (isinstance(width, int) and isinstance(height, int) and 16 <= width <= 4096 and 16 <= height <= 4096):
        raise InputError(f"--width and --height must be whole numbers of pixels from 16 to 4096, got {width}×{height}")
    from PIL import Image

    if not (math.isfinite(fps) and 0 < fps <= 120):
        raise InputError(f"--fps must be in (0, 120], got {fps}")
    out = Path(out)
    runs = [load_run(run_dir)] + ([load_run(beside)] if beside is not None else [])
    _check_out(out)
    panels: list[_Panel] = []
    writer = None
    try:
        for r in runs:
            panels.append(_Panel(r, width, height, camera))
        writer = _writer(out, fps)
        if isinstance(writer, _GifWriter):
            if fps > 50.0 + 1e-9:
                warnings.warn(
                    f"--fps {fps:g}: a GIF shows at most 50 frames per second (its frame delays count hundredths "
                    "of a second, at least 2): rendering at 50 fps; allowed for a GIF: --fps up to 50, or an .mp4 "
                    "(up to 120)",
                    stacklevel=2,
                )
            fps = 1000.0 / writer.duration
        t0 = min(float(r.t[0]) for r in runs)
        t1 = max(float(r.t[-1]) for r in runs)
        times = t0 + np.arange(math.floor((t1 - t0) * fps + 1e-9) + 1) / fps
        if max_frames is not None:
            times = times[: max(1, int(max_frames))]
        rows = [frame_rows(p.run.t, times) for p in panels]
        for n in range(len(times)):
            imgs = []
            for p, rr in zip(panels, rows):
                k = int(rr[n])
                failed = any(float(p.run.t[k]) >= at for at, _ in p.fail)
                imgs.append(np.asarray(_label(p.frame(k), p.run.title, float(p.run.t[k]), failed)))
            frame = np.concatenate(imgs, axis=1) if len(imgs) > 1 else imgs[0]
            writer.append(Image.fromarray(frame))
            if progress is not None:
                progress(n + 1, len(times))
        writer.close()
        os.replace(_partial(out), out)
    except BaseException:
        if writer is not None:
            _close_quietly(writer)
            _partial(out).unlink(missing_ok=True)
        raise
    finally:
        for p in panels:
            p.close()
    return RenderResult(out, len(times), width * len(runs), height, fps)


def _close_quietly(writer) -> None:
    try:
        writer.close()
    except Exception:  # the original error matters
        pass


def iter_frames(path: str | Path) -> Iterator[np.ndarray]:
    """The frames of a GIF written by :func:`render_run`, as RGB arrays (for tests and checks)."""
    from PIL import Image, ImageSequence

    with Image.open(path) as im:
        for fr in ImageSequence.Iterator(im):
            yield np.asarray(fr.convert("RGB"))

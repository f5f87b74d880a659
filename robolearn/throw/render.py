"""Off-screen rendering of a throw: filmstrip PNG/PDF and GIF/MP4 animation.

Headless OpenGL: unless ``MUJOCO_GL`` is set, :func:`gl_backend` tries EGL
first and OSMesa second, each probed once in a short subprocess (a failing GL
library can abort a process), and points MuJoCo's renderer at the first that
works. System packages (Debian/Ubuntu): EGL needs ``libegl1`` plus a driver
(``libegl-mesa0``/``libgl1-mesa-dri`` for software or Intel/AMD, the NVIDIA
driver's ``libnvidia-egl``); OSMesa needs ``libosmesa6``. With neither,
:class:`RenderError` says so (and the tests skip).

Frames show the MuJoCo scene (arm, ball, target site) from the side with the
ball's trace so far drawn as small spheres, as the course's animation did.
"""

from __future__ import annotations

import functools
import importlib
import io
import os
import subprocess
import sys
from pathlib import Path

import mujoco
import numpy as np

from robolearn import validate
from robolearn.errors import ParameterError, RobolearnError
from robolearn.io import atomic_write_bytes, output_file

__all__ = [
    "FILMSTRIP_STEPS",
    "RenderError",
    "animation",
    "check_frame_size",
    "filmstrip",
    "gl_backend",
    "make_renderer",
    "render_frame",
    "render_rollout",
]

#: 1-based control points shown in the filmstrip (the course's animation frames).
FILMSTRIP_STEPS = (1, 25, 50, 75, 100)

_BACKENDS = ("egl", "osmesa")
_PROBE = (
    "import mujoco\n"
    "from mujoco.{b} import GLContext\n"
    "c = GLContext(8, 8); c.make_current()\n"
    "m = mujoco.MjModel.from_xml_string('<mujoco><worldbody><geom size=\"1\"/></worldbody>"
    "</mujoco>')\n"
    "ctx = mujoco.MjrContext(m, mujoco.mjtFontScale.mjFONTSCALE_100)\n"
    "c.free()\n"
)


class RenderError(RobolearnError):
    """No headless OpenGL backend is available (or rendering failed)."""


def _probe(backend: str) -> bool:
    env = dict(os.environ, MUJOCO_GL=backend, PYOPENGL_PLATFORM=backend)
    try:
        res = subprocess.run(
            [sys.executable, "-c", _PROBE.format(b=backend)],
            env=env, capture_output=True, timeout=60,
        )
    except (OSError, subprocess.TimeoutExpired):
        return False
    return res.returncode == 0


@functools.lru_cache(maxsize=1)
def gl_backend() -> str | None:
    """The headless GL backend in use (``"egl"``, ``"osmesa"``, ...), or None if none works.

    Honours ``MUJOCO_GL`` when set; otherwise probes EGL, then OSMesa.
    """
    chosen = os.environ.get("MUJOCO_GL", "").lower().strip()
    if chosen:
        if chosen in (*_BACKENDS, "glfw") and not _probe(chosen):
            return None
        return chosen
    for backend in _BACKENDS:
        if _probe(backend):
            _activate(backend)
            return backend
    return None


def _activate(backend: str) -> None:
    """Point mujoco.Renderer at ``backend`` (MUJOCO_GL was unset when mujoco was imported)."""
    os.environ.setdefault("PYOPENGL_PLATFORM", backend)
    module = importlib.import_module(f"mujoco.{backend}")
    from mujoco.rendering.classic import gl_context

    gl_context.GLContext = module.GLContext


def make_renderer(model: mujoco.MjModel, height: int = 240, width: int = 320) -> mujoco.Renderer:
    """An off-screen :class:`mujoco.Renderer`; raises :class:`RenderError` without GL."""
    backend = gl_backend()
    if backend is None:
        raise RenderError(
            "no headless OpenGL backend: install libegl1 (EGL) or libosmesa6 (OSMesa), "
            "or set MUJOCO_GL"
        )
    if width > model.vis.global_.offwidth or height > model.vis.global_.offheight:
        model.vis.global_.offwidth = max(width, model.vis.global_.offwidth)
        model.vis.global_.offheight = max(height, model.vis.global_.offheight)
    try:
        return mujoco.Renderer(model, height, width)
    except Exception as exc:  # GL errors come in many types
        raise RenderError(f"could not create a {backend} renderer: {exc}") from exc


def _camera(points: np.ndarray | None = None, aspect: float = 4 / 3) -> mujoco.MjvCamera:
    """Side view (looking along +y) framing the (x, z) ``points`` (default: arm and target)."""
    if points is None:
        points = np.array([[-2.0, -2.2], [2.2, 2.2]])
    points = np.asarray(points, dtype=float).reshape(-1, 2)
    points = points[np.all(np.isfinite(points), axis=1)]
    lo = np.clip(points.min(axis=0), -50.0, 50.0) - 0.3
    hi = np.clip(points.max(axis=0), -50.0, 50.0) + 0.3
    cam = mujoco.MjvCamera()
    cam.type = mujoco.mjtCamera.mjCAMERA_FREE
    cam.lookat[:] = ((lo[0] + hi[0]) / 2, 0.0, (lo[1] + hi[1]) / 2)
    # Default vertical field of view 45 deg: visible height = 2 d tan(22.5 deg).
    half = np.tan(np.radians(22.5))
    cam.distance = max((hi[1] - lo[1]) / (2 * half), (hi[0] - lo[0]) / (2 * half * aspect), 2.0)
    cam.azimuth = 90.0
    cam.elevation = 0.0
    return cam


def _add_sphere(scene: mujoco.MjvScene, pos, radius: float, rgba) -> None:
    if scene.ngeom >= scene.maxgeom:
        return
    mujoco.mjv_initGeom(
        scene.geoms[scene.ngeom], mujoco.mjtGeom.mjGEOM_SPHERE, np.array([radius, 0, 0]),
        np.asarray(pos, dtype=float), np.eye(3).ravel(), np.asarray(rgba, dtype=np.float32),
    )
    scene.ngeom += 1


def render_frame(
    renderer: mujoco.Renderer,
    model: mujoco.MjModel,
    data: mujoco.MjData,
    *,
    ball: np.ndarray | None = None,
    trace: np.ndarray | None = None,
    camera: mujoco.MjvCamera | None = None,
) -> np.ndarray:
    """Render the current state of ``data``, with the ball at ``ball`` and a ``trace``.

    ``ball`` and ``trace`` are (x, z) positions; the ball marker is drawn as a
    scene sphere so that it shows where the task says the ball is (on the end
    effector while held in the course profile).
    """
    camera = camera if camera is not None else _camera()
    renderer.update_scene(data, camera=camera)
    scene = renderer.scene
    scale = max(camera.distance / 6.0, 1.0)
    if trace is not None:
        for x, z in np.asarray(trace).reshape(-1, 2):
            _add_sphere(scene, (x, -0.05, z), 0.025 * scale, (0.95, 0.45, 0.05, 0.7))
    if ball is not None:
        _add_sphere(scene, (ball[0], -0.1, ball[1]), 0.085 * scale, (0.95, 0.6, 0.1, 1.0))
    return renderer.render().copy()


def _set_pose(model: mujoco.MjModel, data: mujoco.MjData, q, ball) -> None:
    from robolearn.throw.model import ThrowLayout

    layout = ThrowLayout.of(model)
    data.qpos[layout.arm_q] = q
    data.qpos[layout.ball_q] = ball  # (x, z); the free joint's y stays 0
    mujoco.mj_forward(model, data)


def render_rollout(
    result, model: mujoco.MjModel, indices, *, height: int = 240, width: int = 320
) -> list[np.ndarray]:
    """Frames (H, W, 3 uint8) of a :class:`~robolearn.throw.ThrowRollout` at 0-based ``indices``."""
    data = mujoco.MjData(model)
    renderer = make_renderer(model, height, width)
    points = np.concatenate([result.ball_pos, result.ee_pos, result.target[None], [[0.0, 0.0]]])
    camera = _camera(points, aspect=width / height)
    try:
        frames = []
        for i in indices:
            _set_pose(model, data, result.q[i], result.ball_pos[i])
            frames.append(
                render_frame(renderer, model, data, ball=result.ball_pos[i],
                             trace=result.ball_pos[: i + 1], camera=camera)
            )
        return frames
    finally:
        renderer.close()


#: Largest frame side (pixels) and most extreme aspect ratio accepted for renders.
MIN_FRAME_SIDE = 16
MAX_FRAME_SIDE = 4096
MAX_ASPECT = 8.0


def check_frame_size(height, width) -> None:
    """Refuse frame sizes that are not positive integers, too large, or too elongated."""
    height = validate.integer("height", height, minimum=MIN_FRAME_SIDE, maximum=MAX_FRAME_SIDE)
    width = validate.integer("width", width, minimum=MIN_FRAME_SIDE, maximum=MAX_FRAME_SIDE)
    ratio = max(height / width, width / height)
    if ratio > MAX_ASPECT:
        raise ParameterError("width", f"aspect ratio {width}x{height} is more extreme than "
                                      f"{MAX_ASPECT:g}:1")


def _last_valid(result) -> int:
    """Index of the last control point with a valid state (all of them unless diverged)."""
    if result.diverged_index is None:
        return len(result.time) - 1
    return max(result.diverged_index - 1, 0)


def _check_theta(theta, n: int) -> np.ndarray:
    return validate.array("theta", theta, shape=(n,))


def _pixels(camera: mujoco.MjvCamera, height: int, width: int):
    """``(x, z) [m] -> (column, row) [px]`` for a frame of :func:`_camera`'s side view.

    The camera looks along +y at the arm's plane y = 0 with MuJoCo's default 45 degree
    vertical field of view, so that plane shows ``2 d tan(22.5 deg)`` metres over the
    frame's height (``d``: the camera distance), +x to the right and +z up.
    """
    per_metre = height / (2.0 * camera.distance * np.tan(np.radians(22.5)))
    cx, cz = float(camera.lookat[0]), float(camera.lookat[2])

    def to_pixel(x: float, z: float) -> tuple[float, float]:
        return width / 2 + (x - cx) * per_metre, height / 2 - (z - cz) * per_metre

    to_pixel.per_metre = per_metre  # type: ignore[attr-defined]
    return to_pixel


def _mark_frame(ax, to_pixel, target, height: int, width: int, *, label: bool) -> None:
    """A ring and label on the target and a scale bar (a round number of metres)."""
    u, v = to_pixel(*target)
    ax.plot(u, v, "o", ms=11, mfc="none", mec="red", mew=1.5)
    if label:
        ax.annotate(f"target ({target[0]:g}, {target[1]:g}) m", (u, v), xytext=(-8, -4),
                    textcoords="offset points", ha="right", va="top", fontsize=7, color="red")
    metres = next(m for m in (5.0, 2.0, 1.0, 0.5, 0.2, 0.1) if m * to_pixel.per_metre <= 0.4 * width)
    length = metres * to_pixel.per_metre
    x0, y0 = 0.95 * width - length, 0.93 * height  # bottom right: clear of the arm and ball
    ax.plot([x0, x0 + length], [y0, y0], color="black", lw=2.5, solid_capstyle="butt")
    ax.text(x0 + length / 2, y0 - 0.03 * height, f"{metres:g} m", ha="center", va="bottom", fontsize=7)
    ax.set_xlim(-0.5, width - 0.5)
    ax.set_ylim(height - 0.5, -0.5)


def _schematic_panel(ax, result, i: int) -> None:
    """Draw the arm, ball, trace and target of control point ``i`` with matplotlib."""
    q = result.q[i]
    elbow = np.array([np.sin(q[0]), np.cos(q[0])])
    ax.plot([0.0, elbow[0], result.ee_pos[i, 0]], [0.0, elbow[1], result.ee_pos[i, 1]],
            "-o", color="tab:blue", lw=3, ms=4)
    ax.plot(*result.ball_pos[: i + 1].T, ".", color="tab:orange", ms=2)
    ax.plot(*result.ball_pos[i], "o", color="tab:orange", ms=8)
    ax.plot(*result.target, "o", color="red", ms=7)
    ax.annotate("target", result.target, xytext=(-5, 5), textcoords="offset points", ha="right",
                fontsize=6, color="red")
    pts = np.concatenate([result.ball_pos, result.ee_pos, result.target[None], [[0.0, 0.0]]])
    pts = pts[np.all(np.isfinite(pts), axis=1)]
    lo, hi = np.clip(pts.min(axis=0), -50, 50) - 0.3, np.clip(pts.max(axis=0), -50, 50) + 0.3
    ax.set_xlim(lo[0], hi[0])
    ax.set_ylim(lo[1], hi[1])
    ax.set_aspect("equal")
    ax.set_xlabel("x (m)", fontsize=7)
    ax.set_ylabel("z (m)", fontsize=7)
    ax.tick_params(labelsize=6)


def filmstrip(
    theta: np.ndarray,
    profile: str = "course",
    out_path: str | os.PathLike = "throw_filmstrip.png",
    *,
    height: int = 240,
    width: int = 320,
    env=None,
    renderer: str = "auto",
) -> Path:
    """Render the throw at control points 1, 25, 50, 75 and 100 into one PNG (and PDF).

    Parameters
    ----------
    theta : array_like (10,)
        DMP weights.
    profile : str
        ``"course"`` or ``"physical"``.
    out_path : path
        Output PNG; a PDF with the same stem is written next to it.
    height, width : int
        Pixel size of each MuJoCo frame.
    env : ThrowEnv or None
        Reuse an existing environment (its profile wins over ``profile``).
    renderer : {"auto", "mujoco", "schematic"}
        ``"mujoco"``: off-screen MuJoCo frames (raises :class:`RenderError`
        without a GL backend); ``"schematic"``: matplotlib line drawings of the
        same states (no GL needed); ``"auto"``: MuJoCo when a GL backend works,
        else the schematic.

    Returns
    -------
    Path
        The PNG written.
    """
    from matplotlib.figure import Figure

    from robolearn.throw.env import ThrowEnv

    if not isinstance(renderer, str) or renderer not in ("auto", "mujoco", "schematic"):
        raise ParameterError("renderer", f"must be auto, mujoco or schematic, got {renderer!r}")
    env = validate.instance("env", env, ThrowEnv) if env is not None else ThrowEnv(profile, nthread=0)
    theta = _check_theta(theta, env.profile.n_params)
    out = output_file(out_path, "out_path")
    if out.suffix.lower() != ".png":
        raise ParameterError("out_path", f"filmstrip must be a .png file, got {out.name!r}")
    if renderer == "auto":
        renderer = "mujoco" if gl_backend() is not None else "schematic"
    check_frame_size(height, width)
    result = env.rollout(theta)
    steps = FILMSTRIP_STEPS
    index = [min(s - 1, _last_valid(result)) for s in steps]
    aspect = height / width if renderer == "mujoco" else 1.0
    fig = Figure(figsize=(2.6 * len(steps), 2.6 * aspect + 0.9))
    axes = fig.subplots(1, len(steps))
    if renderer == "mujoco":
        frames = render_rollout(result, env.model, index, height=height, width=width)
        points = np.concatenate([result.ball_pos, result.ee_pos, result.target[None], [[0.0, 0.0]]])
        to_pixel = _pixels(_camera(points, aspect=width / height), height, width)
        for k, (ax, frame) in enumerate(zip(axes, frames, strict=True)):
            ax.imshow(frame)
            ax.set_xticks([])
            ax.set_yticks([])
            _mark_frame(ax, to_pixel, result.target, height, width, label=k == 0)
    else:
        for ax, i in zip(axes, index, strict=True):
            _schematic_panel(ax, result, i)
    for ax, i in zip(axes, index, strict=True):
        ax.set_title(f"step {i + 1}  (t = {result.time[i]:.2f} s)", fontsize=9)
    if result.diverged:
        title = (f"{env.profile.name} throw DIVERGED in control step {result.diverged_index} "
                 f"(t = {result.time[result.diverged_index]:.2f} s): the physics blew up; "
                 "frames up to the last valid state")
    else:
        title = (f"{env.profile.name} throw: reward {result.reward:.1f}, ball at "
                 f"({result.ball_final[0]:.2f}, {result.ball_final[1]:.2f}) m, target "
                 f"({result.target[0]:.0f}, {result.target[1]:.0f}) m (red ring); orange dots: "
                 "ball trace" + ("; bar: scale in the arm's plane" if renderer == "mujoco" else ""))
    fig.suptitle(title, fontsize=9, color="red" if result.diverged else "black")
    fig.tight_layout()
    blobs = []
    for fmt in ("png", "pdf"):
        buf = io.BytesIO()
        fig.savefig(buf, format=fmt, dpi=150)
        blobs.append(buf.getvalue())
    # Both rendered before either is written: a failure leaves no half of the pair.
    atomic_write_bytes(out, blobs[0])
    atomic_write_bytes(out.with_suffix(".pdf"), blobs[1])
    return out


def animation(
    theta: np.ndarray,
    profile: str = "course",
    out_path: str | os.PathLike = "throw.gif",
    *,
    stride: int = 2,
    height: int = 240,
    width: int = 320,
    env=None,
) -> Path:
    """Render the whole throw as an animated GIF (``.gif``) or MP4 (``.mp4``, needs imageio-ffmpeg).

    Every ``stride``-th control point becomes a frame, played in real time.
    """
    from robolearn.throw.env import ThrowEnv

    env = validate.instance("env", env, ThrowEnv) if env is not None else ThrowEnv(profile, nthread=0)
    theta = _check_theta(theta, env.profile.n_params)
    stride = validate.positive_int("stride", stride)
    out = output_file(out_path, "out_path")
    suffix = out.suffix.lower()
    if suffix not in (".gif", ".mp4"):
        raise ParameterError("out_path", f"animation must be .gif or .mp4, got {out.name!r}")
    check_frame_size(height, width)
    result = env.rollout(theta)
    last = _last_valid(result)
    idx = list(range(0, last + 1, stride))
    if idx[-1] != last:
        idx.append(last)
    frames = render_rollout(result, env.model, idx, height=height, width=width)
    fps = 1.0 / (env.profile.control_dt * stride)
    if suffix == ".gif":
        from PIL import Image

        images = [Image.fromarray(f) for f in frames]
        buf = io.BytesIO()
        images[0].save(buf, format="GIF", save_all=True, append_images=images[1:],
                       duration=round(1000 / fps), loop=0)
        atomic_write_bytes(out, buf.getvalue())
        return out
    try:
        import imageio.v2 as imageio
    except ImportError as exc:
        raise ParameterError(
            "out_path", "MP4 output needs the imageio and imageio-ffmpeg packages; use .gif"
        ) from exc
    out.parent.mkdir(parents=True, exist_ok=True)
    tmp = out.with_name(f".{out.name}.tmp.mp4")
    imageio.mimwrite(tmp, frames, fps=fps)
    os.replace(tmp, out)
    return out

"""Off-screen rendering (skips without a headless GL backend) and the ``robolearn throw`` CLI."""

from __future__ import annotations

import json

import numpy as np
import pytest

from robolearn.cli import main
from robolearn.throw import ThrowEnv
from robolearn.throw.render import gl_backend, make_renderer, render_frame

THETA = "300,100,-200,500,200,-300,400,100,0,-100"


@pytest.fixture(scope="module")
def gl() -> str:
    backend = gl_backend()
    if backend is None:
        pytest.skip("no headless OpenGL backend (EGL: libegl1 + a driver; OSMesa: libosmesa6)")
    return backend


def test_small_frame_shows_arm_ball_and_target(gl):
    import mujoco

    env = ThrowEnv("course", nthread=0)
    data = mujoco.MjData(env.model)
    data.qpos[:4] = (-np.pi, 0.0, 0.0, -2.0)  # arm hanging, ball body on its tip
    mujoco.mj_forward(env.model, data)
    renderer = make_renderer(env.model, 120, 160)
    try:
        frame = render_frame(renderer, env.model, data, ball=np.array([0.0, -2.0]))
    finally:
        renderer.close()
    assert frame.shape == (120, 160, 3) and frame.dtype == np.uint8
    r, g, b = (frame[..., k].astype(int) for k in range(3))
    assert ((r > 150) & (g < 80) & (b < 80)).any()  # red target
    assert ((r > 180) & (g > 90) & (g < 190) & (b < 80)).any()  # orange ball
    assert (b - r > 40).sum() > 20  # blue arm


def test_filmstrip_and_gif(gl, tmp_path):
    from PIL import Image

    from robolearn.throw import animation, filmstrip

    theta = np.array([float(v) for v in THETA.split(",")])
    png = filmstrip(theta, "course", tmp_path / "strip.png", height=60, width=80)
    assert png.is_file() and png.with_suffix(".pdf").is_file()
    with Image.open(png) as im:
        assert im.width > 3 * im.height  # five panels side by side
    gif = animation(theta, "physical", tmp_path / "throw.gif", stride=10, height=48, width=64)
    with Image.open(gif) as im:
        assert im.n_frames == 11  # points 0, 10, ..., 90 and the last one


def test_cli_render(gl, tmp_path, capsys):
    out = tmp_path / "cli.png"
    assert main(["throw", "render", "--theta", THETA, "--out", str(out), "--width", "80",
                 "--height", "60", "--json"]) == 0
    files = json.loads(capsys.readouterr().out)["files"]
    assert [p[-3:] for p in files] == ["png", "pdf", "gif"]
    assert all((tmp_path / p.split("/")[-1]).is_file() for p in files)


def test_schematic_filmstrip_needs_no_gl(tmp_path):
    from robolearn.errors import ParameterError
    from robolearn.throw import filmstrip

    png = filmstrip(np.zeros(10), "physical", tmp_path / "s.png", renderer="schematic")
    assert png.stat().st_size > 10_000 and png.with_suffix(".pdf").is_file()
    with pytest.raises(ParameterError, match="renderer"):
        filmstrip(np.zeros(10), "course", tmp_path / "t.png", renderer="vulkan")
    with pytest.raises(ParameterError, match="theta"):
        filmstrip(np.zeros(3), "course", tmp_path / "t.png", renderer="schematic")


def test_cli_render_schematic(tmp_path, capsys):
    out = tmp_path / "s.png"
    assert main(["throw", "render", "--renderer", "schematic", "--out", str(out)]) == 0
    assert out.is_file() and not out.with_suffix(".gif").exists()


def test_cli_reward_json(capsys):
    assert main(["throw", "reward", "--theta", "0,0,0,0,0,0,0,0,0,0", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert set(out) >= {"reward", "ball_final", "torque_cost", "distance_cost", "diverged"}
    assert out["reward"] == pytest.approx(-210403.84)
    assert out["ball_final"] == pytest.approx([0.0, -3.128])
    assert out["diverged"] is False


def test_cli_reward_physical_text(capsys):
    assert main(["throw", "reward", "--profile", "physical", "--theta=" + THETA]) == 0
    text = capsys.readouterr().out
    assert "reward" in text and "physical" in text


@pytest.mark.parametrize(
    "argv",
    [
        ["throw", "reward", "--theta", "1,2,3"],
        ["throw", "reward", "--theta", "1,2,3,4,5,6,7,8,9,inf"],
        ["throw", "reward", "--theta", "1,2,3,4,5,6,7,8,9,x"],
        ["throw", "reward", "--torque-limit", "5", "--theta", "0,0,0,0,0,0,0,0,0,0"],
        ["throw", "render", "--theta", "0,0,0,0,0,0,0,0,0,0", "--out", "strip.jpg"],
    ],
)
def test_cli_errors(argv, capsys):
    assert main(argv) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("error: ")


def test_step_env_rgb_array(gl):
    from robolearn.throw.gym_env import ThrowStepEnv

    env = ThrowStepEnv("course", render_mode="rgb_array")
    env.reset()
    env.step(np.zeros(2))
    frame = env.render()
    env.close()
    assert frame.shape == (240, 320, 3) and frame.std() > 5.0


def test_episodic_env_rgb_array(gl):
    import gymnasium as gym

    import robolearn  # noqa: F401 - registers the ids

    env = gym.make("robolearn/ThrowEpisodic-v0", render_mode="rgb_array")
    env.reset(seed=0)
    start = env.render()
    env.step(np.array([float(v) for v in THETA.split(",")]))
    end = env.render()
    assert start.shape == end.shape == (240, 320, 3) and not np.array_equal(start, end)

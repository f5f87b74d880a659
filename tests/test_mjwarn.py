"""MuJoCo's instability warnings are collected inside robolearn's batched calls."""

from __future__ import annotations

import mujoco
import numpy as np

from robolearn.mjwarn import captured_warnings
from robolearn.throw import ThrowEnv

UNSTABLE = "<mujoco><worldbody><body><freejoint/><geom size='.1'/></body></worldbody></mujoco>"


def test_captured_and_handler_restored():
    def mine(msg: str) -> None:
        seen.append(msg)

    seen: list[str] = []
    mujoco.set_mju_user_warning(mine)
    try:
        model = mujoco.MjModel.from_xml_string(UNSTABLE)
        data = mujoco.MjData(model)
        with captured_warnings() as messages:
            data.qvel[:] = 1e20
            mujoco.mj_step(model, data)
        assert messages and "unstable" in messages[0] and not seen
        mujoco.mj_resetData(model, data)
        data.qvel[:] = 1e20
        mujoco.mj_step(model, data)
        assert seen  # the caller's handler is back
    finally:
        mujoco.set_mju_user_warning(None)


def test_diverging_throws_are_flagged_without_stderr_noise(capfd, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    batch = ThrowEnv("course").evaluate(np.full((12, 10), 1e30))
    assert batch.diverged.all() and np.all(np.isfinite(batch.rewards))
    assert "unstable" not in capfd.readouterr().err
    assert not (tmp_path / "MUJOCO_LOG.TXT").exists()

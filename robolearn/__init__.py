"""robolearn: the robot-learning course exercises as a physics-backed lab.

Strands
-------
- :mod:`robolearn.spinbot` - the 3-DoF Spinbot, simulated torque data and
  the sheet's least-squares identification.
- :mod:`robolearn.identification` - regressor-based identification for any MJCF chain.
- :mod:`robolearn.gridworld` / :mod:`robolearn.mdp` - dynamic programming.
- :mod:`robolearn.throw`, :mod:`robolearn.dmp`, :mod:`robolearn.policy_search` -
  the ball-throwing pendulum and episodic policy search.

Importing robolearn registers the Gymnasium ids ``robolearn/ThrowEpisodic-v0`` and
``robolearn/ThrowStep-v0`` (string entry points; nothing of robolearn.throw is imported
until ``gymnasium.make``). Gymnasium itself is not imported here: the ids are registered
when it is (at once if it already was).
"""

import sys


def _cli_start_guard() -> None:
    """While ``python -m robolearn`` or the console script starts (this package is imported
    before :mod:`robolearn.__main__`), a Ctrl-C prints one line instead of an import
    traceback; :func:`robolearn.__main__.main` puts the normal handler back first thing.
    A library import (any other ``argv[0]``) is left alone."""
    import os
    import signal

    if sys.argv[:1] != ["-m"] and os.path.basename(sys.argv[0] if sys.argv else "") != "robolearn":
        return

    def quiet(signum, frame):
        os.write(2, b"error: interrupted\n")
        os._exit(130)

    try:
        if signal.getsignal(signal.SIGINT) is signal.default_int_handler:
            signal.signal(signal.SIGINT, quiet)
    except ValueError:  # pragma: no cover - not the main thread
        pass


_cli_start_guard()

import importlib.util  # noqa: E402 - after the guard
import logging  # noqa: E402

from robolearn.errors import RobolearnError  # noqa: E402

__version__ = "0.1.0"

# The library logs (``logging.getLogger(__name__)`` per module) and configures nothing: an
# application (the CLI: :func:`robolearn.cli.configure_logging`) decides what is shown.
logging.getLogger(__name__).addHandler(logging.NullHandler())
__all__ = ["RobolearnError", "__version__", "register_gymnasium_envs"]

#: Gymnasium id -> (entry point, vector entry point).
GYMNASIUM_ENVS = {
    "robolearn/ThrowEpisodic-v0": ("robolearn.throw.gym_env:ThrowEpisodicEnv",
                                   "robolearn.throw.gym_env:ThrowEpisodicVectorEnv"),
    "robolearn/ThrowStep-v0": ("robolearn.throw.gym_env:ThrowStepEnv",
                               "robolearn.throw.gym_env:ThrowStepVectorEnv"),
}


def register_gymnasium_envs() -> None:
    """Register robolearn's Gymnasium ids (idempotent)."""
    import gymnasium

    for env_id, (entry, vector_entry) in GYMNASIUM_ENVS.items():
        if env_id not in gymnasium.registry:
            gymnasium.register(id=env_id, entry_point=entry, vector_entry_point=vector_entry)


class _RegisterAfterGymnasium:
    """Meta-path finder: run :func:`register_gymnasium_envs` right after ``gymnasium`` is imported."""

    def find_spec(self, fullname, path, target=None):
        if fullname != "gymnasium":
            return None
        sys.meta_path.remove(self)
        spec = importlib.util.find_spec(fullname)
        if spec is None or spec.loader is None or not hasattr(spec.loader, "exec_module"):
            return spec
        exec_module = spec.loader.exec_module

        def exec_and_register(module):
            exec_module(module)
            register_gymnasium_envs()

        spec.loader.exec_module = exec_and_register  # type: ignore[method-assign]
        return spec


if "gymnasium" in sys.modules:
    register_gymnasium_envs()
elif not any(isinstance(f, _RegisterAfterGymnasium) for f in sys.meta_path):
    sys.meta_path.insert(0, _RegisterAfterGymnasium())

"""``robolearn throw``: rewards and headless renders of the ball-throwing pendulum."""

from __future__ import annotations

import argparse
import os
import sys
from pathlib import Path

import numpy as np

from robolearn.cli import ALWAYS, Rule, add_common, examples, option_rules, subparser
from robolearn.errors import ParameterError
from robolearn.io import dumps, output_file
from robolearn.numparse import parse_float

__all__ = ["N_THETA", "parse_theta", "register"]

N_THETA = 10


def parse_theta(text: str) -> np.ndarray:
    """Parse ``"v1,...,v10"`` (commas and/or spaces) into a finite (10,) array."""
    parts = [p for p in text.replace(",", " ").split() if p]
    if len(parts) != N_THETA:
        raise ParameterError("--theta", f"expected {N_THETA} comma-separated numbers, got "
                             f"{len(parts)}")
    try:
        values = np.array([parse_float(p) for p in parts])
    except ValueError as exc:
        raise ParameterError("--theta", f"not a number: {exc}") from None
    if not np.all(np.isfinite(values)):
        raise ParameterError("--theta", "contains NaN or inf")
    return values


def _add_theta(parser: argparse.ArgumentParser) -> None:
    parser.add_argument(
        "--theta", default=",".join(["0"] * N_THETA), metavar="v1,...,v10",
        help="DMP weights: 5 for joint 1, then 5 for joint 2 (default: zeros); write "
             "--theta=-1,2,... when the first value is negative",
    )
    parser.add_argument("--profile", choices=["course", "physical"], default="course",
                        help="course: the course's exact dynamics; physical: rigid-body physics")


def _reward(args: argparse.Namespace) -> int:
    from robolearn.throw import ThrowEnv

    theta = parse_theta(args.theta)
    env = ThrowEnv(args.profile, nthread=0, torque_limit=args.torque_limit,
                   ground=True if args.ground else None)
    summary = env.rollout(theta).summary()
    if args.json:
        print(dumps(summary))
    else:
        bx, bz = summary["ball_final"]
        print(f"profile        {summary['profile']}")
        print(f"reward         {summary['reward']:.6f}")
        print(f"torque_cost    {summary['torque_cost']:.6f}")
        print(f"distance_cost  {summary['distance_cost']:.6f}")
        print(f"ball_final     ({bx:.6f}, {bz:.6f}) m")
        print(f"diverged       {summary['diverged']}")
        if summary["diverged"]:
            print(f"diverged_at    control step {summary['diverged_at_step']}")
    return 0


def _render(args: argparse.Namespace) -> int:
    from robolearn.throw import ThrowEnv
    from robolearn.throw.render import animation, check_frame_size, filmstrip

    # Every input is checked before the first file is written.
    theta = parse_theta(args.theta)
    out = output_file(args.out, "--out")
    if out.suffix.lower() != ".png":
        raise ParameterError("--out", f"the filmstrip must be a .png file, got {out.name!r}")
    output_file(out.with_suffix(".pdf"), "--out")
    try:
        check_frame_size(args.height, args.width)
    except ParameterError as exc:
        raise ParameterError(f"--{exc.name}", str(exc)[len(exc.name) + 2 :]) from None
    anim = None
    if not args.no_animation and args.renderer == "mujoco":
        anim = Path(args.animation) if args.animation else out.with_suffix(".gif")
        if anim.suffix.lower() not in (".gif", ".mp4"):
            raise ParameterError("--animation", f"must be a .gif or .mp4 file, got {anim.name!r}")
        output_file(anim, "--animation")
    elif args.animation:
        raise ParameterError("--animation", "no animation is written with --no-animation or "
                                            "--renderer schematic")
    env = ThrowEnv(args.profile, nthread=0)
    summary = env.rollout(theta).summary()
    written = [out, out.with_suffix(".pdf")] + ([anim] if anim is not None else [])
    # All or nothing: every file is rendered under a temporary name next to its target and
    # renamed only when all of them exist (a failed animation leaves no PNG or PDF).
    tag = f".{os.getpid()}.{os.urandom(4).hex()}.partial"
    staged = [p.with_name(f".{p.stem}{tag}{p.suffix}") for p in written]
    try:
        filmstrip(theta, out_path=staged[0], env=env, height=args.height, width=args.width,
                  renderer=args.renderer)
        if anim is not None:
            animation(theta, out_path=staged[2], env=env, height=args.height, width=args.width)
        for tmp, final in zip(staged, written, strict=True):
            os.replace(tmp, final)
    finally:
        for tmp in staged:
            tmp.unlink(missing_ok=True)
    if args.json:
        print(dumps({"files": [str(p) for p in written], **summary}))
    else:
        for p in written:
            print(p)
        if summary["diverged"]:
            print(f"warning: the throw diverged at control step {summary['diverged_at_step']}; "
                  "the frames stop at its last valid state", file=sys.stderr)
    return 0


def register(subparsers) -> None:
    parser = subparser(
        subparsers, "throw",
        help="ball-throwing 2-link pendulum: rewards and renders",
        description="The policy-search task: a 2-link arm driven by two 5-basis DMPs throws a "
                    "ball at the target (2, 1). Profiles: course (exact course dynamics in "
                    "MuJoCo) and physical (1 m / 1 kg rods, gravity, a ball held rigidly until the release).",
        epilog=examples(
            "robolearn throw reward --theta 0,0,0,0,0,0,0,0,0,0",
            "robolearn throw reward --profile physical --theta 300,100,-200,500,200,"
            "-300,400,100,0,-100 --json",
            "robolearn throw render --theta 300,100,-200,500,200,-300,400,100,0,-100 "
            "--out throw.png",
        ),
    )
    sub = parser.add_subparsers(dest="throw_command", metavar="SUBCOMMAND",
                                parser_class=type(parser))
    sub.required = True

    rew = subparser(sub, "reward", help="reward of one throw",
                    epilog=examples("robolearn throw reward --theta 0,0,0,0,0,0,0,0,0,0 --json"))
    _add_theta(rew)
    rew.add_argument("--torque-limit", type=float, default=None, metavar="NM",
                     help="physical profile: joint torque bound (N m)")
    rew.add_argument("--ground", action="store_true",
                     help="physical profile: ball-ground contact (plane at z = -2.5 m)")
    add_common(rew)
    physical = Rule({"--profile": ("physical",)})
    option_rules(rew, {"--theta": ALWAYS, "--profile": ALWAYS, "--torque-limit": physical,
                       "--ground": physical})
    rew.set_defaults(func=_reward)

    ren = subparser(sub, "render", help="headless filmstrip PNG/PDF and GIF/MP4 of a throw",
                    epilog=examples("robolearn throw render --theta 0,0,0,0,0,0,0,0,0,0 "
                                    "--out throw.png --animation throw.gif"))
    _add_theta(ren)
    ren.add_argument("--out", required=True, metavar="FILE.png",
                     help="filmstrip PNG (a PDF is written next to it)")
    ren.add_argument("--animation", default=None, metavar="FILE",
                     help="animation path, .gif or .mp4 (default: FILE.gif next to --out)")
    ren.add_argument("--no-animation", action="store_true", help="only the filmstrip")
    ren.add_argument("--renderer", choices=["mujoco", "schematic"], default="mujoco",
                     help="mujoco: off-screen MuJoCo frames (needs EGL or OSMesa); schematic: "
                          "matplotlib drawing of the same states, no GL, no animation")
    ren.add_argument("--width", type=int, default=320, metavar="PX",
                     help="frame width in pixels, 16..4096 (aspect at most 8:1; default 320)")
    ren.add_argument("--height", type=int, default=240, metavar="PX",
                     help="frame height in pixels, 16..4096 (default 240)")
    add_common(ren)
    mujoco = Rule({"--renderer": ("mujoco",)})
    option_rules(ren, {"--theta": ALWAYS, "--profile": ALWAYS, "--out": ALWAYS,
                       "--renderer": ALWAYS, "--width": mujoco, "--height": mujoco,
                       "--no-animation": mujoco,
                       "--animation": Rule({"--renderer": ("mujoco",)}, excludes=("--no-animation",))})
    ren.set_defaults(func=_render)


if __name__ == "__main__":  # pragma: no cover
    from robolearn.cli import main

    sys.exit(main(["throw", *sys.argv[1:]]))

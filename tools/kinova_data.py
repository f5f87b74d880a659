"""Trim the real Kinova Gen3 logs into the package's example data (run once, by hand).

``python -m tools.kinova_data SRC`` reads the four CSV logs of SRC (the CC0 logs of the
public repository ``wissem01chiha/dynamic-identification``, folder ``pyDynaMapp/data/kinova/``,
commit 3b3baef) and writes ``robolearn/data/kinova_gen3/<name>.csv`` in the plain log layout
(:mod:`robolearn.logs`) with the Menagerie Gen3's joint names:

- ``t`` [s]: the source's ``Time`` is a sample index at 1 kHz, so ``t = Time / 1000``;
- ``q_joint_k``, ``dq_joint_k``: ``Position<k>`` [rad], ``Velocity<k>`` [rad/s];
- ``u_joint_k``: ``TorqueCur<k>`` [N m], the torque from motor current, the one channel that
  is alive in every file (see ``robolearn/data/kinova_gen3/README.md``);
- ``torque_joint_k``, ``torquesm_joint_k``: the ``Torque`` and ``TorqueSm`` channels, kept
  so that the channel choice can be checked (the log reader ignores them).

Every row is kept as logged (stale repeats included); only the columns are trimmed and the
numbers rounded (positions and velocities to 6 significant digits, torques to 4), which
keeps the four files at about 3.5 MB together.
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
OUT = ROOT / "robolearn" / "data" / "kinova_gen3"
FILES = ("RunTrajectory1", "Trajectory1", "RecordTrajectory_quadratic", "opti_traj_testing1")
JOINTS = tuple(f"joint_{k}" for k in range(1, 8))
#: source channel -> shipped column prefix
CHANNELS = {"TorqueCur": "u", "Torque": "torque", "TorqueSm": "torquesm"}


def _fmt(x: float, digits: int) -> str:
    s = f"{x:.{digits}g}"
    return "0" if s in ("0", "-0") else s


def trim(src: Path, name: str) -> Path:
    """Write the trimmed copy of ``src/<name>.csv``; returns its path."""
    path = src / f"{name}.csv"
    header = path.read_text().splitlines()[0].split(",")
    table = np.genfromtxt(path, delimiter=",", skip_header=1)
    col = {h: table[:, i] for i, h in enumerate(header)}
    names = ["t"] + [f"q_{j}" for j in JOINTS] + [f"dq_{j}" for j in JOINTS]
    blocks = [(col["Time"] / 1000.0, 6)]
    blocks += [(col[f"Position{k}"], 6) for k in range(1, 8)]
    blocks += [(col[f"Velocity{k}"], 6) for k in range(1, 8)]
    for channel, prefix in CHANNELS.items():
        names += [f"{prefix}_{j}" for j in JOINTS]
        blocks += [(col[f"{channel}{k}"], 4) for k in range(1, 8)]
    data = np.column_stack([b for b, _ in blocks])
    if not np.all(np.isfinite(data)):
        raise SystemExit(f"{path}: non-finite values in the kept columns")
    digits = [d for _, d in blocks]
    lines = [",".join(names)]
    lines += [",".join(_fmt(v, d) for v, d in zip(row, digits, strict=True)) for row in data]
    OUT.mkdir(parents=True, exist_ok=True)
    out = OUT / f"{name}.csv"
    out.write_text("\n".join(lines) + "\n")
    return out


def main(argv: list[str] | None = None) -> int:
    argv = sys.argv[1:] if argv is None else argv
    if len(argv) != 1:
        raise SystemExit("usage: python -m tools.kinova_data SRC")
    for name in FILES:
        out = trim(Path(argv[0]), name)
        print(f"{out.relative_to(ROOT)}: {out.stat().st_size / 1e6:.2f} MB")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

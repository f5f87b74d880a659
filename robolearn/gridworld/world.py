"""Grid worlds: symbol grids loaded from text, rewards per symbol, transition models.

Cells are indexed ``(row, column)`` from 0 with row 0 at the top; the flat state id
is ``row * n_cols + column``.  The course text numbers cells from 1, so its state
"(9,4)" is ``(8, 3)`` here.

Actions: ``0`` down (row + 1), ``1`` right (column + 1), ``2`` up (row - 1),
``3`` left (column - 1), ``4`` stay.  The grid is walled: a move off the grid
leaves the robot where it is.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from importlib import resources
from pathlib import Path

import numpy as np

from robolearn import validate
from robolearn.errors import ArgumentTypeError, DataFormatError, ParameterError
from robolearn.mdp import MDP

__all__ = [
    "ACTION_ARROWS",
    "ACTION_DELTAS",
    "ACTION_NAMES",
    "COURSE_REWARDS",
    "COURSE_SLIP",
    "DETERMINISTIC",
    "DOWN",
    "LEFT",
    "MAX_GRID_BYTES",
    "N_ACTIONS",
    "PERPENDICULAR",
    "RIGHT",
    "SPARSE_BYTES_PER_STATE",
    "STAY",
    "SYMBOL_NAMES",
    "UP",
    "GridWorld",
    "StochasticModel",
    "course_grid_path",
    "course_world",
    "neighbours",
    "resolve_model",
    "transition_model",
]

DOWN, RIGHT, UP, LEFT, STAY = 0, 1, 2, 3, 4
ACTION_NAMES: tuple[str, ...] = ("down", "right", "up", "left", "stay")
ACTION_ARROWS: tuple[str, ...] = ("v", ">", "^", "<", "o")
#: (d_row, d_col) of each action.
ACTION_DELTAS: tuple[tuple[int, int], ...] = ((1, 0), (0, 1), (-1, 0), (0, -1), (0, 0))
N_ACTIONS = 5

#: Rewards of the course symbols.
COURSE_REWARDS: dict[str, float] = {
    "0": 0.0,
    "O": -1e5,  # dangerous (passable)
    "D": 35.0,  # dirt
    "W": -100.0,  # water
    "C": -3000.0,  # cat
    "T": 1000.0,  # toy
}
#: Largest grid file :meth:`GridWorld.load` reads (two bytes a cell: ~1e8 cells).
MAX_GRID_BYTES = 256 * 2**20
SYMBOL_NAMES: dict[str, str] = {
    "0": "empty", "O": "dangerous", "D": "dirt", "W": "water", "C": "cat", "T": "toy",
}


@dataclass(frozen=True)
class StochasticModel:
    """Outcome probabilities of a move.

    A move reaches its target with ``success``, slips to each of the two
    perpendicular neighbours with ``slip`` and stays put with ``fail``; ``stay`` is
    always certain.  Blocked outcomes (walls) leave the robot in place.
    """

    success: float = 0.7
    slip: float = 0.1
    fail: float = 0.1

    def __post_init__(self) -> None:
        for name in ("success", "slip", "fail"):
            validate.probability(name, getattr(self, name))
        total = self.success + 2 * self.slip + self.fail
        if abs(total - 1.0) > 1e-12:
            raise ParameterError(
                "stochastic model", f"success + 2*slip + fail must be 1, got {total!r}"
            )


DETERMINISTIC = StochasticModel(1.0, 0.0, 0.0)
COURSE_SLIP = StochasticModel(0.7, 0.1, 0.1)


def resolve_model(stochastic: bool | StochasticModel) -> StochasticModel:
    """``False`` -> deterministic, ``True`` -> the course's 0.7/0.1/0.1 model."""
    if isinstance(stochastic, StochasticModel):
        return stochastic
    if not isinstance(stochastic, bool | np.bool_):
        raise ArgumentTypeError("stochastic", "must be True, False or a StochasticModel, got "
                                f"{type(stochastic).__name__}")
    return COURSE_SLIP if stochastic else DETERMINISTIC


@dataclass(frozen=True)
class GridWorld:
    """A rectangular world of symbols with a reward per cell.

    Attributes
    ----------
    symbols : (rows, cols) array of str
    rewards : (rows, cols) float array
    """

    symbols: np.ndarray
    rewards: np.ndarray

    @property
    def shape(self) -> tuple[int, int]:
        return (int(self.rewards.shape[0]), int(self.rewards.shape[1]))

    @property
    def n_states(self) -> int:
        return int(self.rewards.size)

    def state(self, row: int, col: int) -> int:
        """Flat state id of ``(row, col)``; :class:`ParameterError` when off the grid."""
        row, col = validate.integer("row", row), validate.integer("col", col)
        self.check_cell(row, col, "row/col")
        return row * self.shape[1] + col

    def cell(self, state: int) -> tuple[int, int]:
        """``(row, col)`` of a flat state id."""
        state = validate.integer("state", state)
        if not 0 <= state < self.n_states:
            raise ParameterError("state", f"must lie in [0, {self.n_states}), got {state}")
        r, c = divmod(int(state), self.shape[1])
        return (r, c)

    def check_cell(self, row: int, col: int, name: str = "state") -> None:
        """:class:`ParameterError` naming ``name`` unless ``(row, col)`` is a cell of the grid."""
        validate.instance("name", name, str)
        row, col = validate.integer(name, row), validate.integer(name, col)
        n, m = self.shape
        if not (0 <= row < n and 0 <= col < m):
            raise ParameterError(
                name, f"cell ({row}, {col}) is off the {n} x {m} grid "
                f"(rows 0..{n - 1}, columns 0..{m - 1})"
            )

    @classmethod
    def from_symbols(
        cls, symbols: np.ndarray, rewards: Mapping[str, float] | None = None
    ) -> GridWorld:
        """Build from a 2-D symbol array and a symbol -> reward table."""
        table = dict(COURSE_REWARDS if rewards is None else rewards)
        for k, v in table.items():
            if not math.isfinite(float(v)):
                raise ParameterError("rewards", f"symbol {k!r} has a non-finite reward {v!r}")
        sym = np.asarray(symbols, dtype=str)
        if sym.ndim != 2 or sym.size == 0:
            raise ParameterError("symbols", "must be a non-empty 2-D array")
        unknown = sorted(set(np.unique(sym)) - set(table))
        if unknown:
            raise ParameterError(
                "symbols", f"unknown symbol(s) {unknown} (known: {sorted(table)})"
            )
        keys = np.array(sorted(table))
        vals = np.array([float(table[k]) for k in keys])
        rew = vals[np.searchsorted(keys, sym)]
        return cls(symbols=sym, rewards=rew)

    @classmethod
    def from_text(
        cls,
        text: str,
        rewards: Mapping[str, float] | None = None,
        *,
        source: str = "<text>",
    ) -> GridWorld:
        """Parse a grid: one row per line, symbols separated by spaces (or one per character).

        Blank lines and lines starting with ``#`` are ignored.  Every symbol must be
        a key of ``rewards`` (default :data:`COURSE_REWARDS`).

        Raises
        ------
        DataFormatError
            Naming ``source`` and the line/column of an unknown symbol, a ragged row or an
            empty grid.
        """
        validate.instance("text", text, str)
        if rewards is not None:
            validate.instance("rewards", rewards, Mapping, "mapping of symbol to reward")
        table = dict(COURSE_REWARDS if rewards is None else rewards)
        known = set(table)
        rows: list[list[str]] = []
        width = None
        for lineno, raw in enumerate(text.splitlines(), start=1):
            line = raw.strip()
            if not line or line.startswith("#"):
                continue
            parts = line.split()  # whitespace inside a (stripped) line <=> several parts
            cells = parts if len(parts) > 1 else list(line)
            if not known.issuperset(cells):  # the common case is checked at C speed
                col, s = next((i, c) for i, c in enumerate(cells, start=1) if c not in known)
                raise DataFormatError(
                    source,
                    f"unknown symbol {s!r} (known: {' '.join(sorted(table))})",
                    line=lineno,
                    column=col,
                )
            if width is None:
                width = len(cells)
            elif len(cells) != width:
                raise DataFormatError(
                    source, f"ragged row: {len(cells)} cells, expected {width}", line=lineno
                )
            rows.append(cells)
        if not rows:
            raise DataFormatError(source, "empty grid (no rows of symbols)")
        return cls.from_symbols(np.array(rows, dtype=str), table)

    @classmethod
    def load(cls, path: str | Path, rewards: Mapping[str, float] | None = None) -> GridWorld:
        """Read a grid file (see :meth:`from_text`).

        A missing file is a :class:`~robolearn.errors.MissingFileError` (also a
        ``FileNotFoundError``), a path of the wrong type an
        :class:`~robolearn.errors.ArgumentTypeError` (also a ``TypeError``).
        """
        from robolearn.io import input_path

        path = input_path(path, "path")
        if path.is_dir():
            raise DataFormatError(path, "is a directory, not a grid file")
        if path.exists():
            if not path.is_file():  # /dev/zero, a FIFO: reading could never end
                raise DataFormatError(path, "not a regular file")
            size = path.stat().st_size
            if size > MAX_GRID_BYTES:
                raise DataFormatError(
                    path, f"{size / 2**20:.0f} MiB is far beyond a grid file "
                    f"(at most {MAX_GRID_BYTES // 2**20} MiB, about 1e8 cells)"
                )
        try:
            text = path.read_text(encoding="utf-8")
        except UnicodeDecodeError as exc:
            raise DataFormatError(path, f"not a UTF-8 text file ({exc.reason})") from None
        return cls.from_text(text, rewards, source=str(path))

    def to_text(self) -> str:
        """Inverse of :meth:`from_text` (space-separated)."""
        return "\n".join(" ".join(row) for row in self.symbols) + "\n"

    def tile(self, rows: int, cols: int) -> GridWorld:
        """Repeat the world periodically and crop it to ``rows x cols`` (benchmark worlds)."""
        rows, cols = validate.positive_int("rows", rows), validate.positive_int("cols", cols)
        validate.check_memory("rows/cols", rows * cols * (self.symbols.itemsize
                                                        + self.rewards.itemsize),
                              f"a {rows} x {cols} world")
        n, m = self.shape
        reps = (-(-rows // n), -(-cols // m))
        return GridWorld(
            symbols=np.tile(self.symbols, reps)[:rows, :cols].copy(),
            rewards=np.tile(self.rewards, reps)[:rows, :cols].copy(),
        )


def course_grid_path() -> Path:
    """Path of the course grid shipped as package data."""
    return Path(str(resources.files("robolearn.gridworld").joinpath("course.txt")))


def course_world() -> GridWorld:
    """The course's 9 x 10 grid world with :data:`COURSE_REWARDS`."""
    return GridWorld.load(course_grid_path())


def neighbours(shape: tuple[int, int]) -> np.ndarray:
    """Target state of every action from every state, shape ``(5, S)``; walls keep the state."""
    if (isinstance(shape, str | bytes) or not isinstance(shape, tuple | list | np.ndarray)
            or np.ndim(shape) != 1 or len(shape) != 2):
        raise ArgumentTypeError("shape", f"must be (rows, columns), got {shape!r}")
    n, m = (validate.positive_int("shape", v) for v in shape)
    validate.check_memory("shape", 3 * N_ACTIONS * n * m * np.dtype(np.intp).itemsize,
                          f"the neighbours of {n} x {m} states")
    r, c = np.divmod(np.arange(n * m), m)
    out = np.empty((N_ACTIONS, n * m), dtype=np.intp)
    for a, (dr, dc) in enumerate(ACTION_DELTAS):
        rr = np.clip(r + dr, 0, n - 1)
        cc = np.clip(c + dc, 0, m - 1)
        out[a] = rr * m + cc
    return out


#: Peak bytes per state of :func:`transition_model` (17 non-zeros a state as COO triplets,
#: then CSR) and of the sparse solvers' work arrays.
SPARSE_BYTES_PER_STATE = 1200  # measured peak: ~1170 (tracemalloc, 300 x 300)

#: The two actions perpendicular to each move (slip targets).
PERPENDICULAR: tuple[tuple[int, int], ...] = ((LEFT, RIGHT), (UP, DOWN), (LEFT, RIGHT), (UP, DOWN))


def transition_model(
    world: GridWorld, stochastic: bool | StochasticModel = False
) -> MDP:
    """The world as a sparse :class:`~robolearn.mdp.MDP` (per-state rewards).

    ``stochastic=False`` is deterministic, ``True`` the course model (0.7 success,
    0.1 slip to each side, 0.1 stay), or pass a :class:`StochasticModel`.
    """
    validate.instance("world", world, GridWorld)
    model = resolve_model(stochastic)
    S = world.n_states
    validate.check_memory("world", S * SPARSE_BYTES_PER_STATE,
                          f"the sparse transition model of {S} states")
    nb = neighbours(world.shape)
    states = np.arange(S)
    rows, cols, vals = [], [], []
    for a in range(4):
        outcomes = [
            (nb[a], model.success),
            (nb[PERPENDICULAR[a][0]], model.slip),
            (nb[PERPENDICULAR[a][1]], model.slip),
            (states, model.fail),
        ]
        for target, p in outcomes:
            if p > 0:
                rows.append(a * S + states)
                cols.append(target)
                vals.append(np.full(S, p))
    rows.append(STAY * S + states)
    cols.append(states)
    vals.append(np.ones(S))
    import scipy.sparse as sp  # only here: importing the grid world stays light

    P = sp.coo_array(
        (np.concatenate(vals), (np.concatenate(rows), np.concatenate(cols))),
        shape=(N_ACTIONS * S, S),
    ).tocsr()  # duplicates (wall hits) are summed
    return MDP.from_transitions(P, world.rewards.ravel())

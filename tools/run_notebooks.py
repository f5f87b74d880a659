"""Execute the notebooks into ``.ipynb`` files: the one path ``make notebooks`` and the tests take.

    python -m tools.run_notebooks [--out DIR] [NOTEBOOK ...]

Each jupytext percent script ``notebooks/NN_name.py`` is read with jupytext and executed
with nbclient in a fresh kernel, the one its own ``kernelspec`` header names (a notebook
without one is refused: ``jupytext --execute`` would then look for a kernel whose command
is this very interpreter, which a fresh virtual environment's ``python3`` kernel is not).
The kernel starts in ``notebooks/``, with ``ROBOLEARN_OUT=DIR`` so that the figures a
notebook saves land next to its ``DIR/NN_name.ipynb``, which is written even when a cell
fails (the traceback is in it). The first failing notebook stops the run (exit status 1).
"""

from __future__ import annotations

import argparse
import os
import sys
from collections.abc import Iterator, Mapping, Sequence
from contextlib import contextmanager
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
NOTEBOOKS = sorted((ROOT / "notebooks").glob("[0-9][0-9]_*.py"))


class NotebookError(RuntimeError):
    """A notebook has no kernelspec or one of its cells failed."""


@contextmanager
def _environment(env: Mapping[str, str]) -> Iterator[None]:
    """This process's environment replaced by ``env`` (the kernel inherits it)."""
    saved = dict(os.environ)
    os.environ.clear()
    os.environ.update(env)
    try:
        yield
    finally:
        os.environ.clear()
        os.environ.update(saved)


def run(notebook: str | os.PathLike, out_dir: str | os.PathLike, env: Mapping[str, str] | None = None,
        timeout: float = 600) -> Path:
    """Execute ``notebook`` into ``out_dir/<stem>.ipynb`` and return that path.

    ``env`` is the kernel's environment (default: this process's); ``ROBOLEARN_OUT`` is set
    to ``out_dir``. ``timeout`` bounds each cell in seconds. Raises :class:`NotebookError`.
    """
    import jupytext
    import nbformat
    from nbclient import NotebookClient
    from nbclient.exceptions import CellExecutionError

    notebook, out_dir = Path(notebook), Path(out_dir).absolute()
    out_dir.mkdir(parents=True, exist_ok=True)
    nb = jupytext.read(notebook)
    kernel = nb.metadata.get("kernelspec", {}).get("name")
    if not kernel:
        raise NotebookError(f"{notebook}: no kernelspec in the jupytext header")
    target = out_dir / f"{notebook.stem}.ipynb"
    client = NotebookClient(nb, timeout=timeout, kernel_name=kernel,
                            resources={"metadata": {"path": str(notebook.resolve().parent)}})
    full = dict(os.environ if env is None else env) | {"ROBOLEARN_OUT": str(out_dir)}
    try:
        with _environment(full):
            client.execute()
    except CellExecutionError as exc:
        raise NotebookError(f"{notebook}: {exc}") from None
    finally:
        nbformat.write(nb, target)
    return target


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m tools.run_notebooks",
                                     description=__doc__.splitlines()[0])
    parser.add_argument("--out", default="notebook_output", help="output folder (default: notebook_output)")
    parser.add_argument("notebooks", nargs="*", type=Path, help="notebooks to run (default: all)")
    args = parser.parse_args(argv)
    for nb in args.notebooks or NOTEBOOKS:
        print(f"executing {nb.name} ...", flush=True)
        try:
            print(f"wrote {run(nb, args.out)}", flush=True)
        except NotebookError as exc:
            print(f"error: {exc}", file=sys.stderr)
            return 1
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

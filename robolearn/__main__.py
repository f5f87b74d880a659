"""``python -m robolearn`` and the ``robolearn`` console script.

A Ctrl-C at any moment, the CLI's own imports (tqdm, argparse: a few hundred ms)
included, prints one ``error: interrupted`` line and exits 130 instead of a
KeyboardInterrupt traceback from the import machinery; this module imports nothing of
robolearn before its guard is in place.
"""

import signal
import sys

__all__ = ["main"]

EXIT_INTERRUPTED = 130


def _interrupted() -> int:
    try:
        signal.signal(signal.SIGINT, signal.SIG_IGN)  # a second Ctrl-C cannot cut the line
        sys.stderr.write("error: interrupted\n")
        sys.stderr.flush()
    except (KeyboardInterrupt, OSError, ValueError):  # pragma: no cover - stderr gone
        pass
    return EXIT_INTERRUPTED


def main() -> int:
    """Run the CLI (:func:`robolearn.cli.main`) with interrupts guarded from the first import."""
    try:
        try:  # the start-up guard of robolearn/__init__ hands over to KeyboardInterrupt here
            handler = signal.getsignal(signal.SIGINT)
            if getattr(handler, "__module__", None) == "robolearn":  # the guard, not a caller's
                signal.signal(signal.SIGINT, signal.default_int_handler)
        except ValueError:  # pragma: no cover - not the main thread
            pass
        from robolearn.cli import main as cli_main

        code = cli_main()
    except KeyboardInterrupt:
        return _interrupted()
    try:  # the interpreter's exit (thread joins, atexit) is not interruptible into a traceback
        signal.signal(signal.SIGINT, signal.SIG_IGN)
    except (ValueError, OSError):  # pragma: no cover - not the main thread
        pass
    return code


if __name__ == "__main__":
    raise SystemExit(main())

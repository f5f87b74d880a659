"""Check a ``robolearn reproduce`` output folder the way a newcomer would look at it.

    python tools/check_report.py [DIR]     (default: reproduce, the full run's folder;
                                            the quick run's is reproduce-quick)

Exits 1 with one line per problem when ``report.md``, ``report.html`` or
``results.json`` is missing or a link in ``report.md`` does not resolve.
"""

from __future__ import annotations

import sys
from pathlib import Path

from robolearn.report import check_report, links


def main(argv: list[str] | None = None) -> int:
    args = sys.argv[1:] if argv is None else argv
    out = Path(args[0] if args else "reproduce")
    problems = check_report(out)
    for problem in problems:
        print(f"error: {problem}", file=sys.stderr)
    if problems:
        return 1
    n = len(links((out / "report.md").read_text(encoding="utf-8")))
    print(f"{out}: report.md, report.html and results.json present; all {n} links resolve")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

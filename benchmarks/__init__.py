"""robolearn's benchmarks: every ``bench_*.py`` module defines ``run(quick) -> list[dict]``.

Each row: ``benchmark``, ``case``, ``value``, ``unit``, ``baseline`` (what the
ratio compares against, measured in the same process), ``ratio`` and
``target``. Run them all with ``python -m benchmarks`` (``--quick`` for a
short pass, ``--only NAME`` to select).
"""

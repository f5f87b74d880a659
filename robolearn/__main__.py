"""``python -m robolearn`` runs the CLI."""

from robolearn.cli import main

__all__: list[str] = []

raise SystemExit(main())

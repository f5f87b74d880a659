"""``python -m robolearn`` runs the CLI."""

from robolearn.cli import main

raise SystemExit(main())

"""Data files shipped inside the package (see ``README.md`` beside this file)."""

__all__: list[str] = []

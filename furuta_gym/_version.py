"""The package version, in a module that imports nothing (so that every module may import it)."""

__version__ = "0.2.0"  # = pyproject.toml's version (tested); see CHANGELOG.md

"""proxexp: proximity-sensing in-hand manipulation experiments (sim and real hand)."""

from importlib.metadata import version

# One source for the version: the package metadata (pyproject.toml), as `proxexp --version`.
__version__ = version("proxexp")

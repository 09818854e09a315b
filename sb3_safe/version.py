"""The package version, read from ``version.txt`` (as SB3 does), importable without the rest of the package."""

from pathlib import Path

__version__ = (Path(__file__).parent / "version.txt").read_text().strip()

"""``files.sha256``: the SHA-256 of every raw per-run file of a committed results folder (``sha256sum`` format).

The tables of a results folder are recomputed from its raw files by the tests; a digest list makes a change to a
raw file that moves no figure of the tables (a training log column, an episode outside every window) fail too.
:func:`export_results` writes it for a benchmark; ``benchmarks/marathon_trpo.py`` for the marathon's files.
Check a folder by hand with ``cd FOLDER && sha256sum -c files.sha256``.
"""

from __future__ import annotations

import hashlib
from collections.abc import Iterable
from pathlib import Path

DIGEST_FILE = "files.sha256"
#: the raw files of a benchmark folder (``sb3-safe benchmark``'s export)
BENCHMARK_RAW = ("runs/*/*/seed_*/result.json", "runs/*/*/seed_*/config.json", "runs/*/*/seed_*/progress.csv",
                 "runs/*/*/seed_*/episodes.csv.gz", "runs/*/*/seed_*/eval_episodes.csv")  # fmt: skip


def _sha256(path: Path) -> str:
    return hashlib.sha256(path.read_bytes()).hexdigest()


def raw_files(folder: str | Path, patterns: Iterable[str] = BENCHMARK_RAW) -> list[Path]:
    """The files of ``folder`` matching ``patterns``, sorted, relative to ``folder``."""
    folder = Path(folder)
    return sorted({p.relative_to(folder) for pattern in patterns for p in folder.glob(pattern) if p.is_file()})


def write_digests(folder: str | Path, patterns: Iterable[str] = BENCHMARK_RAW) -> Path:
    """Write ``folder/files.sha256`` for the raw files of ``patterns`` (the patterns are its first line)."""
    folder = Path(folder)
    patterns = list(patterns)
    lines = [f"# raw files: {' '.join(patterns)}"]
    lines += [f"{_sha256(folder / name)}  {name.as_posix()}" for name in raw_files(folder, patterns)]
    path = folder / DIGEST_FILE
    path.write_text("\n".join(lines) + "\n")
    return path


def verify_digests(folder: str | Path) -> list[str]:
    """What differs between ``folder``'s raw files and its ``files.sha256``: one line per changed, missing or
    unlisted file; ``[]`` when they agree.

    :raises FileNotFoundError: when the folder has no ``files.sha256``
    """
    folder = Path(folder)
    lines = (folder / DIGEST_FILE).read_text().splitlines()
    patterns = lines[0].removeprefix("# raw files:").split()
    listed: dict[str, str] = {}  # name -> digest; a line is "<digest>  <name>" (sha256sum's format)
    for line in lines[1:]:
        if line.strip():
            digest, name = line.split("  ", 1)
            listed[name] = digest
    problems = []
    for name, digest in listed.items():
        path = folder / name
        if not path.is_file():
            problems.append(f"{name}: missing")
        elif _sha256(path) != digest:
            problems.append(f"{name}: changed since {DIGEST_FILE} was written")
    problems += [f"{name}: not in {DIGEST_FILE}" for name in map(str, raw_files(folder, patterns)) if name not in listed]
    return problems

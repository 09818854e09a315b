"""Files that survive a crash: atomic writes (temporary name, then ``os.replace``) and line-counted logs.

A process killed while writing, or a machine that stops, leaves either the old file or the new one, never half of
one: :func:`atomic_write` writes a temporary file in the same folder, flushes it to the disk, renames it into place
and syncs the folder. The logs a run appends to (``progress.csv``, ``episodes.csv``, Monitor files) are counted in
lines (:func:`count_lines`) when a resume checkpoint is written and cut back to that count
(:func:`truncate_lines`) when the run resumes from it, so that they continue without gaps or duplicate rows;
:class:`ContinuingCSVOutputFormat` then appends to ``progress.csv`` and :class:`IterationOffset` continues its
iteration count.
"""

from __future__ import annotations

import io
import os
from collections.abc import Callable
from typing import Any

from stable_baselines3.common.logger import CSVOutputFormat, KVWriter


def _tmp_path(path: str) -> str:
    directory = os.path.dirname(os.path.abspath(path))
    return os.path.join(directory, f".{os.path.basename(path)}.{os.getpid()}.tmp")


def fsync_dir(directory: str) -> None:
    """Flush a folder's entries (a rename into it) to the disk; a no-op where folders cannot be opened."""
    try:
        fd = os.open(directory, os.O_RDONLY)
    except OSError:
        return
    try:
        os.fsync(fd)
    except OSError:
        pass
    finally:
        os.close(fd)


def atomic_write(path: str, write: Callable[[io.BufferedWriter], object]) -> None:
    """Write ``path`` through a temporary file in the same folder and ``os.replace`` it into place.

    A crash during the write leaves at most a stray ``.tmp`` file, never a half-written file.
    """
    tmp_path = _tmp_path(path)
    try:
        with open(tmp_path, "wb") as file_handler:
            write(file_handler)
            file_handler.flush()
            os.fsync(file_handler.fileno())
        os.replace(tmp_path, path)
        fsync_dir(os.path.dirname(os.path.abspath(path)))
    finally:
        if os.path.exists(tmp_path):
            os.remove(tmp_path)


def atomic_save(path: str, save: Callable[[str], None]) -> None:
    """Like :func:`atomic_write` for savers that take a path (``VecNormalize.save``)."""
    tmp_path = _tmp_path(path)
    try:
        save(tmp_path)
        os.replace(tmp_path, path)
    finally:
        if os.path.exists(tmp_path):
            os.remove(tmp_path)


def sync_file(path: str) -> None:
    """Flush a file that another handle writes to the disk (its rows up to now survive a power loss)."""
    fd = os.open(path, os.O_RDONLY)
    try:
        os.fsync(fd)
    finally:
        os.close(fd)


def count_lines(path: str) -> int:
    """The number of complete lines (newline-terminated) of a text file."""
    count = 0
    with open(path, "rb") as handle:
        for block in iter(lambda: handle.read(1 << 20), b""):
            count += block.count(b"\n")
    return count


def truncate_lines(path: str, lines: int) -> None:
    """Cut ``path`` after its first ``lines`` complete lines (the rows written after a checkpoint go).

    :raises ValueError: when the file has fewer complete lines
    """
    with open(path, "rb+") as handle:
        seen, offset = 0, 0
        if lines > 0:
            for block in iter(lambda: handle.read(1 << 20), b""):
                start = 0
                while seen < lines:
                    index = block.find(b"\n", start)
                    if index < 0:
                        break
                    seen += 1
                    start = index + 1
                if seen == lines:
                    offset += start
                    break
                offset += len(block)
        if seen < lines:
            raise ValueError(f"{path} has {seen} complete lines, fewer than the {lines} to keep.")
        handle.truncate(offset)


class IterationOffset(KVWriter):
    """The first output format of a resumed run's logger: ``time/iterations`` continues the count of the run
    before the resume (SB3 counts the iterations of each ``learn`` call from 1)."""

    def __init__(self, offset: int):
        self.offset = int(offset)

    def write(self, key_values: dict[str, Any], key_excluded: dict[str, tuple[str, ...]], step: int = 0) -> None:
        if "time/iterations" in key_values:
            key_values["time/iterations"] += self.offset  # the same dict goes to the formats after this one

    def close(self) -> None:
        pass


class ContinuingCSVOutputFormat(CSVOutputFormat):
    """SB3's CSV writer that continues an existing file (its header and rows kept) instead of emptying it.

    :param filename: the CSV file; a new one is created when it does not exist or is empty
    """

    def __init__(self, filename: str):
        if not (os.path.isfile(filename) and os.path.getsize(filename) > 0):
            super().__init__(filename)
            return
        self.file = open(filename, "r+")
        header = self.file.readline().rstrip("\n")
        self.keys = header.split(",") if header else []
        self.separator = ","
        self.quotechar = '"'
        self.file.seek(0, os.SEEK_END)

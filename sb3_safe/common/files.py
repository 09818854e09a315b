"""Files that survive a crash: atomic writes (temporary name, then ``os.replace``) and line-counted logs.

A process killed while writing, or a machine that stops, leaves either the old file or the new one, never half of
one: :func:`atomic_write` writes a temporary file in the same folder, flushes it to the disk, renames it into place
and syncs the folder. The logs a run appends to (``progress.csv``, ``episodes.csv``, Monitor files) are counted in
lines (:func:`count_lines`) when a resume checkpoint is written and cut back to that count
(:func:`truncate_lines`) when the run resumes from it, so that they continue without gaps or duplicate rows.
"""

from __future__ import annotations

import os
from collections.abc import Callable
from typing import IO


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


def atomic_write(path: str, write: Callable[[IO[bytes]], None]) -> None:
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

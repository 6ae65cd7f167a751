"""Atomic JSON files: written to a temporary file, flushed to disk, then renamed.

A crash, a full or a read-only disk mid-write leaves the previous file intact
and no temporary behind; the error (DiskWriteError, an OSError with the
errno) names the file and the cause in one line. With `keep_previous` the
file being replaced stays as `<name>.prev.json`, so a checkpoint found corrupt
can be rolled back to the one before it.
"""
from __future__ import annotations

import errno
import json
import os
import shutil
from pathlib import Path
from typing import Any

import numpy as np

#: errors that more free space or a writable disk cure: wait and retry, never give up the state
DISK_ERRNOS = frozenset({errno.ENOSPC, errno.EDQUOT, errno.EROFS, errno.EFBIG})


class DiskWriteError(OSError):
    """A file could not be written; the previous version is kept."""

    def __str__(self) -> str:
        return self.strerror


def _plain(obj: Any) -> Any:
    if isinstance(obj, np.ndarray):
        return obj.tolist()
    if isinstance(obj, np.generic):
        return obj.item()
    raise TypeError(f"cannot store {type(obj).__name__} in a checkpoint")


def previous_path(path: str | Path) -> Path:
    path = Path(path)
    return path.with_name(path.stem + ".prev" + path.suffix)


def write_json(path: str | Path, data: Any, keep_previous: bool = False) -> Path:
    path = Path(path)
    tmp = path.with_name(path.name + ".tmp")
    text = json.dumps(data, default=_plain, indent=1, sort_keys=True) + "\n"
    try:
        with open(tmp, "w") as fh:
            fh.write(text)
            fh.flush()
            os.fsync(fh.fileno())
        if keep_previous and path.exists():
            prev, link = previous_path(path), path.with_name(path.name + ".prev.tmp")
            link.unlink(missing_ok=True)
            try:
                os.link(path, link)   # no copy: the old file itself, under a second name
            except OSError as exc:
                if exc.errno in DISK_ERRNOS:
                    raise
                shutil.copyfile(path, link)  # a file system without hard links
            os.replace(link, prev)
        os.replace(tmp, path)
    except OSError as exc:
        for leftover in (tmp, path.with_name(path.name + ".prev.tmp")):
            try:
                leftover.unlink(missing_ok=True)
            except OSError:
                pass  # a read-only disk: the first error is the one to report
        why = exc.strerror or str(exc)
        raise DiskWriteError(exc.errno, f"could not write {path}: {why}; the previous version is kept "
                                        "(free disk space, make it writable, or choose another folder)") from exc
    return path


def read_json(path: str | Path) -> Any:
    path = Path(path)
    try:
        return json.loads(path.read_text())
    except (json.JSONDecodeError, UnicodeDecodeError) as exc:
        raise ValueError(f"{path}: corrupt JSON ({exc}); restore it or start afresh") from None

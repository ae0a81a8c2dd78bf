"""Atomic file writes and output-folder checks shared by every command."""

from __future__ import annotations

import os
import tempfile
from pathlib import Path

from .errors import InputError


def ensure_writable_dir(path: str | Path, field: str = "--out") -> Path:
    """Create `path` if needed and prove it is writable, or raise InputError naming the field."""
    path = Path(path)
    if path.exists() and not path.is_dir():
        raise InputError(f"{field}: {path} exists and is not a folder")
    try:
        path.mkdir(parents=True, exist_ok=True)
        with tempfile.NamedTemporaryFile(dir=path, prefix=".probe-"):
            pass
    except OSError as e:
        raise InputError(f"{field}: folder {path} is not writable ({e.strerror})") from None
    return path


def ensure_writable_file(path: str | Path, field: str = "--out") -> Path:
    path = Path(path)
    ensure_writable_dir(path.parent if str(path.parent) else Path("."), field)
    if path.exists() and path.is_dir():
        raise InputError(f"{field}: {path} is a folder, expected a file name")
    return path


def _umask() -> int:
    mask = os.umask(0o022)
    os.umask(mask)
    return mask


def atomic_write(path: str | Path, data: bytes | str) -> Path:
    """Write via a temporary file in the same folder and rename: readers never see half a file."""
    path = Path(path)
    payload = data.encode() if isinstance(data, str) else data
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    try:
        with os.fdopen(fd, "wb") as fh:
            fh.write(payload)
            fh.flush()
            os.fsync(fh.fileno())
        os.chmod(tmp, 0o666 & ~_umask())  # mkstemp makes 0600; give the file the usual mode
        os.replace(tmp, path)
    except BaseException:
        try:
            os.unlink(tmp)
        except OSError:
            pass
        raise
    return path


def read_journal(path: str | Path) -> tuple[list[dict], int]:
    """The complete JSON lines of an append-only journal, and the byte length they take; a torn or
    unreadable tail (a kill mid-write) ends the list. A missing file is an empty journal."""
    import json

    path = Path(path)
    if not path.exists():
        return [], 0
    entries, good = [], 0
    for line in path.read_bytes().splitlines(keepends=True):
        if not line.endswith(b"\n"):
            break
        try:
            entries.append(json.loads(line))
        except ValueError:  # not JSON, or not UTF-8: a torn or unreadable tail
            break
        good += len(line)
    return entries, good

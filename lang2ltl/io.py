"""Atomic file output: nothing a user ran is lost to a half-written file.

Every file the project writes goes through these helpers: the data is written to
a temporary file in the destination directory and renamed over the target, so a
reader sees either the old file or the complete new one.
"""
from __future__ import annotations

import json
import os
import tempfile
from pathlib import Path
from typing import Any

from .errors import BadInput


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


def publish_mode(path: str | os.PathLike) -> None:
    """Give a finished temporary file the mode a plain ``open`` would (mkstemp makes it 0600)."""
    os.chmod(path, 0o666 & ~_umask())


def _check_parent(path: Path) -> None:
    parent = path.parent if str(path.parent) else Path(".")
    if not parent.is_dir():
        raise BadInput(f"{path}: directory {parent} does not exist")
    if not os.access(parent, os.W_OK):
        raise BadInput(f"{path}: directory {parent} is not writable")


def atomic_write_bytes(path: str | os.PathLike, data: bytes) -> Path:
    """Write ``data`` to ``path`` atomically; return the path."""
    path = Path(path)
    _check_parent(path)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent or ".")
    try:
        with os.fdopen(fd, "wb") as fh:
            fh.write(data)
            fh.flush()
            os.fsync(fh.fileno())
        publish_mode(tmp)
        os.replace(tmp, path)
    except BaseException:
        try:
            os.unlink(tmp)
        except FileNotFoundError:
            pass
        raise
    return path


def atomic_write_text(path: str | os.PathLike, text: str) -> Path:
    """Write UTF-8 ``text`` to ``path`` atomically."""
    return atomic_write_bytes(path, text.encode("utf-8"))


def atomic_write_json(path: str | os.PathLike, obj: Any, indent: int | None = 2) -> Path:
    """Write ``obj`` as JSON (trailing newline) to ``path`` atomically."""
    return atomic_write_text(path, json.dumps(obj, indent=indent, sort_keys=False) + "\n")


def temp_path_for(path: str | os.PathLike) -> Path:
    """A temporary sibling of ``path`` for writers that need a file name (video encoders).

    Call :func:`publish_mode` on it and rename it over ``path`` with :func:`os.replace`
    when the file is complete.
    """
    path = Path(path)
    _check_parent(path)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=path.suffix or ".tmp", dir=path.parent or ".")
    os.close(fd)
    return Path(tmp)


MAX_INPUT_BYTES = 2_000_000


def read_text_file(path: str | os.PathLike, what: str = "file", limit: int = MAX_INPUT_BYTES) -> str:
    """Read a user's text file with a size limit and a one-line error on failure."""
    path = Path(path)
    try:
        size = path.stat().st_size
    except FileNotFoundError:
        raise BadInput(f"{path}: no such {what}") from None
    except OSError as exc:
        raise BadInput(f"{path}: cannot read {what}: {exc.strerror}") from None
    if path.is_dir():
        raise BadInput(f"{path}: is a directory, expected a {what}")
    if size > limit:
        raise BadInput(f"{path}: {what} is {size} bytes, over the {limit}-byte limit")
    try:
        return path.read_text(encoding="utf-8")
    except UnicodeDecodeError as exc:
        raise BadInput(f"{path}: {what} is not UTF-8 text (byte {exc.start})") from None
    except OSError as exc:
        raise BadInput(f"{path}: cannot read {what}: {exc.strerror}") from None


def load_json_file(path: str | os.PathLike, what: str = "JSON file", limit: int = MAX_INPUT_BYTES) -> Any:
    """Parse a user's JSON file; malformed JSON is a one-line error with line and column."""
    text = read_text_file(path, what, limit)
    if not text.strip():
        raise BadInput(f"{path}: {what} is empty")
    try:
        return json.loads(text)
    except json.JSONDecodeError as exc:
        raise BadInput(f"{path}:{exc.lineno}:{exc.colno}: malformed JSON: {exc.msg}") from None

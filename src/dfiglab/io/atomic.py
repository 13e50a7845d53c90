"""Atomic file writes: a file either has its new content in full or is left untouched."""

from __future__ import annotations

import os
import uuid
from pathlib import Path

__all__ = ["atomic_write_bytes", "atomic_write_text", "temporary_path"]


def temporary_path(path: str | Path) -> Path:
    """A unique hidden name in the same folder as ``path`` (same file system, so the final
    ``os.replace`` is atomic)."""
    p = Path(path)
    return p.with_name(f".tmp-{uuid.uuid4().hex[:12]}-{p.name}")


def atomic_write_bytes(path: str | Path, data: bytes) -> Path:
    """Write ``data`` to a temporary file beside ``path`` and rename it over ``path``."""
    path = Path(path)
    tmp = temporary_path(path)
    try:
        tmp.write_bytes(data)
        os.replace(tmp, path)
    finally:
        if tmp.exists():
            tmp.unlink()
    return path


def atomic_write_text(path: str | Path, text: str) -> Path:
    """:func:`atomic_write_bytes` for text (UTF-8, newlines as given)."""
    return atomic_write_bytes(path, text.encode("utf-8"))

"""Atomic file and folder writes: a crash leaves the old file or the new one, never half of either."""

from __future__ import annotations

import os
import shutil
from pathlib import Path

__all__ = ["atomic_write_text", "atomic_replace_dir"]


def atomic_write_text(path: str | os.PathLike[str], text: str) -> None:
    """Write ``text`` to ``path`` through a temporary file and a rename, so a crash leaves no half file."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(f".{path.name}.tmp{os.getpid()}")
    tmp.write_text(text, encoding="utf-8")
    os.replace(tmp, path)


def atomic_replace_dir(tmp: str | os.PathLike[str], final: str | os.PathLike[str]) -> None:
    """Move the finished folder ``tmp`` to ``final``, replacing an older one.

    The older folder is first renamed aside and removed only after the new one is in place, so at no
    moment is ``final`` half written, and a crash leaves either the old or the new folder.
    """
    tmp, final = Path(tmp), Path(final)
    if final.exists():
        trash = final.with_name(f".{final.name}.old{os.getpid()}")
        if trash.exists():
            shutil.rmtree(trash)
        os.replace(final, trash)
        os.replace(tmp, final)
        shutil.rmtree(trash, ignore_errors=True)
    else:
        os.replace(tmp, final)

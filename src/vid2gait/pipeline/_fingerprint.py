"""What a finished video was made from: its input's content, its keypoints and the settings that shape
its outputs. A rerun keeps a finished video only when its fingerprint is the same."""

from __future__ import annotations

import hashlib
from pathlib import Path
from typing import Any

from ._options import PipelineOptions

__all__ = ["fingerprint", "changes"]

#: Bytes read at a time while hashing an input.
_CHUNK = 1 << 20

#: The option fields that shape a video's outputs (``overwrite`` and ``background_plots`` do not).
_SETTINGS = ("models", "n_synth", "rng", "webm", "fps", "person", "start", "end")


def _hash_file(h: Any, path: Path) -> None:
    with open(path, "rb") as fh:
        while chunk := fh.read(_CHUNK):
            h.update(chunk)


def _content(path: Path) -> str:
    """SHA-256 of a file, or of a folder's files (names and bytes, sorted by name)."""
    h = hashlib.sha256()
    if path.is_dir():
        for p in sorted(q for q in path.iterdir() if q.is_file() and not q.name.startswith(".")):
            h.update(p.name.encode("utf-8") + b"\0")
            _hash_file(h, p)
    else:
        _hash_file(h, path)
    return h.hexdigest()


def _init_content(init: object) -> str | None:
    """SHA-256 of the initial keypoints (a file's bytes, or a :class:`Keypoints`' JSON); None for none."""
    if init is None:
        return None
    from ..keypoints import Keypoints

    if isinstance(init, Keypoints):
        return hashlib.sha256(init.to_json().encode("utf-8")).hexdigest()
    path = Path(str(init))
    # a missing file is reported by the keypoints reader, with its own message
    return _content(path) if path.is_file() else f"missing: {path}"


def fingerprint(path: Path, init: object, options: PipelineOptions) -> dict[str, Any]:
    """The fingerprint of one video's work: input and keypoints hashes, and the settings."""
    settings = {k: getattr(options, k) for k in _SETTINGS}
    settings["models"] = list(settings["models"])
    return {"input": _content(path), "init": _init_content(init), "settings": settings}


def changes(old: dict[str, Any] | None, new: dict[str, Any]) -> list[str]:
    """What differs between two fingerprints, in words (empty when they are the same)."""
    if not old:
        return ["the earlier outputs record no fingerprint"]
    out = []
    if old.get("input") != new["input"]:
        out.append("the input's content changed")
    if old.get("init") != new["init"]:
        out.append("the keypoints changed")
    was, now = old.get("settings", {}), new["settings"]
    out += [f"{k} {was.get(k)!r} -> {now[k]!r}" for k in now if was.get(k) != now[k]
            and not (was.get(k) is None and k not in was and now[k] is None)]  # a setting added later
    return out

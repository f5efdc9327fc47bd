"""The inputs of a video folder: video files, files OpenCV decodes, and folders of frames."""

from __future__ import annotations

import os
from collections.abc import Sequence
from pathlib import Path

__all__ = ["find_videos", "output_names", "VIDEO_SUFFIXES"]

#: File suffixes taken as videos without probing (others are probed with OpenCV).
VIDEO_SUFFIXES = (".mp4", ".avi", ".mov", ".mkv", ".webm", ".m4v", ".mpg", ".mpeg", ".wmv", ".flv",
                  ".ogv", ".3gp", ".ts", ".mts", ".gif")
_IMAGE_SUFFIXES = (".png", ".jpg", ".jpeg")
_SIDECAR_SUFFIXES = (".json", ".csv", ".txt", ".md", ".html", ".bvh", ".npz", ".py", ".yaml", ".yml")


def _opencv_opens(path: Path) -> bool:
    import cv2

    cap = cv2.VideoCapture(str(path))
    try:
        return bool(cap.isOpened()) and bool(cap.read()[0])
    finally:
        cap.release()


def find_videos(video_dir: str | os.PathLike[str], *,
                exclude: Sequence[str | os.PathLike[str]] = ()) -> tuple[list[Path], list[Path]]:
    """The inputs of a folder, sorted by name, and the entries that are not inputs.

    Inputs are files with a video suffix (:data:`VIDEO_SUFFIXES`, whatever their content: a corrupt
    one is an input that will fail), other files OpenCV opens and decodes a frame from, and sub-folders
    holding ``.png``/``.jpg`` files (frame folders). Hidden entries, ``exclude`` d paths and sidecar
    files (JSON, CSV, text) are never inputs.

    Raises
    ------
    NotADirectoryError
        If ``video_dir`` is not a folder.
    """
    root = Path(video_dir)
    if root.is_file():
        raise NotADirectoryError(f"'{root}' is a file; give the folder that holds the videos (one video: "
                                 "vid2gait track)")
    if not root.is_dir():
        raise NotADirectoryError(f"video folder '{root}' does not exist or is not a folder")
    skip = {Path(p).resolve() for p in exclude}
    inputs: list[Path] = []
    ignored: list[Path] = []
    for p in sorted(root.iterdir(), key=lambda q: q.name):
        if p.name.startswith(".") or p.resolve() in skip:
            continue
        if p.is_dir():
            if any(c.suffix.lower() in _IMAGE_SUFFIXES for c in p.iterdir() if c.is_file()):
                inputs.append(p)
            else:
                ignored.append(p)
        elif p.suffix.lower() in VIDEO_SUFFIXES:
            inputs.append(p)
        elif p.suffix.lower() in _SIDECAR_SUFFIXES or p.suffix.lower() in _IMAGE_SUFFIXES:
            ignored.append(p)
        elif p.is_file() and _opencv_opens(p):
            inputs.append(p)
        else:
            ignored.append(p)
    return inputs, ignored


def output_names(inputs: list[Path]) -> list[str]:
    """Output folder names: the stems, with the suffix appended where two inputs share a stem."""
    stems = [p.stem if p.is_file() else p.name for p in inputs]
    out = []
    for p, s in zip(inputs, stems):
        if stems.count(s) > 1 and p.suffix:
            s = f"{s}-{p.suffix.lstrip('.').lower()}"
        out.append(s)
    return out

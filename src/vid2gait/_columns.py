"""``angles.columns.txt``: the sidecar that says what each column of an ``angles.csv`` holds, in which
unit and convention (docs/conventions.md), for a reader who has only the files."""

from __future__ import annotations

import os
from pathlib import Path

from ._files import atomic_write_text

__all__ = ["write_columns_sidecar", "SIDECAR_NAME"]

#: Name of the sidecar next to ``angles.csv``.
SIDECAR_NAME = "angles.columns.txt"

_ANGLES = {
    "hip": "0 with the thigh along the trunk's downward axis; positive when the thigh is forward (flexion)",
    "knee": "0 straight; positive when flexed (shank behind the thigh's line)",
    "shoulder": "0 with the upper arm along the trunk's downward axis; positive when the arm is forward",
    "elbow": "0 straight; positive when flexed",
}

_FIXED = (
    ("frame", "frame number in the source video (0 = its first frame)"),
    ("time_s", "seconds since the first frame of the video: frame / fps"),
)

_ROOT = (
    ("root_x_px", "pelvis centre, pixels from the image's left edge"),
    ("root_y_px", "pelvis centre, pixels from the image's top edge (y down)"),
    ("trunk_deg", "trunk lean from the image vertical, degrees; positive toward the facing direction"),
    ("scale", "pixels per unit of body length (one unit: the default skeleton's thigh)"),
    ("confidence", "tracking confidence 0..1; 0 where the track was lost"),
)


def write_columns_sidecar(header: list[str], path: str | os.PathLike[str]) -> Path:
    """Write the sidecar for an ``angles.csv`` with columns ``header`` to ``path``."""
    lines = ["Columns of angles.csv (vid2gait; docs/conventions.md). Empty cell: unknown (track lost,",
             "or the joint was not observed). Angles are sagittal-plane flexion, in degrees; sides are the",
             "person's own left and right; 'forward' is the way the person faces.", ""]
    known = dict(_FIXED + _ROOT)
    for col in header:
        if col in known:
            lines.append(f"{col}: {known[col]}")
        elif col.endswith("_deg"):
            joint = col[: -len("_deg")]
            kind = joint.split("_")[-1]
            lines.append(f"{col}: {joint.replace('_', ' ')} angle, degrees; {_ANGLES.get(kind, 'see docs')}")
        else:
            lines.append(f"{col}: (not a vid2gait column)")
    path = Path(path)
    atomic_write_text(path, "\n".join(lines) + "\n")
    return path

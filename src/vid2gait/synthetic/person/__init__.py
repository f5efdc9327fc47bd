"""Footage-like renders of real motion capture: clothed people on photographs, with ground truth.

Where :func:`vid2gait.synthetic.render_stick` draws rigid textured capsules, this draws what a camera
sees of a person: loose clothes wider than the limbs that lag and wrinkle, hair, shoes and skin, over a
photograph, in sun and shade, with a shadow, a second person, noise and a codec (issue 14). The truth
is the mocap's own sagittal angles and projected joints, so trackers can be measured against it.
"""

from __future__ import annotations

from ._render import GAITS, OTHER_PERSON_LABEL, PersonVideo, infer_gait, render_person
from ._scene import BACKGROUNDS, GROUNDS, PHOTOS

__all__ = [
    "BACKGROUNDS",
    "GAITS",
    "GROUNDS",
    "OTHER_PERSON_LABEL",
    "PHOTOS",
    "PersonVideo",
    "infer_gait",
    "render_person",
]

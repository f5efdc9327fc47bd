"""Rendering: skeleton overlays, side-by-side synthesized gaits, matplotlib plots and the HTML report.

Frames are BGR ``uint8`` (OpenCV order, as :func:`vid2gait.video.read_video` gives them). matplotlib is
imported only inside the plotting functions.
"""

from __future__ import annotations

from ._draw import SIDE_COLORS, as_bgr, blank_panel, draw_confidence_bar, draw_label, draw_skeleton
from ._overlay import synth_keypoints, webm_path, write_synth_overlay, write_tracked_overlay
from ._plots import plot_angles, plot_cyclograms, plot_histograms, plot_spectra
from ._report import write_index, write_report
from ._strip import write_png, write_synth_strip, write_tracked_strip

__all__ = [
    "SIDE_COLORS",
    "as_bgr",
    "blank_panel",
    "draw_confidence_bar",
    "draw_label",
    "draw_skeleton",
    "plot_angles",
    "plot_cyclograms",
    "plot_histograms",
    "plot_spectra",
    "synth_keypoints",
    "webm_path",
    "write_index",
    "write_png",
    "write_report",
    "write_synth_overlay",
    "write_synth_strip",
    "write_tracked_overlay",
    "write_tracked_strip",
]

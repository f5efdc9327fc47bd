"""Where the benchmarks find the shared data: ``../shared`` beside the project folder (absent in a
fresh clone without it: the benchmarks skip), and the mocap takes they mean."""

from __future__ import annotations

from pathlib import Path

ROOT = Path(__file__).absolute().parents[1]  # not resolved: a linked checkout keeps its ../shared
#: The shared folder, next to the project folder (as CI lays it out).
SHARED = ROOT.parent / "shared"
MOCAP = SHARED / "data" / "mocap"


def mocap_takes(root: Path = MOCAP) -> list[Path]:
    """The takes of the SOURCES.md table: every CMU AMC/BVH and the Bandai Namco takes at the top of its
    folder, not the 399 takes of ``bandai_namco/dataset-2/`` (a separate collection)."""
    if not root.is_dir():
        return []
    cmu = [*root.glob("cmu/**/*.amc"), *root.glob("cmu/**/*.bvh")]
    return sorted([*cmu, *root.glob("bandai_namco/*.bvh")])

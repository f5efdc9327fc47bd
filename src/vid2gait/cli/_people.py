"""``vid2gait people VIDEO``: the person tracks of a clip, the walker marked, to choose one with --person."""

from __future__ import annotations

import argparse
import sys

__all__ = ["add_parser", "format_table"]


def add_parser(subparsers: argparse._SubParsersAction) -> argparse.ArgumentParser:
    """Register ``people``."""
    p = subparsers.add_parser(
        "people",
        help="list the person tracks of a video and the walker chosen",
        description="Find the people in VIDEO (moving blobs and a pedestrian detector, linked frame to "
        "frame), print one row per person track (index, frames, mean height, travel, stride rate, "
        "walker score, share of frames in full view) with the chosen one marked '*', and optionally "
        "write them as JSON and a contact sheet of boxes. Exit code 1 when the spec finds nobody.",
    )
    p.add_argument("video", metavar="VIDEO", help="video file or frame folder")
    p.add_argument("--person", default="walker", metavar="SPEC",
                   help="who to choose: 'walker' (default), 'largest', an index from the table, or "
                        "'x,y@frame' (the person whose box holds that pixel at that frame)")
    p.add_argument("-o", "--out", default=None, metavar="people.json", help="write the tracks as JSON")
    p.add_argument("--overlay", default=None, metavar="PNG", help="write a contact sheet with the boxes")
    p.add_argument("--fps", type=float, default=None, help="frame rate (default: the file's; folders 30)")
    p.set_defaults(func=_run)
    return p


def format_table(people, chosen=None) -> str:  # type: ignore[no-untyped-def]
    """One line per person track; the chosen one marked '*'."""
    lines = [f"{'':1} {'index':>5} {'frames':>11} {'height px':>9} {'travel':>7} {'stride Hz':>9} "
             f"{'score':>6} {'in view':>7} {'facing':>7} {'walker':>6}"]
    for t in people.tracks:
        mark = "*" if chosen is not None and t.index == chosen.index else " "
        hz = f"{t.stride_hz:.2f}" if t.stride_hz == t.stride_hz else "-"
        lines.append(f"{mark:1} {t.index:>5} {f'{t.frames[0]}-{t.frames[-1]}':>11} {t.mean_height:>9.0f} "
                     f"{t.travel_heights:>6.1f}h {hz:>9} {t.walker_score:>6.2f} "
                     f"{100 * t.in_view_share:>6.0f}% {t.facing:>7} {'yes' if t.is_walker else 'no':>6}")
    lines.append(f"{len(people)} person track(s) in {people.n_frames} frames at {people.fps:g} fps")
    return "\n".join(lines)


def _run(args: argparse.Namespace) -> int:
    from ..errors import PersonNotFoundError
    from ..people import choose_person, draw_people, find_people

    people = find_people(args.video, fps=args.fps)
    chosen, failure = None, None
    try:
        chosen = choose_person(people, args.person)
    except PersonNotFoundError as exc:
        failure = exc
    print(format_table(people, chosen))
    if chosen is not None:
        print(f"chosen: person {chosen.index} (--person {args.person}), facing {chosen.facing}, "
              f"in full view at frames {chosen.in_view_frames[0]}-{chosen.in_view_frames[-1]}")
    if args.out:
        print(f"wrote {people.save_json(args.out, chosen)}", file=sys.stderr)
    if args.overlay and people.n_frames:
        print(f"wrote {draw_people(args.video, people, args.overlay, chosen=chosen)}", file=sys.stderr)
    if failure is not None:
        raise failure
    return 0

"""The ``vid2gait`` command. Each subcommand lives in its own module of this package.

A subcommand module defines ``add_parser(subparsers)`` that registers its parser and sets
``func(args) -> int`` as the default. Handlers parse, call one public function and write files; no
algorithm code lives here. Exit codes: 0 all done, 1 some inputs failed, 2 usage error.
"""

from __future__ import annotations

import argparse
import importlib
import logging
import sys
from collections.abc import Sequence

from ..errors import Vid2GaitError

__all__ = ["main", "build_parser"]

#: Subcommand modules, in the order ``--help`` lists them. A module not yet present is skipped.
_COMMANDS = ("demo", "run", "track", "people", "fit", "synth", "render_stick", "render_person", "plot",
             "compare", "identify")


def build_parser() -> argparse.ArgumentParser:
    """The argument parser with every available subcommand."""
    parser = argparse.ArgumentParser(
        prog="vid2gait",
        description="Track gaits in video, model them as linear systems with non-Gaussian input, "
        "and synthesize new gaits.",
    )
    from .. import __version__

    parser.add_argument("--version", action="version", version=f"vid2gait {__version__}")
    verbosity = parser.add_mutually_exclusive_group()
    verbosity.add_argument("-v", "--verbose", action="count", default=0, help="more log output (-vv: debug)")
    verbosity.add_argument("-q", "--quiet", action="store_true", help="only warnings and errors, no progress")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    for name in _COMMANDS:
        try:
            mod = importlib.import_module(f"{__name__}._{name}")
        except ModuleNotFoundError as exc:
            if exc.name != f"{__name__}._{name}":
                raise
            continue
        mod.add_parser(sub)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Run the command line; return the exit code (0 done, 1 some inputs failed, 2 usage error)."""
    parser = build_parser()
    try:
        args = parser.parse_args(argv)
    except SystemExit as exc:  # argparse exits 2 on usage errors, 0 on --help
        return int(exc.code or 0)
    level = {0: logging.WARNING, 1: logging.INFO}.get(args.verbose, logging.DEBUG)
    if args.quiet:
        level = logging.WARNING
    logging.basicConfig(level=level, format="%(levelname)s %(name)s: %(message)s", stream=sys.stderr)
    if not getattr(args, "func", None):
        parser.print_help(sys.stderr)
        return 2
    try:
        return int(args.func(args))
    except Vid2GaitError as exc:
        logging.getLogger("vid2gait").error("%s", exc)
        return 1
    except (FileNotFoundError, IsADirectoryError, NotADirectoryError) as exc:
        logging.getLogger("vid2gait").error("%s", exc)
        return 1


def progress_enabled(args: argparse.Namespace) -> bool:
    """Whether to show tqdm bars for this invocation."""
    return not getattr(args, "quiet", False)

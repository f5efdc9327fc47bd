"""``--variants`` of the tracker benchmarks: ``name:field=value,stage.field=value;name2:...``, one
tracker configuration per name, compared on the same clips in one run. Values are JSON (``true``,
``[3, 2]``) or Python literals (``True``, ``(3, 2)``); commas inside brackets belong to the value."""

from __future__ import annotations

import ast
import json
import re

_ITEM_SEPARATOR = re.compile(r",(?![^\[\(]*[\]\)])")  # a comma outside brackets


def _value(item: str, text: str) -> object:
    """The value of one ``field=value`` item, JSON first, then a Python literal."""
    try:
        return json.loads(text)
    except json.JSONDecodeError:
        pass
    try:
        return ast.literal_eval(text)
    except (ValueError, SyntaxError):
        raise SystemExit(f"--variants: the value of {item!r} must be JSON or a Python literal "
                         f"(true, 0.3, [3, 2]); found {text!r}") from None


def parse_variants(text: str) -> list[tuple[str, dict]]:
    """The (name, {field: value}) pairs of a ``--variants`` text; an empty field list is the defaults."""
    out = []
    for part in filter(None, (p.strip() for p in text.split(";"))):
        name, _, fields = part.partition(":")
        kv = {}
        for item in filter(None, (f.strip() for f in _ITEM_SEPARATOR.split(fields))):
            key, sep, val = item.partition("=")
            if not sep:
                raise SystemExit(f"--variants: {item!r} in variant {name.strip()!r} is not field=value")
            kv[key.strip()] = _value(item, val.strip())
        out.append((name.strip(), kv))
    return out


def track_options(fields: dict | None):
    """``TrackOptions`` with ``fields`` changed (``stage.field``; a bare field is ``fit``'s; a list value
    becomes a tuple), as :func:`parse_variants` gives them."""
    from dataclasses import replace

    from vid2gait.track import TrackOptions

    opts = TrackOptions()
    for key, value in (fields or {}).items():
        stage, _, name = key.rpartition(".")
        stage = stage or "fit"
        value = tuple(value) if isinstance(value, list) else value
        opts = replace(opts, **{stage: replace(getattr(opts, stage), **{name: value})})
    return opts

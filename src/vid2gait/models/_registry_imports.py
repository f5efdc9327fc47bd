"""Imported by ``models.load`` so that every model kind is registered (each module registers itself)."""

from __future__ import annotations

from . import _ar, _dynamic_ica, _particle, _subspace  # noqa: F401

"""Imported by ``models.load`` so that every model kind is registered. Each model module adds itself."""

from __future__ import annotations

import importlib
import logging

logger = logging.getLogger(__name__)

# Modules that define registered models. A module not yet present is skipped.
_MODULES = ("_ar", "_subspace", "_dynamic_ica", "_particle")

for _name in _MODULES:
    try:
        importlib.import_module(f"vid2gait.models.{_name}")
    except ModuleNotFoundError as exc:  # pragma: no cover - only while a model is being built
        if exc.name != f"vid2gait.models.{_name}":
            raise

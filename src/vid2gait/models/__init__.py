"""Gait models: fit on an AngleSeries, simulate new ones, score, save and load."""

from __future__ import annotations

from ._base import GaitModel, load

__all__ = ["GaitModel", "load"]

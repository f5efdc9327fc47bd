"""vid2gait.evaluate: residuals, KL divergence, prediction error, statistics and fidelity of gaits."""

from __future__ import annotations

from ._metrics import amari_index, kl_divergence, prediction_error, residual_rms

__all__ = ["amari_index", "kl_divergence", "prediction_error", "residual_rms"]

"""post: what is done to the track after the frame loop (bridging hidden limbs, blanking, the
silhouette check in ``_silcheck``, loaded when used), as an ordered list of stages."""

from ._fill import fill_hidden, gait_phase
from ._stages import (
           BlankUnbridged,
           BridgeHidden,
           CheckSilhouettes,
           PostStage,
           Tracked,
           blank_limb,
           post_stages,
)

__all__ = ["fill_hidden", "gait_phase", "Tracked", "PostStage", "BridgeHidden", "BlankUnbridged",
           "CheckSilhouettes", "post_stages", "blank_limb"]

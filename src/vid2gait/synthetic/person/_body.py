"""A clothed body, frame by frame: garment outlines (lagging, wrinkling) in depth order.

Convention
----------
Everything is in output-image pixels (:mod:`._canvas`). A garment piece is a centre line with a
half-width on each side: the body part's half-width times the garment's looseness, plus a wrinkle term
(smooth random in time and along the piece, larger at a flexed knee or elbow). The cloth lags the
body: each piece's end is displaced by a share of ``lagged - current``, where ``lagged`` is an
exponentially smoothed copy of the limb point's path relative to the pelvis (time constant
``CLOTH_LAG_S``), clipped to ``LAG_MAX`` thigh lengths. Labels are indices into
:data:`vid2gait.synthetic.SEGMENT_NAMES`, the segment a garment covers.
"""

from __future__ import annotations

import math
from collections.abc import Iterator
from dataclasses import dataclass

import numpy as np

from .._figure import SEGMENT_NAMES
from ._canvas import axis_affine, capsule_outline, ellipse_outline
from ._outfit import BODY_HALF_WIDTH, TRUNK_HALF_DEPTH, TRUNK_HALF_WIDTH, Outfit, fabric_patch
from ._place import Placement

__all__ = ["ClothedBody"]

#: Time constant of the cloth's lag behind the limbs, seconds (loose cotton settles in ~0.1 s).
CLOTH_LAG_S = 0.1
#: Largest cloth displacement from the lag, thigh lengths.
LAG_MAX = 0.12
#: A piece's end moves off its joint by at most this share of its half-width, so the joint stays
#: inside the garment (the keypoints of the truth lie on the person).
LAG_SHARE_OF_WIDTH = 0.4
#: Wrinkle amplitude on a garment's outline (thigh lengths) straight, and added at full flexion.
WRINKLE_BASE, WRINKLE_FLEX = 0.012, 0.03
#: Temporal smoothing of the wrinkles, seconds (folds form and fade over a few frames).
WRINKLE_TIME_S = 0.1
#: Samples along each garment's centre line.
N_ALONG = 7
#: Trouser hems hang this much wider than the ankle's garment width would give.
HEM_FLARE = 1.2
#: The shirt's hem hangs this far below the pelvis (share of the trunk), its flat bottom and rounded
#: shoulders as end caps of these depths (1 is a half disc).
SHIRT_HEM, SHIRT_CAPS = 0.1, (0.55, 0.3)
#: Short sleeves end this far down the upper arm; shorts this far down the thigh.
SHORT_SLEEVE, SHORTS_LENGTH = 0.55, 0.8
#: Head radius bounds (thigh lengths), and the hand's length (thigh lengths, wrist to fingertips).
HEAD_RADIUS_RANGE, HAND_LENGTH = (0.25, 0.3), 0.2
#: Largest patch resolution (pixels per thigh length); finer patches only cost memory.
MAX_RES = 160.0

_LABEL = {name: k for k, name in enumerate(SEGMENT_NAMES)}


@dataclass(frozen=True)
class _Piece:
    polygon: np.ndarray
    patch: np.ndarray
    affine: np.ndarray
    label: int


def _clip_norm(v: np.ndarray, limit: float) -> np.ndarray:
    norm = float(np.hypot(*v))
    return v if norm <= limit else v * (limit / norm)


def _smooth_in_time(rng: np.random.Generator, shape: tuple[int, ...], sigma_frames: float) -> np.ndarray:
    from scipy.ndimage import gaussian_filter

    x = rng.standard_normal(shape)
    sig = [sigma_frames, 1.0] + [0.0] * (len(shape) - 2)
    x = gaussian_filter(x, sigma=sig, mode="nearest")
    return x / max(float(x.std()), 1e-9)


class ClothedBody:
    """The garments of one person over a clip, drawn frame by frame into a :class:`~._canvas.Canvas`.

    ``single_label`` gives every piece that label (a second person) instead of its segment's.
    """

    def __init__(
        self,
        placement: Placement,
        outfit: Outfit,
        *,
        fps: float,
        rng: np.random.Generator,
        single_label: int | None = None,
    ) -> None:
        self.pl = placement
        self.outfit = outfit
        self.s = placement.scale
        self.n = placement.px.shape[0]
        self._single_label = single_label
        self.near = placement.near_side()
        self.far = "left" if self.near == "right" else "right"
        self.fwd = np.array([np.sign(placement.rotation[0, 0]) or 1.0, 0.0])
        self._lag = self._lags(fps)
        self._flex = self._flexion()
        self._wrinkle = _smooth_in_time(rng, (self.n, N_ALONG, 2, 16), WRINKLE_TIME_S * fps)
        res = min(self.s * 2.0, MAX_RES)
        self.res = res
        self._patches = self._make_patches(rng, res)

    # ---- per-clip precomputation -------------------------------------------------------------------
    def _lags(self, fps: float) -> dict[str, np.ndarray]:
        alpha = 1.0 - math.exp(-1.0 / (CLOTH_LAG_S * fps))
        pelvis = self.pl.point("pelvis")
        out = {}
        for name in (
            "left_knee",
            "right_knee",
            "left_ankle",
            "right_ankle",
            "left_elbow",
            "right_elbow",
            "left_wrist",
            "right_wrist",
            "head",
        ):
            rel = self.pl.point(name) - pelvis
            lagged = np.empty_like(rel)
            lagged[0] = rel[0]
            for t in range(1, len(rel)):
                lagged[t] = lagged[t - 1] + alpha * (rel[t] - lagged[t - 1])
            d = lagged - rel
            norm = np.linalg.norm(d, axis=1, keepdims=True)
            cap = LAG_MAX * self.s
            out[name] = d * np.minimum(1.0, cap / np.maximum(norm, 1e-9))
        return out

    def _flexion(self) -> dict[str, np.ndarray]:
        out = {}
        for side in ("left", "right"):
            for a, b, c in (("hip", "knee", "ankle"), ("shoulder", "elbow", "wrist")):
                u = self.pl.point(f"{side}_{b}") - self.pl.point(f"{side}_{a}")
                v = self.pl.point(f"{side}_{c}") - self.pl.point(f"{side}_{b}")
                cos = np.einsum("ij,ij->i", u, v) / np.maximum(
                    np.linalg.norm(u, axis=1) * np.linalg.norm(v, axis=1), 1e-9
                )
                out[f"{side}_{b}"] = np.clip(np.arccos(np.clip(cos, -1, 1)) / (np.pi / 2), 0.0, 1.0)
        return out

    def _make_patches(self, rng: np.random.Generator, res: float) -> dict[str, np.ndarray]:
        col, lo, bw = self.outfit.colours, self.outfit.looseness, BODY_HALF_WIDTH
        stripes = self.outfit.stripes
        p = {
            "shirt": fabric_patch(
                rng,
                col["shirt"],
                length=2.0,
                half_width=lo["shirt"] * TRUNK_HALF_DEPTH,
                res=res,
                stripes=stripes,
            ),
            "face": fabric_patch(rng, col["skin"], length=0.6, half_width=0.25, res=res, folds=False),
            "hair": fabric_patch(rng, col["hair"], length=1.2, half_width=0.25, res=res),
        }
        # each patch as wide as its garment, so the shading darkens the garment's own rims
        for side in ("left", "right"):
            for kind, garment, half in (
                ("upper", "sleeve", lo["sleeve"] * bw["upper_arm"]),
                ("lower", "sleeve", lo["sleeve"] * 0.85 * bw["forearm"]),
                ("thigh", "trousers", lo["trousers"] * bw["thigh"]),
                ("shank", "trousers", lo["trousers"] * bw["shank"]),
                ("shoe", "shoe", 0.075),
                ("skin", "skin", bw["forearm"]),
            ):
                p[f"{side}_{kind}"] = fabric_patch(
                    rng,
                    col[garment],
                    length=1.1,
                    half_width=half,
                    res=res,
                    folds=garment not in ("skin", "shoe"),
                    stripes=stripes and garment == "sleeve",
                )
        return p

    # ---- pieces ------------------------------------------------------------------------------------
    def _label(self, segment: str) -> int:
        return self._single_label if self._single_label is not None else _LABEL[segment]

    def _piece(
        self,
        t: int,
        a: np.ndarray,
        b: np.ndarray,
        w_a: float,
        w_b: float,
        patch: str,
        segment: str,
        *,
        lag_a: np.ndarray | None = None,
        lag_b: np.ndarray | None = None,
        flex: float = 0.0,
        wrinkle: int = 0,
        wrinkle_gain: float = 1.0,
    ) -> _Piece:
        k = np.linspace(0.0, 1.0, N_ALONG)[:, None]
        la = np.zeros(2) if lag_a is None else _clip_norm(lag_a, LAG_SHARE_OF_WIDTH * w_a * self.s)
        lb = np.zeros(2) if lag_b is None else _clip_norm(lag_b, LAG_SHARE_OF_WIDTH * w_b * self.s)
        centre = a + k * (b - a) + (1 - k) * la + k * lb
        width = (w_a + k[:, 0] * (w_b - w_a)) * self.s
        amp = wrinkle_gain * (WRINKLE_BASE + WRINKLE_FLEX * flex) * self.s
        wr = self._wrinkle[t, :, :, wrinkle % 16] * amp
        half_l = np.maximum(width + wr[:, 0], 0.3 * width)
        half_r = np.maximum(width + wr[:, 1], 0.3 * width)
        poly = capsule_outline(centre, half_l, half_r)
        pt = self._patches[patch]
        return _Piece(poly, pt, axis_affine(a, b, pt.shape, self.res, self.s), self._label(segment))

    def _arm(self, t: int, side: str) -> Iterator[_Piece]:
        bw, lo = BODY_HALF_WIDTH, self.outfit.looseness["sleeve"]
        sh, el, wr, hand = (self.pl.point(f"{side}_{j}")[t] for j in ("shoulder", "elbow", "wrist", "hand"))
        lag_el, lag_wr = self._lag[f"{side}_elbow"][t], self._lag[f"{side}_wrist"][t]
        flex = float(self._flex[f"{side}_elbow"][t])
        ua, fa = f"{side}_upper_arm", f"{side}_forearm"
        if not self.outfit.long_sleeves:
            yield self._piece(t, sh, el, bw["upper_arm"], 0.8 * bw["upper_arm"], f"{side}_skin", ua)
            end = sh + SHORT_SLEEVE * (el - sh)
            yield self._piece(
                t,
                sh,
                end,
                lo * bw["upper_arm"],
                1.1 * lo * bw["upper_arm"],
                f"{side}_upper",
                ua,
                lag_b=0.5 * lag_el,
                wrinkle=1,
            )
            yield self._piece(t, el, wr, 0.9 * bw["forearm"], 0.75 * bw["forearm"], f"{side}_skin", fa)
        else:
            yield self._piece(
                t,
                sh,
                el,
                lo * bw["upper_arm"],
                lo * 0.9 * bw["upper_arm"],
                f"{side}_upper",
                ua,
                lag_b=0.4 * lag_el,
                flex=flex,
                wrinkle=1,
            )
            yield self._piece(
                t,
                el,
                wr,
                lo * 0.85 * bw["forearm"],
                lo * 0.8 * bw["forearm"],
                f"{side}_lower",
                fa,
                lag_a=0.4 * lag_el,
                lag_b=0.6 * lag_wr,
                flex=flex,
                wrinkle=2,
            )
        d = hand - wr
        norm = float(np.hypot(*d))
        tip = wr + d / max(norm, 1e-9) * min(norm, HAND_LENGTH * self.s)
        yield self._piece(t, wr, tip, bw["hand"], 0.8 * bw["hand"], f"{side}_skin", fa)

    def _leg(self, t: int, side: str) -> Iterator[_Piece]:
        bw, lo = BODY_HALF_WIDTH, self.outfit.looseness["trousers"]
        hip, knee, ankle, toe = (self.pl.point(f"{side}_{j}")[t] for j in ("hip", "knee", "ankle", "toe"))
        lag_k, lag_a = self._lag[f"{side}_knee"][t], self._lag[f"{side}_ankle"][t]
        flex = float(self._flex[f"{side}_knee"][t])
        th, shk = f"{side}_thigh", f"{side}_shank"
        w_hip, w_knee, w_ankle = 1.15 * bw["thigh"], 0.85 * bw["thigh"], 0.75 * bw["shank"]
        if self.outfit.shorts:
            yield self._piece(t, hip, knee, w_hip, w_knee, f"{side}_skin", th)
            end = hip + SHORTS_LENGTH * (knee - hip)
            yield self._piece(
                t, hip, end, lo * w_hip, lo * w_knee, f"{side}_thigh", th, lag_b=0.4 * lag_k, wrinkle=3
            )
            yield self._piece(t, knee, ankle, 0.9 * bw["shank"], w_ankle, f"{side}_skin", shk)
            yield from self._shoe(t, side, ankle, toe, knee)
            return
        yield self._piece(
            t,
            hip,
            knee,
            lo * w_hip,
            lo * w_knee,
            f"{side}_thigh",
            th,
            lag_b=0.35 * lag_k,
            flex=flex,
            wrinkle=3,
        )
        yield from self._shoe(t, side, ankle, toe, knee)
        yield self._piece(
            t,
            knee,
            ankle,
            lo * w_knee,
            HEM_FLARE * lo * w_ankle,
            f"{side}_shank",
            shk,
            lag_a=0.35 * lag_k,
            lag_b=0.8 * lag_a,
            flex=flex,
            wrinkle=4,
        )

    def _shoe(
        self, t: int, side: str, ankle: np.ndarray, toe: np.ndarray, knee: np.ndarray
    ) -> Iterator[_Piece]:
        f = toe - ankle
        f = f / max(float(np.hypot(*f)), 1e-9)
        g = ankle - knee
        g = g / max(float(np.hypot(*g)), 1e-9)
        s = self.s
        heel = ankle + 0.06 * s * g - 0.05 * s * f
        yield self._piece(t, heel, toe, 0.095, 0.055, f"{side}_shoe", f"{side}_foot")

    def _trunk(self, t: int) -> Iterator[_Piece]:
        neck, pelvis = self.pl.point("neck")[t], self.pl.point("pelvis")[t]
        rot = self.pl.rotation
        fx, rx = abs(rot[0, 0]), abs(rot[0, 2])
        lo = self.outfit.looseness["shirt"]
        axis = pelvis - neck
        k = np.linspace(0.0, 1.0, N_ALONG)
        depth = TRUNK_HALF_DEPTH * (1.0 - 0.1 * np.sin(np.pi * k) + 0.08 * k)  # chest, waist, hem
        lateral = TRUNK_HALF_WIDTH * (1.0 - 0.12 * k)
        half = lo * np.hypot(depth * fx, lateral * rx) * self.s
        # the rounded shoulders end at the neck: the centre line starts a cap's depth below it
        top = neck + axis / max(float(np.hypot(*axis)), 1e-9) * SHIRT_CAPS[0] * half[0]
        hem = pelvis + SHIRT_HEM * axis
        chest = 0.05 * self.s * np.sin(np.pi * np.clip(1.4 * k, 0, 1)) * fx
        centre = top + k[:, None] * (hem - top) + chest[:, None] * self.fwd
        hem_lag = 0.12 * (self._lag["left_knee"][t] + self._lag["right_knee"][t])
        centre += (k**3)[:, None] * hem_lag
        amp = (WRINKLE_BASE + 0.3 * WRINKLE_FLEX) * self.s
        wr = self._wrinkle[t, :, :, 5] * amp * (0.3 + k)[:, None]
        poly = capsule_outline(centre, half + wr[:, 0], half + wr[:, 1], cap_depth=SHIRT_CAPS)
        pt = self._patches["shirt"]
        yield _Piece(poly, pt, axis_affine(top, hem, pt.shape, self.res, self.s), self._label("trunk"))

    def _head(self, t: int) -> Iterator[_Piece]:
        neck, head, crown = (self.pl.point(j)[t] for j in ("neck", "head", "head_top"))
        up = crown - head
        r = float(np.clip(np.hypot(*up) / self.s, *HEAD_RADIUS_RANGE)) * self.s
        up = up / max(float(np.hypot(*up)), 1e-9)
        back = -self.fwd
        hair, face = self._patches["hair"], self._patches["face"]
        lab = self._label("head")
        if self.outfit.long_hair:
            start = head + back * 0.45 * r
            end = neck + back * 0.25 * r - up * 0.5 * self.s + np.array([0.0, 1.0]) * self._lag["head"][t, 1]
            yield self._piece(
                t, start, end, 0.8 * r / self.s, 0.12, "hair", "head", wrinkle=6, wrinkle_gain=2.0
            )
        yield self._piece(
            t,
            neck,
            0.5 * (neck + head),
            BODY_HALF_WIDTH["neck"],
            BODY_HALF_WIDTH["neck"],
            "left_skin",
            "head",
        )
        cap = ellipse_outline(head + (0.12 * back + 0.1 * up) * r, up, 1.0 * r, 0.95 * r)
        yield _Piece(cap, hair, axis_affine(head - up * r, head + up * r, hair.shape, self.res, self.s), lab)
        face_c = head + (0.14 * self.fwd - 0.1 * up) * r
        face_poly = ellipse_outline(face_c, up, 0.92 * r, 0.8 * r)
        yield _Piece(
            face_poly, face, axis_affine(head - up * r, head + up * r, face.shape, self.res, self.s), lab
        )

    def pieces(self, t: int) -> Iterator[_Piece]:
        """Frame ``t``'s pieces, farthest first: far arm, far leg, near leg, shirt, head, near arm."""
        yield from self._arm(t, self.far)
        yield from self._leg(t, self.far)
        yield from self._leg(t, self.near)
        yield from self._trunk(t)
        yield from self._head(t)
        yield from self._arm(t, self.near)

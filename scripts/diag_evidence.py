"""Per-frame log of the likelihood judgement on the accuracy test's stick-figure renders (issue 14).

Renders ``render_gait(GAIT, 150, rng=1)`` (the clip of ``tests/track/test_track_accuracy.py``), tracks
it once per variant and prints, per variant, the per-joint RMSE against the truth; with ``--frames``
also, per frame, the confidence, the limbs frozen and vetoed, and for the two segments of one limb
(``--limb far-arm|far-leg``) their visible / checked / inlier points, the mean person posterior against
the background and the veto's posterior (with the part behind, ``evidence_behind``), next to the
reported angle errors of that limb's two joints (degrees; NaN where not reported). Nothing is
asserted; the figures are in docs/benchmarks_person.md ("The judged stick-figure run").

Usage: ``python scripts/diag_evidence.py [--gait run] [--frames]
[--variants "off:likelihood_reliability=false;on:likelihood_reliability=true"] [--limb far-arm]``
"""

from __future__ import annotations

import argparse
import warnings

import numpy as np

from _variants import parse_variants, track_options


def _recorder(step_cls, segment_evidence):
    """Wrap ``FrameStep.assess`` and ``judge`` to keep, per fitted frame, what the judgement saw."""
    rows: list[dict] = []
    assess, judge = step_cls.assess, step_cls.judge
    last: dict = {}

    def judged(self, val, key, seg, uv, behind):
        out = judge(self, val, key, seg, uv, behind)
        last["veto"] = segment_evidence(out[3], seg, self.state.sk.chain.n_segments)[0]
        return out

    def assessed(self, pyr, pose, frozen, gains, kept):
        fit = assess(self, pyr, pose, frozen, gains, kept)
        seg, n_seg = self.state.pts.segments, self.state.sk.chain.n_segments

        def count(mask):
            return np.bincount(seg[mask], minlength=n_seg)

        rows.append(dict(vis=count(fit.visible), chk=count(fit.checked), inl=count(fit.checked & fit.inlier),
                         ev=fit.evidence, veto=last.pop("veto", None), bad=fit.limb_bad, frozen=fit.frozen,
                         conf=fit.confidence, names=self.state.sk.segment_names))
        return fit

    step_cls.assess, step_cls.judge = assessed, judged
    return rows


def _print_frames(rows, err, segs, joints) -> None:
    def num(a, k):
        return -1.0 if a is None else float(a[k])

    for t, r in enumerate(rows, start=1):
        cells = " ".join(f"{r['names'][k][:10]:10s} v{r['vis'][k]:3d} c{r['chk'][k]:3d} i{r['inl'][k]:3d} "
                         f"q{num(r['ev'], k):5.2f} qv{num(r['veto'], k):5.2f}" for k in segs)
        print(f"t{t:3d} conf {r['conf']:.2f} bad {r['bad'].astype(int)} frozen {r['frozen'].astype(int)} "
              f"{cells} err {err[t, joints[0]]:6.2f} {err[t, joints[1]]:6.2f}")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--gait", default="run", choices=["walk", "run"])
    ap.add_argument("--variants", default="off:likelihood_reliability=false;on:likelihood_reliability=true")
    ap.add_argument("--frames", action="store_true", help="also the per-frame log")
    ap.add_argument("--limb", default="far-arm", choices=["far-arm", "far-leg"])
    args = ap.parse_args()

    from vid2gait import synthetic
    from vid2gait.conventions import JOINT_NAMES
    from vid2gait.track import track_video
    from vid2gait.track.frame import _step

    video = synthetic.render_gait(args.gait, 150, rng=1)
    far = "left" if video.facing == "right" else "right"
    parts = ("upper_arm", "forearm", "shoulder", "elbow") if args.limb == "far-arm" else (
        "thigh", "shank", "hip", "knee")
    joints = [JOINT_NAMES.index(f"{far}_{parts[2]}"), JOINT_NAMES.index(f"{far}_{parts[3]}")]
    rows = _recorder(_step.FrameStep, _step.segment_evidence)
    print(f"{args.gait}, rng 1, 150 frames, facing {video.facing} (far side: {far})")
    for name, fields in parse_variants(args.variants):
        rows.clear()
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            res = track_video(video.frames, init=video.keypoints_at(0), fps=video.fps,
                              options=track_options(fields))
        err = np.degrees(res.angles.values - video.truth.values)
        rmse = np.sqrt(np.nanmean(err ** 2, axis=0))
        print(f"== {name}: lost {int(res.lost.sum())}, RMSE "
              + " ".join(f"{j} {r:.3f}" for j, r in zip(JOINT_NAMES, rmse)))
        if args.frames and rows:
            names = rows[0]["names"]
            segs = [names.index(f"{far}_{parts[0]}"), names.index(f"{far}_{parts[1]}")]
            _print_frames(rows, err, segs, joints)


if __name__ == "__main__":
    main()

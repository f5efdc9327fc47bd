"""`TrackOptions`: every tuning value of the tracker, one small frozen dataclass per stage.

Each field says in one line why it has its value; the measurements behind the values are in
``docs/tracker.md``. ``track_video``'s keyword arguments override the matching fields.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace

__all__ = ["TrackOptions", "PrepareOptions", "InitOptions", "FitOptions", "SearchOptions", "LossOptions",
           "PostOptions"]


@dataclass(frozen=True)
class PrepareOptions:
    """The frames the tracker works on."""

    working_height: int = 240  # rows tracked (fps vs. pixels per limb; docs/tracker.md)
    min_person_height: float = 140.0  # px: a smaller person is tracked at more rows (docs/tracker.md)
    max_working_height: int = 720  # rows: the most a small person makes the tracker use
    deinterlace: bool | None = None  # None: track fields where combing is detected


@dataclass(frozen=True)
class InitOptions:
    """The initial pose: automatic initialisation, its calibration and the body's thickness."""

    refine_init: bool = True  # calibrate an automatic initialisation on short tracking passes
    thickness: float | None = None  # factor on the capsule radii; None: measured
    thicker: float = 1.3  # a measured thickness below this is not applied (thinner measures hurt)
    pass_seconds: float = 1.5  # video tracked per calibration pass (about one and a half strides)
    min_pass_frames: int = 20  # frames per calibration pass at least
    # whom to track (vid2gait.people): 'walker', 'largest', an index, 'x,y@frame'; None: no person finding
    person: str | None = "walker"
    backward: bool = True  # also track from the initialisation frame back to the clip's first frame
    # ... where that is at least this long: a backward run of a frame or two carries the initialisation's
    # guessed hidden limbs into the bridging (a yaw -30 walk's far arm 1.2 -> 4.4 deg for 1 frame back)
    min_backward_seconds: float = 1.0
    # --- given keypoints that may be a few pixels off (issue 14; track/init/_keypoint_fit.py) ---
    # fit given keypoints robustly (priors on yaw, segment ratios, knees and elbows; soft-L1), with
    # refine_init; exact keypoints keep their fit (their noise is estimated from the plain fit)
    robust_keypoints: bool = True
    # also calibrate given keypoints on tracking passes, as an automatic initialisation (yaw, joint
    # offsets over frames); None: where the robust fit finds them noisy (exact ones do not need it)
    calibrate_keypoints: bool | None = None
    # the facing of given keypoints: 'given' (the keypoints'), 'motion' (the person's travel where the
    # person finder measures one, else the pose's: knees bend backward, elbows forward)
    keypoint_facing: str = "given"


@dataclass(frozen=True)
class FitOptions:
    """The Gauss-Newton fit of one frame (Bregler & Malik's twist update) and its prediction."""

    pyramid_levels: int = 2  # coarse-to-fine levels
    iterations: tuple[int, ...] = (3, 4)  # Gauss-Newton steps per level, finest first
    # steps per level when every limb fits at the prediction ((3, 0) lagged fast knee extensions)
    easy_iterations: tuple[int, ...] | None = (3, 2)
    alt_iterations: tuple[int, ...] = (1, 2)  # for the unsearched hypothesis (a check, not the fit)
    step_tol: float = 5e-4  # radians: stop a level when no joint moves more
    root_step_tol_px: float = 0.05  # ... and the root less than this (working px)
    # steps per level on the root alone before the limb search, kept where they move the pelvis more
    # than root_align_px (camera shake, a jerky root)
    root_align: tuple[int, ...] = (0, 2)
    root_align_px: float = 1.0
    flow_init: bool = False  # start from the chain's fit to DIS flow (less accurate on thin fast limbs)
    flow_min_points: int = 50  # fewer previous-frame points: no flow start
    flow_iterations: int = 2  # Gauss-Newton steps of the chain on the flow
    estimate_yaw: bool = False  # also track the yaw (otherwise: as fitted at initialisation)
    key_weight: float = 1.0  # weight of the keyframe residuals
    prev_weight: float = 0.5  # weight of the previous-frame residuals (drifts; half the keyframe's)
    # layers: a point's fit weight times 1 - exp(-e^2 / 2 s^2) of its residual e against the clip's
    # background (static camera), s this many noise levels (points the background explains drop out); 0: off
    layer_noise: float = 0.0  # 2: tried, worse on render-person walks across (docs/benchmarks_person.md)
    # ... for a run whose initial pose has at least this share of its points off the background
    layer_min_share: float = 0.5
    # lighting: each segment's keyframe intensities times its least-squares gain onto the frame, within
    # 1 / max_segment_gain .. max_segment_gain (shade is 0.45-0.7 of the sun in render-person); 1: off
    max_segment_gain: float = 1.0
    max_points: int = 4000  # template points at most (their spacing grows to fit)
    freeze_support: float = 0.25  # a limb with less of its points visible keeps its angles (hidden)
    # prior standard deviations of the update around the prediction: root v (x, y, z), w (x, y, z), joints
    prior_sigma: tuple[float, ...] = (0.3, 0.3, 0.05, 0.1, 0.1, 0.3) + (math.radians(20.0),) * 8
    damping: float = 0.8  # constant-velocity prediction: this share of the last frame's motion
    initial_noise: float = 4.0  # grey levels: residual noise assumed until the first frame measures it
    min_noise: float = 2.0  # grey levels: the measured noise at least (a perfect first fit is luck)
    inlier_noise: float = 3.0  # a final residual within this many noise levels is an inlier
    min_inlier_grey: float = 10.0  # ... or within this many grey levels
    min_checked: int = 10  # fewer keyframe points visible at the fit: no residual measured
    bad_segment_points: int = 8  # a segment with this many checked points can make its limb bad
    bad_segment_inliers: float = 0.5  # ... when fewer than this share of them are inliers
    # ... and is one of the limb's first this many segments (upper arm, forearm; thigh, shank, foot). 2 (a
    # misfitting rigid foot leaves its leg measured) helps render-person walks in place (legs' median RMSE
    # 12.5 -> 8.3 deg) but moves a stick run's far shoulder to 1.006 deg (test tolerance 1.0): kept at 3
    veto_segments: int = 3
    trusted_segment_points: int = 15  # a segment needs this many checked points to be judged alone
    trusted_segment_inliers: float = 0.85  # ... and this share of inliers to refresh the keyframe
    trusted_limb_points: int = 30  # a limb judged as a whole (its segments too small) needs these
    trusted_limb_inliers: float = 0.9  # ... and this share of inliers
    # a frame's confidence is its inlier share, lowered where less of the template than this is visible
    full_support: float = 0.25
    key_fill_confidence: float = 0.8  # a frame this confident adds its newly seen points to the keyframe
    # template update: a frame this confident moves the keyframe intensities of its trusted inlier points
    # this share of the way to its own (the appearance follows the person); 0: a fixed template
    template_rate: float = 0.0
    template_confidence: float = 0.8
    # ... only points further than this many noise levels from the clip's background (static camera)
    template_person_noise: float = 3.0
    cost_tau_noise: float = 4.0  # limb costs truncate residuals at this many noise levels
    cost_min_noise: float = 5.0  # ... the noise at least this (grey levels)
    cost_min_points: int = 10  # a limb with fewer keyframe points is not costed
    cache_size: int = 6  # poses whose projections and support maps are kept (the step reuses ~4)
    # --- reliability from likelihoods (issue 14; frame/_evidence.py, docs/tracker.md) ---
    # judge points, segments and the frame's confidence by how much better the person (keyframe under a
    # per-segment gain and bias) explains each pixel than the clip's static background; False: grey levels
    likelihood_reliability: bool = False
    evidence_noise: float = 3.0  # residuals truncated at this many noise levels (beyond: not explained)
    evidence_min_noise: float = 4.0  # grey levels: the noise at least (codec and sensor on footage)
    evidence_bad: float = 0.4  # a segment whose points' mean person posterior is below this misfits
    evidence_veto_segments: int = 2  # ... and vetoes its limb if one of its first this many (not the foot)
    # ... as does one whose lit keyframe residuals are mostly outside the band (the model on the person,
    # but on the wrong part of them): stick-figure run 1.17 -> 0.80 deg, but render-person on the person
    # 90.4 -> 83.9 %, median joint 23.8 -> 31.8 deg (docs/benchmarks_person.md)
    evidence_misfit: bool = False
    # ... the background judges a run where this share of its points is off it at the start (in place,
    # the walker is part of the median background: the grey-level rule judges then)
    evidence_min_share: float = 0.5
    lighting_gain: float = 2.2  # per-segment gain at most (shade is 0.45-0.7 of the sun in render-person)
    lighting_bias: float = 60.0  # grey levels of per-segment bias at most (sun to shade: +-30 on vtest)
    lighting_ridge: float = 100.0  # grey levels^2 pulling the gain to 1 (uniform cloth: a bias only)
    # template update, drift-corrected (Matthews, Ishikawa & Baker): a segment's keyframe follows the
    # frame only where re-registering the pose to the first keyframe moves its points less than this
    # (1 px with evidence_template_rate 1: the stick-figure walk of test_track_accuracy 0.12 -> 1.03 deg)
    template_drift_px: float = 0.25
    template_drift_iterations: tuple[int, ...] = (2, 0)  # its Gauss-Newton steps per level, finest first
    template_evidence: float = 0.7  # ... and only a segment this surely on the person (mean posterior)
    # a run the background judges also follows the person's appearance (template_rate, where that is 0)
    # and lighting (max_segment_gain in the fit, where that is lower): render-person walks across, 3 seeds
    # with and without a second person: on the person 68.5 -> 90.4 %, confidently wrong 9.4 -> 0.6 %
    # (rate 1: 88.0 / 1.1 %; docs/benchmarks_person.md)
    evidence_template_rate: float = 0.3
    evidence_fit_gain: float = 2.2
    # --- the judged stick-figure run (issue 14, fourth session; docs/benchmarks_person.md "The judged
    # stick-figure run"). Under likelihood_reliability all five below together take test_track_accuracy's
    # run (rng 1) from 1.17 deg worst / far arm 0.95, 1.81 to 0.61 / 0.997, 0.78 (within its 1.0), but
    # render-person (CMU walk, 3 seeds, keypoints) worst 19.1 -> 28.1 deg, legs RMSE 12.1 -> 17.1,
    # reported 57 -> 69 %, and 8 other tests of tests/track still fail with likelihood on: all off.
    # A segment's veto also weighs the model's own parts behind it: a point whose pixel the (lit)
    # keyframe of a hidden point of another segment within evidence_behind_px explains better is evidence
    # against its segment (a forearm on the trunk, a shank on the other leg; _evidence.behind_residual)
    evidence_behind: bool = False
    evidence_behind_px: int = 1  # the point grid's step is about 1 px: the nearest hidden point is <= 1 px
    # the template update moves only the points whose pixel the person explains this surely (posterior
    # against the background and the part behind); 0: off (0.7 / 0.9: stick run far elbow 1.86 / 1.43)
    template_point_evidence: float = 0.0
    # a segment misfits (and may veto its limb) where its lit inlier share falls below this share of what
    # is usual for it in the run (a running mean at evidence_misfit_rate per frame): relative, so that
    # loose clothing that always fits half its points is not flagged where painted limbs are; 0: off
    # (0.6 is the value that passes the stick run; 0.5 and 0.4: far elbow 1.38, near elbow 1.71)
    evidence_misfit_relative: float = 0.0
    evidence_misfit_rate: float = 0.1  # ~10 frames of memory: a third of a stride at 30 Hz
    # the template update moves only segments whose lit inlier share is below this (a template that still
    # explains its segment needs no refresh, and every refresh risks drift); 1.01: every segment
    template_stale_share: float = 1.01
    # the fit takes the lighting (evidence_fit_gain) only once evidence_light_segments segments of at
    # least evidence_light_points checked points are on average more than this many noise levels off
    # their first keyframe (sun to shade); until then the gain only lets a partly seen segment slide (the
    # stick run's far elbow 1.34 with the gain, 0.71 without); 0: from the run's start
    evidence_light_change: float = 0.0
    evidence_light_points: int = 50
    evidence_light_segments: int = 2  # ... in at least this many segments (one slid onto another colour: 1)
    # shape term (issue 14, frame/_shape.py): each outline point's offset from the strongest edge along its
    # normal as a row of the fit; a 1-px outline offset costs shape_weight times what a 1-px offset of a
    # template point of the model's median gradient costs (key + previous-frame rows); 0: off (render-person:
    # no measurable gain, x1.55 CPU per frame; docs/tracker.md "Shape terms")
    shape_weight: float = 0.0
    shape_max_px: float = 4.0  # level px searched along each normal (an edge further away pulls nothing)
    shape_edge_gain: float = 2.0  # the image outline: edges this many times the model's median gradient
    shape_probe_px: float = 1.5  # an outline point counts where the model is background this far outward
    # per-segment widths (track/init/_widths.py): each run's capsule radii fitted to the frame's edges at its
    # initial pose (loose clothes, hair), after the global thickness (no measurable gain on render-person)
    fit_widths: bool = False
    # --- ankles (issue 14; body/_skeleton.py, docs/tracker.md "Ankles") ---
    # each foot turns on an ankle hinge fitted by the Gauss-Newton step (a rigid foot misfits at toe-off
    # and flags its leg); False: the foot rigid at 90 degrees to the shank
    ankles: bool = False
    # prior standard deviation (radians) of an ankle's update around the prediction
    ankle_prior_sigma: float = math.radians(20.0)
    # ... and of its pull toward neutral (the foot at 90 degrees to the shank). A foot has few points: without
    # the pull its ankle takes up the leg's misfit (stick run, worst leg joint 2.8 deg; 10 deg: 0.56; 5: 0.38)
    ankle_neutral_sigma: float = math.radians(5.0)
    # silhouette term (issue 14, frame/_silhouette.py): rows pulling the axis points onto the foreground
    # (against the clip's static background) and the outer outline onto its boundary; a 1-px residual
    # costs silhouette_weight times a 1-px offset of a template point of the model's median gradient
    # (key + previous-frame rows, as shape_weight); 0: off (render-person walks: erratic, no robust gain;
    # vtest.avi: on the person 66 -> 47 %; docs/tracker.md "Silhouette term")
    silhouette_weight: float = 0.0
    silhouette_max_px: float = 4.0  # level px: the rows' Tukey range (a point further off pulls nothing)
    # ... of a rim inside the silhouette pulled outward (the clothes' extra width: trousers 1.25-1.75x a leg,
    # 1-3 px per side at 240 rows; beyond, the other leg or the trunk is there); 0: inward pulls only
    silhouette_outward_px: float = 2.0
    silhouette_arms: bool = True  # the arms carry rows too (False: the trunk, head and legs only)
    # --- the chosen person's box as a measurement of the root (issue 13, track/run/_rootbox.py): the pelvis
    # keeps its offset in the box within this many box heights (1 sd, a box seen in full; / sqrt(cue
    # confidence) for weaker cues): the pelvis's sway in the box through a stride, 0.02-0.05 heights on
    # render-person truth and vtest.avi's hand marks; 0: off. Off by default: at 0.04 (with the shadow-free
    # box) vtest.avi's walker is on her in 78 -> 96 % of the hand-marked frames and the sun-and-shade walk
    # of tests/track/test_reliability.py keeps 0 lost, 100 % on, but render-person walks from automatic
    # initialisation (CMU 16_15, seeds 0-2) are on the person 77 -> 47 %, confidently wrong 6 -> 18 %
    # (docs/tracker.md "The person's box as a measurement of the root")
    root_box_sigma: float = 0.0
    # ... and the scale follows the box's height within this (log scale, 1 sd): the box's height error,
    # 3 % between people boxes and hand marks on vtest.avi, plus the head's and feet's stride bob
    root_box_scale_sigma: float = 0.05
    # ... and each box's bottom moves up to the feet where the person's cast shadow lies under them
    # (track/run/_shadow.py: the ground darkened by a common factor, its chroma kept): the people finder's
    # box takes the shadow in (render-person in sun and shade: up to 20.5 px taller than the person; with
    # the rule within 5.0 px; vtest.avi's walker: bottoms 2.4 px off her hand-marked feet, with it 1.1)
    root_box_shadow: bool = True
    # ... and the pelvis's offset in the box is the first run's (the initialisation's pose), kept through
    # re-acquisitions (False: each run's own): a re-acquired start 11 px low held vtest.avi's walker off
    # MediaPipe's pelvis in 64 % of the frames (kept: 11 %)
    root_box_first_offset: bool = True
    # ... and (True) the box's x is its trunk column (run/_trunk.py: the median foreground column of the
    # box's trunk band), not its centre: the centre swings 0.03-0.09 box heights (sd) with the stride on
    # render-person, the trunk column 0.004-0.006; off: on vtest.avi's walker with the box on, on her
    # 95.7 -> 87.0 % of the hand-marked frames, confidently wrong 0 -> 4.3 % (docs/benchmarks_real.md)
    root_box_trunk: bool = False
    # ... and (True) the pelvis's x offset in the box is the body's, 0 (the box's centre over a stride:
    # render-person truth -0.03..+0.02 box heights, vtest.avi's hand marks -0.006), not the first run's
    # start pose's: from automatic initialisation that pose is 0.03-0.06 heights off in x on render-person
    # and its offset held the track there (scripts/diag_rootauto.py, docs/benchmarks_real.md)
    root_box_body_x: bool = False
    # ... and (True) a frame whose fitted pelvis is off the box's measured one (beyond the 99.9 % ellipse
    # of the measurement's sd, run/_rootloss.py) counts towards a loss, as one off the person's box: the
    # fit can drift away from a right measurement (render-person seed 0: 0.03 -> 0.31 heights in 12 frames)
    root_box_loss: bool = False
    # ... and (True, with root_box_shadow) the box's sides move in to the person's columns where those
    # beside hold more cast shadow than anything else (run/_shadow.side_columns): in low sun the shadow
    # cast sideways made render-person boxes up to 0.9 heights wide, their centre 0.29 heights off
    root_box_shadow_sides: bool = False
    # ... and (True) the learnt offset of the pelvis in the box is held to a body's range
    # (run/_rootbox.BODY_OFFSET_RANGE, x within 0.05, y -0.05..+0.07 box heights): an automatic start 0.09
    # heights high (render-person seed 2) learnt -0.10 and the box held the pelvis there
    root_box_body_bounds: bool = False


@dataclass(frozen=True)
class SearchOptions:
    """The discrete search over each limb's two joint angles before the continuous fit."""

    enabled: bool = True  # large inter-frame motion (a run's knee: ~25 deg per frame) needs it
    level: int = 1  # pyramid level scored
    tau_noise: float = 4.0  # residuals truncated at this many noise levels
    min_tau: float = 20.0  # ... at least at this many grey levels
    alt_min_move: float = math.radians(4.5)  # a search move this large (either joint) is double-checked
    margin: float = 0.8  # a candidate replaces the start only below this share of its cost
    penalty: float = 0.02  # cost per radian squared of offset (units of tau**2): small moves on ties
    min_seen: float = 0.35  # the winner's share of points clear of nearer segments at least
    max_fit: float = 0.25  # ... and its mean truncated squared residual below this times tau**2
    keep_inliers: float = 0.7  # a limb whose start points are this share within tau / 2 is not searched


@dataclass(frozen=True)
class LossOptions:
    """When the track is lost, and what happens then."""

    threshold: float = 0.35  # confidence below which a frame counts towards a loss
    frames: int = 3  # consecutive low-confidence frames that make a loss
    reacquire: bool = True  # re-initialise automatically after a loss
    # a pelvis further outside the chosen person's box than this share of its height is off the person
    # (issue 13's on-person measure: within 0.2 of the height of the person's pelvis)
    off_person_share: float = 0.2


@dataclass(frozen=True)
class PostOptions:
    """What is done to the track after the frame loop."""

    fill_hidden: bool = True  # bridge hidden limbs' gaps (validated bridges only)
    silhouette_check: bool = True  # report limbs that misfit the foreground silhouettes unknown
    misfit_confidence: float = 0.25  # each limb reported unknown takes this off its frame's confidence
    masks_ahead_bytes: int = 128 * 2 ** 20  # foreground masks computed ahead only below this (packed)
    # --- leg swaps (post/_legswap.py, issue 14): near/far swaps at crossings and a mirrored facing undone
    leg_swaps: bool = True  # relabel stretches between leg crossings where image and gait prior say swapped
    legswap_mirror: bool = True  # mirror the clip's facing where the gait prior favours it by the margin
    legswap_cross_separation: float = 0.35  # thigh lengths: knees and ankles closer than this cross
    legswap_min_stretch: int = 6  # frames between crossings at least (a stride is ~30 at 30 Hz; > 2x window)
    legswap_image_weight: float = 1.0  # nats per frame of full front evidence (both cues at 1)
    legswap_switch_cost: float = 4.0  # nats per label change: the base tracker swaps rarely
    legswap_noise_deg: float = 5.0  # the tracker's angle noise, widening the mocap prior
    legswap_max_state_cost: float = 20.0  # nats: one leg state's cost capped (a misfit frame, not a swap)
    legswap_mirror_margin: float = 50.0  # nats over the clip a mirrored facing must win by
    legswap_prior_weight: float = 0.25  # the prior's cost at a cut counts ~4 frames sharing differences
    # a limb whose elbow and wrist (knee and ankle) leave the chosen person's box (grown by
    # LossOptions.off_person_share) reported unknown, misfit_confidence off its frame (post/_person.py)
    limbs_off_person: bool = True
    # --- the silhouette check near the person (post/_silcheck.py, post/_shadow.py; branch legmarks)
    # its applicability counts only the foreground within the figure's box grown by this many person
    # heights (other people farther away do not switch it off; vtest.avi: far share 0.90 over the frame,
    # 0.16 within one height); 0: the whole frame (before)
    silhouette_region: float = 1.0
    # foreground that is the background dimmed (a cast shadow) is not the person (vtest.avi: legs posed
    # into the shadow around her feet were "on the foreground")
    silhouette_shadows: bool = True


@dataclass(frozen=True)
class TrackOptions:
    """All tuning of :func:`vid2gait.track.track_video` (defaults are the tested ones).

    ``prefetch``: build the next frame's pyramid on a worker thread while the current one is fitted
    (the same values); None: when the load average leaves a core free.
    """

    prepare: PrepareOptions = field(default_factory=PrepareOptions)
    init: InitOptions = field(default_factory=InitOptions)
    fit: FitOptions = field(default_factory=FitOptions)
    search: SearchOptions = field(default_factory=SearchOptions)
    loss: LossOptions = field(default_factory=LossOptions)
    post: PostOptions = field(default_factory=PostOptions)
    prefetch: bool | None = None

    def overridden(self, **keywords) -> TrackOptions:
        """These options with each of ``track_video``'s keywords that is given (not None) in its field
        (:data:`KEYWORD_FIELDS`)."""
        out = self
        for key, value in keywords.items():
            if value is not None:
                stage, name = KEYWORD_FIELDS[key]
                out = replace(out, **{stage: replace(getattr(out, stage), **{name: value})})
        return out

    def validate(self) -> None:
        """Raise ``ValueError`` naming the first option out of range."""
        th, wh, lv = self.init.thickness, self.prepare.working_height, self.fit.pyramid_levels
        mp = self.prepare.min_person_height
        if th is not None and not (math.isfinite(th) and 0.2 <= th <= 5.0):
            raise ValueError(f"thickness must be a factor between 0.2 and 5; got {th!r}")
        if wh < 32:
            raise ValueError(f"working_height must be at least 32 pixels; got {wh}")
        if lv < 1:
            raise ValueError(f"pyramid_levels must be at least 1; got {lv}")
        if not (math.isfinite(mp) and mp >= 0):
            raise ValueError(f"min_person_height must be a non-negative number of pixels; got {mp!r}")
        if self.init.keypoint_facing not in ("given", "motion"):
            raise ValueError(
                f"keypoint_facing must be 'given' or 'motion'; got {self.init.keypoint_facing!r}")


#: track_video's keywords and the options field each overrides (stage, field)
KEYWORD_FIELDS = {"working_height": ("prepare", "working_height"),
                  "min_person_height": ("prepare", "min_person_height"),
                  "deinterlace": ("prepare", "deinterlace"), "pyramid_levels": ("fit", "pyramid_levels"),
                  "flow_init": ("fit", "flow_init"), "estimate_yaw": ("fit", "estimate_yaw"),
                  "lost_threshold": ("loss", "threshold"), "reacquire": ("loss", "reacquire"),
                  "refine_init": ("init", "refine_init"), "person": ("init", "person"),
                  "thickness": ("init", "thickness"),
                  "fill_hidden": ("post", "fill_hidden"), "silhouette_check": ("post", "silhouette_check")}

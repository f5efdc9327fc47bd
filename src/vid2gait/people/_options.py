"""Every tuned number of person finding, named once with its reason (one options object, STYLE.md)."""

from __future__ import annotations

from dataclasses import dataclass, fields

__all__ = ["PeopleOptions"]


@dataclass(frozen=True)
class PeopleOptions:
    """Tuning of :func:`vid2gait.people.find_people`; the defaults are what the tests and figures use.

    Sizes in "work pixels" are at the reduced working size (``work_width``); heights relative to a
    person are shares of the box height, so they do not depend on the frame size.
    """

    #: Frames are reduced to at most this width for the background model: a 320x240 tracker frame costs
    #: ~5 ms, and the background model at 192 columns ~1 ms (bench_people.py); people of vtest.avi
    #: (60-110 px of 768) stay 15-27 px tall, enough for a box and the leg spread.
    work_width: int = 192
    #: The background is the median of this many frames sampled every ``bg_sample_s`` seconds around
    #: the frame examined (4.5 s in all): a walker covers a pixel well under half of that.
    bg_samples: int = 9
    bg_sample_s: float = 0.5
    #: Grey-level difference from the background that makes a pixel foreground: above the noise of
    #: compressed footage (vtest.avi: ~6 levels) and under a person's contrast on grass or tarmac.
    fg_threshold: float = 20.0
    #: Median filter (work pixels, odd) of the foreground mask: removes single-pixel speckle.
    despeckle: int = 3
    #: Frames are kept for the HOG detector (while the background waits for later samples) at most
    #: this wide: people of 60 px at 768 columns stay 37 px tall, enlarged for the detector.
    detail_width: int = 480
    #: Smallest blob height, work pixels: below it a blob is noise or too far away for gait.
    min_blob_height: int = 10
    #: Smallest blob area as a share of the blob's box (a person fills 30-60 % of it; noise less).
    min_blob_fill: float = 0.15
    #: Aspect ratio range (height / width) of a person blob; wider blobs are cars, merged people
    #: are handled by the linker before this test (it applies to new tracks only).
    min_blob_aspect: float = 1.0
    #: Foreground parts are one person's when their x ranges overlap by this share of the narrower and
    #: they are apart vertically by under this share of the taller (legs split from the torso by
    #: clothing like the background; two people side by side overlap less).
    group_overlap: float = 0.5
    group_gap: float = 0.15
    #: Vertical closing (work pixels) that joins a person's torso and legs split by clothing that
    #: matches the background; horizontal closing is kept small so that neighbours stay apart.
    close_height: int = 7
    close_width: int = 3
    #: Run the HOG detector every this many frames, on up to ``hog_max_regions`` regions around the
    #: tracks' predicted boxes and new blobs, taken in turn: one region costs about as much as the
    #: background model's frame, so this bounds the detector to about a quarter of the finder's time.
    hog_every: int = 4
    hog_max_regions: int = 1
    #: Run the HOG detector over the whole frame every this many frames, to find people who stand
    #: still (absorbed into the background, so no blob); 0: never. At ``hog_full_width`` columns one
    #: run costs ~40 background-model frames, so it runs once every 100 frames (~1 ms a frame).
    hog_full_every: int = 100
    #: The whole-frame HOG run reduces frames to this width (people under ~100 px there are missed).
    hog_full_width: int = 400
    #: HOG's person height in its 64x128 window (px): ROIs are scaled so the expected person is this tall.
    hog_person_px: float = 96.0
    #: SVM score a HOG window needs (OpenCV's default 0 gives many false hits on textured ground).
    hog_threshold: float = 0.3
    #: A HOG box is the padded 64x128 window: the person is the central share of its width and height.
    hog_width_share: float = 0.5
    hog_height_share: float = 0.8
    #: IoU above which a blob and a HOG box are the same person (cue "both").
    fuse_iou: float = 0.3
    #: IoU a detection needs with a track's predicted box to continue it.
    link_iou: float = 0.2
    #: Seconds a track may go without a detection before it ends (bridged by its prediction): a crossing
    #: of two people at walking speed hides the far one for up to ~1 s.
    max_gap_s: float = 1.2
    #: Smoothing of a track's box (share of the new detection; the rest is the prediction).
    box_gain: float = 0.7
    #: Smoothing of a track's velocity (share of the newest displacement).
    velocity_gain: float = 0.3
    #: A detection covering this share of two predicted boxes is a merge of two people (a crossing).
    merge_cover: float = 0.5
    #: ... and only people at least this share of the detection's height: a fragment (a foot, an
    #: arm's blob) inside a person's box is no second person.
    merge_height_share: float = 0.6
    #: Tracks shorter than this many detected frames are dropped (noise, a flicker of the background).
    min_track_frames: int = 8
    #: Box margin to the frame border (work pixels) under which the body counts as cut by the border.
    border_margin: int = 1
    #: A box shorter than this share of the track's typical (80th percentile) height is cut or occluded.
    full_height_share: float = 0.8
    #: Lower share of the box whose foreground spread is the leg signal (thighs down to the feet).
    leg_share: float = 0.35
    #: Stride frequency range, Hz (human walking and running: 0.5-3 Hz strides, two steps each).
    min_stride_hz: float = 0.5
    max_stride_hz: float = 3.0
    #: Autocorrelation of the leg signal at the step period at which periodicity scores 0 and 1.
    periodicity_floor: float = 0.1
    periodicity_full: float = 0.6
    #: Periodicity a walker needs (a swaying or standing person stays under it; walkers of vtest.avi
    #: and the renderings reach 0.4-0.9).
    min_periodicity: float = 0.25
    #: Largest height jitter (:func:`~vid2gait.people._evidence.height_jitter`) of a walker: walkers of
    #: the renderings 0.01-0.06, most of vtest.avi 0.01-0.11 (0.18-0.24 where a pair merges and
    #: parts); boxes jumping between body parts of a person standing and gesturing 0.3-0.5.
    max_height_jitter: float = 0.15
    #: Travel, in body heights over the track, that scores full (a walker crossing the view travels
    #: 2-6 heights; walking in place travels none and scores by its leg motion alone).
    travel_full: float = 1.5
    #: Time in full view (s) that scores full: about ten strides at a usual cadence (1 Hz), what the
    #: models want; a walker seen whole for longer is preferred (vtest.avi: the walker crossing the whole
    #: view in 10 s over one seen for 4 s before a lamp post hides him).
    duration_full_s: float = 10.0
    #: A person at least this share of the frame height scores full size; a smaller one scores in
    #: proportion (the tracker wants ~140 of 240 rows: with two walkers, the larger one is analysed).
    size_full_share: float = 0.5
    #: Weights of periodic leg motion and travel in the walker score (legs weigh more: a car or a
    #: cyclist travels without them; a person walking in place treads without travel).
    weight_periodic: float = 0.6
    weight_travel: float = 0.4
    #: Share of a track's frames that must show the whole body for it to count as a walker.
    min_in_view_share: float = 0.2

    def __post_init__(self) -> None:
        for f in fields(self):
            value = getattr(self, f.name)
            if value < 0:
                raise ValueError(f"PeopleOptions.{f.name} must be >= 0; got {value}")
        if self.work_width < 32:
            raise ValueError(f"PeopleOptions.work_width must be >= 32 pixels; got {self.work_width}")
        if not self.min_stride_hz < self.max_stride_hz:
            raise ValueError(f"PeopleOptions.min_stride_hz ({self.min_stride_hz}) must be below "
                             f"max_stride_hz ({self.max_stride_hz})")
        if self.bg_samples < 1:
            raise ValueError(f"PeopleOptions.bg_samples must be >= 1; got {self.bg_samples}")
        for name in ("despeckle", "close_width", "close_height"):
            if getattr(self, name) % 2 == 0:
                raise ValueError(f"PeopleOptions.{name} must be odd (a centred filter); got "
                                 f"{getattr(self, name)}")
        if self.hog_every < 1:
            raise ValueError(f"PeopleOptions.hog_every must be >= 1; got {self.hog_every}")

"""The report's videos play in headless Chromium (issue 15, item 4): H.264 mp4 and the WebM copies.

A small report (40 frames, 160x120) with ``tracked.mp4`` and ``synth_overlay.mp4`` as written by default
(H.264 through imageio-ffmpeg), and one with their VP8 WebM copies, which the page then shows instead. A
script injected into each page plays every ``<video>`` (muted) and records, at its first ``timeupdate``
past 0, ``currentTime``, ``readyState``, the decoded size and the median grey level of the shown frame
(drawn on a canvas); Chromium's ``--dump-dom`` returns the record. The written frames are a uniform grey
of :data:`GREY` under a thin skeleton, so the decoded median must come back as that grey.
"""

from __future__ import annotations

import json
import re
import shutil
import subprocess
from pathlib import Path

import numpy as np
import pytest

from vid2gait.render import write_report, write_synth_overlay, write_tracked_overlay
from vid2gait.series import AngleSeries

from .conftest import walk_angles

CHROMIUM = shutil.which("chromium") or shutil.which("chromium-browser")
pytestmark = pytest.mark.skipif(CHROMIUM is None,
                                reason="chromium is not installed (apt-get install chromium)")

#: Background grey of the fake track's frames (``conftest.fake_track``).
GREY = 60
#: Allowed error of the decoded median grey: YUV 4:2:0 coding and limited-range conversion move a flat
#: grey by 1-3 levels; a wrong or blank frame is off by tens.
GREY_TOLERANCE = 6
#: Virtual time Chromium gives the page (ms): loading, playing to the first frame and the record.
VIRTUAL_TIME_MS = 8000
#: Real-time limit of one Chromium run (s); a run takes 5-10 s on a loaded 2-core machine.
CHROMIUM_TIMEOUT_S = 120

#: MIME types the probe asks ``canPlayType`` about, to tell a Chromium without a codec from a bad file.
H264_TYPE = 'video/mp4; codecs="avc1.42E01E"'
VP8_TYPE = 'video/webm; codecs="vp8"'

_PROBE = """<script>
window.addEventListener("load", function () {
  var vids = Array.prototype.slice.call(document.querySelectorAll("video"));
  var out = vids.map(function (v) {
    return {src: v.getAttribute("src"), play: "pending", done: false,
            canH264: v.canPlayType('H264_TYPE'), canVP8: v.canPlayType('VP8_TYPE')};
  });
  var dumped = false;
  function dump() {
    if (dumped) { return; }
    dumped = true;
    vids.forEach(function (v, i) {
      if (!out[i].done) { out[i].currentTime = v.currentTime; out[i].readyState = v.readyState; }
      out[i].error = v.error ? [v.error.code, v.error.message] : null;
    });
    var pre = document.createElement("pre"); pre.id = "video-probe"; pre.textContent = JSON.stringify(out);
    document.body.appendChild(pre);
  }
  function check() {
    if (out.every(function (o, i) { return o.done || vids[i].error; })) { dump(); }
  }
  function grey(v) {  // median of the red channel of the frame shown now
    var c = document.createElement("canvas"); c.width = v.videoWidth; c.height = v.videoHeight;
    var ctx = c.getContext("2d"); ctx.drawImage(v, 0, 0);
    var d = ctx.getImageData(0, 0, c.width, c.height).data, r = [];
    for (var k = 0; k < d.length; k += 4) { r.push(d[k]); }
    r.sort(function (a, b) { return a - b; });
    return r[r.length >> 1];
  }
  vids.forEach(function (v, i) {
    v.muted = true;
    v.addEventListener("timeupdate", function () {
      if (out[i].done || !(v.currentTime > 0)) { return; }
      out[i].done = true; out[i].currentTime = v.currentTime; out[i].readyState = v.readyState;
      out[i].size = [v.videoWidth, v.videoHeight];
      try { out[i].grey = grey(v); } catch (e) { out[i].grey = e.name + ": " + e.message; }
      check();
    });
    v.addEventListener("error", check);
    v.play().then(function () { out[i].play = "ok"; },
                  function (e) { out[i].play = e.name + ": " + e.message; check(); });
  });
  setTimeout(dump, WAIT_MS);
});
</script></body>""".replace("H264_TYPE", H264_TYPE).replace("VP8_TYPE", VP8_TYPE).replace(
    "WAIT_MS", str(VIRTUAL_TIME_MS - 1000))


def _write_report_dir(out: Path, fake_track, *, webm: bool) -> Path:
    frames, track, _ = fake_track
    assert int(np.median(frames)) == GREY  # the ground truth the decoded frames are compared with
    g = AngleSeries(walk_angles(len(frames), hz=1.1), 30.0)
    write_tracked_overlay(frames, track, out / "tracked.mp4", webm=webm)
    write_synth_overlay(frames, track, {"Gaussian": g}, out / "synth_overlay.mp4", webm=webm)
    write_report(out, title="playback")
    return out


@pytest.fixture(scope="module")
def report_dirs(tmp_path_factory, fake_track) -> dict[str, Path]:
    """Two report folders: the default H.264 mp4 only, and with the WebM copies (shown instead)."""
    root = tmp_path_factory.mktemp("playback")
    return {"h264": _write_report_dir(root / "h264", fake_track, webm=False),
            "webm": _write_report_dir(root / "webm", fake_track, webm=True)}


def _play_in_chromium(page: Path, profile: Path) -> list[dict]:
    """Play every ``<video>`` of ``page`` in headless Chromium; the probe's record of each."""
    probe = page.with_name("_probe_" + page.name)
    probe.write_text(page.read_text().replace("</body>", _PROBE))
    assert CHROMIUM is not None
    cmd = [CHROMIUM, "--headless", "--no-sandbox", "--disable-gpu", "--disable-background-networking",
           "--disable-component-update", "--disable-sync", "--no-first-run", f"--user-data-dir={profile}",
           "--autoplay-policy=no-user-gesture-required",
           "--allow-file-access-from-files",  # the page's own videos are then same-origin: canvas readable
           f"--virtual-time-budget={VIRTUAL_TIME_MS}",
           "--dump-dom", probe.as_uri()]
    try:
        res = subprocess.run(cmd, capture_output=True, text=True, timeout=CHROMIUM_TIMEOUT_S, check=False)
    finally:
        probe.unlink()
    m = re.search(r'<pre id="video-probe">(.*?)</pre>', res.stdout)
    assert m, f"no probe output from chromium (rc {res.returncode}): {res.stderr[-800:]}"
    return json.loads(m.group(1).replace("&quot;", '"').replace("&amp;", "&"))


# the media element's codes (HTMLMediaElement.error.code), for the failure messages
_MEDIA_ERRORS = {1: "MEDIA_ERR_ABORTED", 2: "MEDIA_ERR_NETWORK", 3: "MEDIA_ERR_DECODE",
                 4: "MEDIA_ERR_SRC_NOT_SUPPORTED"}


@pytest.mark.parametrize("kind, expected", [("h264", ["tracked.mp4", "synth_overlay.mp4"]),
                                            ("webm", ["tracked.webm", "synth_overlay.webm"])])
def test_report_videos_play_in_headless_chromium(report_dirs, tmp_path, kind, expected):
    videos = _play_in_chromium(report_dirs[kind] / "report.html", tmp_path / "profile")
    assert [v["src"] for v in videos] == expected, videos
    if kind == "h264" and not videos[0]["canH264"]:
        pytest.skip(f"this Chromium build plays no H.264 (canPlayType({H264_TYPE!r}) is empty)")
    for v in videos:
        error = v["error"] and f"{_MEDIA_ERRORS.get(v['error'][0], v['error'][0])}: {v['error'][1]}"
        assert v["play"] == "ok" and error is None, (v["src"], v["play"], error)
        assert v["currentTime"] > 0, v  # playback advanced
        assert v["readyState"] >= 2, v  # HAVE_CURRENT_DATA: a decoded frame is shown
        # decoded at the written size: one 160x120 panel per shown series (tracked: 1; synthesis: 2)
        assert v["size"] == [160 * (1 if "tracked" in v["src"] else 2), 120], v
        assert isinstance(v["grey"], int) and abs(v["grey"] - GREY) <= GREY_TOLERANCE, v


def test_the_probe_reports_a_video_chromium_cannot_play(tmp_path):
    # the control: OpenCV's mp4v (MPEG-4 Part 2, what the report wrote before H.264) does not play in
    # Chromium; the probe records the media error and no progress, so the test above can fail
    from vid2gait.video import VideoWriter

    with VideoWriter(tmp_path / "mp4v.mp4", 30.0, (160, 120), fourcc="mp4v") as w:
        for _ in range(30):
            w.write(np.full((120, 160, 3), GREY, np.uint8))
    page = tmp_path / "page.html"
    page.write_text('<!doctype html><html><body><video muted src="mp4v.mp4"></video></body></html>')
    (video,) = _play_in_chromium(page, tmp_path / "profile")
    assert video["play"] != "ok" and not video.get("done"), video
    assert video["error"] is not None and video["error"][0] == 4, video  # MEDIA_ERR_SRC_NOT_SUPPORTED
    assert video["currentTime"] == 0 and video["readyState"] == 0, video

"""Plots, report.html and index.html: files written, links relative and resolving, rendered by Chromium."""

from __future__ import annotations

import json
import re
import shutil
import subprocess
from pathlib import Path

import numpy as np
import pytest

from vid2gait.render import (
    plot_angles,
    plot_cyclograms,
    plot_histograms,
    plot_spectra,
    write_index,
    write_report,
    write_synth_overlay,
    write_synth_strip,
)
from vid2gait.series import AngleSeries

from .conftest import walk_angles

CHROMIUM = shutil.which("chromium") or shutil.which("chromium-browser")


def _png_size(path: Path) -> tuple[int, int]:
    head = path.read_bytes()[:24]
    assert head[:8] == b"\x89PNG\r\n\x1a\n", f"{path} is not a PNG"
    return int.from_bytes(head[16:20], "big"), int.from_bytes(head[20:24], "big")


@pytest.fixture(scope="module")
def report_dir(tmp_path_factory, fake_track):
    frames, track, truth = fake_track
    out = tmp_path_factory.mktemp("report") / "clip"
    g = AngleSeries(walk_angles(40, hz=1.1), 30.0)
    ng = AngleSeries(walk_angles(40, phase=0.5), 30.0)
    plot_angles(track.angles, out / "plots" / "angles.png", title="tracked")
    plot_angles([track.angles, g, ng], out / "plots" / "original_vs_synth.png",
                labels=["tracked", "Gaussian", "non-Gaussian"])
    rng = np.random.default_rng(0)
    plot_histograms({"source 1": rng.laplace(size=200), "source 2": rng.normal(size=200)},
                    out / "plots" / "sources_ar-ica.png",
                    densities={"source 1": lambda x: 0.5 * np.exp(-np.abs(x))})
    plot_spectra({"tracked": g, "Gaussian": ng}, out / "plots" / "spectra.png", stride_hz=1.0)
    plot_cyclograms({"tracked": g, "Gaussian": ng}, out / "plots" / "cyclograms.png")
    write_synth_strip(frames, track, {"Gaussian": g, "non-Gaussian": ng}, out / "synth_strip.png")
    # the synthesis overlay with its WebM copy (which the page plays); the tracked overlay not written
    write_synth_overlay(frames, track, {"Gaussian": g}, out / "synth_overlay.mp4", webm=True)
    track.save(out)
    (out / "synth").mkdir()
    g.to_csv(out / "synth" / "lds.csv")
    write_report(out, title="clip <walk>", track_summary={"frames": 40, "lost frames": 3},
                 scores={"ar-ica": {"residual_rms_deg": 1.25, "kl": 0.01}, "lds": {"residual_rms_deg": 2.5}},
                 fidelity={"ar-ica": {"auc": 0.61}}, stride_hz=1.0, notes=["a note"],
                 index_link="../index.html")
    summary = {"videos": [{"name": "clip", "status": "ok", "output": "clip", "n_frames": 40, "stride_hz": 1.0,
                           "lost_fraction": 0.075},
                          {"name": "bad", "status": "failed", "reason": "VideoReadError: no frames <here>"}],
               "versions": {"vid2gait": "0.1.0"}, "arguments": {"jobs": 1}}
    (out.parent / "summary.json").write_text(json.dumps(summary))
    write_index(out.parent, summary)
    return out


def test_plots_are_pngs_of_sensible_size(report_dir):
    for name in ("angles", "original_vs_synth", "sources_ar-ica", "spectra", "cyclograms"):
        w, h = _png_size(report_dir / "plots" / f"{name}.png")
        assert 300 < w < 2000 and 200 < h < 1500, (name, w, h)
    # the film strip: three rows (original, Gaussian, non-Gaussian) of the 120 px frames
    assert _png_size(report_dir / "synth_strip.png")[1] == 3 * 120
    assert not list(report_dir.rglob(".*tmp*"))  # temporary files renamed away


def test_plot_errors(tmp_path):
    s = AngleSeries(walk_angles(10), 30.0)
    with pytest.raises(ValueError, match="plot_angles got 2 series but 1 labels"):
        plot_angles([s, s], tmp_path / "a.png", labels=["one"])
    with pytest.raises(ValueError, match="at least one series"):
        plot_spectra({}, tmp_path / "b.png")
    assert not list(tmp_path.iterdir())


def _links(html: str) -> list[str]:
    return re.findall(r'(?:href|src)="([^"]+)"', html)


def test_report_content_and_links(report_dir):
    html = (report_dir / "report.html").read_text()
    assert "clip &lt;walk&gt;" in html and "<walk>" not in html  # escaped
    for text in ("residual_rms_deg", "1.25", "stride frequency (Hz)", "0.61", "a note", "lost frames"):
        assert text in html
    links = _links(html)
    assert "../index.html" in links and "plots/angles.png" in links and "synth_strip.png" in links
    for link in links:
        assert not re.match(r"^[a-z]+:", link), link  # relative only, no external resources
        assert (report_dir / link).resolve().is_file(), link
    assert "tracked.mp4" not in links  # not written here, so not linked


def test_report_plays_the_webm_copy(report_dir):
    from html.parser import HTMLParser

    class Videos(HTMLParser):
        def __init__(self) -> None:
            super().__init__()
            self.videos: list[dict[str, str | None]] = []

        def handle_starttag(self, tag, attrs):
            if tag == "video":
                self.videos.append(dict(attrs))

    html = (report_dir / "report.html").read_text()
    parser = Videos()
    parser.feed(html)
    # one <video> (the synthesis overlay has a WebM copy), playing that copy; the mp4 stays linked
    assert [v["src"] for v in parser.videos] == ["synth_overlay.webm"]
    assert "controls" in parser.videos[0]
    assert (report_dir / "synth_overlay.webm").stat().st_size > 0
    assert 'href="synth_overlay.mp4"' in html


def test_index_lists_every_video(report_dir):
    html = (report_dir.parent / "index.html").read_text()
    assert 'href="clip/report.html"' in html and 'src="clip/plots/angles.png"' in html
    assert "VideoReadError: no frames &lt;here&gt;" in html and "1 of 2 videos processed" in html
    for link in _links(html):
        assert (report_dir.parent / link).is_file(), link


_PROBE = """<script>
window.addEventListener("load", function () {
  var out = [];
  for (var i = 0; i < document.images.length; i++) {
    out.push([document.images[i].getAttribute("src"), document.images[i].naturalWidth]);
  }
  var pre = document.createElement("pre"); pre.id = "img-probe"; pre.textContent = JSON.stringify(out);
  document.body.appendChild(pre);
});
</script></body>"""


def _chromium(args: list[str], tmp: Path) -> subprocess.CompletedProcess:
    cmd = [CHROMIUM, "--headless", "--no-sandbox", "--disable-gpu", "--disable-background-networking",
           "--disable-component-update", "--disable-sync", "--no-first-run", f"--user-data-dir={tmp}", *args]
    return subprocess.run(cmd, capture_output=True, text=True, timeout=90, check=False)


@pytest.mark.skipif(CHROMIUM is None, reason="chromium is not installed (apt-get install chromium)")
@pytest.mark.parametrize("page", ["clip/report.html", "index.html"])
def test_pages_render_in_chromium_with_images_loaded(report_dir, tmp_path, page):
    path = report_dir.parent / page
    probe = path.with_name("_probe_" + path.name)
    probe.write_text(path.read_text().replace("</body>", _PROBE))
    try:
        res = _chromium(["--virtual-time-budget=10000", "--dump-dom", probe.as_uri()], tmp_path / "profile")
    finally:
        probe.unlink()
    m = re.search(r'<pre id="img-probe">(.*?)</pre>', res.stdout)
    assert m, f"no probe output from chromium (rc {res.returncode}): {res.stderr[-500:]}"
    images = json.loads(m.group(1).replace("&quot;", '"'))
    assert len(images) >= (5 if "report" in page else 1)
    if "report" in page:  # the overlay's WebM copy is in the rendered page as a <video>
        assert re.search(r'<video[^>]*src="synth_overlay\.webm"', res.stdout), res.stdout[-2000:]
    assert all(width > 0 for _, width in images), images  # every image decoded
    shot = tmp_path / "shot.png"
    _chromium(["--window-size=1200,900", f"--screenshot={shot}", path.as_uri()], tmp_path / "profile2")
    import cv2

    img = cv2.imread(str(shot))
    # not a blank page: the figures give many distinct grey levels and a spread of intensities
    assert img is not None and img.std() > 10 and len(np.unique(img[..., 0])) > 50


def test_plot_angles_with_an_unobserved_joint(tmp_path):
    # a far arm hidden all clip (NaN but for the init frame) gets a "not observed" panel, no warning
    # (warnings are errors in this suite) and the other panels as usual
    values = walk_angles(60)
    values[1:, 0] = np.nan
    out = plot_angles(AngleSeries(values, 30.0), tmp_path / "a.png", title="hidden arm")
    w, h = _png_size(out)
    assert w > 400 and h > 300

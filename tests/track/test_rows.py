"""The tracker's batched rows and visibility lookups against the reference implementations."""

from __future__ import annotations

import numpy as np

from vid2gait.body import Camera, Skeleton, exp, render_support
from vid2gait.body._skeleton import Pose
from vid2gait.body._support import rasterise
from vid2gait.track.frame._points import make_points, sample, visible
from vid2gait.track.frame._rows import PointSet, axes_terms, design_rows, normal_equations, photometric_design
from vid2gait.track.frame._sampling import eroded_labels, lookup_visible, sample_xy


def _setup(seed=0):
    rng = np.random.default_rng(seed)
    sk = Skeleton()
    g = exp(rng.normal(size=6) * [0, 0, 0, 0.3, 0.3, 0.3])
    angles = rng.uniform(-1.0, 1.0, size=8)
    pts = make_points(sk, spacing=0.05, margin=0.02, levels=2)
    return rng, sk, g, angles, pts


def test_photometric_design_matches_image_jacobian():
    rng, sk, g, angles, pts = _setup()
    cam = Camera(scale=40.0, offset=(160.0, 120.0))
    uv, J = sk.chain.image_jacobian(g, angles, cam, pts.segments, pts.rest)
    ix, iy = rng.normal(size=(2, len(uv)))
    ref = ix[:, None] * J[:, 0, :] + iy[:, None] * J[:, 1, :]
    kin = PointSet(sk.chain, pts.segments, pts.rest)
    G = sk.chain.segment_poses(g, angles)
    P = kin.camera_points(G)
    axes, wq = axes_terms(sk.chain, G)
    A = photometric_design(P, kin.mask, ix, iy, cam.scale, axes, wq)
    # same quantity by two algebraic routes: agreement to float64 round-off (1e-9 relative)
    assert np.linalg.norm(A - ref) <= 1e-9 * np.linalg.norm(ref)
    np.testing.assert_allclose(cam.project(P), uv, atol=1e-9)


def test_eroded_lookup_equals_ring_visibility():
    rng, sk, g, angles, pts = _setup(1)
    pose = Pose(position=np.array([160.0, 110.0]), scale=45.0, rotation=g[:3, :3], angles=angles)
    lab = render_support(sk, pose, (240, 320), with_points=False).labels
    uv = np.c_[rng.uniform(-5, 325, 5000), rng.uniform(-5, 245, 5000)]
    seg = rng.integers(0, sk.chain.n_segments, 5000)
    inside = (uv[:, 0] > 100) & (uv[:, 0] < 220)
    seg[inside] = lab[np.clip(np.rint(uv[inside, 1]).astype(int), 0, 239),
                      np.clip(np.rint(uv[inside, 0]).astype(int), 0, 319)].clip(0)  # many hits
    a = visible(lab, uv, seg, ring=1.0)
    b = lookup_visible(eroded_labels(lab), uv, seg)
    assert a.sum() > 100  # enough agreeing hits to compare (163 with this seed)
    assert (~a).sum() > 1000
    np.testing.assert_array_equal(a, b)


def test_design_rows_is_the_transposed_design():
    rng, sk, g, angles, pts = _setup(2)
    kin = PointSet(sk.chain, pts.segments, pts.rest)
    G = sk.chain.segment_poses(g, angles)
    ix, iy = rng.normal(size=(2, kin.n))
    axes, wq = axes_terms(sk.chain, G)
    A = photometric_design(kin.camera_points(G), kin.mask, ix, iy, 30.0, axes, wq)
    At = design_rows(kin.camera_points_T(G), kin.maskT, ix, iy, 30.0, axes, wq)
    np.testing.assert_allclose(At, A.T, rtol=1e-12, atol=1e-9)  # same arithmetic, other layout
    img = rng.uniform(0, 255, size=(40, 50, 3)).astype(np.float32)
    x, y = rng.uniform(-2, 52, 300), rng.uniform(-2, 42, 300)
    np.testing.assert_allclose(sample_xy(img, x, y), sample(img, np.c_[x, y]).T, atol=1e-4)


def test_normal_equations_match_the_full_design():
    rng, sk, g, angles, pts = _setup(3)
    kin = PointSet(sk.chain, pts.segments, pts.rest)
    G = sk.chain.segment_poses(g, angles)
    PT = kin.camera_points_T(G)
    axes, wq = axes_terms(sk.chain, G)
    active = np.array([0, 1, 2, 5, 6, 7, 8, 9, 12, 13])  # two joints frozen, as for a hidden limb
    for frac in (0.6, 0.02):  # above and below the size where the per-run sums take over
        idx = np.flatnonzero(rng.random(kin.n) < frac)
        ix, iy, we = rng.normal(size=(3, len(idx)))
        w = rng.uniform(0.0, 1.0, len(idx))
        A = design_rows(PT[:, idx], kin.maskT[:, idx], ix, iy, 30.0, axes, wq)
        H, gv = normal_equations(kin, PT, idx, ix, iy, 30.0, axes, wq, w, we, active)
        # the same sums in another order: agreement to float64 round-off
        H_ref = ((A * w) @ A.T)[np.ix_(active, active)]
        np.testing.assert_allclose(H, H_ref, rtol=0, atol=1e-11 * np.abs(H_ref).max())
        g_ref = (A @ we)[active]
        np.testing.assert_allclose(gv, g_ref, rtol=0, atol=1e-11 * np.abs(g_ref).max())


def test_eroded_labels_on_the_box_keep_every_lookup():
    rng, sk, g, angles, pts = _setup(4)
    for position in ((160.0, 110.0), (20.0, 30.0), (330.0, 120.0)):  # inside, over an edge, mostly out
        pose = Pose(position=np.array(position), scale=45.0, rotation=g[:3, :3], angles=angles)
        lab, depth, box = rasterise(sk, pose, (240, 320))
        full = render_support(sk, pose, (240, 320), with_points=False)
        np.testing.assert_array_equal(lab, full.labels)
        x0, y0, x1, y1 = box
        np.testing.assert_array_equal(depth, full.depth[y0:y1, x0:x1])
        outside = np.ones(lab.shape, dtype=bool)
        outside[y0:y1, x0:x1] = False
        assert np.all(lab[outside] == -1) and np.all(np.isinf(full.depth[outside]))
        for step in (1, 2):  # the full map and a pyramid level's subsampled one
            sub = lab[::step, ::step]
            b = tuple(-(-v // step) for v in box)
            a, r = eroded_labels(sub), eroded_labels(sub, b)
            # a lookup compares with a segment index (>= 0): the two maps agree wherever one is >= 0
            np.testing.assert_array_equal(np.where(a >= 0, a, -1), np.where(r >= 0, r, -1))
    assert (lab >= 0).sum() > 100  # the last pose still has part of the figure in view


def _rasterise_reference(sk, pose, shape):
    """Per-pixel reference of the support-map labels (float32 arithmetic as the renderer): nearest
    capsule front surface, the lower index on a tie, -1 off the figure."""
    H, W = shape
    G = sk.segment_poses(pose)
    s = float(pose.scale)
    ends = np.einsum("kij,kej->kei", G[:, :3, :3], sk.capsule_ends) + G[:, None, :3, 3]
    e2 = (ends[:, :, :2] * s + np.asarray(pose.position)).astype(np.float32)
    ys, xs = np.mgrid[0:H, 0:W].astype(np.float32)
    best = np.full((H, W), np.inf, dtype=np.float32)
    lab = np.full((H, W), -1, dtype=np.int16)
    for k, r in enumerate(np.asarray(sk.capsule_radii, dtype=float)):
        a, ab = e2[k, 0], e2[k, 1] - e2[k, 0]
        L2 = np.float32((ab * ab).sum())
        c = ab * (np.float32(1.0) / L2) if L2 > 1e-12 else np.zeros(2, np.float32)
        px, py = xs - a[0], ys - a[1]
        t = np.minimum(np.maximum(px * c[0] + py * c[1], np.float32(0)), np.float32(1))
        d2 = (px - t * ab[0]) ** 2 + (py - t * ab[1]) ** 2
        q = np.sqrt(np.maximum(np.float32(r * r) - d2 * np.float32(1.0 / (s * s)), np.float32(0)))
        z = t * np.float32(ends[k, 1, 2] - ends[k, 0, 2]) + np.float32(ends[k, 0, 2]) - q
        win = (z < best) & (d2 < np.float32((r * s) ** 2))
        best[win], lab[win] = z[win], k
    return lab


def test_rasterise_labels_match_per_pixel_reference():
    # the windowed renderer (0-d label arrays, float32 scalars) against a whole-image evaluation; a
    # few pixels may differ where a pixel centre lies on a capsule's rim within float32 rounding
    # (measured: 0 of 76800 pixels on each of these poses)
    rng = np.random.default_rng(3)
    sk = Skeleton()
    for _ in range(6):
        pose = Pose(position=rng.uniform([120, 90], [200, 150]), scale=float(rng.uniform(40, 70)),
                    rotation=exp(rng.normal(size=6) * [0, 0, 0, 0.2, 0.2, 0.2])[:3, :3],
                    angles=rng.uniform(-1.0, 1.2, size=8), facing="right")
        lab, _, _ = rasterise(sk, pose, (240, 320))
        ref = _rasterise_reference(sk, pose, (240, 320))
        assert np.count_nonzero(lab != ref) <= 5

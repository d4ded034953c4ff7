# SPDX-License-Identifier: Apache-2.0
"""rigcal.undistort on the simulator's renders: the field's straight rows of
markers, curved by the 90 deg lens, are straight once undistorted; the maps
are those of `rigcal undistort`; a rectified pair puts a point on one row."""

import csv
from collections import defaultdict

import cv2
import numpy as np
import pytest

import rigcal
from conftest import rigcal_cli

# The most a marker centre found by the decoder in the undistorted image may
# lie off the straight line through its row of markers (measured: at most
# 0.08 px, against 3-15 px in the images as taken).
STRAIGHT_PX = 0.15


def field_lines(path):
    """Codes of markers on one straight line of the field (the truth), in groups."""
    with open(path) as f:
        rows = [r for r in csv.reader(l for l in f if not l.startswith("#"))]
    header, rows = rows[0], rows[1:]
    col = {name: k for k, name in enumerate(header)}
    groups = defaultdict(list)
    for r in rows:
        p = np.array([float(r[col[k]]) for k in ("x_mm", "y_mm", "z_mm")])
        n = np.array([float(r[col[k]]) for k in ("nx", "ny", "nz")])
        u = np.array([float(r[col[k]]) for k in ("ux", "uy", "uz")])
        v = np.cross(n, u)
        plane = (tuple(np.round(n, 3)), round(float(n @ p) / 50.0))
        groups[(plane, "u", round(float(v @ p) / 50.0))].append((r[col["code"]], p))
        groups[(plane, "v", round(float(u @ p) / 50.0))].append((r[col["code"]], p))
    lines = []
    for members in groups.values():
        if len(members) < 5:
            continue
        pts = np.array([p for _, p in members])
        centred = pts - pts.mean(axis=0)
        # Straight in space to a tenth of a millimetre.
        _, s, _ = np.linalg.svd(centred, full_matrices=False)
        if s[1] / np.sqrt(len(pts)) < 0.1:
            lines.append({code for code, _ in members})
    return lines


def worst_off_line(detections, lines):
    """The largest distance of a detected centre from the line fitted to its row."""
    at = {m["code"]: (m["col"], m["row"]) for m in detections["markers"]}
    worst, fitted = 0.0, 0
    for codes in lines:
        pts = np.array([at[c] for c in codes if c in at])
        if len(pts) < 5:
            continue
        centred = pts - pts.mean(axis=0)
        _, _, vt = np.linalg.svd(centred, full_matrices=False)
        worst = max(worst, np.abs(centred @ vt[1]).max())
        fitted += 1
    return worst, fitted


def test_straight_lines_of_the_field_are_straight_once_undistorted(scene):
    cam = rigcal.load(scene.result).camera(0)
    lines = field_lines(scene.field_truth)
    assert len(lines) > 20
    checked = 0
    for path in scene.images(0):
        image = cv2.imread(str(path), cv2.IMREAD_GRAYSCALE)
        before, rows_before = worst_off_line(rigcal.decode(image, scene.field), lines)
        # The camera's own principal distance: the markers keep their size.
        flat = rigcal.undistort(image, cam)
        after, rows_after = worst_off_line(rigcal.decode(flat, scene.field), lines)
        if rows_after < 3:
            continue
        # The lens bends the rows by pixels; undistorted they are straight.
        assert before > 1.0, path
        assert after < STRAIGHT_PX, f"{path}: {after:.3f} px off a straight row"
        checked += 1
    assert checked >= 4


def test_the_maps_are_the_command_lines_and_cv2_remap_reads_them(scene, tmp_path):
    cam = rigcal.load(scene.result).camera(1)
    path = scene.images(1)[2]
    image = cv2.imread(str(path), cv2.IMREAD_UNCHANGED)
    map_x, map_y, K = cam.undistort_map(fov_deg=100, size=(1000, 700))
    assert map_x.shape == (700, 1000) and map_x.dtype == np.float32
    np.testing.assert_allclose(K, cam.pinhole(fov_deg=100, size=(1000, 700))["K"])
    assert K[0, 0] == pytest.approx(500 / np.tan(np.radians(50)))
    ours = rigcal.undistort(image, cam, fov_deg=100, size=(1000, 700))
    by_cv2 = cv2.remap(image, map_x, map_y, cv2.INTER_LINEAR, borderMode=cv2.BORDER_CONSTANT)
    assert np.abs(ours.astype(int) - by_cv2.astype(int)).max() <= 1
    rigcal_cli("undistort", scene.result, "--camera", 1, path, "--out", tmp_path, "--fov", 100,
               "--size", "1000x700")
    written = cv2.imread(str(tmp_path / path.name), cv2.IMREAD_UNCHANGED)
    np.testing.assert_array_equal(written, ours)
    with pytest.raises(rigcal.Error, match="calibrated at 1280x720"):
        rigcal.undistort(image[:100], cam)
    with pytest.raises(rigcal.Error, match="--fov 190"):
        rigcal.undistort(image, cam, fov_deg=190)


def test_a_rectified_pair_puts_every_point_on_one_row(scene):
    cal = rigcal.load(scene.result)
    a, b = cal.camera(0), cal.camera(1)
    rect = rigcal.rectify(a, b, fov_deg=110)
    # Both rectified images are the pinhole asked for.
    assert rect.P1[0, 0] == pytest.approx(640 / np.tan(np.radians(55)))
    np.testing.assert_allclose(rect.P1[:, :3], rect.P2[:, :3])
    assert rect.baseline_mm == pytest.approx(np.linalg.norm(b.t_cv - b.R_cv @ a.R_cv.T @ a.t_cv))
    # Points in a's view, turned from its axis towards b's, in the master's
    # frame (the ring's cameras are 120 deg apart: their views do not meet).
    a_axis = a.R_cv.T @ [0, 0, 1]
    between = a_axis + b.R_cv.T @ [0, 0, 1]
    axis = a_axis + between / np.linalg.norm(between)
    axis /= np.linalg.norm(axis)
    rng = np.random.default_rng(4)
    points = a.R_cv.T @ (-a.t_cv) + 2500 * axis + rng.uniform(-300, 300, (60, 3))
    xa = points @ a.R_cv.T + a.t_cv
    ra = (rect.P1[:, :3] @ (rect.R1 @ xa.T)).T
    rb = (rect.P2 @ np.vstack([rect.R1 @ xa.T, np.ones(len(xa))])).T
    ra, rb = ra[:, :2] / ra[:, 2:], rb[:, :2] / rb[:, 2:]
    np.testing.assert_allclose(ra[:, 1], rb[:, 1], atol=1e-6)
    # Each rectified image reads the point from where its camera images it.
    map_x, map_y = rect.map1
    w, h = rect.size
    in_a = a.project(points)
    aw, ah = a.image_size
    seen = (ra[:, 0] > 0) & (ra[:, 0] < w - 1) & (ra[:, 1] > 0) & (ra[:, 1] < h - 1) & (
        in_a[:, 0] >= 0) & (in_a[:, 0] <= aw - 1) & (in_a[:, 1] >= 0) & (in_a[:, 1] <= ah - 1)
    assert seen.sum() > 10
    at_x = ra[seen, 0].astype(np.float32)[None]
    at_y = ra[seen, 1].astype(np.float32)[None]
    read = np.column_stack([cv2.remap(m, at_x, at_y, cv2.INTER_LINEAR).ravel()
                            for m in (map_x, map_y)])
    # Between the maps' pixels, bilinear interpolation of a smooth map.
    assert np.linalg.norm(read - in_a[seen], axis=1).max() < 0.05

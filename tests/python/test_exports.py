# SPDX-License-Identifier: Apache-2.0
"""Camera.project against each export read by its consumer: OpenCV's YAML
through cv2 (projectPoints, fisheye.projectPoints) and mrcal's cameramodel
through mrcal, within the fit error each export states (0 where the model
is written exactly)."""

import re

import cv2
import mrcal
import numpy as np
import pytest

import rigcal
from conftest import rigcal_cli
from test_project import points_before

# What printing the coefficients to 17 digits and OpenCV's own arithmetic
# leave of an exact export.
EXACT_PX = 1e-6


def on_image(cam, pixels):
    """Which pixels are projected and fall inside the image (the exports' fits
    cover the image)."""
    w, h = cam.image_size
    return np.isfinite(pixels).all(axis=1) & (pixels[:, 0] >= 0) & (pixels[:, 0] <= w - 1) & (
        pixels[:, 1] >= 0) & (pixels[:, 1] <= h - 1)


def opencv_cameras(path):
    fs = cv2.FileStorage(str(path), cv2.FILE_STORAGE_READ)
    cameras = {}
    for i in range(int(fs.getNode("num_cameras").real())):
        node = fs.getNode(f"camera_{i}")
        cameras[i] = {
            "K": node.getNode("camera_matrix").mat(),
            "D": node.getNode("distortion_coefficients").mat().ravel(),
            "R": node.getNode("R").mat(),
            "T": node.getNode("T").mat().ravel(),
            "fisheye": node.getNode("distortion_model").string() == "fisheye",
            "fit_max_px": node.getNode("fit_max_px").real(),
        }
    return cameras


@pytest.mark.parametrize("which", ["result", "fraser_result"])
def test_project_agrees_with_opencvs_reading_of_the_export(scene, tmp_path, which):
    result = getattr(scene, which)
    out = tmp_path / "opencv.yaml"
    rigcal_cli("export", "--format", "opencv", result, "--out", out)
    cal = rigcal.load(result)
    for i, c in opencv_cameras(out).items():
        cam = cal.camera(i)
        points = points_before(cam, seed=10 + i)
        ours = cam.project(points)
        rvec, _ = cv2.Rodrigues(c["R"])
        if c["fisheye"]:
            theirs, _ = cv2.fisheye.projectPoints(points[None], rvec, c["T"], c["K"], c["D"])
        else:
            theirs, _ = cv2.projectPoints(points, rvec, c["T"], c["K"], c["D"])
        theirs = theirs.reshape(-1, 2)
        seen = on_image(cam, ours)
        error = np.linalg.norm(ours[seen] - theirs[seen], axis=1).max()
        if cam.model == "opencv":
            assert c["fit_max_px"] == 0.0
            assert error < EXACT_PX, f"camera {i}"
        else:
            assert 0.0 < c["fit_max_px"]
            assert error <= c["fit_max_px"] * 1.05 + 1e-6, (
                f"camera {i}: {error} px against the stated {c['fit_max_px']} px")


@pytest.mark.parametrize("which", ["result", "fraser_result"])
def test_project_agrees_with_mrcals_reading_of_the_export(scene, tmp_path, which):
    result = getattr(scene, which)
    out = tmp_path / "mrcal"
    rigcal_cli("export", "--format", "mrcal", result, "--out", out)
    cal = rigcal.load(result)
    for cam in cal.cameras:
        path = out / f"cam{cam.index}.cameramodel"
        model = mrcal.cameramodel(str(path))
        header = path.read_text().splitlines()[0]
        stated = 0.0 if "written exactly" in header else float(
            re.search(r"max ([0-9.]+) px", header).group(1))
        points = points_before(cam, seed=20 + cam.index)
        ours = cam.project(points)
        lensmodel, intrinsics = model.intrinsics()
        theirs = mrcal.project(mrcal.transform_point_rt(model.extrinsics_rt_fromref(), points),
                               lensmodel, intrinsics)
        seen = on_image(cam, ours)
        error = np.linalg.norm(ours[seen] - theirs[seen], axis=1).max()
        worst = np.flatnonzero(seen)[np.argmax(np.linalg.norm(ours[seen] - theirs[seen], axis=1))]
        assert error <= max(stated * 1.05 + 1e-4, EXACT_PX), (
            f"camera {cam.index}: {error} px against the stated {stated} px, at point "
            f"{points[worst]}: rigcal {ours[worst]}, mrcal {theirs[worst]}; {header}")

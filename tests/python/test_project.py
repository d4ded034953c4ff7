# SPDX-License-Identifier: Apache-2.0
"""Camera.project and Camera.unproject: exactly `rigcal project` and
`rigcal unproject` (the C++ results), both frames, every shape."""

import numpy as np
import pytest

import rigcal
from conftest import rigcal_cli


def csv_rows(text):
    return np.array([[float(v) for v in line.split(",")] for line in text.splitlines()[1:]])


def points_before(cam, n=400, seed=1):
    """Points of the master's OpenCV frame that `cam` sees, 0.5 to 6 m away."""
    rng = np.random.default_rng(seed)
    in_cam = np.column_stack([rng.uniform(-0.9, 0.9, n), rng.uniform(-0.5, 0.5, n),
                              np.ones(n)]) * rng.uniform(500, 6000, n)[:, None]
    # x_cam = R_cv x_master + t_cv
    return (in_cam - cam.t_cv) @ cam.R_cv


@pytest.mark.parametrize("frame", ["opencv", "rigcal"])
def test_project_is_the_command_lines_projection(scene, tmp_path, frame):
    cal = rigcal.load(scene.result)
    for cam in cal.cameras:
        points = points_before(cam, seed=cam.index)
        if frame == "rigcal":
            points = points * np.array([1.0, -1.0, -1.0])
        pixels = cam.project(points, frame=frame)
        assert pixels.shape == (len(points), 2)
        assert np.isfinite(pixels).all()
        np.savetxt(tmp_path / "points.csv", points, delimiter=",", fmt="%.17g")
        cli = rigcal_cli("project", scene.result, "--camera", cam.index, tmp_path / "points.csv",
                         "--frame", frame)
        np.testing.assert_allclose(pixels, csv_rows(cli.stdout), atol=2e-9)
        # The same physical points in the other frame land on the same pixels.
        other = "rigcal" if frame == "opencv" else "opencv"
        np.testing.assert_allclose(cam.project(points * [1.0, -1.0, -1.0], frame=other), pixels,
                                   atol=1e-9)


def test_unproject_is_the_command_lines_and_projects_back(scene, tmp_path):
    cam = rigcal.load(scene.result).camera(1)
    w, h = cam.image_size
    cols, rows = np.meshgrid(np.linspace(0, w - 1, 33), np.linspace(0, h - 1, 19))
    pixels = np.column_stack([cols.ravel(), rows.ravel()])
    rays = cam.unproject(pixels)
    np.testing.assert_allclose(np.linalg.norm(rays, axis=1), 1.0, atol=1e-12)
    np.savetxt(tmp_path / "pixels.csv", pixels, delimiter=",", fmt="%.17g")
    cli = rigcal_cli("unproject", scene.result, "--camera", 1, tmp_path / "pixels.csv")
    np.testing.assert_allclose(rays, csv_rows(cli.stdout), atol=2e-12)
    # Rays of the camera's frame at 2 m, taken to the master's frame.
    in_master = (2000.0 * rays - cam.t_cv) @ cam.R_cv
    np.testing.assert_allclose(cam.project(in_master), pixels, atol=1e-6)


def test_shapes_and_the_domain(scene):
    cam = rigcal.load(scene.result).camera(0)
    one = cam.project([0.0, 0.0, 3000.0])
    assert one.shape == (2,)
    assert cam.project(np.zeros((0, 3))).shape == (0, 2)
    behind = cam.project([[0.0, 0.0, -3000.0], [10.0, 0.0, 3000.0]])
    assert np.isnan(behind[0]).all() and np.isfinite(behind[1]).all()
    # Integers and lists are taken as doubles.
    np.testing.assert_allclose(cam.project([[0, 0, 3000]]), [one])
    with pytest.raises(rigcal.Error, match="N x 3"):
        cam.project(np.zeros((4, 2)))
    with pytest.raises(rigcal.Error, match="neither 'opencv' nor 'rigcal'"):
        cam.project([0.0, 0.0, 3000.0], frame="ros")

# SPDX-License-Identifier: Apache-2.0
"""rigcal.load: every figure of result.json, read by the tools' own reader;
a bad file is rigcal.Error with the tools' message."""

import json

import numpy as np
import pytest

import rigcal
from conftest import rigcal_cli


def test_every_camera_figure_is_the_files(scene):
    cal = rigcal.load(scene.result)
    data = json.loads(scene.result.read_text())
    assert cal.method == data["method"] == "rig"
    assert cal.master == data["master"]
    assert len(cal.cameras) == len(data["cameras"]) == 3
    for cam, c in zip(cal.cameras, data["cameras"]):
        assert cam.index == c["index"]
        assert cam.model == c["model"] == "opencv"
        assert cam.param_names == ["fx", "fy", "cx", "cy", "k1", "k2", "p1", "p2", "k3"]
        assert cam.params.tolist() == [c["interior"][n] for n in cam.param_names]
        assert cam.interior == c["interior"]
        assert cam.sigma.tolist() == [c["interior_sigma"][n] for n in cam.param_names]
        assert cam.image_size == (c["width"], c["height"]) == (1280, 720)
        assert cam.pixel_size_mm == c["pixel_size_mm"]
        assert cam.rms_px == (c["rms_px"]["x"], c["rms_px"]["y"], c["rms_px"]["xy"])
        np.testing.assert_array_equal(cam.R, np.array(c["relative"]["R"]))
        np.testing.assert_array_equal(cam.T, np.array(c["relative"]["T_mm"]))
        # OpenCV's convention of the exports: R_cv = F R^T F, t_cv = -F R^T T.
        F = np.diag([1.0, -1.0, -1.0])
        np.testing.assert_allclose(cam.R_cv, F @ cam.R.T @ F, atol=1e-15)
        np.testing.assert_allclose(cam.t_cv, -F @ cam.R.T @ cam.T, atol=1e-12)
        assert cam.observations == c["observations"]
    assert cal.adjustment == data["adjustment"]
    assert cal.check_points == data["check_points"]
    assert cal.camera(2).index == 2
    assert "opencv" in rigcal.lens_models and "kannala-brandt" in rigcal.lens_models


def test_a_bad_file_is_the_tools_one_line_message(scene, tmp_path):
    broken = tmp_path / "result.json"
    data = json.loads(scene.result.read_text())
    data["cameras"][1]["interior"]["fx"] = -3
    broken.write_text(json.dumps(data))
    with pytest.raises(rigcal.Error) as raised:
        rigcal.load(broken)
    # The same line as the command line's, without its "rigcal project: ".
    cli = rigcal_cli("project", broken, "--camera", 0, broken, check=False)
    assert cli.returncode == 1
    assert "rigcal project: " + str(raised.value) + "\n" == cli.stderr
    assert "\n" not in str(raised.value)
    with pytest.raises(rigcal.Error):
        rigcal.load(tmp_path / "missing.json")
    with pytest.raises(rigcal.Error, match="no camera 7"):
        rigcal.load(scene.result).camera(7)

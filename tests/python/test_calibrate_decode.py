# SPDX-License-Identifier: Apache-2.0
"""rigcal.calibrate and rigcal.decode: the command line's chain and decoder
from Python, their results the same, their errors the same lines."""

import json

import cv2
import numpy as np
import pytest

import rigcal
from conftest import rigcal_cli


def test_calibrate_is_the_command_lines_calibration(scene, tmp_path):
    out = tmp_path / "result.json"
    cal = rigcal.calibrate(field=scene.field, sessions=[scene.sim], model="opencv", threads=1,
                           out=out)
    assert out.exists()
    assert "PASS rig" in cal.summary
    cli = rigcal_cli("calibrate", "--field", scene.field, "--sessions", scene.sim, "--model",
                     "opencv", "--threads", 1, "--out", tmp_path / "cli.json")
    assert "PASS rig" in cli.stdout
    other = rigcal.load(tmp_path / "cli.json")
    for ours, theirs in zip(cal.cameras, other.cameras):
        assert ours.model == theirs.model == "opencv"
        np.testing.assert_allclose(ours.params, theirs.params, rtol=1e-9, atol=1e-9)
        np.testing.assert_allclose(ours.T, theirs.T, atol=1e-6)
    assert cal.adjustment["sigma0_px"] == pytest.approx(other.adjustment["sigma0_px"], rel=1e-9)
    # Without out: a temporary result, read and gone.
    again = rigcal.calibrate(field=scene.field, sessions=scene.sim, method="single", threads=2)
    assert again.method == "single"


def test_calibrate_fails_with_the_command_lines_message(scene):
    with pytest.raises(rigcal.Error) as raised:
        rigcal.calibrate(field=scene.field, sessions=[scene.sim], master=9)
    cli = rigcal_cli("calibrate", "--field", scene.field, "--sessions", scene.sim, "--master", 9,
                     "--out", "/tmp/rigcal_never_written.json", check=False)
    assert cli.returncode == 2
    assert "rigcal calibrate: " + str(raised.value) == cli.stderr.splitlines()[-1]
    assert str(raised.value) == "master camera 9 is not one of the 3 cameras"
    with pytest.raises(rigcal.Error, match="sessions"):
        rigcal.calibrate(field=scene.field, sessions=[])


def test_decode_is_rigcal_decode(scene):
    path = scene.images(2)[1]
    image = cv2.imread(str(path), cv2.IMREAD_GRAYSCALE)
    ours = rigcal.decode(image, scene.field, name=str(path))
    theirs = json.loads(rigcal_cli("decode", "--field", scene.field, path).stdout)["images"][0]
    assert ours == theirs
    assert len(ours["markers"]) > 10
    # Colour arrays are taken as rigcal takes colour images (grey, luma).
    colour = cv2.imread(str(path), cv2.IMREAD_COLOR)
    assert rigcal.decode(colour, scene.field, name=str(path))["markers"] == ours["markers"]
    # Without a field: found and read, nothing labelled.
    unlabelled = rigcal.decode(image)
    assert unlabelled["markers"] == [] and len(unlabelled["unlabelled"]) >= len(ours["markers"])
    with pytest.raises(rigcal.Error, match="8-bit"):
        rigcal.decode(np.zeros((4, 4, 7), np.uint8))
    with pytest.raises(rigcal.Error):
        rigcal.decode(image, scene.root / "no_field.csv")

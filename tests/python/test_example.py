# SPDX-License-Identifier: Apache-2.0
"""docs/examples/overlay.py runs as the docs say and its overlay fits."""

import os
import re
import subprocess
import sys
from pathlib import Path

import cv2

EXAMPLE = Path(__file__).resolve().parents[2] / "docs" / "examples" / "overlay.py"


def test_the_overlay_example_projects_the_field_onto_its_image(scene, tmp_path):
    image = scene.images(1)[3]
    out = tmp_path / "overlay.png"
    run = subprocess.run([sys.executable, str(EXAMPLE), str(scene.result), str(scene.field),
                          str(image), "1", str(out)], capture_output=True, text=True,
                         env=os.environ)
    assert run.returncode == 0, run.stderr
    found, rms = re.search(r"(\d+) markers found.*RMS ([0-9.]+) px", run.stdout).groups()
    assert int(found) > 10
    # The field's survey noise (0.5 mm) over a few metres: well under a pixel.
    assert float(rms) < 0.5, run.stdout
    assert cv2.imread(str(out)).shape == (720, 1280, 3)

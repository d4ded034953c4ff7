# SPDX-License-Identifier: Apache-2.0
"""The scene the Python tests share: one simulated rig of three wide-angle
webcams (OpenCV's model, 90 deg) before the field, calibrated twice by the
command line, in the lens's own model and in the default fraser model (whose
exports are fits with a stated error)."""

import json
import os
import subprocess
from pathlib import Path

import pytest

RIGCAL = os.environ.get("RIGCAL_EXE", "rigcal")


def rigcal_cli(*args, check=True):
    """Runs the rigcal program (not the module): the C++ results to compare with."""
    run = subprocess.run([RIGCAL, *map(str, args)], capture_output=True, text=True)
    if check and run.returncode != 0:
        raise AssertionError(f"rigcal {' '.join(map(str, args))}: {run.stderr}")
    return run


class Scene:
    def __init__(self, root: Path):
        self.root = root
        self.sim = root / "sim"
        self.field = self.sim / "field.csv"
        self.field_truth = self.sim / "field_truth.csv"
        self.result = root / "opencv.json"         # calibrated in the lens's model
        self.fraser_result = root / "fraser.json"  # in the default model

    def images(self, camera):
        return sorted(self.sim.glob(f"s1/e*/cam{camera}.png"))

    def truth(self):
        return json.loads((self.sim / "truth.json").read_text())


@pytest.fixture(scope="session")
def scene(tmp_path_factory):
    root = tmp_path_factory.mktemp("rigcal_python")
    s = Scene(root)
    rigcal_cli("simulate", "--out", s.sim, "--cameras", 3, "--width", 1280, "--height", 720,
               "--pixel-size-mm", 0.004, "--batches", 1, "--min-stations", 5,
               "--max-stations", 5, "--headings", 4, "--model", "opencv", "--fov", 90,
               "--threads", 2, "--seed", 3)
    # One thread: the same solution on a loaded machine as on an idle one
    # (two threads sum the cost in the order they finish, and a point near
    # the rejection threshold can go either way).
    rigcal_cli("calibrate", "--field", s.field, "--sessions", s.sim, "--model", "opencv",
               "--threads", 1, "--out", s.result)
    rigcal_cli("calibrate", "--field", s.field, "--sessions", s.sim, "--threads", 1,
               "--out", s.fraser_result)
    return s

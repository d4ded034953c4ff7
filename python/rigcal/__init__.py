# SPDX-License-Identifier: Apache-2.0
"""rigcal from Python: calibrations of multi-camera rigs, used with exactly
their own lens models (docs/python.md).

    import rigcal
    cal = rigcal.load("result.json")
    cam = cal.camera(1)
    pixels = cam.project(points)          # N x 3 mm in the master's frame -> N x 2
    rays = cam.unproject(pixels)          # -> N x 3 unit rays in the camera's frame
    flat = rigcal.undistort(image, cam, fov_deg=120)

Points are in OpenCV's convention (x right, y down, z forward, the exports'
frame: x_i = R_cv x_0 + t_cv) unless frame="rigcal" (docs/camera-model.md).
Every error is rigcal.Error with rigcal's one-line message.
"""

import os
import tempfile

from ._rigcal import (Calibration, Camera, Error, Rectification, decode, lens_models, load,
                      rectify, undistort)
from ._rigcal import _run

__all__ = ["Calibration", "Camera", "Error", "Rectification", "calibrate", "decode",
           "lens_models", "load", "rectify", "run", "undistort"]


def run(*args):
    """Runs `rigcal ARGS...` in this process; returns (exit status, stdout, stderr)."""
    return _run([str(a) for a in args])


def _flag_arguments(options):
    args = []
    for key, value in options.items():
        flag = "--" + key.replace("_", "-")
        if value is None or value is False:
            continue
        if value is True:
            args.append(flag)
        elif isinstance(value, (list, tuple)):
            for item in value:
                args += [flag, str(item)]
        else:
            args += [flag, str(value)]
    return args


def calibrate(field=None, sessions=(), target=None, out=None, **options):
    """Calibrates a rig from epoch sessions by the same chain as `rigcal calibrate`.

    field: a field file (or target: a board such as "chessboard:9x6:25");
    sessions: session folders, or folders of sessions; out: where result.json
    goes (default: a temporary folder, removed afterwards). Every other
    keyword is the command's option of that name: method="single",
    master=2, model="kannala-brandt" or model=["fraser", "3:double-sphere"],
    check_points=4, export="opencv,mrcal", report="report.html", ...
    (`rigcal calibrate --help`). True gives a flag, a list repeats it.

    Returns the Calibration, with .summary (the printed summary) and
    .warnings (the lines on stderr). A failure raises rigcal.Error with the
    command's message.
    """
    if isinstance(sessions, (str, os.PathLike)):
        sessions = [sessions]
    if not sessions:
        raise Error("calibrate: give sessions=[folder, ...]")
    args = ["calibrate"]
    if field is not None:
        args += ["--field", os.fspath(field)]
    if target is not None:
        args += ["--target", str(target)]
    for s in sessions:
        args += ["--sessions", os.fspath(s)]
    args += _flag_arguments(options)
    with tempfile.TemporaryDirectory(prefix="rigcal_") as scratch:
        result_path = os.fspath(out) if out is not None else os.path.join(scratch, "result.json")
        status, printed, errors = _run(args + ["--out", result_path])
        if status != 0:
            # The command's one line, without its "rigcal calibrate: ".
            lines = [l for l in errors.splitlines() if l and ": warning: " not in l]
            if not lines:
                raise Error(f"rigcal calibrate exited with {status}")
            raise Error(lines[-1].removeprefix("rigcal calibrate: "))
        calibration = load(result_path)
    calibration.summary = printed
    calibration.warnings = [l for l in errors.splitlines() if l]
    return calibration

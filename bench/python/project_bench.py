#!/usr/bin/python3
# SPDX-License-Identifier: Apache-2.0
"""Camera.project side by side with cv2.projectPoints on the same points and
one core (issue 28, item 4): the opencv model against cv2.projectPoints with
the same coefficients, kannala-brandt against cv2.fisheye.projectPoints, the
fraser models (a Newton solve per point) and double-sphere against the
former. Prints the best of --repeat runs in ms and per point.

    PYTHONPATH=build/release/python python3 bench/python/project_bench.py [--points N]
"""
import argparse
import json
import os
import tempfile
import time

import cv2
import numpy as np

import rigcal

W, H = 1920, 1080

# One camera per model, with a lens of its kind (a webcam's barrel, a wide
# angle, fisheyes); fraser's terms in image-plane mm at a 2.5 um pitch.
MODELS = {
    "fraser": {"x0": 0.01, "y0": -0.01, "f": 2.5, "k1": -4e-3, "k2": 1.5e-4, "p1": 4e-5,
               "p2": -4e-5, "b1": 1e-4, "b2": -1e-4},
    "fraser-k3": {"x0": 0.01, "y0": -0.01, "f": 2.5, "k1": -4e-3, "k2": 1.5e-4, "p1": 4e-5,
                  "p2": -4e-5, "b1": 1e-4, "b2": -1e-4, "k3": -2e-6},
    "opencv": {"fx": 1000.0, "fy": 1001.0, "cx": 959.5, "cy": 539.5, "k1": -0.3, "k2": 0.1,
               "p1": 1e-3, "p2": -1e-3, "k3": -0.02},
    "opencv-rational": {"fx": 700.0, "fy": 700.0, "cx": 959.5, "cy": 539.5, "k1": 0.5,
                        "k2": 0.05, "p1": 1e-4, "p2": -1e-4, "k3": 0.001, "k4": 0.8,
                        "k5": 0.1, "k6": 0.005},
    "kannala-brandt": {"fx": 600.0, "fy": 600.0, "cx": 959.5, "cy": 539.5, "k1": 0.02,
                       "k2": -0.005, "k3": 0.002, "k4": -0.0005},
    "double-sphere": {"fx": 400.0, "fy": 400.0, "cx": 959.5, "cy": 539.5, "xi": -0.2,
                      "alpha": 0.6},
}


def result_with(model, interior, path):
    camera = {"index": 0, "width": W, "height": H, "pixel_size_mm": 0.0025,
              "interior": interior, "interior_sigma": {k: 0.0 for k in interior},
              "relative": {"R": np.eye(3).tolist(), "T_mm": [0, 0, 0],
                           "phi_omega_kappa_deg": [0, 0, 0]},
              "rms_px": {"x": 0, "y": 0, "xy": 0}, "observations": 0}
    if model != "fraser":
        camera["model"] = model
    with open(path, "w") as f:
        json.dump({"format": "rigcal.calibration/1", "method": "rig", "master": 0,
                   "cameras": [camera],
                   "adjustment": {"observations": 0, "unknowns": 0, "dof": 0, "sigma0_px": 0,
                                  "iterations": 0, "rejected": 0},
                   "check_points": {"count": 0, "rms_mm": {"X": 0, "Y": 0, "Z": 0}}}, f)
    return rigcal.load(path).camera(0)


def best_ms(fn, repeat):
    best = float("inf")
    for _ in range(repeat):
        start = time.perf_counter()
        fn()
        best = min(best, time.perf_counter() - start)
    return best * 1e3


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--points", type=int, default=1_000_000)
    parser.add_argument("--repeat", type=int, default=5)
    args = parser.parse_args()
    cv2.setNumThreads(1)
    rng = np.random.default_rng(1)
    n = args.points
    # Points in front of the camera within some 100 deg, 0.5 to 10 m away.
    points = np.column_stack([rng.uniform(-1.0, 1.0, n), rng.uniform(-0.55, 0.55, n),
                              np.ones(n)]) * rng.uniform(500, 10000, n)[:, None]
    zero = np.zeros(3)
    print(f"{n} points, one core, best of {args.repeat} (ms; ns per point)")
    with tempfile.TemporaryDirectory() as scratch:
        cams = {m: result_with(m, p, os.path.join(scratch, m + ".json"))
                for m, p in MODELS.items()}
        rows = []
        o = MODELS["opencv"]
        K = np.array([[o["fx"], 0, o["cx"]], [0, o["fy"], o["cy"]], [0, 0, 1]])
        D = np.array([o["k1"], o["k2"], o["p1"], o["p2"], o["k3"]])
        opencv_ms = best_ms(lambda: cv2.projectPoints(points, zero, zero, K, D), args.repeat)
        ours, theirs = cams["opencv"].project(points), cv2.projectPoints(points, zero, zero, K,
                                                                          D)[0].reshape(-1, 2)
        # The same model: the same pixels, where rigcal's domain has them (no fold).
        finite = np.isfinite(ours).all(axis=1)
        agree = np.abs(ours[finite] - theirs[finite]).max()
        rows.append(("cv2.projectPoints (5 coefficients)", opencv_ms, ""))
        kb = MODELS["kannala-brandt"]
        Kf = np.array([[kb["fx"], 0, kb["cx"]], [0, kb["fy"], kb["cy"]], [0, 0, 1]])
        Df = np.array([kb["k1"], kb["k2"], kb["k3"], kb["k4"]])
        fisheye_ms = best_ms(lambda: cv2.fisheye.projectPoints(points[None], zero, zero, Kf, Df),
                             args.repeat)
        rows.append(("cv2.fisheye.projectPoints", fisheye_ms, ""))
        for model, cam in cams.items():
            ms = best_ms(lambda: cam.project(points), args.repeat)
            peer = fisheye_ms if model == "kannala-brandt" else opencv_ms
            peer_name = "fisheye" if model == "kannala-brandt" else "projectPoints"
            rows.append((f"rigcal {model}", ms, f"{ms / peer:.2f} x cv2 {peer_name}"))
        for name, ms, ratio in rows:
            print(f"  {name:38s} {ms:9.1f} ms {ms * 1e6 / n:7.1f} ns   {ratio}")
        print(f"  opencv model vs cv2.projectPoints: largest difference {agree:.2e} px")


if __name__ == "__main__":
    main()

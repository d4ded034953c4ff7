#!/usr/bin/python3
# SPDX-License-Identifier: Apache-2.0
"""Loads a calibration, finds where the camera stood from one image, projects
the whole field into that image with the camera's own lens model and draws it
over the image (docs/python.md).

    python3 overlay.py result.json field.csv s1/e0003/cam1.png 1 overlay.png

Green circles: every marker of the field, projected. Red crosses: the
markers rigcal.decode found. Prints how far they are apart.
"""
import csv
import sys

import cv2
import numpy as np

import rigcal


def read_field(path):
    with open(path) as f:
        rows = list(csv.DictReader(line for line in f if not line.startswith("#")))
    return {r["code"]: [float(r["x_mm"]), float(r["y_mm"]), float(r["z_mm"])]
            for r in rows if r["x_mm"]}


def main(result_path, field_path, image_path, camera_index, out_path):
    cam = rigcal.load(result_path).camera(int(camera_index))
    field = read_field(field_path)
    image = cv2.imread(image_path, cv2.IMREAD_GRAYSCALE)

    # The markers in the image, and the rays the camera's model gives them.
    found = [m for m in rigcal.decode(image, field_path)["markers"] if m["code"] in field]
    pixels = np.array([[m["col"], m["row"]] for m in found])
    rays = cam.unproject(pixels)

    # The camera's pose from its rays (a pinhole of unit focal length on the
    # rays' directions: any lens narrower than 180 degrees), then the field
    # in the master's frame: x_cam = R_cv x_master + t_cv.
    world = np.array([field[m["code"]] for m in found])
    ok, rvec, tvec = cv2.solvePnP(world, rays[:, :2] / rays[:, 2:], np.eye(3), None)
    if not ok:
        raise SystemExit(f"{image_path}: no pose from {len(found)} markers")
    cam_from_world = cv2.Rodrigues(rvec)[0]
    every = np.array(list(field.values()))
    in_cam = every @ cam_from_world.T + tvec.ravel()
    in_master = (in_cam - cam.t_cv) @ cam.R_cv
    projected = cam.project(in_master)

    overlay = cv2.cvtColor(image, cv2.COLOR_GRAY2BGR)
    for col, row in projected[np.isfinite(projected).all(axis=1)]:
        cv2.circle(overlay, (int(round(col)), int(round(row))), 9, (0, 200, 0), 2)
    for col, row in pixels:
        cv2.drawMarker(overlay, (int(round(col)), int(round(row))), (0, 0, 255),
                       cv2.MARKER_CROSS, 14, 2)
    cv2.imwrite(out_path, overlay)

    again = cam.project((world @ cam_from_world.T + tvec.ravel() - cam.t_cv) @ cam.R_cv)
    rms = np.sqrt(np.mean(np.sum((again - pixels) ** 2, axis=1)))
    w, h = cam.image_size
    on_image = np.isfinite(projected).all(axis=1) & (projected[:, 0] >= 0) & (
        projected[:, 0] <= w - 1) & (projected[:, 1] >= 0) & (projected[:, 1] <= h - 1)
    print(f"{len(found)} markers found, {on_image.sum()} of the field's {len(every)} "
          f"projected into the image; found vs projected RMS {rms:.3f} px; wrote {out_path}")


if __name__ == "__main__":
    if len(sys.argv) != 6:
        raise SystemExit(__doc__)
    main(*sys.argv[1:])

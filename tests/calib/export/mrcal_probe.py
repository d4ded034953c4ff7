#!/usr/bin/python3
# SPDX-License-Identifier: Apache-2.0
"""Reads rigcal's mrcal export with mrcal itself (export_test.cpp).

request.json: {"master_points": [[x, y, z], ...],
               "cameras": [{"model": "cam0.cameramodel", "points": [[x, y, z], ...]}]}
reply.json:   {"cameras": [{"lensmodel", "imagersize", "pixels": mrcal.project(points),
                            "mapped": master points in the camera's frame (rt_cam_ref)}]}
"""
import json
import sys

import mrcal
import numpy as np


def main(request_path, reply_path):
    with open(request_path) as f:
        request = json.load(f)
    master_points = np.array(request["master_points"], dtype=float)
    cameras = []
    for cam in request["cameras"]:
        model = mrcal.cameramodel(cam["model"])
        lensmodel, intrinsics = model.intrinsics()
        pixels = mrcal.project(np.array(cam["points"], dtype=float), lensmodel, intrinsics)
        mapped = mrcal.transform_point_rt(model.extrinsics_rt_fromref(), master_points)
        cameras.append({"lensmodel": lensmodel,
                        "imagersize": [int(v) for v in model.imagersize()],
                        "pixels": pixels.tolist(),
                        "mapped": mapped.tolist()})
    with open(reply_path, "w") as f:
        json.dump({"cameras": cameras}, f)


if __name__ == "__main__":
    main(sys.argv[1], sys.argv[2])

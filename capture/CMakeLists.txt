# V4L2 capture (issue "Capture"): knows cameras, never markers.

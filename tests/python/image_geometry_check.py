#!/usr/bin/env python3
"""Reprojects our cropped stereo disparities as a ROS 2 user's node would; prints one JSON line.

image_geometry_check.py STEREO_BAG SIM_BAG

Every /plantstereo/stereo/disparity in STEREO_BAG is read with its /plantstereo/stereo/camera_info (same
stamp) through image_geometry's PinholeCameraModel, restated below from vision_opencv's
image_geometry/cameramodels.py (fromCameraInfo: K and P from the message, principal point moved by
roi.x_offset / roi.y_offset and divided by the binning; projectPixelTo3dRay), the point of pixel (u, v)
being the ray at the depth Z = f*T/d of the DisparityImage. The same points from the full-frame model:
SIM_BAG's ZED-left camera_info (no roi) at the frame pixel (u + x_offset, v + y_offset), whose true
disparity (the simulator's /sim/disparity) the cropped pixel's is compared with. No ROS package of
image_geometry is on PyPI, hence the restatement.
"""
import json
import sys

import numpy as np

from check_cloud import read  # each topic's messages by stamp


class PinholeCameraModel:
    """image_geometry.PinholeCameraModel's fromCameraInfo and projectPixelTo3dRay."""

    def __init__(self, msg):
        self.K = np.array(msg.k, dtype=np.float64).reshape(3, 3)
        self.P = np.array(msg.p, dtype=np.float64).reshape(3, 4)
        self.width, self.height = msg.width, msg.height
        self.binning_x = max(1, msg.binning_x)
        self.binning_y = max(1, msg.binning_y)
        roi = msg.roi
        self.raw_roi = (roi.x_offset, roi.y_offset, roi.width, roi.height)
        if self.raw_roi == (0, 0, 0, 0):
            self.raw_roi = (0, 0, self.width, self.height)
        x_offset, y_offset = self.raw_roi[0], self.raw_roi[1]
        self.K[0, 2] = (self.K[0, 2] - x_offset) / self.binning_x
        self.K[1, 2] = (self.K[1, 2] - y_offset) / self.binning_y
        self.P[0, 0] /= self.binning_x
        self.P[1, 1] /= self.binning_y
        self.P[0, 2] = (self.P[0, 2] - x_offset) / self.binning_x
        self.P[1, 2] = (self.P[1, 2] - y_offset) / self.binning_y

    def fx(self):
        return self.P[0, 0]

    def fy(self):
        return self.P[1, 1]

    def cx(self):
        return self.P[0, 2]

    def cy(self):
        return self.P[1, 2]

    def project_pixel_to_3d_ray(self, u, v):
        x = (u - self.cx()) / self.fx()
        y = (v - self.cy()) / self.fy()
        norm = np.sqrt(x * x + y * y + 1)
        return x / norm, y / norm, 1.0 / norm


def points(model, u, v, z):
    rx, ry, rz = model.project_pixel_to_3d_ray(u, v)
    return np.stack([rx * z / rz, ry * z / rz, z], axis=-1)


def main(stereo_bag, sim_bag):
    got = read(stereo_bag, ["/plantstereo/stereo/disparity", "/plantstereo/stereo/camera_info"])
    sim = read(sim_bag, ["/zed/zed_node/left/color/rect/camera_info", "/sim/disparity"])
    full = PinholeCameraModel(next(iter(sim["/zed/zed_node/left/color/rect/camera_info"].values())))
    frames, count, worst, rois, truth_errors = 0, 0, 0.0, set(), []
    for stamp, msg in sorted(got["/plantstereo/stereo/disparity"].items()):
        info = got["/plantstereo/stereo/camera_info"].get(stamp)
        if info is None:
            continue
        cropped = PinholeCameraModel(info)
        image = msg.image
        assert image.encoding == "32FC1", image.encoding
        d = np.frombuffer(bytes(image.data), dtype="<f4").reshape(image.height, image.width)
        assert (image.width, image.height) == cropped.raw_roi[2:], (image.width, image.height, cropped.raw_roi)
        v, u = np.nonzero(np.isfinite(d) & (d > msg.min_disparity))
        z = msg.f * msg.t / d[v, u].astype(np.float64)
        here = points(cropped, u.astype(np.float64), v.astype(np.float64), z)
        x_offset, y_offset = cropped.raw_roi[0], cropped.raw_roi[1]
        there = points(full, (u + x_offset).astype(np.float64), (v + y_offset).astype(np.float64), z)
        if len(z):
            worst = max(worst, float(np.abs(here - there).max()))
        # The simulator's true disparity at the frame pixel: the window lies where the camera_info says.
        truth = sim["/sim/disparity"].get(stamp)
        if truth is not None:
            t = np.frombuffer(bytes(truth.image.data), dtype="<f4").reshape(truth.image.height, truth.image.width)
            t = t[v + y_offset, u + x_offset]
            ok = np.isfinite(t) & (t > 0)
            truth_errors.extend(np.abs(d[v, u][ok] - t[ok]).tolist())
        frames, count = frames + 1, count + len(z)
        rois.add(cropped.raw_roi)
    median = float(np.median(truth_errors)) if truth_errors else None
    print(json.dumps({"frames": frames, "points": count, "max_error_m": worst, "rois": sorted(rois),
                      "median_truth_error_px": median}))


if __name__ == "__main__":
    main(sys.argv[1], sys.argv[2])

#!/usr/bin/env python3
"""OpenCV's answer to SGBM's holes: StereoSGBM (the paper's parameters, as tests/python/opencv_stereo.py)
plus the ximgproc weighted-least-squares filter guided by the left image (opencv-contrib).

Note: `cv2.ximgproc.createDisparityWLSFilter(left_matcher)` reconfigures the left matcher (it sets
disp12MaxDiff to 1000000 and speckleWindowSize to 0, OpenCV's ximgproc/src/disparity_filters.cpp), so the
plain SGBM output is computed first with a matcher of its own. Lambda 8000 and sigma 1.5 are the values of
OpenCV's disparity-filtering sample.

Usage: sgbm_wls.py LEFT RIGHT --min-disp N --num-disp N --sgbm-out A.tiff --wls-out B.tiff
Writes float32 disparity (NaN where OpenCV gives none), prints one JSON line with the densities.
"""
import argparse
import json

import cv2
import numpy as np
import tifffile


def sgbm(min_disp, num_disp):
    return cv2.StereoSGBM_create(
        minDisparity=min_disp, numDisparities=num_disp, blockSize=3, P1=216, P2=864,
        disp12MaxDiff=1, uniquenessRatio=10, speckleWindowSize=100, speckleRange=32,
        mode=cv2.STEREO_SGBM_MODE_SGBM)


def as_float(raw, min_disp):
    d = raw.astype(np.float32) / 16.0
    d[raw < min_disp * 16] = np.nan
    return d


def main():
    p = argparse.ArgumentParser()
    p.add_argument("left")
    p.add_argument("right")
    p.add_argument("--min-disp", type=int, required=True)
    p.add_argument("--num-disp", type=int, required=True)
    p.add_argument("--sgbm-out", required=True)
    p.add_argument("--wls-out", required=True)
    p.add_argument("--lambda", dest="lam", type=float, default=8000.0)
    p.add_argument("--sigma", type=float, default=1.5)
    a = p.parse_args()
    cv2.setNumThreads(1)
    left, right = cv2.imread(a.left, cv2.IMREAD_COLOR), cv2.imread(a.right, cv2.IMREAD_COLOR)
    if left is None or right is None:
        raise SystemExit("cannot read the pair")
    # OpenCV wants numDisparities divisible by 16.
    num = -(-a.num_disp // 16) * 16
    plain = sgbm(a.min_disp, num).compute(left, right)
    left_matcher = sgbm(a.min_disp, num)
    wls = cv2.ximgproc.createDisparityWLSFilter(left_matcher)
    right_matcher = cv2.ximgproc.createRightMatcher(left_matcher)
    wls.setLambda(a.lam)
    wls.setSigmaColor(a.sigma)
    dl, dr = left_matcher.compute(left, right), right_matcher.compute(right, left)
    filtered = wls.filter(dl, left, disparity_map_right=dr)
    out = {}
    for name, raw, path in (("sgbm", plain, a.sgbm_out), ("wls", filtered, a.wls_out)):
        d = as_float(raw, a.min_disp)
        tifffile.imwrite(path, d)
        out[name + "_density"] = float(np.isfinite(d).mean())
    print(json.dumps(out))


if __name__ == "__main__":
    main()

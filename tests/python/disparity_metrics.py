#!/usr/bin/env python3
"""The PlantStereo paper's disparity metrics (Sec. V), computed independently of our Rust `eval`.

A ground-truth pixel counts when its disparity is finite and 0 < d* < --gt-max (the paper's maxdisp, 256).
An estimate is valid when it is finite and > 0 (NaN, 0 and OpenCV's negative marker are not).

  density     share (%) of ground-truth pixels with a valid estimate
  all         every ground-truth pixel, an invalid estimate taken as --fill (0): the paper's tables
  valid_only  ground-truth pixels whose estimate is valid

Each block gives n, bad1/bad3/bad5 (% of pixels with |d - d*| > 1, 3, 5 px), epe (mean |d - d*|) and
rmse. Disparities are read from float32 TIFF, or 16-bit PNG divided by --png-scale (0 = none).

Usage: disparity_metrics.py ESTIMATE TRUTH [--gt-max 256] [--fill 0]   (prints one JSON line)
"""
import argparse
import json
import sys

import numpy as np

THRESHOLDS = (1, 3, 5)


def read_disparity(path, png_scale=256.0):
    """One disparity map as a float32 (rows, columns) array; PNG zeros become NaN."""
    name = str(path).lower()
    if name.endswith((".tif", ".tiff")):
        import tifffile

        values = np.asarray(tifffile.imread(path), dtype=np.float32)
    elif name.endswith(".png"):
        import cv2

        raw = cv2.imread(str(path), cv2.IMREAD_UNCHANGED)
        if raw is None:
            sys.exit(f"disparity_metrics: cannot read {path}")
        values = np.where(raw == 0, np.nan, raw.astype(np.float32) / np.float32(png_scale))
    else:
        sys.exit(f"disparity_metrics: {path}: expected a .tiff or 16-bit .png disparity")
    if values.ndim == 3:
        values = values[..., 0]
    if values.ndim != 2:
        sys.exit(f"disparity_metrics: {path}: expected one channel, got shape {values.shape}")
    return values


def error_block(errors):
    """bad-δ, EPE and RMSE of absolute errors (float64)."""
    if errors.size == 0:
        block = {f"bad{t}": float("nan") for t in THRESHOLDS}
        block.update(epe=float("nan"), rmse=float("nan"), n=0)
        return block
    block = {f"bad{t}": 100.0 * np.count_nonzero(errors > t) / errors.size for t in THRESHOLDS}
    block["epe"] = float(errors.mean())
    block["rmse"] = float(np.sqrt(np.mean(np.square(errors))))
    block["n"] = int(errors.size)
    return block


def score(estimate, truth, gt_max=256.0, fill=0.0):
    if estimate.shape != truth.shape:
        sys.exit(f"disparity_metrics: estimate is {estimate.shape}, truth {truth.shape}")
    with np.errstate(invalid="ignore"):
        counted = np.isfinite(truth) & (truth > 0) & (truth < gt_max)
        valid = np.isfinite(estimate) & (estimate > 0)
    truth64 = truth.astype(np.float64)
    guess = np.where(valid, estimate, np.float32(fill)).astype(np.float64)
    matched = counted & valid
    n = int(np.count_nonzero(counted))
    return {
        "n_gt_valid": n,
        "density": 100.0 * np.count_nonzero(matched) / n if n else float("nan"),
        "all": error_block(np.abs(guess[counted] - truth64[counted])),
        "valid_only": error_block(np.abs(guess[matched] - truth64[matched])),
    }


def main():
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("estimate")
    p.add_argument("truth")
    p.add_argument("--gt-max", type=float, default=256.0)
    p.add_argument("--fill", type=float, default=0.0)
    p.add_argument("--png-scale", type=float, default=256.0)
    a = p.parse_args()
    result = score(read_disparity(a.estimate, a.png_scale), read_disparity(a.truth, a.png_scale), a.gt_max, a.fill)
    print(json.dumps(result))


if __name__ == "__main__":
    main()

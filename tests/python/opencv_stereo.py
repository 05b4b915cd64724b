#!/usr/bin/env python3
"""OpenCV's StereoBM / StereoSGBM with the PlantStereo paper's settings: the reference our matchers are
compared with in tests and benchmarks.

The paper (Sec. V) sets BM's block to 15, and SGM's block to 3 with P1 = 216, P2 = 864 and a left-right
check of 1 px. What it leaves open takes OpenCV's own sample values (samples/python/stereo_match.py:
uniqueness 10, speckle window 100, range 32) for SGBM and OpenCV's defaults for BM. SGBM gets the colour
image (P1 and P2 above are 8·3·3² and 32·3·3², three channels); BM gets grey.

OpenCV's int16 result (1/16 px) is divided by 16; values below minDisparity·16 are OpenCV's "no match" and
become NaN, or --invalid-value. `compute()` is timed --repeat times after one untimed run.

Usage: opencv_stereo.py LEFT RIGHT [TRUTH] --method bm|sgbm [--mode sgbm|3way|hh|hh4] --min-disp N
       --num-disp N [--threads 1] [--repeat 5] [--out disp.tiff] [--invalid-value V]
Prints one JSON line: times (wall time_s_min / time_s_median, process cpu_s_median), the parameters, and
with TRUTH the metrics of disparity_metrics.py under "metrics".
"""
import argparse
import json
import statistics
import sys
import time
from pathlib import Path

import cv2
import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
import disparity_metrics  # noqa: E402

MODES = {
    "sgbm": cv2.STEREO_SGBM_MODE_SGBM,
    "3way": cv2.STEREO_SGBM_MODE_SGBM_3WAY,
    "hh": cv2.STEREO_SGBM_MODE_HH,
    "hh4": cv2.STEREO_SGBM_MODE_HH4,
}


def matcher(a):
    if a.method == "bm":
        m = cv2.StereoBM_create(numDisparities=a.num_disp, blockSize=15)
        m.setMinDisparity(a.min_disp)
        return m, {"blockSize": 15}
    params = dict(blockSize=3, P1=216, P2=864, disp12MaxDiff=1, uniquenessRatio=10, speckleWindowSize=100,
                  speckleRange=32)
    m = cv2.StereoSGBM_create(minDisparity=a.min_disp, numDisparities=a.num_disp, mode=MODES[a.mode], **params)
    return m, params


def main():
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("left")
    p.add_argument("right")
    p.add_argument("truth", nargs="?")
    p.add_argument("--method", choices=("bm", "sgbm"), default="sgbm")
    p.add_argument("--mode", choices=sorted(MODES), default="sgbm")
    p.add_argument("--min-disp", type=int, default=0)
    p.add_argument("--num-disp", type=int, default=256)
    p.add_argument("--threads", type=int, default=1)
    p.add_argument("--repeat", type=int, default=5)
    p.add_argument("--out")
    p.add_argument("--invalid-value", type=float)
    a = p.parse_args()
    if a.num_disp <= 0 or a.num_disp % 16:
        sys.exit("opencv_stereo: --num-disp must be a positive multiple of 16, as OpenCV requires")
    if a.repeat < 1:
        sys.exit("opencv_stereo: --repeat must be at least 1")
    cv2.setNumThreads(a.threads)
    images = []
    for path in (a.left, a.right):
        image = cv2.imread(path, cv2.IMREAD_COLOR)
        if image is None:
            sys.exit(f"opencv_stereo: cannot read {path}")
        images.append(cv2.cvtColor(image, cv2.COLOR_BGR2GRAY) if a.method == "bm" else image)
    m, params = matcher(a)
    m.compute(*images)  # untimed: first-call allocations
    wall, cpu, raw = [], [], None
    for _ in range(a.repeat):
        c, t = time.process_time(), time.perf_counter()
        raw = m.compute(*images)
        wall.append(time.perf_counter() - t)
        cpu.append(time.process_time() - c)
    none = raw < a.min_disp * 16
    disparity = raw.astype(np.float32) / np.float32(16)
    disparity[none] = np.nan
    result = {
        "method": a.method if a.method == "bm" else f"sgbm-{a.mode}",
        "params": dict(params, minDisparity=a.min_disp, numDisparities=a.num_disp),
        "opencv": cv2.__version__,
        "threads": cv2.getNumThreads(),
        "time_s_min": min(wall),
        "time_s_median": statistics.median(wall),
        "cpu_s_median": statistics.median(cpu),
    }
    if a.out:
        import tifffile

        written = disparity if a.invalid_value is None else np.where(none, np.float32(a.invalid_value), disparity)
        tifffile.imwrite(a.out, written.astype(np.float32))
        result["out"] = a.out
    if a.truth:
        result["metrics"] = disparity_metrics.score(disparity, disparity_metrics.read_disparity(a.truth))
    print(json.dumps(result))


if __name__ == "__main__":
    main()

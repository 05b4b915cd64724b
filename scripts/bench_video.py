#!/usr/bin/env python3
"""Colour images as JPEG (what rerun_node logs, `EncodedImage`) beside H.264 (what rerun's `VideoStream`
would take): bytes per frame and PSNR against the rendered frame, over a simulator sequence (the plant
turns in front of a still camera, as at a stop of the robot).

  python3 -m venv /tmp/avenv && /tmp/avenv/bin/pip install av numpy opencv-python-headless
  target/release/sim --scene SCENE.yaml render --out FRAMES --frames 30
  /tmp/avenv/bin/python scripts/bench_video.py FRAMES

H.264 by libx264 (PyAV's FFmpeg), no B-frames (a live stream), one key frame per 30 frames (10 s at
3 Hz), at a few CRF values. Prints a markdown table.
"""
import glob
import os
import sys

import av
import cv2
import numpy as np


def psnr(a, b):
    mse = np.mean((a.astype(np.float64) - b.astype(np.float64)) ** 2)
    return float("inf") if mse == 0 else 10 * np.log10(255.0 ** 2 / mse)


def h264(frames, crf, preset):
    h, w = frames[0].shape[:2]
    codec = av.CodecContext.create("libx264", "w")
    codec.width, codec.height, codec.pix_fmt = w - w % 2, h - h % 2, "yuv420p"
    codec.options = {"crf": str(crf), "preset": preset, "bf": "0", "g": "30", "tune": "zerolatency"}
    packets = []
    for f in frames:
        vf = av.VideoFrame.from_ndarray(f[: codec.height, : codec.width], format="rgb24")
        packets += [bytes(p) for p in codec.encode(vf)]
    packets += [bytes(p) for p in codec.encode(None)]
    decoder = av.CodecContext.create("h264", "r")
    decoded = []
    for data in packets:
        for frame in decoder.decode(av.Packet(data)):
            decoded.append(frame.to_ndarray(format="rgb24"))
    for frame in decoder.decode(None):
        decoded.append(frame.to_ndarray(format="rgb24"))
    quality = np.mean([psnr(f[: codec.height, : codec.width], d) for f, d in zip(frames, decoded)])
    return sum(len(p) for p in packets) / len(frames), quality


def main():
    folder = sys.argv[1]
    paths = sorted(glob.glob(os.path.join(folder, "*", "left.png")))
    frames = [cv2.cvtColor(cv2.imread(p), cv2.COLOR_BGR2RGB) for p in paths]
    h, w = frames[0].shape[:2]
    print(f"{len(frames)} frames of {w}×{h}\n")
    print("| encoding | per frame | PSNR |\n|---|---|---|")
    for q in (90, 75):
        sizes, quality = [], []
        for f in frames:
            ok, data = cv2.imencode(".jpg", cv2.cvtColor(f, cv2.COLOR_RGB2BGR), [cv2.IMWRITE_JPEG_QUALITY, q])
            sizes.append(len(data))
            quality.append(psnr(f, cv2.cvtColor(cv2.imdecode(data, cv2.IMREAD_COLOR), cv2.COLOR_BGR2RGB)))
        print(f"| JPEG {q} (4:2:0) | {np.mean(sizes) / 1e3:.0f} kB | {np.mean(quality):.1f} dB |")
    for crf in (18, 23, 28):
        size, quality = h264(frames, crf, "veryfast")
        print(f"| H.264 CRF {crf} (veryfast, no B-frames, key every 30) | {size / 1e3:.0f} kB | {quality:.1f} dB |")


if __name__ == "__main__":
    main()

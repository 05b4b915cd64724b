#!/usr/bin/env python3
"""A ROS 2 node of your own reading plantstereo's output with rclpy (ROS 2 Jazzy): the stereo disparity
(32FC1 pixels, -1 where there is none, over the window of the frame its camera_info names) and the cloud
(x, y, z, rgb as float32, 16 bytes a point). Prints one JSON line per message.

    python3 examples/rclpy_subscriber.py [--count N] [--timeout S]

With the demo (scripts/demo) running, use its domain: ROS_DOMAIN_ID=77 ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST.
docs/topics.md says what every topic carries.
"""
import argparse
import json
import time

import numpy as np
import rclpy
from rclpy.node import Node
from sensor_msgs.msg import CameraInfo, PointCloud2
from stereo_msgs.msg import DisparityImage


def disparity_values(msg):
    """The disparity image as a float32 array (rows × columns) and the mask of pixels that have one."""
    img = msg.image
    if img.encoding != "32FC1":
        raise ValueError(f"disparity encoding {img.encoding}, expected 32FC1")
    dtype = np.dtype(">f4" if img.is_bigendian else "<f4")
    rows = np.frombuffer(bytes(img.data), dtype=dtype).reshape(img.height, img.step // 4)
    d = rows[:, : img.width]
    # No disparity: a value below min_disparity (-1 on our topics), never 0.
    return d, np.isfinite(d) & (d >= msg.min_disparity)


def cloud_points(msg):
    """x, y, z (metres, rows of 3) and r, g, b (0..255, rows of 3) of a PointCloud2 with an rgb field."""
    offsets = {f.name: f.offset for f in msg.fields}
    dtype = np.dtype({"names": ["x", "y", "z", "rgb"],
                      "formats": ["<f4", "<f4", "<f4", "<u4"],
                      "offsets": [offsets["x"], offsets["y"], offsets["z"], offsets["rgb"]],
                      "itemsize": msg.point_step})
    points = np.frombuffer(bytes(msg.data), dtype=dtype, count=msg.width * msg.height)
    xyz = np.stack([points["x"], points["y"], points["z"]], axis=1)
    keep = np.isfinite(xyz).all(axis=1)
    packed = points["rgb"][keep]  # the float's bits are 0x00RRGGBB (PCL's convention)
    rgb = np.stack([(packed >> 16) & 255, (packed >> 8) & 255, packed & 255], axis=1)
    return xyz[keep], rgb


class Listener(Node):
    def __init__(self, count):
        super().__init__("plantstereo_listener")
        self.count, self.seen = count, {"disparity": 0, "cloud": 0}
        self.windows = {}  # stamp → (x, y, width, height) from the disparity's camera_info, or None
        self.waiting = {}  # stamp → a disparity's line whose camera_info has not come yet
        # rclpy's default profile (reliable, volatile, keep last 10) matches our publishers.
        self.create_subscription(CameraInfo, "/plantstereo/stereo/camera_info", self.on_info, 10)
        self.create_subscription(DisparityImage, "/plantstereo/stereo/disparity", self.on_disparity, 10)
        self.create_subscription(PointCloud2, "/plantstereo/cloud", self.on_cloud, 10)

    @staticmethod
    def stamp(header):
        return header.stamp.sec + header.stamp.nanosec * 1e-9

    def on_info(self, info):
        roi = info.roi
        whole = roi.width == 0 or (roi.width, roi.height) == (info.width, info.height)
        stamp = self.stamp(info.header)
        self.windows[stamp] = None if whole else (roi.x_offset, roi.y_offset, roi.width, roi.height)
        while len(self.windows) > 32:
            self.windows.pop(next(iter(self.windows)))
        if stamp in self.waiting:  # the camera_info may come after its disparity
            self.emit(self.waiting.pop(stamp), self.windows[stamp])

    def emit(self, line, window):
        # Pixel (u, v) of the disparity is (u + x, v + y) of the ZED-left frame.
        print(json.dumps(dict(line, window=window)), flush=True)
        self.seen["disparity"] += 1

    def on_disparity(self, msg):
        d, valid = disparity_values(msg)
        depth = msg.f * msg.t / d[valid]  # Z = f·T/d, metres
        stamp = self.stamp(msg.header)
        line = {
            "topic": "disparity", "stamp": stamp, "frame_id": msg.header.frame_id,
            "width": int(msg.image.width), "height": int(msg.image.height),
            "valid": int(valid.sum()), "invalid": int((~valid).sum()), "invalid_minus_one": int((d == -1.0).sum()),
            "median_depth_m": float(np.median(depth)) if depth.size else None,
        }
        if stamp in self.windows:
            self.emit(line, self.windows[stamp])
        else:
            self.waiting[stamp] = line
            while len(self.waiting) > 8:
                self.waiting.pop(next(iter(self.waiting)))

    def on_cloud(self, msg):
        xyz, rgb = cloud_points(msg)
        print(json.dumps({
            "topic": "cloud", "stamp": self.stamp(msg.header), "frame_id": msg.header.frame_id,
            "points": int(len(xyz)), "median_z_m": float(np.median(xyz[:, 2])) if len(xyz) else None,
            "mean_rgb": [float(v) for v in rgb.mean(axis=0)] if len(rgb) else None,
        }), flush=True)
        self.seen["cloud"] += 1

    def done(self):
        return all(n >= self.count for n in self.seen.values())


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--count", type=int, default=3, help="disparities and clouds to read, each")
    ap.add_argument("--timeout", type=float, default=120.0)
    args = ap.parse_args()
    rclpy.init()
    node = Listener(args.count)
    deadline = time.time() + args.timeout
    while rclpy.ok() and not node.done() and time.time() < deadline:
        rclpy.spin_once(node, timeout_sec=0.2)
    done = node.done()
    node.destroy_node()
    rclpy.shutdown()
    raise SystemExit(0 if done else 1)


if __name__ == "__main__":
    main()

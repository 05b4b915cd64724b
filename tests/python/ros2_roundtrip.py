#!/usr/bin/env python3
"""rclpy (ROS 2 Jazzy, rmw_fastrtps_cpp) on both ends of a bag: publish messages for `bag record`, or
receive what `bag play` sends. Prints one JSON line per message (sorted by topic and stamp), so the two
runs can be compared field for field.

  ros2_roundtrip.py publish --count N     # N bgra8 images and N camera_infos, once recorded
  ros2_roundtrip.py receive --count N     # until N of each arrived (or --timeout)
"""
import argparse
import array
import hashlib
import json
import sys
import time

import rclpy
import rclpy.executors
from rclpy.qos import QoSProfile, ReliabilityPolicy
from sensor_msgs.msg import CameraInfo, Image

IMAGE = "/zed/zed_node/left/color/rect/image"
INFO = "/zed/zed_node/left/color/rect/camera_info"


def describe(topic, m):
    d = {"topic": topic, "stamp": [m.header.stamp.sec, m.header.stamp.nanosec], "frame": m.header.frame_id,
         "width": m.width, "height": m.height}
    if isinstance(m, Image):
        d.update(encoding=m.encoding, step=m.step, sha256=hashlib.sha256(bytes(m.data)).hexdigest())
    else:
        d.update(k=list(m.k), p=list(m.p), distortion=m.distortion_model)
    return d


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("mode", choices=["publish", "receive"])
    ap.add_argument("--count", type=int, default=5)
    ap.add_argument("--timeout", type=float, default=60.0)
    args = ap.parse_args()
    rclpy.init()
    node = rclpy.create_node(f"roundtrip_{args.mode}")
    qos = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE)
    executor = rclpy.executors.SingleThreadedExecutor()
    executor.add_node(node)
    out = []
    if args.mode == "publish":
        pubs = {IMAGE: node.create_publisher(Image, IMAGE, qos), INFO: node.create_publisher(CameraInfo, INFO, qos)}
        deadline = time.time() + args.timeout
        while any(p.get_subscription_count() == 0 for p in pubs.values()):
            if time.time() > deadline:
                print("no recorder subscribed", file=sys.stderr)
                return 1
            executor.spin_once(timeout_sec=0.1)
        time.sleep(0.5)
        for i in range(args.count):
            img = Image()
            img.header.stamp.sec, img.header.stamp.nanosec = 1700000000 + i, 1000 * i
            img.header.frame_id = "zed_left_camera_frame_optical"
            img.width, img.height, img.encoding, img.step = 32, 16, "bgra8", 128
            img.data = array.array("B", bytes((i * 7 + k) % 256 for k in range(128 * 16)))
            info = CameraInfo()
            info.header = img.header
            info.width, info.height, info.distortion_model = 32, 16, "plumb_bob"
            info.k = [1384.4, 0.0, 16.0 + i, 0.0, 1384.4, 8.0, 0.0, 0.0, 1.0]
            info.p = [1384.4, 0.0, 16.0 + i, -168.3, 0.0, 1384.4, 8.0, 0.0, 0.0, 0.0, 1.0, 0.0]
            pubs[INFO].publish(info)
            pubs[IMAGE].publish(img)
            out += [describe(IMAGE, img), describe(INFO, info)]
            executor.spin_once(timeout_sec=0.1)
        time.sleep(1.0)  # reliable delivery to the recorder
    else:
        got = {IMAGE: [], INFO: []}
        node.create_subscription(Image, IMAGE, lambda m: got[IMAGE].append(m), qos)
        node.create_subscription(CameraInfo, INFO, lambda m: got[INFO].append(m), qos)
        deadline = time.time() + args.timeout
        while any(len(v) < args.count for v in got.values()):
            if time.time() > deadline:
                print(f"timeout: {[(k, len(v)) for k, v in got.items()]}", file=sys.stderr)
                return 1
            executor.spin_once(timeout_sec=0.1)
        out = [describe(t, m) for t, ms in got.items() for m in ms]
    for d in sorted(out, key=lambda d: (d["topic"], d["stamp"])):
        print(json.dumps(d), flush=True)
    node.destroy_node()
    rclpy.shutdown()
    return 0


if __name__ == "__main__":
    sys.exit(main())

#!/usr/bin/env python3
"""A user's image viewer subscription: rclpy (Fast DDS, stock settings) with qos_profile_sensor_data
(best effort, keep last 5), as image_view and RViz subscribe to camera images.

  sensor_reader.py TOPIC --count N [--timeout S]

Prints {"ready": true} once subscribed, then one JSON line: {"images": [[stamp_ns, bytes], ...]} when it
has N images or nothing arrived for S seconds.
"""
import argparse
import json
import time

import rclpy
from rclpy.qos import qos_profile_sensor_data
from sensor_msgs.msg import Image


def main():
    parser = argparse.ArgumentParser()
    parser.add_argument("topic")
    parser.add_argument("--count", type=int, required=True)
    parser.add_argument("--timeout", type=float, default=30.0)
    a = parser.parse_args()
    rclpy.init()
    node = rclpy.create_node("sensor_reader")
    got = []
    last = [time.time()]

    def on_image(m):
        got.append([m.header.stamp.sec * 1_000_000_000 + m.header.stamp.nanosec, len(m.data)])
        last[0] = time.time()

    node.create_subscription(Image, a.topic, on_image, qos_profile_sensor_data)
    print(json.dumps({"ready": True}), flush=True)
    while len(got) < a.count and time.time() - last[0] < a.timeout:
        rclpy.spin_once(node, timeout_sec=0.1)
    print(json.dumps({"images": got}), flush=True)
    node.destroy_node()
    rclpy.shutdown()


if __name__ == "__main__":
    main()

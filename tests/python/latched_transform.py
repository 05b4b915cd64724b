#!/usr/bin/env python3
"""rclpy (ROS 2 Jazzy, rmw_fastrtps_cpp) joining late: reads a latched geometry_msgs/TransformStamped
(transient local, as tf2's static broadcaster and our refined transform publish) and prints it as one
JSON line.

  latched_transform.py TOPIC [--timeout S]
"""
import argparse
import json
import sys
import time

import rclpy
from geometry_msgs.msg import TransformStamped
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("topic")
    ap.add_argument("--timeout", type=float, default=20.0)
    args = ap.parse_args()
    rclpy.init()
    node = rclpy.create_node("latched_transform_reader")
    qos = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.TRANSIENT_LOCAL)
    got = []
    node.create_subscription(TransformStamped, args.topic, got.append, qos)
    deadline = time.time() + args.timeout
    while not got and time.time() < deadline:
        rclpy.spin_once(node, timeout_sec=0.1)
    if not got:
        print(f"no message on {args.topic} within {args.timeout} s", file=sys.stderr)
        return 1
    # A late joiner may be handed more than one historical sample (seen: the one before the last, then
    # the last); one callback per spin, so drain a while and keep the newest.
    drain_until = time.time() + 1.0
    while time.time() < drain_until:
        rclpy.spin_once(node, timeout_sec=0.1)
    m = got[-1]
    t, r = m.transform.translation, m.transform.rotation
    print(json.dumps({
        "stamp": [m.header.stamp.sec, m.header.stamp.nanosec],
        "frame": m.header.frame_id,
        "child": m.child_frame_id,
        "translation": [t.x, t.y, t.z],
        "rotation": [r.x, r.y, r.z, r.w],
        "received": len(got),
    }))
    node.destroy_node()
    rclpy.shutdown()
    return 0


if __name__ == "__main__":
    sys.exit(main())

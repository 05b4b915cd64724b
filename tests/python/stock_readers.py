#!/usr/bin/env python3
"""A user's own subscriber to our outputs, with stock settings: rclpy (Fast DDS) or Cyclone DDS.

  stock_readers.py rclpy|cyclone --count N [--timeout S]

Subscribes as a plain `create_subscription(..., 10)` does (reliable, volatile, keep-last 10) to the stereo
disparity (/plantstereo/stereo/disparity) and the cloud (/plantstereo/cloud) until it has N of each or
the timeout passes, with no XML profile and no socket buffer asked for. Prints {"ready": true} once
subscribed, then one JSON line: for each topic the messages received as [stamp_ns, latency_ms, bytes]
(latency = wall clock at the callback − header.stamp, the ZED frame's time).
"""
import argparse
import json
import os
import sys
import time

TOPICS = {"disparity": "/plantstereo/stereo/disparity", "cloud": "/plantstereo/cloud"}


def entry(msg, payload):
    now = time.time_ns()
    stamp = msg.header.stamp.sec * 1_000_000_000 + msg.header.stamp.nanosec
    return [stamp, (now - stamp) / 1e6, len(payload)]


def run_rclpy(a, got):
    import rclpy
    from sensor_msgs.msg import PointCloud2
    from stereo_msgs.msg import DisparityImage

    rclpy.init()
    node = rclpy.create_node("stock_reader")
    node.create_subscription(DisparityImage, TOPICS["disparity"],
                             lambda m: got["disparity"].append(entry(m, m.image.data)), 10)
    node.create_subscription(PointCloud2, TOPICS["cloud"], lambda m: got["cloud"].append(entry(m, m.data)), 10)
    print(json.dumps({"ready": True}), flush=True)
    deadline = time.time() + a.timeout
    while min(len(v) for v in got.values()) < a.count and time.time() < deadline:
        rclpy.spin_once(node, timeout_sec=0.1)


def run_cyclone(a, got):
    from cyclonedds.domain import DomainParticipant
    from cyclonedds.qos import Policy, Qos
    from cyclonedds.sub import DataReader
    from cyclonedds.topic import Topic
    from cyclonedds.util import duration

    sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
    from ros_idl import DisparityImage, PointCloud2, valid

    dp = DomainParticipant(int(os.environ.get("ROS_DOMAIN_ID", "0")))
    qos = Qos(Policy.Reliability.Reliable(duration(milliseconds=100)), Policy.Durability.Volatile,
              Policy.History.KeepLast(10))
    readers = {
        "disparity": (DataReader(dp, Topic(dp, "rt" + TOPICS["disparity"], DisparityImage), qos=qos),
                      lambda m: m.image.data),
        "cloud": (DataReader(dp, Topic(dp, "rt" + TOPICS["cloud"], PointCloud2), qos=qos), lambda m: m.data),
    }
    print(json.dumps({"ready": True}), flush=True)
    deadline = time.time() + a.timeout
    while min(len(v) for v in got.values()) < a.count and time.time() < deadline:
        for name, (reader, payload) in readers.items():
            for m in valid(reader.take(N=10)):
                got[name].append(entry(m, payload(m)))
        time.sleep(0.005)


def main():
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("backend", choices=("rclpy", "cyclone"))
    p.add_argument("--count", type=int, required=True)
    p.add_argument("--timeout", type=float, default=120.0)
    a = p.parse_args()
    got = {name: [] for name in TOPICS}
    (run_rclpy if a.backend == "rclpy" else run_cyclone)(a, got)
    print(json.dumps(got), flush=True)


if __name__ == "__main__":
    main()

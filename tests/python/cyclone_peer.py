#!/usr/bin/env python3
"""A ROS 2 peer on Eclipse Cyclone DDS (the DDS behind rmw_cyclonedds_cpp), for interop tests.

  cyclone_peer.py pub TOPIC image|camera_info [--count N] [--rate HZ]   publishes deterministic samples and
                                                                        prints each as a JSON line
  cyclone_peer.py sub TOPIC image|camera_info [--count N] [--timeout S] prints each sample as a JSON line

Topic names are ROS names (`/zed/...`); on the wire they become `rt/zed/...` with ROS 2 type names.
"""
import argparse
import json
import sys
import time

from cyclonedds.domain import DomainParticipant
from cyclonedds.pub import DataWriter
from cyclonedds.qos import Policy, Qos
from cyclonedds.sub import DataReader
from cyclonedds.topic import Topic
from cyclonedds.util import duration

from ros_idl import CameraInfo, Header, Image, RegionOfInterest, Time, valid


def sample(kind, seq):
    """The deterministic sample number `seq` of a kind; tests compute the same values."""
    header = Header(Time(1700000000 + seq, 250000000), "mechmind_camera" if kind == "camera_info" else "zed_left")
    if kind == "image":
        width, height = 16, 8
        return Image(header, height, width, "bgr8", 0, width * 3, bytes((i * 13 + seq) % 256 for i in range(width * height * 3)))
    return CameraInfo(header, 1200, 1920, "plumb_bob", [0.01 * seq, -0.02, 0.0, 0.0, 0.003],
                      [2734.9911, 0, 964.9017, 0, 2734.7569, 622.0475, 0, 0, 1], [1, 0, 0, 0, 1, 0, 0, 0, 1],
                      [2734.9911, 0, 964.9017, 0, 0, 2734.7569, 622.0475, 0, 0, 0, 1, 0], 0, 0,
                      RegionOfInterest(0, 0, 0, 0, False))


def to_json(msg):
    def plain(v):
        if hasattr(v, "__dataclass_fields__"):
            return {k: plain(getattr(v, k)) for k in v.__dataclass_fields__}
        if isinstance(v, (list, tuple)):
            return [plain(x) for x in v]
        if isinstance(v, bytes):  # uint8[] (ros_idl reads it as bytes): printed as numbers, as topic echo does
            return list(v)
        return v
    return json.dumps(plain(msg))


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("mode", choices=["pub", "sub"])
    ap.add_argument("topic")
    ap.add_argument("kind", choices=["image", "camera_info"])
    ap.add_argument("--count", type=int, default=1)
    ap.add_argument("--rate", type=float, default=10.0)
    ap.add_argument("--timeout", type=float, default=30.0)
    args = ap.parse_args()
    cls = Image if args.kind == "image" else CameraInfo
    dp = DomainParticipant(int(__import__("os").environ.get("ROS_DOMAIN_ID", "0")))
    topic = Topic(dp, "rt" + args.topic, cls)
    if args.mode == "pub":
        qos = Qos(Policy.Reliability.Reliable(duration(milliseconds=100)), Policy.History.KeepLast(10))
        writer = DataWriter(dp, topic, qos=qos)
        for seq in range(args.count):
            msg = sample(args.kind, seq % 1000)
            writer.write(msg)
            print(to_json(msg), flush=True)
            time.sleep(1.0 / args.rate)
        return 0
    reader = DataReader(dp, topic, qos=Qos(Policy.Reliability.BestEffort, Policy.History.KeepLast(10)))
    deadline = time.time() + args.timeout
    got = 0
    while got < args.count:
        if time.time() > deadline:
            print(f"timeout: {got} of {args.count} samples on {args.topic}", file=sys.stderr)
            return 1
        for msg in valid(reader.take(N=10)):
            print(to_json(msg), flush=True)
            got += 1
        time.sleep(0.01)
    return 0


if __name__ == "__main__":
    sys.exit(main())

#!/usr/bin/env python3
"""A stock ROS 2 peer that sends or receives big messages, for the transport tests and benchmark.

  transport_peer.py rclpy|cyclone pub KIND TOPIC --rate HZ --count N
  transport_peer.py rclpy|cyclone sub KIND TOPIC --count N --timeout S

rclpy is Jazzy's rclpy on rmw_fastrtps_cpp (Fast DDS), cyclone is Eclipse Cyclone DDS's Python binding;
both keep every setting stock: no XML profile, no socket buffer asked for, so a reader's socket has the
kernel's net.core.rmem_default. QoS as a plain `create_subscription(..., 10)`: reliable, volatile,
keep-last 10.

KIND is one of the messages of `topic flood` (the same sizes): image (1046×606 bgra8, 2.5 MB), depth
(1920×1200 32FC1, 9.2 MB), disparity (1046×606 32FC1 DisparityImage, 2.5 MB), cloud10 / cloud32
(PointCloud2 xyz+rgb, 10 / 32 MB). A sender stamps header.stamp with the wall clock just before it
publishes; a receiver takes latency = its wall clock at the callback − header.stamp.

Prints one JSON line at the end: the sender {"sent", "cpu_s", "wall_s"}; the receiver {"received",
"latency_ms": {median, p99, max}, "cpu_s", "wall_s", "first_bytes_ok"} where cpu_s is the process's CPU time
(user + system) from the first message to the end and first_bytes_ok checks the payload's pattern.
"""
import argparse
import json
import os
import resource
import signal
import sys
import time

KINDS = {
    # kind: (ROS type, bytes of payload)
    "image": ("sensor_msgs/msg/Image", 1046 * 606 * 4),
    "depth": ("sensor_msgs/msg/Image", 1920 * 1200 * 4),
    "disparity": ("stereo_msgs/msg/DisparityImage", 1046 * 606 * 4),
    "cloud10": ("sensor_msgs/msg/PointCloud2", 625_000 * 16),
    "cloud32": ("sensor_msgs/msg/PointCloud2", 2_000_000 * 16),
}
# The image kinds: width, height, encoding, frame_id (the drivers' frames, as `topic flood`'s).
ZED_FRAME = "zed_left_camera_frame_optical"
IMAGES = {
    "image": (1046, 606, "bgra8", ZED_FRAME),
    "depth": (1920, 1200, "32FC1", "mechmind_camera/depth_map"),
    "disparity": (1046, 606, "32FC1", ZED_FRAME),
}


def pattern(n, seq):
    """The payload of message `seq`: bytes (i + seq) mod 251, as `topic flood` sends them."""
    block = bytes((i + seq) % 251 for i in range(251 * 64))
    reps = n // len(block) + 1
    return (block * reps)[:n]


def cpu_seconds():
    r = resource.getrusage(resource.RUSAGE_SELF)
    return r.ru_utime + r.ru_stime


def percentile(values, q):
    if not values:
        return None
    s = sorted(values)
    return s[min(len(s) - 1, int(round(q * (len(s) - 1))))]


class Tally:
    """What a receiver got: latencies, CPU and time from the first message, the first payload's check."""

    def __init__(self, kind):
        self.kind, self.latencies, self.cpu0, self.t0, self.ok = kind, [], None, None, None

    def add(self, msg):
        now = time.time_ns()
        stamp = msg.header.stamp
        if self.cpu0 is None:
            self.cpu0, self.t0 = cpu_seconds(), time.time()
        self.latencies.append((now - (stamp.sec * 1_000_000_000 + stamp.nanosec)) / 1e6)
        if self.ok is None:
            data = msg.image.data if self.kind == "disparity" else msg.data
            self.ok = len(data) == KINDS[self.kind][1] and bytes(data[:251]) in (pattern(251, 0), pattern(251, 1))

    def summary(self):
        return {
            "received": len(self.latencies),
            "latency_ms": {
                "median": percentile(self.latencies, 0.5),
                "p99": percentile(self.latencies, 0.99),
                "max": max(self.latencies) if self.latencies else None,
            },
            "cpu_s": cpu_seconds() - self.cpu0 if self.cpu0 is not None else 0.0,
            "wall_s": time.time() - self.t0 if self.t0 is not None else 0.0,
            "first_bytes_ok": self.ok,
            "latencies_ms": [round(v, 2) for v in self.latencies],
        }


# ------------------------------------------------------------------------------------------------- rclpy
def rclpy_message(kind, seq):
    import array

    from sensor_msgs.msg import Image, PointCloud2, PointField
    from stereo_msgs.msg import DisparityImage

    data = array.array("B", pattern(KINDS[kind][1], seq))
    if kind in IMAGES:
        w, h, enc, frame = IMAGES[kind]
        img = Image(height=h, width=w, encoding=enc, is_bigendian=0, step=w * 4)
        img.data = data
        img.header.frame_id = frame
        if kind != "disparity":
            return img
        return DisparityImage(image=img, f=1384.4, t=0.1216, min_disparity=0.0, max_disparity=256.0, delta_d=1.0 / 16)
    n = KINDS[kind][1] // 16
    fields = [PointField(name=c, offset=4 * i, datatype=7, count=1) for i, c in enumerate(("x", "y", "z", "rgb"))]
    cloud = PointCloud2(height=1, width=n, fields=fields, is_bigendian=False, point_step=16, row_step=16 * n,
                        is_dense=True)
    cloud.data = data
    cloud.header.frame_id = ZED_FRAME
    return cloud


def run_rclpy(a):
    import rclpy
    from rclpy.qos import QoSProfile, ReliabilityPolicy, DurabilityPolicy, HistoryPolicy

    rclpy.init()
    node = rclpy.create_node(f"transport_{a.mode}")
    qos = QoSProfile(reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.VOLATILE,
                     history=HistoryPolicy.KEEP_LAST, depth=10)
    ros_type = KINDS[a.kind][0]
    if ros_type == "sensor_msgs/msg/Image":
        from sensor_msgs.msg import Image as cls
    elif ros_type == "sensor_msgs/msg/PointCloud2":
        from sensor_msgs.msg import PointCloud2 as cls
    else:
        from stereo_msgs.msg import DisparityImage as cls
    if a.mode == "pub":
        pub = node.create_publisher(cls, a.topic, qos)
        wait_for_match(lambda: pub.get_subscription_count() >= a.subscribers, a.timeout, node, rclpy)
        messages = [rclpy_message(a.kind, seq) for seq in range(2)]
        cpu0, t0 = cpu_seconds(), time.time()
        for seq in range(a.count):
            due = t0 + seq / a.rate
            while time.time() < due:
                rclpy.spin_once(node, timeout_sec=max(0.0, due - time.time()))
            msg = messages[seq % 2]
            now = time.time_ns()
            msg.header.stamp.sec, msg.header.stamp.nanosec = now // 1_000_000_000, now % 1_000_000_000
            pub.publish(msg)
        linger(a.linger, node, rclpy)
        print(json.dumps({"sent": a.count, "cpu_s": cpu_seconds() - cpu0, "wall_s": time.time() - t0}), flush=True)
        return
    tally = Tally(a.kind)
    node.create_subscription(cls, a.topic, tally.add, qos)
    print(json.dumps({"ready": True}), flush=True)
    deadline = time.time() + a.timeout
    while len(tally.latencies) < a.count and time.time() < deadline:
        rclpy.spin_once(node, timeout_sec=0.1)
    print(json.dumps(tally.summary()), flush=True)


def wait_for_match(matched, timeout, node, rclpy):
    deadline = time.time() + timeout
    while not matched():
        if time.time() > deadline:
            sys.exit("transport_peer: no subscriber matched")
        rclpy.spin_once(node, timeout_sec=0.05)
    # Discovery of the reader's locators can trail the match a little.
    end = time.time() + 0.5
    while time.time() < end:
        rclpy.spin_once(node, timeout_sec=0.05)


def linger(seconds, node, rclpy):
    """Keep the writer alive while readers ask for repairs."""
    end = time.time() + seconds
    while time.time() < end:
        rclpy.spin_once(node, timeout_sec=0.05)


# ----------------------------------------------------------------------------------------------- Cyclone
def run_cyclone(a):
    from cyclonedds.domain import DomainParticipant
    from cyclonedds.pub import DataWriter
    from cyclonedds.qos import Policy, Qos
    from cyclonedds.sub import DataReader
    from cyclonedds.topic import Topic
    from cyclonedds.util import duration

    sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
    from ros_idl import DisparityImage, Header, Image, PointCloud2, PointField, RegionOfInterest, Time, valid

    ros_type = KINDS[a.kind][0]
    cls = {"sensor_msgs/msg/Image": Image, "sensor_msgs/msg/PointCloud2": PointCloud2,
           "stereo_msgs/msg/DisparityImage": DisparityImage}[ros_type]
    dp = DomainParticipant(int(os.environ.get("ROS_DOMAIN_ID", "0")))
    topic = Topic(dp, "rt" + a.topic, cls)
    qos = Qos(Policy.Reliability.Reliable(duration(milliseconds=100)), Policy.Durability.Volatile,
              Policy.History.KeepLast(10))

    def message(seq, stamp_ns):
        stamp = Time(stamp_ns // 1_000_000_000, stamp_ns % 1_000_000_000)
        data = pattern(KINDS[a.kind][1], seq)
        if a.kind in IMAGES:
            w, h, enc, frame = IMAGES[a.kind]
            header = Header(stamp, frame)
            img = Image(header, h, w, enc, 0, w * 4, data)
            if a.kind != "disparity":
                return img
            return DisparityImage(header, img, 1384.4, 0.1216, RegionOfInterest(0, 0, 0, 0, False), 0.0, 256.0, 1.0 / 16)
        n = KINDS[a.kind][1] // 16
        fields = [PointField(c, 4 * i, 7, 1) for i, c in enumerate(("x", "y", "z", "rgb"))]
        return PointCloud2(Header(stamp, ZED_FRAME), 1, n, fields, False, 16, 16 * n, data, True)

    if a.mode == "pub":
        writer = DataWriter(dp, topic, qos=qos)
        deadline = time.time() + a.timeout
        while len(writer.get_matched_subscriptions()) < a.subscribers:
            if time.time() > deadline:
                sys.exit("transport_peer: no subscriber matched")
            time.sleep(0.05)
        time.sleep(0.5)
        cpu0, t0 = cpu_seconds(), time.time()
        for seq in range(a.count):
            due = t0 + seq / a.rate
            time.sleep(max(0.0, due - time.time()))
            writer.write(message(seq % 2, time.time_ns()))
        time.sleep(a.linger)
        print(json.dumps({"sent": a.count, "cpu_s": cpu_seconds() - cpu0, "wall_s": time.time() - t0}), flush=True)
        return
    reader = DataReader(dp, topic, qos=qos)
    tally = Tally(a.kind)
    print(json.dumps({"ready": True}), flush=True)
    deadline = time.time() + a.timeout
    while len(tally.latencies) < a.count and time.time() < deadline:
        for msg in valid(reader.take(N=10)):
            tally.add(msg)
        time.sleep(0.002)
    print(json.dumps(tally.summary()), flush=True)


def main():
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("backend", choices=("rclpy", "cyclone"))
    p.add_argument("mode", choices=("pub", "sub"))
    p.add_argument("kind", choices=sorted(KINDS))
    p.add_argument("topic")
    p.add_argument("--rate", type=float, default=15.0)
    p.add_argument("--count", type=int, default=150)
    p.add_argument("--timeout", type=float, default=60.0, help="sub: give up after this; pub: wait this for a reader")
    p.add_argument("--subscribers", type=int, default=1, help="pub: readers to wait for")
    p.add_argument("--linger", type=float, default=3.0, help="pub: seconds to stay after the last message")
    a = p.parse_args()
    signal.signal(signal.SIGTERM, lambda *_: sys.exit(0))
    (run_rclpy if a.backend == "rclpy" else run_cyclone)(a)


if __name__ == "__main__":
    main()

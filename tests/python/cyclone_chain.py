#!/usr/bin/env python3
"""A ROS 2 peer on Eclipse Cyclone DDS driving our node chain like the real drivers would.

  cyclone_chain.py BAG --disparities N --clouds N [--period S] [--timeout S]

Republishes the driver topics of a simulator bag (ZED left/right images and camera_infos, Mech-Mind depth and
camera_info, /tf_static latched) with ROS 2 type names, one frame set every PERIOD seconds, while it subscribes
to /plantstereo/registered/disparity (stereo_msgs/DisparityImage) and /plantstereo/cloud
(sensor_msgs/PointCloud2), decodes them and prints one JSON line per received message.
"""
import argparse
import json
import os
import sys
import time
import numpy as np
from cyclonedds.domain import DomainParticipant
from cyclonedds.pub import DataWriter
from cyclonedds.qos import Policy, Qos
from cyclonedds.sub import DataReader
from cyclonedds.topic import Topic
from cyclonedds.util import duration
from rosbags.rosbag2 import Reader
from rosbags.typesys import Stores, get_typestore

from ros_idl import (CameraInfo, DisparityImage, Header, Image, PointCloud2, Quaternion, RegionOfInterest,
                     TFMessage, Time, Transform, TransformStamped, Vector3, valid)


def header(h):
    return Header(Time(h.stamp.sec, h.stamp.nanosec), h.frame_id)


def image(m):
    return Image(header(m.header), m.height, m.width, m.encoding, m.is_bigendian, m.step, bytes(m.data))


def camera_info(m):
    roi = m.roi
    return CameraInfo(header(m.header), m.height, m.width, m.distortion_model, list(m.d), list(m.k), list(m.r),
                      list(m.p), m.binning_x, m.binning_y,
                      RegionOfInterest(roi.x_offset, roi.y_offset, roi.height, roi.width, roi.do_rectify))


def tf_message(m):
    out = []
    for t in m.transforms:
        tr, ro = t.transform.translation, t.transform.rotation
        out.append(TransformStamped(header(t.header), t.child_frame_id,
                                    Transform(Vector3(tr.x, tr.y, tr.z), Quaternion(ro.x, ro.y, ro.z, ro.w))))
    return TFMessage(out)


DRIVER_TOPICS = {
    "/zed/zed_node/left/color/rect/image": (Image, image),
    "/zed/zed_node/right/color/rect/image": (Image, image),
    "/zed/zed_node/left/color/rect/camera_info": (CameraInfo, camera_info),
    "/zed/zed_node/right/color/rect/camera_info": (CameraInfo, camera_info),
    "/mechmind/depth_map": (Image, image),
    "/mechmind/camera_info": (CameraInfo, camera_info),
    "/tf_static": (TFMessage, tf_message),
}


def describe_disparity(m):
    d = np.frombuffer(bytes(m.image.data), dtype="<f4").reshape(m.image.height, m.image.width)
    valid = np.isfinite(d) & (d >= m.min_disparity)
    return {"topic": "disparity", "stamp": [m.header.stamp.sec, m.header.stamp.nanosec],
            "width": int(m.image.width), "height": int(m.image.height), "encoding": m.image.encoding,
            "f": float(m.f), "t": float(m.t), "valid": float(valid.mean()),
            "mean": float(d[valid].mean()) if valid.any() else None}


def describe_cloud(m):
    names = [(f.name, f.offset, f.datatype) for f in m.fields]
    pts = np.frombuffer(bytes(m.data), dtype=np.dtype({"names": ["x", "y", "z"], "formats": ["<f4"] * 3,
                        "offsets": [0, 4, 8], "itemsize": m.point_step}))
    finite = np.isfinite(pts["z"])
    return {"topic": "cloud", "stamp": [m.header.stamp.sec, m.header.stamp.nanosec], "fields": names,
            "point_step": int(m.point_step), "points": int(finite.sum()),
            "mean_z": float(pts["z"][finite].mean()) if finite.any() else None}


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("bag")
    ap.add_argument("--disparities", type=int, default=2)
    ap.add_argument("--clouds", type=int, default=2)
    ap.add_argument("--period", type=float, default=1.0)
    ap.add_argument("--timeout", type=float, default=60.0)
    ap.add_argument("--depth-frames", type=int, default=-1,
                    help="publish the Mech-Mind depth of only the first N frame sets (the camera then stops)")
    ap.add_argument("--malformed", action="store_true",
                    help="also publish bad depth images: an rgb8 one and a 32FC1 one with short data")
    args = ap.parse_args()
    ts = get_typestore(Stores.ROS2_JAZZY)
    dp = DomainParticipant(int(os.environ.get("ROS_DOMAIN_ID", "0")))
    reliable = Qos(Policy.Reliability.Reliable(duration(seconds=1)), Policy.History.KeepLast(10))
    # /tf_static carries two messages (the ZED's tree, the calibration): keep both for late joiners.
    latched = Qos(Policy.Reliability.Reliable(duration(seconds=1)), Policy.Durability.TransientLocal,
                  Policy.History.KeepLast(10))
    readers = {
        "disparity": DataReader(dp, Topic(dp, "rt/plantstereo/registered/disparity", DisparityImage), qos=reliable),
        "cloud": DataReader(dp, Topic(dp, "rt/plantstereo/cloud", PointCloud2), qos=reliable),
    }
    writers = {name: DataWriter(dp, Topic(dp, "rt" + name, cls), qos=latched if name == "/tf_static" else reliable)
               for name, (cls, _) in DRIVER_TOPICS.items()}
    # Frame sets in bag order: everything with one ZED stamp goes out together.
    frames, current = [], []
    with Reader(args.bag) as reader:
        for conn, _t, raw in reader.messages():
            if conn.topic not in DRIVER_TOPICS:
                continue
            msg = ts.deserialize_cdr(raw, conn.msgtype)
            if conn.topic == "/zed/zed_node/left/color/rect/image" and current:
                frames.append(current)
                current = []
            current.append((conn.topic, DRIVER_TOPICS[conn.topic][1](msg)))
    frames.append(current)
    time.sleep(2.0)  # discovery
    counts = {"disparity": 0, "cloud": 0}
    wanted = {"disparity": args.disparities, "cloud": args.clouds}
    describe = {"disparity": describe_disparity, "cloud": describe_cloud}

    def drain():
        for kind, reader in readers.items():
            for m in valid(reader.take(N=10)):
                counts[kind] += 1
                print(json.dumps(describe[kind](m)), flush=True)

    depth_sent = 0
    for frame in frames:
        for topic, msg in frame:
            if topic == "/mechmind/depth_map":
                if 0 <= args.depth_frames <= depth_sent:
                    continue
                depth_sent += 1
            writers[topic].write(msg)
        end = time.time() + args.period
        while time.time() < end:
            drain()
            time.sleep(0.02)
    if args.malformed:
        stamp = Header(Time(5, 0), "mechmind_camera/depth_map")
        writers["/mechmind/depth_map"].write(Image(stamp, 1, 2, "rgb8", 0, 6, bytes([1, 2, 3, 4, 5, 6])))
        writers["/mechmind/depth_map"].write(Image(stamp, 2, 2, "32FC1", 0, 8, bytes(12)))
        time.sleep(1.0)
    deadline = time.time() + args.timeout
    while any(counts[k] < wanted[k] for k in counts):
        if time.time() > deadline:
            print(f"timeout: got {counts}, wanted {wanted}", file=sys.stderr)
            return 1
        drain()
        time.sleep(0.05)
    return 0


if __name__ == "__main__":
    sys.exit(main())

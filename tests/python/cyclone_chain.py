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
from dataclasses import dataclass

import numpy as np
from cyclonedds.domain import DomainParticipant
from cyclonedds.idl import IdlStruct, types
from cyclonedds.pub import DataWriter
from cyclonedds.qos import Policy, Qos
from cyclonedds.sub import DataReader
from cyclonedds.topic import Topic
from cyclonedds.util import duration
from rosbags.rosbag2 import Reader
from rosbags.typesys import Stores, get_typestore


@dataclass
class Time(IdlStruct, typename="builtin_interfaces::msg::dds_::Time_"):
    sec: types.int32
    nanosec: types.uint32


@dataclass
class Header(IdlStruct, typename="std_msgs::msg::dds_::Header_"):
    stamp: Time
    frame_id: str


@dataclass
class Image(IdlStruct, typename="sensor_msgs::msg::dds_::Image_"):
    header: Header
    height: types.uint32
    width: types.uint32
    encoding: str
    is_bigendian: types.uint8
    step: types.uint32
    data: types.sequence[types.uint8]


@dataclass
class RegionOfInterest(IdlStruct, typename="sensor_msgs::msg::dds_::RegionOfInterest_"):
    x_offset: types.uint32
    y_offset: types.uint32
    height: types.uint32
    width: types.uint32
    do_rectify: bool


@dataclass
class CameraInfo(IdlStruct, typename="sensor_msgs::msg::dds_::CameraInfo_"):
    header: Header
    height: types.uint32
    width: types.uint32
    distortion_model: str
    d: types.sequence[types.float64]
    k: types.array[types.float64, 9]
    r: types.array[types.float64, 9]
    p: types.array[types.float64, 12]
    binning_x: types.uint32
    binning_y: types.uint32
    roi: RegionOfInterest


@dataclass
class Vector3(IdlStruct, typename="geometry_msgs::msg::dds_::Vector3_"):
    x: types.float64
    y: types.float64
    z: types.float64


@dataclass
class Quaternion(IdlStruct, typename="geometry_msgs::msg::dds_::Quaternion_"):
    x: types.float64
    y: types.float64
    z: types.float64
    w: types.float64


@dataclass
class Transform(IdlStruct, typename="geometry_msgs::msg::dds_::Transform_"):
    translation: Vector3
    rotation: Quaternion


@dataclass
class TransformStamped(IdlStruct, typename="geometry_msgs::msg::dds_::TransformStamped_"):
    header: Header
    child_frame_id: str
    transform: Transform


@dataclass
class TFMessage(IdlStruct, typename="tf2_msgs::msg::dds_::TFMessage_"):
    transforms: types.sequence[TransformStamped]


@dataclass
class DisparityImage(IdlStruct, typename="stereo_msgs::msg::dds_::DisparityImage_"):
    header: Header
    image: Image
    f: types.float32
    t: types.float32
    valid_window: RegionOfInterest
    min_disparity: types.float32
    max_disparity: types.float32
    delta_d: types.float32


@dataclass
class PointField(IdlStruct, typename="sensor_msgs::msg::dds_::PointField_"):
    name: str
    offset: types.uint32
    datatype: types.uint8
    count: types.uint32


@dataclass
class PointCloud2(IdlStruct, typename="sensor_msgs::msg::dds_::PointCloud2_"):
    header: Header
    height: types.uint32
    width: types.uint32
    fields: types.sequence[PointField]
    is_bigendian: bool
    point_step: types.uint32
    row_step: types.uint32
    data: types.sequence[types.uint8]
    is_dense: bool


def header(h):
    return Header(Time(h.stamp.sec, h.stamp.nanosec), h.frame_id)


def image(m):
    return Image(header(m.header), m.height, m.width, m.encoding, m.is_bigendian, m.step, list(bytes(m.data)))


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
    "/zed/zed_node/left/image_rect_color": (Image, image),
    "/zed/zed_node/right/image_rect_color": (Image, image),
    "/zed/zed_node/left/camera_info": (CameraInfo, camera_info),
    "/zed/zed_node/right/camera_info": (CameraInfo, camera_info),
    "/mechmind/depth_image": (Image, image),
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
    args = ap.parse_args()
    ts = get_typestore(Stores.ROS2_JAZZY)
    dp = DomainParticipant(int(os.environ.get("ROS_DOMAIN_ID", "0")))
    reliable = Qos(Policy.Reliability.Reliable(duration(seconds=1)), Policy.History.KeepLast(10))
    latched = Qos(Policy.Reliability.Reliable(duration(seconds=1)), Policy.Durability.TransientLocal,
                  Policy.History.KeepLast(1))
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
            if conn.topic == "/zed/zed_node/left/image_rect_color" and current:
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
            for m in reader.take(N=10):
                counts[kind] += 1
                print(json.dumps(describe[kind](m)), flush=True)

    for frame in frames:
        for topic, msg in frame:
            writers[topic].write(msg)
        end = time.time() + args.period
        while time.time() < end:
            drain()
            time.sleep(0.02)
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

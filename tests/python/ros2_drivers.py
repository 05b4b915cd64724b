#!/usr/bin/env python3
"""ROS 2 Jazzy itself (rclpy on rmw_fastrtps_cpp) playing today's camera drivers into our node chain.

  ros2_drivers.py BAG --zed zed5|zed4 --depth mecheye2.3|mecheye2.0 [--depth-unit mm|m] [--frames N]
                  [--tf-order zed-first|calibration-first] [--late-calibration S] [--move-calibration]
                  [--scene-depth] [--color-image] [--depth-lag S] [--pace-by-stereo] [--bad-input]

As the drivers do (names and QoS from their source, see nodes/runtime/src/drivers.rs):
- node /zed/zed_node publishes ~/left/color/rect/image, ~/right/color/rect/image (bgra8, from the simulator
  bag) and their camera_infos, beside the image and at <image>/camera_info, reliable keep-last 10 (4.x–5.0:
  ~/left/image_rect_color, ~/left/camera_info); frames zed_left_camera_frame_optical (or ..._optical_frame);
- node /mechmind_camera_publisher_service publishes /mechmind/depth_map (or /mechmind/depth_image), 32FC1,
  reliable keep-last 1, stamped at publish time, every 5th ZED frame, each after a 2D capture's
  camera_info of another size on the shared /mechmind/camera_info (which must never reach registration);
- /tf_static from two latched publishers (Eclipse Cyclone DDS writers: the Jazzy wheels carry no
  tf2_msgs): the ZED's tree (zed_camera_link → zed_left_camera_frame → optical) and the calibration
  (zed_camera_link → mechmind_camera/depth_map), in either order, optionally late or moved at run time.
The depth image is analytic: a tilted plane, so the registered disparity must equal f·B/Z of that plane at
every ZED-left pixel; or, with --scene-depth, the bag's own depth of the simulated plants (each with its
ZED frame), and with --color-image the depth camera's 2D image after it on /mechmind/color_image (bgr8,
in the depth image's pixels). --depth-lag publishes each capture that many seconds after its ZED frame,
stamped then, as the interface does after capture and processing; --pace-by-stereo waits for stereo's
disparity of each ZED frame before the next (so no pair is skipped, however slow the machine). rclpy
subscribers decode our stereo_msgs/DisparityImage and sensor_msgs/PointCloud2 with ROS 2's own type
support; one JSON line per result, and the ROS graph as rclpy sees it. --bad-input first sends malformed
messages of every kind on every driver topic (see bad_input), one of each kind per throttle period (5 s)
so that each can be logged, then the good frames.
"""
import argparse
import array
import json
import os
import sys
import time

import numpy as np
import rclpy
import rclpy.executors
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from rclpy.serialization import deserialize_message, serialize_message
from rosbags.rosbag2 import Reader
from sensor_msgs.msg import CameraInfo, Image, PointCloud2
from stereo_msgs.msg import DisparityImage

TOPICS = {
    "zed5": {"left": "left/color/rect/image", "right": "right/color/rect/image",
             "left_info": "left/color/rect/camera_info", "right_info": "right/color/rect/camera_info",
             "optical": ("zed_left_camera_frame_optical", "zed_right_camera_frame_optical")},
    "zed4": {"left": "left/image_rect_color", "right": "right/image_rect_color",
             "left_info": "left/camera_info", "right_info": "right/camera_info",
             "optical": ("zed_left_camera_optical_frame", "zed_right_camera_optical_frame")},
}
DEPTH_TOPIC = {"mecheye2.3": "/mechmind/depth_map", "mecheye2.0": "/mechmind/depth_image"}
DEPTH_FRAME = "mechmind_camera/depth_map"
# The calibration of the simulated rig (nodes/sim/scenes/paper_rig.yaml): the depth camera's pose in
# ZED-left optical, P_zed = R·P_depth + t (m).
CALIB_R = np.array([[0.99022184, 0.01741097, -0.13840878], [-0.02072163, 0.99953165, -0.0225139],
                    [0.13795202, 0.02516189, 0.990118958]])
CALIB_T = np.array([0.03682, -0.05459, -0.02353])
# The analytic scene in ZED-left optical coordinates: the plane Z = Z0 + A·X + B·Y.
Z0, A, B = 0.62, 0.15, -0.10


def orthonormal(r):
    u, _, vt = np.linalg.svd(r)
    return u @ vt


def quaternion(r):
    w = np.sqrt(max(0.0, 1 + r[0, 0] + r[1, 1] + r[2, 2])) / 2
    x = np.copysign(np.sqrt(max(0.0, 1 + r[0, 0] - r[1, 1] - r[2, 2])) / 2, r[2, 1] - r[1, 2])
    y = np.copysign(np.sqrt(max(0.0, 1 - r[0, 0] + r[1, 1] - r[2, 2])) / 2, r[0, 2] - r[2, 0])
    z = np.copysign(np.sqrt(max(0.0, 1 - r[0, 0] - r[1, 1] + r[2, 2])) / 2, r[1, 0] - r[0, 1])
    return x, y, z, w


def pose(r, t):
    m = np.eye(4)
    m[:3, :3], m[:3, 3] = r, t
    return m


# zed_macro.urdf.xacro: camera frames at ±baseline/2 along the link's y, optical rpy (−π/2, 0, −π/2).
LINK_TO_OPTICAL_R = np.array([[0, 0, 1], [-1, 0, 0], [0, -1, 0]], dtype=float)


def analytic_depth(k_depth, width, height, depth_to_zed, unit):
    """Depth image of the plane seen from the depth camera (32FC1 in `unit`)."""
    r, t = depth_to_zed[:3, :3], depth_to_zed[:3, 3]
    n = np.array([-A, -B, 1.0])  # n·P = Z0 in ZED-left
    n_d, d_d = r.T @ n, Z0 - n @ t
    u, v = np.meshgrid(np.arange(width) + 0.0, np.arange(height) + 0.0)
    rays = np.stack([(u - k_depth[2]) / k_depth[0], (v - k_depth[5]) / k_depth[4], np.ones_like(u)], -1)
    z = d_d / (rays @ n_d)
    return (z * (1000.0 if unit == "mm" else 1.0)).astype("<f4")


def expected_disparity(left_info, right_info, depth_info, depth_to_zed):
    """f·B/Z of the plane at every ZED-left pixel, and where the depth camera sees that point."""
    k, kd = left_info.k, depth_info.k
    f, tx = right_info.p[0], right_info.p[3]
    baseline = -tx / f
    u, v = np.meshgrid(np.arange(left_info.width) + 0.0, np.arange(left_info.height) + 0.0)
    x, y = (u - k[2]) / k[0], (v - k[5]) / k[4]
    z = Z0 / (1 - A * x - B * y)
    points = np.stack([x * z, y * z, z], -1)
    r, t = depth_to_zed[:3, :3], depth_to_zed[:3, 3]
    p = (points - t) @ r  # Rᵀ(P − t) for each row
    ud, vd = kd[0] * p[..., 0] / p[..., 2] + kd[2], kd[4] * p[..., 1] / p[..., 2] + kd[5]
    seen = (ud >= 0) & (ud <= depth_info.width - 1) & (vd >= 0) & (vd <= depth_info.height - 1)
    return f * baseline / z, seen


def tf_writers(domain, tf_order):
    """Two latched /tf_static writers on Cyclone DDS, as two static publishers on a robot."""
    from cyclonedds.domain import DomainParticipant
    from cyclonedds.pub import DataWriter
    from cyclonedds.qos import Policy, Qos
    from cyclonedds.topic import Topic
    from cyclonedds.util import duration
    sys.path.insert(0, os.path.dirname(__file__))
    from ros_idl import TFMessage
    dp = DomainParticipant(domain)
    topic = Topic(dp, "rt/tf_static", TFMessage)
    latched = Qos(Policy.Reliability.Reliable(duration(seconds=1)), Policy.Durability.TransientLocal,
                  Policy.History.KeepLast(1))
    return dp, {name: DataWriter(dp, topic, qos=latched) for name in tf_order}


def tf_message(edges, stamp):
    from ros_idl import Header, Quaternion, TFMessage, Time, Transform, TransformStamped, Vector3
    out = []
    for parent, child, m in edges:
        q = quaternion(m[:3, :3])
        out.append(TransformStamped(Header(Time(stamp[0], stamp[1]), parent), child,
                                    Transform(Vector3(*map(float, m[:3, 3])), Quaternion(*map(float, q)))))
    return TFMessage(out)


def bad_image(like, **changes):
    """A copy of image `like` with `changes` (data cut or replaced, sizes claimed, encoding, step)."""
    m = Image()
    m.header.frame_id, m.height, m.width = like.header.frame_id, like.height, like.width
    m.encoding, m.is_bigendian, m.step, m.data = like.encoding, like.is_bigendian, like.step, like.data
    for k, v in changes.items():
        setattr(m, k, array.array("B", v) if k == "data" else v)
    return m


def bad_info(like, k=None, p=None):
    m = CameraInfo()
    m.header, m.width, m.height, m.distortion_model = like.header, like.width, like.height, like.distortion_model
    m.d, m.k, m.r, m.p = list(like.d), list(k or like.k), list(like.r), list(p or like.p)
    return m


def bad_input(good_left, good_right, left_info, right_info, depth_info, depth_image):
    """Malformed messages by the throttle key they are logged under, in the order each family sends
    them: every family sends its next one each round (one round per throttle period). Each item:
    (what, [(topic key, message or raw bytes, stamp or None)])."""
    nan, inf = float("nan"), float("inf")
    k0 = list(left_info.k)
    k0[0] = k0[4] = 0.0
    knan = list(left_info.k)
    knan[2] = nan
    short_cdr = serialize_message(good_left)[:40]  # a header and a few fields, then nothing
    half = bad_image(good_right, height=good_right.height // 2, width=good_right.width // 2,
                     step=good_right.step // 2, data=bytes(good_right.step // 2 * (good_right.height // 2)))
    zed = [
        ("short data", [("left", bad_image(good_left, data=bytes(good_left.data)[:1000]), None),
                        ("right", good_right, None)]),
        ("unknown encoding", [("left", bad_image(good_left, encoding="bgra9"), None),
                              ("right", bad_image(good_right, encoding="bgra9"), None)]),
        ("mismatched pair sizes", [("left", good_left, None), ("right", half, None)]),
        ("claimed huge size", [("left", bad_image(good_left, width=200000, height=200000, step=800000), None),
                               ("right", good_right, None)]),
        ("bad step", [("left", bad_image(good_left, step=good_left.width * 4 - 1), None), ("right", good_right, None)]),
        ("1-pixel pair", [("left", bad_image(good_left, width=1, height=1, step=4, data=bytes(4)), None),
                          ("right", bad_image(good_right, width=1, height=1, step=4, data=bytes(4)), None)]),
        ("f = 0 camera_info", [("left_info", bad_info(left_info, k=k0), None), ("left", good_left, None),
                               ("right", good_right, None)]),
        ("NaN camera_info", [("left_info", bad_info(left_info, k=knan), None), ("left", good_left, None),
                             ("right", good_right, None)]),
    ]
    depth = [
        ("short data", [("depth_info", depth_info, None), ("depth", bad_image(depth_image, data=bytes(64)), None)]),
        ("unknown encoding", [("depth", bad_image(depth_image, encoding="32FC9"), None)]),
        ("not a depth encoding", [("depth", bad_image(depth_image, encoding="rgb8",
                                                      step=depth_image.width * 3,
                                                      data=bytes(depth_image.width * 3 * depth_image.height)), None)]),
        ("claimed huge size", [("depth", bad_image(depth_image, width=300000, height=300000, step=1200000), None)]),
        ("f = 0 camera_info", [("depth_info", bad_info(depth_info, k=[0.0] * 9, p=[0.0] * 12), None),
                               ("depth", depth_image, None)]),
        ("NaN camera_info", [("depth_info", bad_info(depth_info, k=[nan] * 9), None), ("depth", depth_image, None)]),
    ]
    # A frame that does not decode at all, on a ZED and the depth topic (each node's "decode" key).
    undecodable = [("short CDR", [("left", short_cdr, None), ("depth", short_cdr, None)])]
    # Stamps: a ZED pair stamped 0 and one far in the future (10⁶ s ahead) must not stall the sync.
    stamps = [("zero stamp", [("left", good_left, (0, 0)), ("right", good_right, (0, 0))]),
              ("far-future stamp", [("left", good_left, "future"), ("right", good_right, "future")])]
    # /tf_static from a third publisher: a zero quaternion and a NaN translation for the depth frame.
    tf = [("zero quaternion", [("tf", (0.0, 0.0, 0.0, 0.0), None)]),
          ("NaN translation", [("tf", (nan, 0.0, 0.0, 1.0), None)])]
    return [zed, depth, undecodable, stamps, tf]


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("bag")
    ap.add_argument("--zed", choices=TOPICS, default="zed5")
    ap.add_argument("--depth", choices=DEPTH_TOPIC, default="mecheye2.3")
    ap.add_argument("--depth-unit", choices=["mm", "m"], default="mm")
    ap.add_argument("--frames", type=int, default=20, help="ZED frame sets to publish")
    ap.add_argument("--rate", type=float, default=3.0, help="ZED frames per second")
    ap.add_argument("--depth-every", type=int, default=5)
    ap.add_argument("--tf-order", choices=["zed-first", "calibration-first"], default="zed-first")
    ap.add_argument("--late-calibration", type=float, default=0.0,
                    help="publish the calibration this many seconds after the drivers started")
    ap.add_argument("--move-calibration", action="store_true",
                    help="halfway, republish the calibration 1 cm off (the registration must follow)")
    ap.add_argument("--scene-depth", action="store_true",
                    help="the bag's depth of its own scene (with its ZED frame) instead of the analytic plane")
    ap.add_argument("--color-image", action="store_true",
                    help="with --scene-depth: the bag's 2D image of each capture after its depth")
    ap.add_argument("--depth-lag", type=float, default=0.0,
                    help="publish each capture this many seconds after its ZED frame, stamped then")
    ap.add_argument("--pace-by-stereo", action="store_true",
                    help="publish the next ZED frame only once stereo's disparity of this one came")
    ap.add_argument("--bad-input", action="store_true",
                    help="first, malformed messages on every driver topic (docs/bad-input.md), then good "
                         "frames whose depth holds NaN, negative and infinite patches")
    ap.add_argument("--timeout", type=float, default=120.0)
    args = ap.parse_args()
    names = TOPICS[args.zed]

    # The simulator's ZED pair and camera_infos, decoded by ROS 2's own type support.
    # scene: the bag's captures by their stamp, [depth, 2D image or None].
    frames, infos, scene = [], {}, {}
    with Reader(args.bag) as reader:
        for conn, _t, raw in reader.messages():
            leaf = conn.topic.removeprefix("/zed/zed_node/")
            if conn.topic in DEPTH_TOPIC.values() or conn.topic == "/mechmind/color_image":
                msg = deserialize_message(raw, Image)
                capture = scene.setdefault((msg.header.stamp.sec, msg.header.stamp.nanosec), [None, None])
                capture[conn.topic == "/mechmind/color_image"] = msg
            if leaf in (names["left"], names["right"]):
                msg = deserialize_message(raw, Image)
                if leaf == names["left"]:
                    frames.append({"left": msg, "stamp": (msg.header.stamp.sec, msg.header.stamp.nanosec)})
                elif frames:
                    frames[-1]["right"] = msg
            elif leaf in (names["left_info"], names["right_info"]):
                infos[leaf] = deserialize_message(raw, CameraInfo)
            elif conn.topic == "/mechmind/camera_info":
                infos["depth"] = deserialize_message(raw, CameraInfo)
    frames = [f for f in frames if "right" in f]
    # Each capture goes with the ZED frame nearest it (the simulator exposes the depth camera a few ms
    # after the ZED), within 20 ms.
    nanos = lambda stamp: stamp[0] * 1_000_000_000 + stamp[1]
    for stamp, capture in scene.items():
        nearest = min(frames, key=lambda f: abs(nanos(f["stamp"]) - nanos(stamp)), default=None)
        if nearest is not None and abs(nanos(nearest["stamp"]) - nanos(stamp)) <= 20_000_000:
            nearest["capture"] = capture
    assert frames and len(infos) == 3, f"bag lacks the {args.zed} topics: {sorted(infos)}"
    left_info, right_info, depth_info = infos[names["left_info"]], infos[names["right_info"]], infos["depth"]
    assert frames[0]["left"].encoding == "bgra8", frames[0]["left"].encoding
    assert left_info.header.frame_id == names["optical"][0], left_info.header.frame_id

    rclpy.init()
    zed = rclpy.create_node("zed_node", namespace="/zed")
    mech = rclpy.create_node("mechmind_camera_publisher_service")
    listener = rclpy.create_node("plantstereo_check")
    zed_qos = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.VOLATILE)
    mech_qos = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE)
    pubs = {k: zed.create_publisher(Image, "~/" + names[k], zed_qos) for k in ("left", "right")}
    info_pubs = {k: [zed.create_publisher(CameraInfo, "~/" + names[k + "_info"], zed_qos)] for k in ("left", "right")}
    if args.zed == "zed5":  # 5.1+ also publishes camera_info in the image's transport namespace
        for k in ("left", "right"):
            info_pubs[k].append(zed.create_publisher(CameraInfo, "~/" + names[k] + "/camera_info", zed_qos))
    depth_pub = mech.create_publisher(Image, DEPTH_TOPIC[args.depth], mech_qos)
    color_pub = mech.create_publisher(Image, "/mechmind/color_image", mech_qos)
    mech_info_pub = mech.create_publisher(CameraInfo, "/mechmind/camera_info", mech_qos)

    got = {"registered": [], "stereo": [], "cloud": [], "registered_info": [], "stereo_info": []}
    reliable5 = QoSProfile(depth=5, reliability=ReliabilityPolicy.RELIABLE, history=HistoryPolicy.KEEP_LAST)
    listener.create_subscription(DisparityImage, "/plantstereo/registered/disparity",
                                 lambda m: got["registered"].append(m), reliable5)
    listener.create_subscription(DisparityImage, "/plantstereo/stereo/disparity",
                                 lambda m: got["stereo"].append(m), reliable5)
    listener.create_subscription(PointCloud2, "/plantstereo/cloud", lambda m: got["cloud"].append(m), reliable5)
    # Each disparity's window of ZED-left (roi), in the camera_info published with it (same stamp).
    listener.create_subscription(CameraInfo, "/plantstereo/registered/camera_info",
                                 lambda m: got["registered_info"].append(m), reliable5)
    listener.create_subscription(CameraInfo, "/plantstereo/stereo/camera_info",
                                 lambda m: got["stereo_info"].append(m), reliable5)
    executor = rclpy.executors.SingleThreadedExecutor()
    for n in (zed, mech, listener):
        executor.add_node(n)

    def spin(seconds):
        end = time.time() + seconds
        while time.time() < end:
            executor.spin_once(timeout_sec=0.02)

    # The tf tree, through the chain the depth camera is really attached by.
    half = -right_info.p[3] / right_info.p[0] / 2
    link_to_left_optical = pose(np.eye(3), [0, half, 0]) @ pose(LINK_TO_OPTICAL_R, [0, 0, 0])
    depth_to_zed = pose(orthonormal(CALIB_R), CALIB_T)
    zed_tree = [("zed_camera_link", "zed_left_camera_frame", pose(np.eye(3), [0, half, 0])),
                ("zed_left_camera_frame", names["optical"][0], pose(LINK_TO_OPTICAL_R, [0, 0, 0])),
                ("zed_camera_link", "zed_right_camera_frame", pose(np.eye(3), [0, -half, 0])),
                ("zed_right_camera_frame", names["optical"][1], pose(LINK_TO_OPTICAL_R, [0, 0, 0]))]
    order = ["zed", "calibration"] if args.tf_order == "zed-first" else ["calibration", "zed"]
    _tf_dp, tf_pubs = tf_writers(int(os.environ.get("ROS_DOMAIN_ID", "0")), order)
    now = time.time()
    stamp = (int(now), int((now % 1) * 1e9))

    def publish_calibration(depth_pose):
        tf_pubs["calibration"].write(tf_message([("zed_camera_link", DEPTH_FRAME, link_to_left_optical @ depth_pose)], stamp))

    def send_bad_input():
        f = frames[0]
        depth = Image()
        depth.header.frame_id = DEPTH_FRAME
        depth.height, depth.width, depth.encoding = depth_info.height, depth_info.width, "32FC1"
        depth.step = depth.width * 4
        depth.data = array.array("B", np.full((depth.height, depth.width), 600.0, "<f4").tobytes())
        families = bad_input(f["left"], f["right"], left_info, right_info, depth_info, depth)
        targets = {"left": pubs["left"], "right": pubs["right"], "depth": depth_pub,
                   "left_info": info_pubs["left"][0], "depth_info": mech_info_pub}
        bad_tf = tf_writers(int(os.environ.get("ROS_DOMAIN_ID", "0")), ["bad"])
        spin(1.0)
        sent_bad = []
        for r in range(max(len(fam) for fam in families)):
            for fam in families:
                if r >= len(fam):
                    continue
                what, items = fam[r]
                now = zed.get_clock().now().to_msg()
                for key, msg, stamp in items:
                    if key == "tf":
                        x, y, z, w = msg
                        from ros_idl import Header, Quaternion, TFMessage, Time, Transform, TransformStamped, Vector3
                        t = TransformStamped(Header(Time(now.sec, now.nanosec), "zed_camera_link"), DEPTH_FRAME,
                                             Transform(Vector3(x, 0.0, 0.0), Quaternion(0.0, y, z, w)))
                        bad_tf[1]["bad"].write(TFMessage([t]))
                        continue
                    if isinstance(msg, bytes):
                        targets[key].publish(msg)
                        continue
                    if stamp == "future":
                        msg.header.stamp.sec, msg.header.stamp.nanosec = now.sec + 1_000_000, now.nanosec
                    elif stamp is not None:
                        msg.header.stamp.sec, msg.header.stamp.nanosec = stamp
                    else:
                        msg.header.stamp = now
                    own_info = any(k == "left_info" for k, _, _ in items)  # the bad info is the one used
                    if key in ("left", "right") and not own_info:
                        info = left_info if key == "left" else right_info
                        info.header.stamp = msg.header.stamp
                        for p in info_pubs[key]:
                            p.publish(info)
                    targets[key].publish(msg)
                sent_bad.append(what)
                spin(0.1)
            spin(5.5)  # the nodes' throttle period: the next of each family is logged too
        now = zed.get_clock().now().to_msg()
        print(json.dumps({"kind": "bad", "sent": sent_bad, "good_from": [now.sec, now.nanosec]}), flush=True)

    spin(3.0)  # discovery
    calibration_due = time.time() + args.late_calibration
    calibration_sent = False
    for name in order:
        if name == "zed":
            tf_pubs["zed"].write(tf_message(zed_tree, stamp))
        elif args.late_calibration <= 0:
            publish_calibration(depth_to_zed)
            calibration_sent = True
        spin(0.3)
    # A 2D capture's camera_info (another camera, another size) on the shared topic, before any depth.
    two_d = CameraInfo()
    two_d.header.frame_id, two_d.width, two_d.height = "mechmind_camera/color_map", 2048, 1536
    two_d.k = [2400.0, 0, 1024, 0, 2400.0, 768, 0, 0, 1]
    two_d.p = [2400.0, 0, 1024, 0, 0, 2400.0, 768, 0, 0, 0, 1, 0]
    mech_info_pub.publish(two_d)
    if args.bad_input:
        send_bad_input()
    depth_values = analytic_depth(depth_info.k, depth_info.width, depth_info.height, depth_to_zed, args.depth_unit)
    moved = depth_to_zed @ pose(np.eye(3), [0.01, 0, 0])
    # depth_with_tf: depth images sent once the calibration was out (earlier ones cannot be registered).
    sent = {"depth": 0, "depth_with_tf": 0, "color_images": 0, "depth_stamps": []}
    pending = []  # captures due later: (time, [depth, 2D image or None])
    moved_at = None

    def publish_capture(depth, color):
        # A capture: the depth camera's camera_info then its depth map, stamped at publish time.
        depth.header.stamp = mech.get_clock().now().to_msg()
        depth.header.frame_id = DEPTH_FRAME
        depth_info.header = depth.header
        mech_info_pub.publish(depth_info)
        depth_pub.publish(depth)
        sent["depth_stamps"].append([depth.header.stamp.sec, depth.header.stamp.nanosec])
        sent["depth"] += 1
        sent["depth_with_tf"] += calibration_sent
        if args.color_image and color is not None:
            color.header.stamp = mech.get_clock().now().to_msg()  # its own publish time
            color_pub.publish(color)
            sent["color_images"] += 1
        mech_info_pub.publish(two_d)  # and a 2D capture's camera_info right after

    def spin_publishing_due(until):
        """Spins until `until()` is false, publishing the captures that come due."""
        while until():
            executor.spin_once(timeout_sec=0.01)
            now = time.time()
            for capture in [c for due, c in pending if due <= now]:
                publish_capture(*capture)
            pending[:] = [(due, c) for due, c in pending if due > now]

    def matched(t):
        return any(m.header.stamp.sec == t.sec and m.header.stamp.nanosec == t.nanosec for m in got["stereo"])

    def publish_zed(f):
        t = zed.get_clock().now().to_msg()
        for k in ("left", "right"):
            img, info = f[k], (left_info if k == "left" else right_info)
            img.header.stamp, info.header.stamp = t, t
            for p in info_pubs[k]:
                p.publish(info)
            pubs[k].publish(img)
        return t

    if args.pace_by_stereo:
        # Until stereo has matched a frame (its subscription may match only after discovery), the first
        # frame again, without a capture.
        give_up = time.time() + 60.0
        while not got["stereo"] and time.time() < give_up:
            publish_zed(frames[0])
            spin(2.0)
        got["stereo"].clear()
    for i in range(args.frames):
        if not calibration_sent and time.time() >= calibration_due:
            publish_calibration(depth_to_zed)
            calibration_sent = True
        if args.move_calibration and i == args.frames // 2:
            publish_calibration(moved)
            depth_values = analytic_depth(depth_info.k, depth_info.width, depth_info.height, moved, args.depth_unit)
            moved_at = time.time()
        f = frames[i % len(frames)]
        t = publish_zed(f)
        if args.scene_depth:
            capture = f.get("capture")
            if capture is not None and capture[0] is None:
                capture = None  # a 2D image without its depth
        elif i % args.depth_every == 0:
            depth = Image()
            depth.height, depth.width, depth.encoding = depth_info.height, depth_info.width, "32FC1"
            depth.step = depth.width * 4
            values = depth_values
            if args.bad_input:  # no depth in three bands of rows: NaN, negative, infinite
                values = depth_values.copy()
                h = values.shape[0]
                values[h // 4:h // 4 + 4], values[h // 2:h // 2 + 4] = np.nan, -1000.0
                values[3 * h // 4:3 * h // 4 + 4] = np.inf
            depth.data = array.array("B", values.tobytes())
            capture = [depth, None]
        else:
            capture = None
        if capture is not None and args.depth_lag > 0:
            pending.append((time.time() + args.depth_lag, capture))
        elif capture is not None:
            publish_capture(*capture)
        # The next frame after 1/rate — with --pace-by-stereo not before stereo matched this one.
        started = time.time()
        next_frame, give_up = started + 1.0 / args.rate, started + 20.0
        spin_publishing_due(lambda: time.time() < next_frame
                            or (args.pace_by_stereo and not matched(t) and time.time() < give_up))
        if args.pace_by_stereo:
            print(f"frame {i}: stereo {'matched' if matched(t) else 'did not match'} it, "
                  f"next after {time.time() - started:.2f} s", file=sys.stderr, flush=True)
    spin_publishing_due(lambda: bool(pending))
    depth_with_tf = sent["depth_with_tf"]
    deadline = time.time() + args.timeout
    while time.time() < deadline and (len(got["registered"]) < depth_with_tf or not got["stereo"] or not got["cloud"]):
        spin(0.2)
    spin(2.0)
    graph = sorted(f"{ns.rstrip('/')}/{n}" for n, ns in listener.get_node_names_and_namespaces())
    print(json.dumps({"kind": "graph", "nodes": graph}), flush=True)
    # The plane is fixed in ZED-left; after a move the depth is rendered through the moved calibration,
    # so the expectation stays the same only if the registration follows the new transform.
    if not args.scene_depth:
        expected, seen = expected_disparity(left_info, right_info, depth_info, depth_to_zed)
    def window(kind, m):
        """[x, y, width, height] of a disparity in ZED-left, as image_geometry reads its camera_info's roi
        (a zero-size roi is the whole frame); None when its camera_info did not come."""
        infos = [i for i in got[kind + "_info"] if i.header.stamp == m.header.stamp]
        if not infos:
            return None
        i = infos[-1]
        r = i.roi
        if r.width == 0 or r.height == 0:
            return [0, 0, i.width, i.height]
        return [r.x_offset, r.y_offset, r.width, r.height]

    for m in got["registered"]:
        roi = window("registered", m)
        if args.scene_depth:  # the bag's plants: no analytic expectation to compare with
            print(json.dumps({"kind": "registered", "stamp": [m.header.stamp.sec, m.header.stamp.nanosec],
                              "frame": m.header.frame_id, "roi": roi}), flush=True)
            continue
        d = np.frombuffer(bytes(m.image.data), dtype="<f4").reshape(m.image.height, m.image.width)
        valid = np.isfinite(d) & (d >= m.min_disparity)
        # The depth camera's view must lie inside the window: nothing it sees may be cut away.
        seen_all = int(seen.sum())
        x, y, w, h = roi if roi else [0, 0, m.image.width, m.image.height]
        win = (slice(y, y + h), slice(x, x + w))
        err = np.abs(d - expected[win])[valid]
        seen_win = seen[win]
        stamp_s = m.header.stamp.sec + m.header.stamp.nanosec * 1e-9
        print(json.dumps({"kind": "registered", "stamp": [m.header.stamp.sec, m.header.stamp.nanosec],
                          "after_move": moved_at is not None and stamp_s > moved_at,
                          "frame": m.header.frame_id, "f": float(m.f), "t": float(m.t), "roi": roi,
                          # Over the ZED-left pixels the depth camera sees (nothing else can register).
                          "density": float(valid[seen_win].sum() / max(seen_all, 1)), "seen": float(seen.mean()),
                          "seen_pixels": seen_all, "seen_outside": seen_all - int(seen_win.sum()),
                          "mean_error": float(err.mean()) if err.size else None,
                          "p99_error": float(np.percentile(err, 99)) if err.size else None,
                          "max_error": float(err.max()) if err.size else None}), flush=True)
    for m in got["stereo"]:
        d = np.frombuffer(bytes(m.image.data), dtype="<f4").reshape(m.image.height, m.image.width)
        print(json.dumps({"kind": "stereo", "frame": m.header.frame_id, "width": int(m.image.width),
                          "roi": window("stereo", m),
                          "stamp": [m.header.stamp.sec, m.header.stamp.nanosec],
                          "valid": float((np.isfinite(d) & (d >= m.min_disparity)).mean())}), flush=True)
    for m in got["cloud"]:
        print(json.dumps({"kind": "cloud", "frame": m.header.frame_id, "points": int(m.width * m.height),
                          "fields": [f.name for f in m.fields]}), flush=True)
    print(json.dumps({"kind": "sent", **sent, "zed": args.frames,
                      "rmw": rclpy.get_rmw_implementation_identifier()}), flush=True)
    for n in (zed, mech, listener):
        n.destroy_node()
    rclpy.shutdown()
    return 0


if __name__ == "__main__":
    sys.exit(main())

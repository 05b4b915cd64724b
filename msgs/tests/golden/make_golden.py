#!/usr/bin/env python3
"""Writes the CDR golden files for plantstereo_msgs, serialized by rosbags (an independent implementation).

For each message type: NAME.json holds the field values (in the Rust structs' serde shape) and NAME.cdr the
bytes rosbags produces for them, encapsulation header included. Humble and Jazzy typestores must agree.
Run: python msgs/tests/golden/make_golden.py   (needs `pip install rosbags numpy`)
"""
import json
import pathlib

import numpy as np
from rosbags.typesys import Stores, get_typestore, get_types_from_msg

OUT = pathlib.Path(__file__).resolve().parent
HUMBLE = get_typestore(Stores.ROS2_HUMBLE)
JAZZY = get_typestore(Stores.ROS2_JAZZY)

# Our own message, registered from its .msg text (the same text msgs/src/plantstereo_msgs.rs carries).
PLANT_TRAITS = """std_msgs/Header header
float64 plant_height
float64 canopy_area
float64 footprint_area
uint32 plant_points
uint32 ground_points
geometry_msgs/Vector3 ground_normal
float64 ground_offset
bool ground_found
"""
EVAL_METRICS = """std_msgs/Header header
float64[] thresholds
float64[] bad_counted
float64[] bad_valid_only
float64 epe_counted
float64 rmse_counted
float64 epe_valid_only
float64 rmse_valid_only
float64 density
uint32 gt_pixels
uint32 frames
"""
REGISTRATION_CHECK = """std_msgs/Header header
bool measured
float64 error_px
uint32 points
uint32 inliers
float64 median_residual
bool refining
string status
geometry_msgs/Transform transform
float64 seconds
"""
for store in (HUMBLE, JAZZY):
    store.register(get_types_from_msg(PLANT_TRAITS, "plantstereo_msgs/msg/PlantTraits"))
    store.register(get_types_from_msg(EVAL_METRICS, "plantstereo_msgs/msg/EvalMetrics"))
    store.register(get_types_from_msg(REGISTRATION_CHECK, "plantstereo_msgs/msg/RegistrationCheck"))


def build(ts, name, values):
    """Constructs a rosbags message of type `name` from plain (JSON-shaped) values, recursively."""
    cls = ts.types[name]
    fields = ts.get_msgdef(name).fields
    kwargs = {}
    for fname, desc in fields:
        value = values[fname]
        kind, detail = desc
        if kind == 1:  # base type
            kwargs[fname] = value
        elif kind == 2:  # named message
            kwargs[fname] = build(ts, detail[0] if isinstance(detail, tuple) else detail, value)
        else:  # array (3) or sequence (4) of base or named
            inner = detail[0]
            if inner[0] == 1:
                dtype = {"uint8": np.uint8, "float64": np.float64, "float32": np.float32}[inner[1][0]]
                kwargs[fname] = np.array(value, dtype=dtype)
            else:
                kwargs[fname] = [build(ts, inner[1][0] if isinstance(inner[1], tuple) else inner[1], v) for v in value]
    return cls(**kwargs)


def header(sec, nsec, frame):
    return {"stamp": {"sec": sec, "nanosec": nsec}, "frame_id": frame}


ROI = {"x_offset": 12, "y_offset": 7, "height": 590, "width": 1030, "do_rectify": True}
IMAGE = {
    "header": header(1700000000, 123456789, "zed_left_camera_optical_frame"),
    "height": 2, "width": 3, "encoding": "rgb8", "is_bigendian": 0, "step": 9,
    "data": list(range(250, 256)) + list(range(12)),
}
DISPARITY_DATA = np.array([[215.25, 0.0, -1.0], [230.5, np.inf, 255.875]], dtype="<f4").tobytes()
TRANSFORM = {"translation": {"x": 0.03682, "y": -0.05459, "z": -0.02353},
             "rotation": {"x": 0.0114, "y": -0.0692, "z": -0.0095, "w": 0.99750}}
TRANSFORM_STAMPED = {"header": header(5, 6, "zed_left_camera_optical_frame"),
                     "child_frame_id": "mechmind_camera", "transform": TRANSFORM}
SAMPLES = {
    "builtin_interfaces/msg/Time": {"sec": -3, "nanosec": 999999999},
    "builtin_interfaces/msg/Duration": {"sec": 2, "nanosec": 500},
    "std_msgs/msg/Header": header(1, 2, "odd"),
    "sensor_msgs/msg/RegionOfInterest": ROI,
    "sensor_msgs/msg/Image": IMAGE,
    "sensor_msgs/msg/CameraInfo": {
        "header": header(1700000000, 5, "zed_right_camera_optical_frame"), "height": 606, "width": 1046,
        "distortion_model": "plumb_bob", "d": [0.0, -0.01, 0.001, 0.0, 0.5],
        "k": [1385.8813, 0, 523.5, 0, 1386.0066, 303.25, 0, 0, 1],
        "r": [1, 0, 0, 0, 1, 0, 0, 0, 1],
        "p": [1384.4, 0, 523.5, -168.34304, 0, 1384.4, 303.25, 0, 0, 0, 1, 0],
        "binning_x": 1, "binning_y": 2, "roi": ROI,
    },
    "sensor_msgs/msg/PointField": {"name": "rgb", "offset": 12, "datatype": 7, "count": 1},
    "sensor_msgs/msg/PointCloud2": {
        "header": header(9, 10, "cloud"), "height": 1, "width": 2,
        "fields": [{"name": "x", "offset": 0, "datatype": 7, "count": 1},
                   {"name": "y", "offset": 4, "datatype": 7, "count": 1},
                   {"name": "z", "offset": 8, "datatype": 7, "count": 1},
                   {"name": "rgb", "offset": 12, "datatype": 7, "count": 1}],
        "is_bigendian": False, "point_step": 16, "row_step": 32,
        "data": list(range(32)), "is_dense": True,
    },
    "stereo_msgs/msg/DisparityImage": {
        "header": header(1700000000, 42, "zed_left"),
        "image": {"header": header(1700000000, 42, "zed_left"), "height": 2, "width": 3, "encoding": "32FC1",
                  "is_bigendian": 0, "step": 12, "data": list(DISPARITY_DATA)},
        "f": 1384.4000244140625, "t": 0.12160000205039978, "valid_window": ROI,
        "min_disparity": 192.0, "max_disparity": 256.0, "delta_d": 0.0625,
    },
    "geometry_msgs/msg/Vector3": TRANSFORM["translation"],
    "geometry_msgs/msg/Quaternion": TRANSFORM["rotation"],
    "geometry_msgs/msg/Transform": TRANSFORM,
    "geometry_msgs/msg/TransformStamped": TRANSFORM_STAMPED,
    "rosgraph_msgs/msg/Clock": {"clock": {"sec": 1700000000, "nanosec": 66666667}},
    "plantstereo_msgs/msg/EvalMetrics": {
        "header": header(1700000000, 250000000, "zed_left_camera_optical_frame"),
        "thresholds": [1.0, 3.0, 5.0], "bad_counted": [31.5, 12.25, 9.0], "bad_valid_only": [20.0, 1.5, 0.75],
        "epe_counted": 25.125, "rmse_counted": 70.5, "epe_valid_only": 0.55, "rmse_valid_only": 1.25,
        "density": 89.5, "gt_pixels": 480000, "frames": 12,
    },
    "plantstereo_msgs/msg/PlantTraits": {
        "header": header(1700000000, 250000000, "zed_left_camera_optical_frame"),
        "plant_height": 0.1677, "canopy_area": 0.0123, "footprint_area": 0.0201,
        "plant_points": 51234, "ground_points": 320000,
        "ground_normal": {"x": 0.01, "y": -0.5, "z": -0.866}, "ground_offset": 0.47, "ground_found": True,
    },
    "plantstereo_msgs/msg/RegistrationCheck": {
        "header": header(1700000000, 250000000, "zed_left_camera_optical_frame"),
        "measured": True, "error_px": 1.375, "points": 131072, "inliers": 98304, "median_residual": 0.015625,
        "refining": True, "status": "moved 0.50 px",
        "transform": TRANSFORM_STAMPED["transform"], "seconds": 0.3125,
    },
    "tf2_msgs/msg/TFMessage": {"transforms": [TRANSFORM_STAMPED, {**TRANSFORM_STAMPED, "child_frame_id": "b"}]},
}


def main():
    for name, values in SAMPLES.items():
        raw = bytes(HUMBLE.serialize_cdr(build(HUMBLE, name, values), name))
        assert raw == bytes(JAZZY.serialize_cdr(build(JAZZY, name, values), name)), name
        stem = name.replace("/msg/", "__").replace("/", "__")
        (OUT / f"{stem}.cdr").write_bytes(raw)
        (OUT / f"{stem}.json").write_text(json.dumps({"type": name, "value": values}, indent=1) + "\n")
        print(f"{name}: {len(raw)} bytes")


if __name__ == "__main__":
    main()

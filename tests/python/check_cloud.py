#!/usr/bin/env python3
"""Checks our point clouds with independent readers and numpy; prints one JSON line.

ros CLOUD_BAG SIM_BAG: every organised /plantstereo/cloud{,/plant,/ground} message in CLOUD_BAG is
  decoded by rosbags + numpy (fields, offsets, point_step, row_step, packed rgb) and compared with the
  points computed here from the simulator bag's /sim/disparity, left image and camera_info of the same
  stamp (Z = f*T/d, X = (u - cx) Z / fx, Y = (v - cy) Z / fy, depth 0.3-1.0 m).
ply FILE DISPARITY_TIFF IMAGE CAMERA_YAML: the PLY is read by plyfile and compared the same way.
"""
import json
import sys

import numpy as np
from rosbags.rosbag2 import Reader
from rosbags.typesys import Stores, get_typestore

TS = get_typestore(Stores.ROS2_JAZZY)
MIN_DEPTH, MAX_DEPTH = 0.3, 1.0


def expected_points(disp, rgb, fx, fy, cx, cy, baseline, min_disparity=0.0):
    """(mask, xyz[h,w,3], rgb[h,w,3]) of the valid pixels."""
    h, w = disp.shape
    valid = np.isfinite(disp) & (disp > 0) & (disp >= min_disparity)
    z = np.where(valid, fx * abs(baseline) / np.where(valid, disp, 1.0), np.nan)
    valid &= (z >= MIN_DEPTH) & (z <= MAX_DEPTH)
    u, v = np.meshgrid(np.arange(w), np.arange(h))
    xyz = np.stack([(u - cx) * z / fx, (v - cy) * z / fy, z], axis=-1)
    return valid, xyz, rgb


def decode_cloud(msg):
    """Checks the layout and returns (xyz[h,w,3] float32, rgb[h,w,3] uint8)."""
    names = [(f.name, f.offset, f.datatype, f.count) for f in msg.fields]
    assert names == [("x", 0, 7, 1), ("y", 4, 7, 1), ("z", 8, 7, 1), ("rgb", 12, 7, 1)], names
    assert msg.point_step == 16 and msg.row_step == 16 * msg.width and not msg.is_bigendian
    dtype = np.dtype({"names": ["x", "y", "z", "rgb"], "formats": ["<f4", "<f4", "<f4", "<u4"],
                      "offsets": [f.offset for f in msg.fields], "itemsize": msg.point_step})
    pts = np.frombuffer(bytes(msg.data), dtype=dtype).reshape(msg.height, msg.width)
    xyz = np.stack([pts["x"], pts["y"], pts["z"]], axis=-1)
    packed = pts["rgb"]
    rgb = np.stack([(packed >> 16) & 255, (packed >> 8) & 255, packed & 255], axis=-1).astype(np.uint8)
    return xyz, rgb


def read(bag, topics):
    out = {t: {} for t in topics}
    with Reader(bag) as reader:
        for conn, _t, raw in reader.messages():
            if conn.topic in out:
                msg = TS.deserialize_cdr(raw, conn.msgtype)
                stamp = (msg.header.stamp.sec, msg.header.stamp.nanosec)
                out[conn.topic].setdefault(stamp, msg)
    return out


def compare(mask, xyz, rgb, got_xyz, got_rgb):
    got_mask = np.isfinite(got_xyz[..., 2])
    both = mask & got_mask
    return {
        "expected": int(mask.sum()),
        "points": int(got_mask.sum()),
        "mask_differences": int((mask != got_mask).sum()),
        "max_xyz_error": float(np.abs(got_xyz[both] - xyz[both]).max()) if both.any() else 0.0,
        "rgb_differences": int((got_rgb[both] != rgb[both]).any(axis=-1).sum()),
    }


def ros(cloud_bag, sim_bag):
    clouds = read(cloud_bag, ["/plantstereo/cloud", "/plantstereo/cloud/plant", "/plantstereo/cloud/ground"])
    sim = read(sim_bag, ["/sim/disparity", "/zed/zed_node/left/color/rect/image", "/zed/zed_node/left/color/rect/camera_info"])
    info = next(iter(sim["/zed/zed_node/left/color/rect/camera_info"].values()))
    frames = []
    for stamp, msg in sorted(clouds["/plantstereo/cloud"].items()):
        d = sim["/sim/disparity"][stamp]
        image = sim["/zed/zed_node/left/color/rect/image"][stamp]
        assert image.encoding == "bgra8", image.encoding  # as the ZED wrapper publishes
        disp = np.frombuffer(bytes(d.image.data), dtype="<f4").reshape(d.image.height, d.image.width)
        bgra = np.frombuffer(bytes(image.data), dtype=np.uint8).reshape(image.height, image.width, 4)
        rgb = np.ascontiguousarray(bgra[..., 2::-1])
        k = info.k
        fx = float(d.f)
        mask, xyz, rgb = expected_points(disp, rgb, fx, k[4] * fx / k[0], k[2], k[5], float(d.t), d.min_disparity)
        assert (msg.height, msg.width) == disp.shape and not msg.is_dense
        frame = compare(mask, xyz, rgb, *decode_cloud(msg))
        plant_xyz, _ = decode_cloud(clouds["/plantstereo/cloud/plant"][stamp])
        ground_xyz, _ = decode_cloud(clouds["/plantstereo/cloud/ground"][stamp])
        plant, ground = np.isfinite(plant_xyz[..., 2]), np.isfinite(ground_xyz[..., 2])
        frame.update({
            "stamp": list(stamp),
            "plant": int(plant.sum()),
            "ground": int(ground.sum()),
            "plant_and_ground": int((plant & ground).sum()),
            "labelled_outside_cloud": int(((plant | ground) & ~mask).sum()),
        })
        frames.append(frame)
    print(json.dumps({"frames": frames}))


def ply(path, disparity_tiff, image_png, camera_yaml):
    import cv2
    import tifffile
    from plyfile import PlyData

    # The camera file is flat "key: number" YAML.
    cam = {}
    for line in open(camera_yaml):
        line = line.split("#")[0].strip()
        if line:
            key, value = line.split(":", 1)
            cam[key.strip()] = float(value)
    disp = tifffile.imread(disparity_tiff).astype(np.float32)
    rgb = cv2.cvtColor(cv2.imread(image_png, cv2.IMREAD_COLOR), cv2.COLOR_BGR2RGB)
    mask, xyz, rgb = expected_points(disp, rgb, cam["fx"], cam["fy"], cam["cx"], cam["cy"], cam["baseline"])
    data = PlyData.read(path)
    v = data["vertex"]
    assert data.text is False and data.byte_order == "<", (data.text, data.byte_order)
    names = [p.name for p in v.properties]
    assert names == ["x", "y", "z", "red", "green", "blue", "label"], names
    got = np.stack([v["x"], v["y"], v["z"]], axis=-1)
    got_rgb = np.stack([v["red"], v["green"], v["blue"]], axis=-1)
    want = xyz[mask]  # row-major, the order the points are written in
    labels = np.asarray(v["label"])
    print(json.dumps({
        "vertices": int(len(v.data)),
        "expected": int(mask.sum()),
        "max_xyz_error": float(np.abs(got - want).max()) if len(want) == len(got) and len(got) else -1.0,
        "rgb_differences": int((got_rgb != rgb[mask]).any(axis=-1).sum()) if len(want) == len(got) else -1,
        "labels": {str(k): int((labels == k).sum()) for k in (0, 1, 2)},
    }))


if __name__ == "__main__":
    {"ros": ros, "ply": ply}[sys.argv[1]](*sys.argv[2:])

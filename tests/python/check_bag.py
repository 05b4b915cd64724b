#!/usr/bin/env python3
"""Reads a bag with independent readers and prints a JSON summary (for tests of bags we write).

rosbags (Humble and Jazzy typestores): every message deserialises and re-serialises to the same bytes.
mcap-ros2-support: every message decodes through the schema text stored in the file.
Prints {"rosbags": {topic: count}, "mcap_ros2": {topic: count}, "types": {topic: type}}.
"""
import json
import pathlib
import sys

from mcap_ros2.reader import read_ros2_messages
from rosbags.rosbag2 import Reader
from rosbags.typesys import Stores, get_typestore


def main(bag):
    summary = {"rosbags": {}, "mcap_ros2": {}, "types": {}}
    for store in (Stores.ROS2_HUMBLE, Stores.ROS2_JAZZY):
        ts = get_typestore(store)
        counts = {}
        with Reader(bag) as reader:
            for conn, _t, raw in reader.messages():
                msg = ts.deserialize_cdr(raw, conn.msgtype)
                again = bytes(ts.serialize_cdr(msg, conn.msgtype))
                if again != bytes(raw):
                    raise SystemExit(f"{store}: {conn.topic} re-serialises differently")
                counts[conn.topic] = counts.get(conn.topic, 0) + 1
                summary["types"][conn.topic] = conn.msgtype
        if summary["rosbags"] and summary["rosbags"] != counts:
            raise SystemExit(f"typestores disagree: {summary['rosbags']} vs {counts}")
        summary["rosbags"] = counts
    for path in sorted(pathlib.Path(bag).glob("*.mcap")):
        for m in read_ros2_messages(str(path)):
            summary["mcap_ros2"][m.channel.topic] = summary["mcap_ros2"].get(m.channel.topic, 0) + 1
            if m.channel.topic.endswith("disparity"):
                assert abs(m.ros_msg.f - 1384.4) < 1e-3 and m.ros_msg.image.encoding == "32FC1"
    print(json.dumps(summary))


if __name__ == "__main__":
    main(sys.argv[1])

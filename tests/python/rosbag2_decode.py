#!/usr/bin/env python3
"""Opens a bag the way rosbag2's own C++ reading code does, and fails where rosbag2 would.

The rules are restated from rosbag2's source (not from our reader):
- rosbag2_storage/include/rosbag2_storage/yaml.hpp, convert<BagMetadata>::decode: `version`,
  `storage_identifier`, `duration.nanoseconds`, `starting_time.nanoseconds_since_epoch`,
  `message_count`, `topics_with_message_count` (a sequence) and `relative_file_paths` always;
  `compression_format`/`compression_mode` from v3, `files` from v5, `custom_data` from v6, `ros_distro`
  from v8; per topic `name`, `type`, `serialization_format`, `offered_qos_profiles` from v4 (a string
  holding YAML up to v8, a sequence from v9), `type_description_hash` from v7. A missing key throws.
- rosbag2_storage/src/rosbag2_storage/qos.cpp: QoS maps with history, depth, reliability, durability,
  deadline/lifespan/liveliness_lease_duration {sec, nsec}, liveliness, avoid_ros_namespace_conventions;
  policies are integers up to v8 and rmw names in v9.
- rosbag2_storage/src/rosbag2_storage/metadata_io.cpp, read_metadata: metadata.yaml holds the map
  under `rosbag2_bagfile_information`.
- rosbag2_storage_mcap/src/mcap_storage.cpp, read_metadata (Jazzy+): the last Metadata record named
  `rosbag2`; its `serialized_metadata` is decoded with YAML::Load + convert<BagMetadata>::decode (no
  wrapper), `ROS_DISTRO` is read when present (Iron's reader requires it); channel metadata
  `offered_qos_profiles` is parsed at the record's version, `topic_type_hash` taken as the type hash;
  counts and times come from the MCAP Statistics record, which must exist.

Usage: rosbag2_decode.py BAG_DIR  → prints JSON {"metadata_yaml": {...}, "mcap": {file: {...}}}
"""
import json
import pathlib
import sys

import yaml
from mcap.reader import make_reader

HISTORY = {"system_default", "keep_last", "keep_all", "unknown"}
RELIABILITY = {"system_default", "reliable", "best_effort", "unknown", "best_available"}
DURABILITY = {"system_default", "transient_local", "volatile", "unknown", "best_available"}
LIVELINESS = {"system_default", "automatic", "manual_by_node", "manual_by_topic", "unknown", "best_available"}


class DecodeError(Exception):
    pass


def need(node, key, where):
    if not isinstance(node, dict) or key not in node:
        raise DecodeError(f"{where}: missing key '{key}' (yaml-cpp would throw)")
    return node[key]


def decode_duration(node, where):
    for k in ("sec", "nsec"):
        if not isinstance(need(node, k, where), int):
            raise DecodeError(f"{where}.{k}: not an integer")


def decode_qos_list(profiles, version, where):
    if not isinstance(profiles, list):
        raise DecodeError(f"{where}: expected a sequence of QoS maps")
    for i, p in enumerate(profiles):
        at = f"{where}[{i}]"
        for key, names in (("history", HISTORY), ("reliability", RELIABILITY),
                           ("durability", DURABILITY), ("liveliness", LIVELINESS)):
            value = need(p, key, at)
            if version >= 9:
                if value not in names:
                    raise DecodeError(f"{at}.{key}: '{value}' is not an rmw policy name (v9)")
            elif not isinstance(value, int):
                raise DecodeError(f"{at}.{key}: '{value}' is not an integer policy (v{version})")
        if not isinstance(need(p, "depth", at), int):
            raise DecodeError(f"{at}.depth: not an integer")
        for key in ("deadline", "lifespan", "liveliness_lease_duration"):
            decode_duration(need(p, key, at), f"{at}.{key}")
        if not isinstance(need(p, "avoid_ros_namespace_conventions", at), bool):
            raise DecodeError(f"{at}.avoid_ros_namespace_conventions: not a bool")
    return len(profiles)


def decode_qos_text(text, version, where):
    """to_rclcpp_qos_vector(text, version): a YAML document holding the sequence."""
    if not isinstance(text, str):
        raise DecodeError(f"{where}: expected a string (v{version})")
    if text.strip() == "":
        return 0
    return decode_qos_list(yaml.safe_load(text), version, where)


def decode_bag_metadata(node, where):
    version = need(node, "version", where)
    if not isinstance(version, int) or not 1 <= version <= 9:
        raise DecodeError(f"{where}.version: {version!r}")
    for key in ("storage_identifier", "message_count", "relative_file_paths"):
        need(node, key, where)
    need(need(node, "duration", where), "nanoseconds", f"{where}.duration")
    need(need(node, "starting_time", where), "nanoseconds_since_epoch", f"{where}.starting_time")
    topics = need(node, "topics_with_message_count", where)
    if not isinstance(topics, list):
        raise DecodeError(f"{where}.topics_with_message_count: not a sequence")
    out = {"version": version, "topics": {}}
    for i, t in enumerate(topics):
        at = f"{where}.topics_with_message_count[{i}]"
        md = need(t, "topic_metadata", at)
        name = need(md, "name", f"{at}.topic_metadata")
        need(md, "type", f"{at}.topic_metadata")
        need(md, "serialization_format", f"{at}.topic_metadata")
        qos_count = 0
        if version >= 4:
            qos = need(md, "offered_qos_profiles", f"{at}.topic_metadata")
            if version >= 9:
                qos_count = decode_qos_list(qos, version, f"{at}.offered_qos_profiles")
            else:
                qos_count = decode_qos_text(qos, version, f"{at}.offered_qos_profiles")
        if version >= 7 and not isinstance(need(md, "type_description_hash", f"{at}.topic_metadata"), str):
            raise DecodeError(f"{at}.type_description_hash: not a string")
        out["topics"][name] = {"count": need(t, "message_count", at), "qos_profiles": qos_count,
                               "type_description_hash": md.get("type_description_hash")}
    if version >= 3:
        need(node, "compression_format", where)
        need(node, "compression_mode", where)
    if version >= 5:
        for j, f in enumerate(need(node, "files", where) or []):
            at = f"{where}.files[{j}]"
            for key in ("path", "message_count"):
                need(f, key, at)
            need(need(f, "starting_time", at), "nanoseconds_since_epoch", f"{at}.starting_time")
            need(need(f, "duration", at), "nanoseconds", f"{at}.duration")
    if version >= 6:
        custom = need(node, "custom_data", where)
        if custom is not None and not isinstance(custom, dict):
            raise DecodeError(f"{where}.custom_data: not a map")
    if version >= 8:
        out["ros_distro"] = need(node, "ros_distro", where)
    out["message_count"] = node["message_count"]
    return out


def read_mcap(path):
    with open(path, "rb") as f:
        reader = make_reader(f)
        summary = reader.get_summary()
        if summary is None or summary.statistics is None:
            raise DecodeError(f"{path}: no Statistics record (rosbag2 reads counts from it)")
        records = [m for m in reader.iter_metadata() if m.name == "rosbag2"]
        if not records:
            raise DecodeError(f"{path}: no Metadata record named 'rosbag2'")
        last = records[-1].metadata
        if "serialized_metadata" not in last:
            raise DecodeError(f"{path}: the 'rosbag2' record has no 'serialized_metadata'")
        if "ROS_DISTRO" not in last:
            raise DecodeError(f"{path}: the 'rosbag2' record has no 'ROS_DISTRO' (Iron's reader requires it)")
        node = yaml.safe_load(last["serialized_metadata"])
        if isinstance(node, dict) and "rosbag2_bagfile_information" in node:
            raise DecodeError(f"{path}: serialized_metadata is wrapped; MCAPStorage decodes the bare map")
        decoded = decode_bag_metadata(node, f"{path.name}:serialized_metadata")
        version = decoded["version"]
        channels = {}
        for channel in summary.channels.values():
            at = f"{path.name}:channel {channel.topic}"
            if channel.message_encoding != "cdr":
                raise DecodeError(f"{at}: message_encoding {channel.message_encoding}")
            qos = need(channel.metadata, "offered_qos_profiles", at)
            channels[channel.topic] = {
                "qos_profiles": decode_qos_text(qos, version, f"{at}.offered_qos_profiles"),
                "topic_type_hash": channel.metadata.get("topic_type_hash"),
                "schema_encoding": summary.schemas[channel.schema_id].encoding,
            }
        return {
            "records": len(records),
            "keys": sorted(last.keys()),
            "ros_distro": last["ROS_DISTRO"],
            "metadata": decoded,
            "channels": channels,
            "statistics_messages": summary.statistics.message_count,
            "profile": reader.get_header().profile,
        }


def main(bag):
    bag = pathlib.Path(bag)
    doc = yaml.safe_load((bag / "metadata.yaml").read_text())
    info = need(doc, "rosbag2_bagfile_information", "metadata.yaml")
    result = {"metadata_yaml": decode_bag_metadata(info, "metadata.yaml"), "mcap": {}}
    for path in sorted(bag.glob("*.mcap")):
        result["mcap"][path.name] = read_mcap(path)
    print(json.dumps(result))


if __name__ == "__main__":
    try:
        main(sys.argv[1])
    except DecodeError as e:
        raise SystemExit(f"rosbag2 would fail: {e}")

#!/usr/bin/env python3
"""A user's rclpy node on our own message types (the plantstereo_msgs interface package, built and
installed by scripts/install): subscribes as a plain `create_subscription(..., 10)` does to the plant
traits, the registration check and the evaluation metrics.

  interface_reader.py --traits N --checks N [--timeout S]

Prints {"ready": true} once subscribed, then one JSON line per message: {"topic": ..., "msg": {every
field, nested messages as objects, arrays as lists}}; exits when it has N traits and N checks, or
after S seconds.
"""
import argparse
import json
import time

import rclpy
from plantstereo_msgs.msg import EvalMetrics, PlantTraits, RegistrationCheck

TOPICS = {
    "/plantstereo/traits": PlantTraits,
    "/plantstereo/registered/check": RegistrationCheck,
    "/plantstereo/eval/metrics": EvalMetrics,
}


def plain(value):
    """A message as JSON-ready data, field by field (the .msg names), recursing into nested ones."""
    if hasattr(value, "get_fields_and_field_types"):
        return {name: plain(getattr(value, name)) for name in value.get_fields_and_field_types()}
    if isinstance(value, (list, tuple)) or hasattr(value, "tolist"):
        return [plain(v) for v in (value.tolist() if hasattr(value, "tolist") else value)]
    return value


def main():
    parser = argparse.ArgumentParser()
    parser.add_argument("--traits", type=int, required=True)
    parser.add_argument("--checks", type=int, required=True)
    parser.add_argument("--timeout", type=float, default=120.0)
    a = parser.parse_args()
    rclpy.init()
    node = rclpy.create_node("interface_reader")
    counts = {topic: 0 for topic in TOPICS}

    def on(topic):
        def callback(msg):
            counts[topic] += 1
            print(json.dumps({"topic": topic, "msg": plain(msg)}), flush=True)
        return callback

    for topic, kind in TOPICS.items():
        node.create_subscription(kind, topic, on(topic), 10)
    print(json.dumps({"ready": True}), flush=True)
    deadline = time.time() + a.timeout
    while time.time() < deadline and (counts["/plantstereo/traits"] < a.traits
                                      or counts["/plantstereo/registered/check"] < a.checks):
        rclpy.spin_once(node, timeout_sec=0.1)
    node.destroy_node()
    rclpy.shutdown()


if __name__ == "__main__":
    main()

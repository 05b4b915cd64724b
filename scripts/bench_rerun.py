#!/usr/bin/env python3
"""Recording sizes: the demo chain (simulator → register, stereo dense, cloud, eval, rerun_node) once per
option set of rerun_node, each recording to an .rrd and, at the same time, streaming live (`--connect`)
into the gRPC server of rerun's own CLI (rerun-sdk), whose received TCP bytes are counted at its socket.

- bytes per frame set: the .rrd's size over the ZED frames it holds (`rerun_node inspect`), start-up
  included; per minute at 3 Hz and 15 Hz: that × rate × 60 (what a session at that rate writes);
- live MB/s at 3 Hz: the stream's bytes over the frames it carried, × 3.

  scripts/bench-rerun [--frames N] [--preset hd1080_half] [--json FILE]

Prints one table (markdown). Build first (scripts/build); runs on loopback.
"""
import argparse
import json
import os
import re
import socket
import subprocess
import sys
import tempfile
import time

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
OPTIONS = [
    ("default (JPEG 90, 16-bit PNG, 12 k points)", []),
    ("--exact", ["rerun_exact:=true"]),
    ("JPEG 75", ["rerun_jpeg_quality:=75"]),
    ("10 k points", ["rerun_view_points:=10000"]),
    ("cloud_every 3", ["rerun_cloud_every:=3"]),
    ("image_every 3, cloud_every 3", ["rerun_image_every:=3", "rerun_cloud_every:=3"]),
]


def free_port():
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def received_bytes(port):
    """TCP payload bytes received so far by the listener on `port` over its accepted connections (ss)."""
    out = subprocess.run(["ss", "-tinH", "state", "established", f"( sport = :{port} )"],
                         capture_output=True, text=True).stdout
    return sum(int(m) for m in re.findall(r"bytes_received:(\d+)", out))


def inspect(path):
    out = subprocess.run([os.path.join(ROOT, "target/release/rerun_node"), "inspect", path],
                         capture_output=True, text=True, check=True).stdout
    return json.loads(out)


def run(label, extra, frames, preset, domain):
    with tempfile.TemporaryDirectory(prefix="plantstereo-bench-rerun-") as tmp:
        scene = os.path.join(tmp, "scene.yaml")
        with open(scene, "w") as f:
            f.write(f"seed: 7\nscene: {{plant: tomato}}\nframes: {{count: 10}}\nzed: {{publish: {preset}}}\n")
        port = free_port()
        env = dict(os.environ, NO_COLOR="1", ROS_DOMAIN_ID=str(domain), ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST",
                   RERUN_ANALYTICS="0", XDG_CONFIG_HOME=tmp, XDG_DATA_HOME=tmp, XDG_CACHE_HOME=tmp)
        server = subprocess.Popen([os.path.join(ROOT, ".venv/bin/rerun"), "--serve-grpc", "--port", str(port),
                                   "--server-memory-limit", "64MiB"],
                                  stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, env=env)
        time.sleep(2)
        args = [os.path.join(ROOT, "target/release/launch"), os.path.join(ROOT, "launch_configs/demo.launch.yaml"),
                f"out:={tmp}/out", f"scene:={scene}", f"frames:={frames}", "rate:=2",
                "pace:=/plantstereo/stereo/disparity", f"rerun_connect:=rerun+http://127.0.0.1:{port}/proxy"] + extra
        peak = 0
        proc = subprocess.Popen(args, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, env=env, text=True)
        log = []
        for line in proc.stdout:
            log.append(line)
            peak = max(peak, received_bytes(port))
        proc.wait()
        time.sleep(1)
        live = max(peak, received_bytes(port))
        server.terminate()
        server.wait()
        text = "".join(log)
        if proc.returncode != 0:
            sys.exit(f"{label}: the demo failed:\n{text[-4000:]}")
        rrd = os.path.join(tmp, "out", "demo.rrd")
        size = os.path.getsize(rrd)
        entities = inspect(rrd)
        images = entities.get("/world/zed_left/image", {}).get("rows", 0)
        shown = max(images, 1)
        errors = sum(1 for line in text.splitlines() if " ERROR " in line)
        return {"option": label, "frames": images, "rrd_bytes": size, "bytes_per_frame": size / shown,
                "live_bytes": live, "live_bytes_per_frame": live / shown, "errors": errors}


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--frames", type=int, default=20)
    ap.add_argument("--preset", default="hd1080_half")
    ap.add_argument("--json")
    args = ap.parse_args()
    cpu = next((l.split(":", 1)[1].strip() for l in open("/proc/cpuinfo") if l.startswith("model name")), "?")
    rows = [run(label, extra, args.frames, args.preset, 71) for label, extra in OPTIONS]
    print(f"\n{args.preset}, {args.frames} frame sets per run; {cpu}, {os.cpu_count()} cores, "
          f"{time.strftime('%Y-%m-%d')}\n")
    print("| rerun_node option | per frame set | per minute at 3 Hz | at 15 Hz | live at 3 Hz | ERROR lines |")
    print("|---|---|---|---|---|---|")
    for r in rows:
        mb = r["bytes_per_frame"] / 1e6
        print(f"| {r['option']} | {mb:.2f} MB | {mb * 180:.0f} MB | {mb * 900:.0f} MB | "
              f"{r['live_bytes_per_frame'] * 3 / 1e6:.2f} MB/s | {r['errors']} |")
    if args.json:
        with open(args.json, "w") as f:
            json.dump(rows, f, indent=1)


if __name__ == "__main__":
    main()

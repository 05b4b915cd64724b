#!/usr/bin/env python3
"""Recording sizes: the demo chain (simulator → register, stereo dense, cloud, eval, rerun_node) once per
option set of rerun_node, each recording to an .rrd and, at the same time, serving live (`--serve`) to a
viewer: rerun's own CLI (rerun-sdk) as a late-joining gRPC client (`rerun --save FILE URL`), whose
received TCP bytes are counted at its socket.

- bytes per frame set: the .rrd's size over the frame sets the simulator published (paced by stereo's
  output, so the chain took every one), start-up and layout included; per minute at 3 Hz and 15 Hz:
  that × rate × 60 (what a session at that rate writes);
- live MB/s at 3 Hz: the stream's bytes over the frames it carried, × 3.

  scripts/bench-rerun [--frames N] [--preset hd2k_half] [--json FILE]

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
    ("6 k points", ["rerun_view_points:=6000"]),
    ("cloud_every 3", ["rerun_cloud_every:=3"]),
    ("image_every 3, cloud_every 3", ["rerun_image_every:=3", "rerun_cloud_every:=3"]),
]


def free_port():
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def received_bytes(port):
    """TCP payload bytes received so far over the connections to `port` (ss)."""
    out = subprocess.run(["ss", "-tinH", "state", "established", f"( dport = :{port} )"],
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
        env = dict(os.environ, NO_COLOR="1", ROS_DOMAIN_ID=str(domain), ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST",
                   RERUN_ANALYTICS="0", XDG_CONFIG_HOME=tmp, XDG_DATA_HOME=tmp, XDG_CACHE_HOME=tmp)
        port = 9876  # rerun_node's --serve port (the launch file's)
        args = [os.path.join(ROOT, "target/release/launch"), os.path.join(ROOT, "launch_configs/demo.launch.yaml"),
                f"out:={tmp}/out", f"scene:={scene}", f"frames:={frames}", "rate:=2",
                "pace:=/plantstereo/stereo/disparity", "rerun_serve:=true"] + extra
        peak = 0
        proc = subprocess.Popen(args, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, env=env, text=True)
        time.sleep(3)
        viewer = subprocess.Popen([os.path.join(ROOT, ".venv/bin/rerun"), "--port", str(free_port()), "--save",
                                   os.path.join(tmp, "viewer.rrd"), f"rerun+http://127.0.0.1:{port}/proxy"],
                                  stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, env=env)
        log = []
        for line in proc.stdout:
            log.append(line)
            peak = max(peak, received_bytes(port))
        proc.wait()
        time.sleep(1)
        live = max(peak, received_bytes(port))
        viewer.terminate()
        viewer.wait()
        text = "".join(log)
        if proc.returncode != 0:
            sys.exit(f"{label}: the demo failed:\n{text[-4000:]}")
        rrd = os.path.join(tmp, "out", "demo.rrd")
        size = os.path.getsize(rrd)
        entities = inspect(rrd)
        images = entities.get("/world/zed_left/image", {}).get("rows", 0)
        errors = sum(1 for line in text.splitlines() if " ERROR " in line)
        viewer_bytes = os.path.getsize(os.path.join(tmp, "viewer.rrd")) if os.path.exists(os.path.join(tmp, "viewer.rrd")) else 0
        return {"option": label, "frames": frames, "images_logged": images, "rrd_bytes": size,
                "viewer_rrd_bytes": viewer_bytes,
                "bytes_per_frame": size / frames, "live_bytes": live, "live_bytes_per_frame": live / frames,
                "errors": errors}


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--frames", type=int, default=20)
    ap.add_argument("--preset", default="hd2k_half", help="the simulator's driver preset (the demo's: hd2k_half)")
    ap.add_argument("--json")
    args = ap.parse_args()
    cpu = next((l.split(":", 1)[1].strip() for l in open("/proc/cpuinfo") if l.startswith("model name")), "?")
    rows = [run(label, extra, args.frames, args.preset, 71) for label, extra in OPTIONS]
    print(f"\n{args.preset}, {args.frames} frame sets per run; {cpu}, {os.cpu_count()} cores, "
          f"{time.strftime('%Y-%m-%d')}\n")
    print("| rerun_node option | per frame set | per minute at 3 Hz | at 15 Hz | live at 3 Hz | images logged | ERROR lines |")
    print("|---|---|---|---|---|---|---|")
    for r in rows:
        mb = r["bytes_per_frame"] / 1e6
        print(f"| {r['option']} | {mb:.2f} MB | {mb * 180:.0f} MB | {mb * 900:.0f} MB | "
              f"{r['live_bytes_per_frame'] * 3 / 1e6:.2f} MB/s | {r['images_logged']} of {r['frames']} | {r['errors']} |")
    if args.json:
        with open(args.json, "w") as f:
            json.dump(rows, f, indent=1)


if __name__ == "__main__":
    main()

#!/usr/bin/env python3
"""Chain rate per resolution: the demo chain (simulator → register, stereo dense, cloud, eval, rerun_node
--save) at each of the simulator's driver presets, with `roi:=auto` and `roi:=full`, twice each:

- paced: the simulator waits for stereo's disparity of each frame set before the next (`pace`), at a
  camera rate no chain reaches; its rate over the run's second half (`steady_rate_hz`: after start-up,
  when stereo matches whole frames until register's first window) is the highest rate the chain takes
  every frame at, and every node's CPU over the run (cores) says where the time goes;
- at a camera rate (`--rate`, 2 Hz): what a robot sends. Skipped frames (stereo, register, cloud),
  ERROR lines and failed publishes are counted.

  scripts/bench-chain [--frames N] [--rate HZ] [--presets hd1080_half,hd2k_half,...] [--json FILE]

Prints one table (markdown). Build first (scripts/build); runs on loopback.
"""
import argparse
import json
import os
import re
import subprocess
import sys
import tempfile
import threading
import time

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from soak import NODES, descendants, sample  # noqa: E402  (one /proc reader for both benches)

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
PRESETS = ["hd1080_half", "hd2k_half", "hd2k_native", "paper_crop"]
ANSI = re.compile(r"\x1b\[[0-9;]*m")


def field(log, node, name):
    """The value of `name=` in `node`'s "stopped" line."""
    for line in log.splitlines():
        if line.startswith(f"[{node}]") and " stopped" in line:
            m = re.search(rf"\b{name}=([0-9.]+)", line)
            if m:
                return float(m.group(1))
    return None


def run(preset, roi, frames, rate, pace, domain):
    """One demo run: (log, cpu seconds per node, wall seconds)."""
    with tempfile.TemporaryDirectory(prefix="plantstereo-bench-chain-") as tmp:
        scene = os.path.join(tmp, "scene.yaml")
        with open(scene, "w") as f:
            f.write(f"seed: 7\nscene: {{plant: tomato}}\nframes: {{count: 4}}\nzed: {{publish: {preset}}}\n")
        args = [os.path.join(ROOT, "target/release/launch"), os.path.join(ROOT, "launch_configs/demo.launch.yaml"),
                f"out:={tmp}/out", f"scene:={scene}", f"roi:={roi}", f"frames:={frames}", f"rate:={rate}",
                "rrd_footer:=false"]
        if pace:
            args.append("pace:=/plantstereo/stereo/disparity")
        env = dict(os.environ, NO_COLOR="1", ROS_DOMAIN_ID=str(domain), ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST")
        started = time.time()
        proc = subprocess.Popen(args, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, env=env, text=True)
        cpu = {}
        # Sample every node's cumulative CPU until it exits (the last sample before exit stands).
        out = []
        reader = threading.Thread(target=lambda: out.append(proc.stdout.read()))
        reader.start()
        while proc.poll() is None:
            for pid in descendants(proc.pid):
                s = sample(pid)
                if s and s[0] in NODES:
                    cpu[(s[0], pid)] = s[2]
            time.sleep(0.2)
        reader.join()
        log = ANSI.sub("", out[0] if out else "")
        per_node = {}
        for (name, _), seconds in cpu.items():
            per_node[name] = per_node.get(name, 0.0) + seconds
        return log, per_node, time.time() - started, proc.returncode


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--frames", type=int, default=12)
    ap.add_argument("--rate", type=float, default=2.0)
    ap.add_argument("--presets", default=",".join(PRESETS))
    ap.add_argument("--rois", default="auto,full")
    ap.add_argument("--json", help="write the rows here too")
    a = ap.parse_args()
    rows = []
    domain = 60
    for preset in a.presets.split(","):
        for roi in a.rois.split(","):
            row = {"preset": preset, "roi": roi}
            for mode, pace, rate in [("paced", True, 30.0), ("camera", False, a.rate)]:
                domain += 1
                log, cpu, wall, rc = run(preset, roi, a.frames, rate, pace, domain)
                seconds = field(log, "sim", "seconds") or 0.0
                row[mode] = {
                    "rc": rc,
                    "rate_hz": field(log, "sim", "steady_rate_hz"),
                    "sent": field(log, "sim", "sent"),
                    "skipped": {n: field(log, n, "skipped") for n in ["stereo", "register", "cloud"]},
                    "errors": sum(1 for l in log.splitlines() if " ERROR " in l),
                    "failed_publishes": log.count("cannot publish"),
                    # Cores per node while the simulator published (start-up and rendering included in
                    # the sim's own, so it is left out).
                    "cores": {n: round(cpu.get(n, 0.0) / seconds, 2) if seconds else None
                              for n in ["register", "stereo", "cloud", "eval", "rerun_node"]},
                    "wall_s": round(wall, 1),
                }
                print(json.dumps(row | {"mode": mode}), file=sys.stderr, flush=True)
            rows.append(row)
    print("| preset | roi | paced rate, steady (Hz) | skipped paced (stereo/register/cloud) | cores paced (register · stereo · cloud · eval · rerun) "
          f"| at {a.rate:g} Hz: skipped (stereo/register/cloud) | ERROR lines · failed publishes |")
    print("|---|---|---|---|---|---|---|")
    fmt = lambda v: "–" if v is None else f"{v:g}"
    for r in rows:
        p, c = r["paced"], r["camera"]
        cores = " · ".join(fmt(p["cores"][n]) for n in ["register", "stereo", "cloud", "eval", "rerun_node"])
        skipped = lambda m: "/".join(fmt(m["skipped"][n]) for n in ["stereo", "register", "cloud"])
        print(f"| {r['preset']} | {r['roi']} | {fmt(p['rate_hz'] and round(p['rate_hz'], 2))} | {skipped(p)} | {cores} "
              f"| {skipped(c)} | {p['errors'] + c['errors']} · {p['failed_publishes'] + c['failed_publishes']} |")
    if a.json:
        with open(a.json, "w") as f:
            json.dump(rows, f, indent=1)
    return 0


if __name__ == "__main__":
    sys.exit(main())

#!/usr/bin/env python3
"""Soak benchmark: the demo chain (simulator → register, stereo, cloud, eval, rerun_node --save) at a camera
rate for a while, every node's resident memory and CPU sampled, then a table, the slope after warm-up per
node, a CSV and a PNG plot.

  scripts/soak MINUTES [--rate HZ] [--warmup S] [--every S] [--out DIR] [--max-growth MB]
               [--rotate-mb MB]

With --rotate-mb, rerun_node records into OUT/rerun/ as files that rotate at that size; afterwards each
is checked with `rerun rrd verify` (rerun-sdk) and their ZED frames are added up against the frames the
rerun_node says it logged.

Growth is the least-squares trend after the warm-up (slope × duration). Exits 1 when a node's exceeds
--max-growth MB (when given).
Build first (scripts/build); runs on loopback (ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST).
"""
import argparse
import csv
import json
import os
import signal
import subprocess
import sys
import time

NODES = ["register", "stereo", "cloud", "eval", "rerun_node", "sim"]
ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
PAGE = os.sysconf("SC_PAGE_SIZE")
TICKS = os.sysconf("SC_CLK_TCK")


def descendants(pid):
    """Every process below `pid`, by /proc's parent links."""
    children = {}
    for entry in os.listdir("/proc"):
        if entry.isdigit():
            try:
                with open(f"/proc/{entry}/stat") as f:
                    fields = f.read().rsplit(")", 1)[1].split()
                children.setdefault(int(fields[1]), []).append(int(entry))
            except OSError:
                continue
    out, todo = [], [pid]
    while todo:
        p = todo.pop()
        for c in children.get(p, []):
            out.append(c)
            todo.append(c)
    return out


def sample(pid):
    """(name, rss MB, cpu seconds) of one process, or None when it is gone."""
    try:
        with open(f"/proc/{pid}/stat") as f:
            stat = f.read()
        name = stat[stat.index("(") + 1:stat.rindex(")")]
        fields = stat.rsplit(")", 1)[1].split()
        cpu = (int(fields[11]) + int(fields[12])) / TICKS
        with open(f"/proc/{pid}/statm") as f:
            rss = int(f.read().split()[1]) * PAGE / 1e6
        return name, rss, cpu
    except (OSError, ValueError):
        return None


def slope(points):
    """Least-squares MB per minute of (seconds, MB) points."""
    if len(points) < 2:
        return 0.0
    n = len(points)
    mx = sum(t for t, _ in points) / n
    my = sum(v for _, v in points) / n
    var = sum((t - mx) ** 2 for t, _ in points)
    return 60.0 * sum((t - mx) * (v - my) for t, v in points) / var if var else 0.0


def plot(path, series, duration, warmup):
    try:
        import cv2
        import numpy as np
    except ImportError:
        return False
    w, h, pad = 1000, 520, 60
    img = np.full((h, w, 3), 255, np.uint8)
    top = max((v for s in series.values() for _, v in s), default=1.0) * 1.1
    x = lambda t: int(pad + (w - 2 * pad) * t / max(duration, 1e-9))
    y = lambda v: int(h - pad - (h - 2 * pad) * v / top)
    cv2.line(img, (pad, h - pad), (w - pad, h - pad), (0, 0, 0), 1)
    cv2.line(img, (pad, pad), (pad, h - pad), (0, 0, 0), 1)
    cv2.line(img, (x(warmup), pad), (x(warmup), h - pad), (180, 180, 180), 1)
    colours = [(200, 60, 40), (40, 140, 40), (40, 60, 200), (160, 40, 160), (20, 160, 180), (90, 90, 90)]
    for k, (name, s) in enumerate(sorted(series.items())):
        c = colours[k % len(colours)]
        for (t0, v0), (t1, v1) in zip(s, s[1:]):
            cv2.line(img, (x(t0), y(v0)), (x(t1), y(v1)), c, 2)
        cv2.putText(img, name, (w - pad - 150, pad + 20 * k), cv2.FONT_HERSHEY_SIMPLEX, 0.5, c, 1)
    cv2.putText(img, f"RSS (MB, max {top / 1.1:.0f}) over {duration:.0f} s; warm-up to the grey line", (pad, 30),
                cv2.FONT_HERSHEY_SIMPLEX, 0.55, (0, 0, 0), 1)
    cv2.imwrite(path, img)
    return True


def rotated_files_hold_every_frame(folder, frames):
    """Each rotated file verifies (`rerun rrd verify`) and their ZED frames add up to `frames` (those
    rerun_node logged)."""
    files = sorted(os.path.join(folder, f) for f in os.listdir(folder) if f.endswith(".rrd"))
    rerun = os.path.join(ROOT, ".venv/bin/rerun")
    total, ok = 0, True
    print(f"\n| file | MB | ZED frames | rerun rrd verify |\n|---|---|---|---|")
    for path in files:
        verify = subprocess.run([rerun, "rrd", "verify", path], capture_output=True, text=True,
                                env=dict(os.environ, RERUN_ANALYTICS="0"))
        entities = json.loads(subprocess.run([os.path.join(ROOT, "target/release/rerun_node"), "inspect", path],
                                             capture_output=True, text=True, check=True).stdout)
        n = entities.get("/world/zed_left/image", {}).get("rows", 0)
        total += n
        ok &= verify.returncode == 0
        print(f"| {os.path.basename(path)} | {os.path.getsize(path) / 1e6:.0f} | {n} | "
              f"{'ok' if verify.returncode == 0 else 'FAILED: ' + verify.stderr.strip()[-200:]} |")
    print(f"{len(files)} files, {total} ZED frames; rerun_node logged {frames}")
    return ok and total == frames


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("minutes", type=float)
    ap.add_argument("--rate", type=float, default=3.0, help="ZED frames per second")
    ap.add_argument("--warmup", type=float, default=60.0, help="seconds not counted in the growth")
    ap.add_argument("--every", type=float, default=10.0, help="seconds between samples")
    ap.add_argument("--out", default=os.path.join(ROOT, "out", "soak"))
    ap.add_argument("--max-growth", type=float, default=None, help="MB a node may grow after the warm-up")
    ap.add_argument("--rotate-mb", type=float, default=None, help="record to rotating files of this size")
    args = ap.parse_args()
    os.makedirs(args.out, exist_ok=True)
    frames = max(1, int(args.minutes * 60 * args.rate))
    env = dict(os.environ, ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST", NO_COLOR="1")
    env.setdefault("ROS_DOMAIN_ID", "78")
    log = open(os.path.join(args.out, "soak.log"), "w")
    launcher = subprocess.Popen(
        [os.path.join(ROOT, "target/release/launch"), os.path.join(ROOT, "launch_configs/demo.launch.yaml"),
         f"out:={args.out}", f"frames:={frames}", f"rate:={args.rate}",
         "rrd_footer:=false"]  # hours-long recordings: no manifest held in memory
        + ([f"rerun_save:={os.path.join(args.out, 'rerun')}", f"rerun_max_file_mb:={args.rotate_mb}"]
           if args.rotate_mb else []),
        stdout=log, stderr=subprocess.STDOUT, env=env, cwd=args.out)
    series, cpu_first, cpu_last = {}, {}, {}
    start = time.time()
    try:
        while launcher.poll() is None:
            t = time.time() - start
            for pid in descendants(launcher.pid):
                s = sample(pid)
                if s is None or s[0] not in NODES:
                    continue
                name, rss, cpu = s
                series.setdefault(name, []).append((t, rss))
                cpu_first.setdefault(name, (t, cpu))
                cpu_last[name] = (t, cpu)
            print(f"{t:7.0f} s  " + "  ".join(f"{n} {v[-1][1]:.0f}" for n, v in sorted(series.items())),
                  flush=True)
            time.sleep(args.every)
    except KeyboardInterrupt:
        launcher.send_signal(signal.SIGINT)
    launcher.wait()
    duration = time.time() - start
    with open(os.path.join(args.out, "rss.csv"), "w", newline="") as f:
        out = csv.writer(f)
        out.writerow(["node", "seconds", "rss_mb"])
        for name, s in sorted(series.items()):
            out.writerows([name, f"{t:.1f}", f"{v:.1f}"] for t, v in s)
    cpu_model = next((l.split(":", 1)[1].strip() for l in open("/proc/cpuinfo") if l.startswith("model name")), "?")
    print(f"\nsoak: {duration:.0f} s at {args.rate} Hz ({frames} frame sets), {os.cpu_count()} cores, {cpu_model}")
    print("| node | RSS after warm-up (MB) | RSS at end (MB) | min–max after warm-up (MB) | growth, fitted (MB) | slope (MB/min) | CPU (%) |")
    print("|---|---|---|---|---|---|---|")
    failed, summary = [], {}
    for name, s in sorted(series.items()):
        after = [(t, v) for t, v in s if t >= args.warmup] or s[-1:]
        # The trend over the time after warm-up (allocator pages for megabyte images come and go, so a
        # single sample's difference is noise): slope × duration.
        growth = slope(after) * (after[-1][0] - after[0][0]) / 60.0
        low, high = min(v for _, v in after), max(v for _, v in after)
        (t0, c0), (t1, c1) = cpu_first[name], cpu_last[name]
        cpu = 100.0 * (c1 - c0) / max(t1 - t0, 1e-9)
        summary[name] = {"start_mb": after[0][1], "end_mb": s[-1][1], "growth_mb": growth,
                         "min_mb": low, "max_mb": high,
                         "slope_mb_per_min": slope(after), "cpu_percent": cpu}
        print(f"| {name} | {after[0][1]:.0f} | {s[-1][1]:.0f} | {low:.0f}–{high:.0f} | {growth:+.1f} | {slope(after):+.2f} | {cpu:.0f} |")
        if args.max_growth is not None and name != "sim" and growth > args.max_growth:
            failed.append(f"{name} grew {growth:.1f} MB")
    with open(os.path.join(args.out, "summary.json"), "w") as f:
        json.dump({"seconds": duration, "rate": args.rate, "cpu": cpu_model, "nodes": summary}, f, indent=1)
    if plot(os.path.join(args.out, "rss.png"), series, duration, args.warmup):
        print(f"plot: {os.path.join(args.out, 'rss.png')}")
    if launcher.returncode != 0:
        print(f"the launch failed (exit {launcher.returncode}): see {log.name}", file=sys.stderr)
        return 1
    if args.rotate_mb:
        # The ZED frames rerun_node says it logged ("stopped ... images=N"), against the files'.
        logged = None
        for line in open(log.name, errors="replace"):
            if line.startswith("[rerun_node]") and " stopped" in line and "images=" in line:
                logged = int(line.split("images=")[1].split()[0])
        if logged is None or not rotated_files_hold_every_frame(os.path.join(args.out, "rerun"), logged):
            return 1
    if failed:
        print("growth above --max-growth: " + ", ".join(failed), file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())

"""Opens a page in headless Chromium (Debian's) and keeps screenshots of it, over the DevTools protocol
on a pipe (--remote-debugging-pipe: commands on fd 3, replies on fd 4, NUL-terminated JSON), until the
page shows detail in every region asked for, or the time runs out.

    browser_view.py URL OUT.png [--timeout S] [--region x0,y0,x1,y1 ...] [--min-spread V]

Regions are fractions of the window. Prints one JSON line: the spread (standard deviation of grey levels)
of each region in the last screenshot, the seconds waited and whether every region passed. Exit 0 when
they did, 1 when not, 2 when the browser could not be driven. WebGL runs on SwiftShader (software), so
no GPU is needed.
"""

import argparse
import base64
import json
import os
import shutil
import subprocess
import sys
import time

import cv2
import numpy as np


class Browser:
    def __init__(self, width, height):
        exe = shutil.which("chromium") or shutil.which("chromium-browser")
        if not exe:
            raise FileNotFoundError("no chromium on PATH (Debian: apt-get install chromium)")
        to_chrome_r, self.to_chrome = os.pipe()
        self.from_chrome, from_chrome_w = os.pipe()

        def pipes():
            # Copies first: either end may already sit on fd 3 or 4 (and a no-op dup2 would leave it
            # close-on-exec).
            read_end, write_end = os.dup(to_chrome_r), os.dup(from_chrome_w)
            os.dup2(read_end, 3)
            os.dup2(write_end, 4)
            os.set_inheritable(3, True)
            os.set_inheritable(4, True)

        self.profile = f"/tmp/plantstereo-chromium-{os.getpid()}"
        self.proc = subprocess.Popen(
            [
                exe,
                "--headless",
                "--no-sandbox",
                "--disable-dev-shm-usage",
                "--disable-gpu-sandbox",
                "--enable-unsafe-swiftshader",
                "--use-angle=swiftshader",
                "--no-first-run",
                "--no-default-browser-check",
                f"--user-data-dir={self.profile}",
                f"--window-size={width},{height}",
                "--remote-debugging-pipe",
                "about:blank",
            ],
            preexec_fn=pipes,
            close_fds=False,
            stdout=subprocess.DEVNULL,
            stderr=None if os.environ.get("BROWSER_VIEW_DEBUG") else subprocess.DEVNULL,
        )
        os.close(to_chrome_r)
        os.close(from_chrome_w)
        self.next_id = 0
        self.buffer = b""

    def call(self, method, params=None, session=None, timeout=60):
        self.next_id += 1
        msg = {"id": self.next_id, "method": method, "params": params or {}}
        if session:
            msg["sessionId"] = session
        os.write(self.to_chrome, json.dumps(msg).encode() + b"\0")
        deadline = time.time() + timeout
        while time.time() < deadline:
            while b"\0" in self.buffer:
                raw, self.buffer = self.buffer.split(b"\0", 1)
                reply = json.loads(raw)
                if reply.get("id") == self.next_id:
                    if "error" in reply:
                        raise RuntimeError(f"{method}: {reply['error']}")
                    return reply.get("result", {})
            chunk = os.read(self.from_chrome, 1 << 20)
            if not chunk:
                raise RuntimeError(f"{method}: the browser closed its pipe")
            self.buffer += chunk
        raise TimeoutError(method)

    def close(self):
        try:
            self.call("Browser.close", timeout=5)
        except Exception:
            pass
        try:
            self.proc.wait(timeout=10)
        except subprocess.TimeoutExpired:
            self.proc.kill()
        shutil.rmtree(self.profile, ignore_errors=True)


def spreads(png, regions):
    grey = cv2.imdecode(np.frombuffer(png, np.uint8), cv2.IMREAD_GRAYSCALE)
    h, w = grey.shape
    out = []
    for x0, y0, x1, y1 in regions:
        part = grey[int(y0 * h) : int(y1 * h), int(x0 * w) : int(x1 * w)].astype(np.float64)
        out.append(float(part.std()) if part.size else 0.0)
    return out


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("url")
    ap.add_argument("out")
    ap.add_argument("--timeout", type=float, default=240)
    ap.add_argument("--region", action="append", default=[])
    ap.add_argument("--min-spread", type=float, default=8.0)
    ap.add_argument("--size", default="1600x1000")
    args = ap.parse_args()
    regions = [tuple(float(v) for v in r.split(",")) for r in args.region] or [(0.0, 0.1, 1.0, 0.9)]
    width, height = (int(v) for v in args.size.split("x"))
    started = time.time()
    try:
        browser = Browser(width, height)
        target = browser.call("Target.createTarget", {"url": "about:blank"})["targetId"]
        session = browser.call("Target.attachToTarget", {"targetId": target, "flatten": True})["sessionId"]
        browser.call("Page.enable", session=session)
        browser.call("Page.navigate", {"url": args.url}, session=session)
    except Exception as e:  # noqa: BLE001 - any failure to drive the browser is reported the same way
        print(json.dumps({"error": f"cannot drive chromium: {e}"}))
        sys.exit(2)
    passed, last = False, []
    try:
        while time.time() - started < args.timeout:
            time.sleep(3)
            shot = base64.b64decode(browser.call("Page.captureScreenshot", {"format": "png"}, session=session)["data"])
            with open(args.out, "wb") as f:
                f.write(shot)
            last = spreads(shot, regions)
            if all(s >= args.min_spread for s in last):
                # Once more after the views settle (textures, point sizes), and keep that one.
                time.sleep(5)
                shot = base64.b64decode(
                    browser.call("Page.captureScreenshot", {"format": "png"}, session=session)["data"]
                )
                with open(args.out, "wb") as f:
                    f.write(shot)
                last = spreads(shot, regions)
                passed = all(s >= args.min_spread for s in last)
                break
    finally:
        browser.close()
    print(json.dumps({"spreads": last, "seconds": round(time.time() - started, 1), "passed": passed}))
    sys.exit(0 if passed else 1)


if __name__ == "__main__":
    main()

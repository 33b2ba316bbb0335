"""The demo's speed as a user feels it: click Generate on the 12 s, 4-row example timeline, wait
until both 3D viewers have fetched their GLB (and the stick-figure videos, which come after).

    python benchmarks/demo_speed.py [--repeats 5] [--checkpoint DIR]

Serves the app on 127.0.0.1 and drives it with headless Chromium (Debian's /usr/bin/chromium,
through Playwright), as the browser test does. Each click uses a new seed, so nothing is cached
between clicks, and the next click waits until the previous one's mp4 downloads are made. Writes benchmarks/results/demo_speed.json.
"""
from __future__ import annotations

import argparse
import json
import os
import socket
import statistics
import sys
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent
CHROMIUM = os.environ.get("EMS_CHROMIUM", "/usr/bin/chromium")
ARGS = ["--no-sandbox", "--use-angle=swiftshader", "--enable-unsafe-swiftshader", "--ignore-gpu-blocklist",
        "--disable-background-networking", "--disable-component-update", "--disable-sync", "--no-first-run"]


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--checkpoint")
    args = ap.parse_args(argv)
    from playwright.sync_api import sync_playwright

    from ems.demo import build_app, launch

    t = time.perf_counter()
    app = build_app(checkpoint=args.checkpoint)
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    launch(app, port=port, prevent_thread_lock=True, quiet=True)
    app.ems_model.get()  # served, then the checkpoint loaded and warmed up behind the page
    startup = time.perf_counter() - t
    url = f"http://127.0.0.1:{port}/"
    runs = []
    with sync_playwright() as p:
        browser = p.chromium.launch(executable_path=CHROMIUM, headless=True, args=ARGS)
        page = browser.new_page(viewport={"width": 1400, "height": 1800})
        fetched = []
        page.on("response", lambda r: fetched.append((time.perf_counter(), r.url)) if r.ok else None)
        page.goto(url)
        page.wait_for_selector("#generate")
        page.wait_for_timeout(1000)
        for k in range(args.repeats + 1):  # the first click warms the page up and is not counted
            page.fill("#seed input", str(100 + k))
            page.wait_for_timeout(300)
            fetched.clear()
            t0 = time.perf_counter()
            page.click("#generate")
            both = videos = None
            while time.perf_counter() - t0 < 120:
                names = {u.rsplit("/", 1)[-1]: ts for ts, u in fetched}
                if both is None and {"factorized.glb", "full.glb"} <= names.keys():
                    both = max(names["factorized.glb"], names["full.glb"]) - t0
                if "both.mp4" in names:
                    videos = names["both.mp4"] - t0
                if both is not None and videos is not None:
                    break
                page.wait_for_timeout(20)
            page.wait_for_function("() => document.querySelector('#full-files')?.innerText.replace(/\\s/g, '')"
                                   ".includes('full.mp4')", timeout=120_000)  # every step of this click is done
            message = page.inner_text("#message")
            if k:
                runs.append({"seed": 100 + k, "both_3d_seconds": both, "videos_seconds": videos,
                             "server": message.split(" on this machine")[0].replace("Generated in", "").strip("* ")})
            print(f"click {k}: both 3D results {both:.2f} s, videos {videos or float('nan'):.2f} s", flush=True)
            page.wait_for_timeout(500)
        browser.close()
    app.close()
    ok = [r["both_3d_seconds"] for r in runs if r["both_3d_seconds"] is not None]
    result = {"benchmark": "demo_speed", "timeline": "the 12 s, 4-row example (paper figure 1)",
              "machine": f"{os.cpu_count()} CPU cores", "startup_seconds": round(startup, 2),
              "median_both_3d_seconds": round(statistics.median(ok), 3) if ok else None,
              "median_videos_seconds": round(statistics.median([r["videos_seconds"] for r in runs
                                                                if r["videos_seconds"]]), 3),
              "goal_seconds": 3.0, "runs": runs}
    out = HERE / "results" / "demo_speed.json"
    from ems.io import atomic_write_bytes

    atomic_write_bytes(out, json.dumps(result, indent=2).encode())
    print(json.dumps({k: v for k, v in result.items() if k != "runs"}))
    return 0


if __name__ == "__main__":
    sys.exit(main())

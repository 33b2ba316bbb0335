"""The demo from a cold start, as a user meets it: ``ems demo`` run again and again, the time from
the command to a served page, and the first click after start-up against a later one.

    python benchmarks/demo_start.py [--starts 20] [--checkpoint DIR]

Each start is the real command (``ems demo --port P``, a fresh process). As soon as the page
answers ("served"), headless Chromium (Debian's /usr/bin/chromium through Playwright, as the
browser test) opens it. The page opens on the default example, made while the model loads behind
the served page; "page complete" is when the browser has both of its GLBs and the 3D viewer has
fetched the last of its code, shaders and textures (the last fetch before five quiet seconds: the
viewer can work for over a second between fetches, and a click then waits for it). Then the first
click on Generate (a new seed); the time to both 3D results is until both new GLBs are fetched. A second click (another seed) is the "later" one. A start fails if the
process exits, or the page is not served within a minute. Goals: 0 failures, served within 10 s,
the first click's 3D results within 1.5 s, like the later ones. The machine's own speed that day,
measured in the same run: a cold ``python -c "import torch"`` before every start, and each served
time as a ratio to it (the page itself needs no PyTorch). Writes
``benchmarks/results/demo_start.json``.
"""
from __future__ import annotations

import argparse
import json
import os
import shutil
import socket
import statistics
import subprocess
import sys
import time
import urllib.request
from pathlib import Path

HERE = Path(__file__).resolve().parent
CHROMIUM = os.environ.get("EMS_CHROMIUM", "/usr/bin/chromium")
ARGS = ["--no-sandbox", "--use-angle=swiftshader", "--enable-unsafe-swiftshader", "--ignore-gpu-blocklist",
        "--disable-background-networking", "--disable-component-update", "--disable-sync", "--no-first-run"]


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def click(page, fetched, seed: int) -> float | None:
    """Seconds from a click on Generate to both GLBs fetched (None: not within 60 s)."""
    page.fill("#seed input", str(seed))
    page.wait_for_timeout(200)
    fetched.clear()
    t0 = time.perf_counter()
    page.click("#generate")
    while time.perf_counter() - t0 < 60:
        names = {u.rsplit("/", 1)[-1]: ts for ts, u in fetched}
        if {"factorized.glb", "full.glb"} <= names.keys():
            return max(names["factorized.glb"], names["full.glb"]) - t0
        page.wait_for_timeout(20)
    return None


def one_start(p, ems: str, checkpoint, k: int) -> dict:
    port = free_port()
    cmd = [ems, "demo", "--port", str(port)] + (["--checkpoint", checkpoint] if checkpoint else [])
    t0 = time.perf_counter()
    proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    opener = urllib.request.build_opener(urllib.request.ProxyHandler({}))
    served = None
    try:
        while time.perf_counter() - t0 < 60 and proc.poll() is None:
            try:
                with opener.open(f"http://127.0.0.1:{port}/", timeout=5) as r:
                    if r.status == 200:
                        served = time.perf_counter() - t0
                        break
            except OSError:
                time.sleep(0.1)
        if served is None:
            proc.terminate()
            out = proc.communicate(timeout=30)[0]
            return {"start": k, "ok": False, "served_seconds": None, "output": out[-2000:]}
        browser = p.chromium.launch(executable_path=CHROMIUM, headless=True, args=ARGS)
        page = browser.new_page(viewport={"width": 1400, "height": 1800})
        fetched = []
        page.on("response", lambda r: fetched.append((time.perf_counter(), r.url)) if r.ok else None)
        page.goto(f"http://127.0.0.1:{port}/")
        page.wait_for_selector("#generate")
        complete = None
        while time.perf_counter() - t0 < 120 and complete is None:
            example = [ts for ts, u in fetched if "/example-" in u and u.endswith(".glb")]
            # both bodies fetched and the 3D viewer done loading (its code, shaders and textures:
            # nothing more fetched for five seconds)
            if len(example) >= 2 and time.perf_counter() - fetched[-1][0] > 5.0:
                complete = fetched[-1][0] - t0
            page.wait_for_timeout(20)
        first = click(page, fetched, 1000 + k)
        page.wait_for_function("() => document.querySelector('#full-files')?.innerText.replace(/\\s/g, '')"
                               ".includes('full.mp4')", timeout=120_000)  # that click's videos are done too
        first_server = page.inner_text("#message").split(" on this machine")[0].replace("Generated in", "").strip("* ")
        later = click(page, fetched, 2000 + k)
        page.wait_for_function("() => document.querySelector('#full-files')?.innerText.replace(/\\s/g, '')"
                               ".includes('full.mp4')", timeout=120_000)
        later_server = page.inner_text("#message").split(" on this machine")[0].replace("Generated in", "").strip("* ")
        browser.close()
        return {"start": k, "ok": first is not None and later is not None and complete is not None,
                "served_seconds": round(served, 2), "page_complete_seconds": complete and round(complete, 2),
                "first_click_3d_seconds": first and round(first, 3), "later_click_3d_seconds": later and round(later, 3),
                "first_click_server": first_server, "later_click_server": later_server}
    finally:
        if proc.poll() is None:
            proc.terminate()
            try:
                proc.wait(30)
            except subprocess.TimeoutExpired:
                proc.kill()


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--starts", type=int, default=20)
    ap.add_argument("--checkpoint")
    args = ap.parse_args(argv)
    from playwright.sync_api import sync_playwright

    ems = shutil.which("ems") or str(Path(sys.executable).with_name("ems"))
    runs = []
    with sync_playwright() as p:
        for k in range(args.starts):
            t = time.perf_counter()  # the baseline: this machine's cold import of PyTorch, now
            subprocess.run([sys.executable, "-c", "import torch"], check=True)
            torch_s = time.perf_counter() - t
            r = one_start(p, ems, args.checkpoint, k) | {"import_torch_seconds": round(torch_s, 2)}
            runs.append(r)
            print(json.dumps(r), flush=True)
    ok = [r for r in runs if r["ok"]]
    med = lambda key: round(statistics.median(r[key] for r in ok), 3) if ok else None
    result = {"benchmark": "demo_start", "machine": f"{os.cpu_count()} CPU cores", "starts": len(runs),
              "failures": len(runs) - len(ok), "median_served_seconds": med("served_seconds"),
              "max_served_seconds": max((r["served_seconds"] for r in ok), default=None),
              "median_page_complete_seconds": med("page_complete_seconds"),
              "max_page_complete_seconds": max((r["page_complete_seconds"] for r in ok), default=None),
              "median_first_click_3d_seconds": med("first_click_3d_seconds"),
              "max_first_click_3d_seconds": max((r["first_click_3d_seconds"] for r in ok), default=None),
              "median_later_click_3d_seconds": med("later_click_3d_seconds"),
              "max_later_click_3d_seconds": max((r["later_click_3d_seconds"] for r in ok), default=None),
              "median_import_torch_seconds": round(statistics.median(r["import_torch_seconds"] for r in runs), 2),
              "median_served_over_import_torch": round(statistics.median(
                  r["served_seconds"] / r["import_torch_seconds"] for r in ok), 2) if ok else None,
              "goals": {"failures": 0, "served_seconds": 10.0, "click_3d_seconds": 1.5}, "runs": runs}
    from ems.io import atomic_write_bytes

    atomic_write_bytes(HERE / "results" / "demo_start.json", json.dumps(result, indent=2).encode())
    print(json.dumps({k: v for k, v in result.items() if k != "runs"}))
    return 0 if not result["failures"] else 1


if __name__ == "__main__":
    sys.exit(main())

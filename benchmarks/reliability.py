"""The reliability suite as one run: bad input everywhere, the demo's API under 20 users, and
memory over many generations.

    python benchmarks/reliability.py [--users 20] [--requests 5] [--generations 500] \
        [--demo-generations 200] [--checkpoint DIR]

1. **Bad input** (CLI, Python API, files): ``tests/test_reliability.py`` run by pytest; every case
   must get one clear message, a non-zero exit, no traceback and no file left (the count of cases
   and of failures is reported).
2. **Memory, in one process**: ``--generations`` generations of the example timelines with new
   seeds; resident memory after the first 10 (the warm process) and at the end.
3. **The demo's API**: the real ``ems demo`` in a fresh process, with its own temporary folder
   (``TMPDIR``) and Gradio cache (``GRADIO_TEMP_DIR``) so that its files can be counted.
   ``--users`` concurrent ``gradio_client`` users making ``--requests`` requests each; every answer
   is checked (two GLBs that parse, the texts asked for); p50 / p95 / max latency. Then bad
   timelines through the API (each must be refused with its message, and the server keep serving),
   then ``--demo-generations`` more requests: the server's resident memory growth and its files
   on disk (bounded: ``ems.demo.results.KEEP_RESULTS`` click folders at most).

Goals (issue 13): 0 errors, every request answered, memory growth <= 50 MB in both, the demo's
files bounded. Writes ``benchmarks/results/reliability.json``.
"""
from __future__ import annotations

import argparse
import json
import os
import random
import shutil
import socket
import subprocess
import sys
import tempfile
import threading
import time
import urllib.request
from pathlib import Path

HERE = Path(__file__).resolve().parent
REPO = HERE.parent
GOAL_MB = 50.0

def rss_mb(pid: int | str = "self") -> float:
    """Resident memory of a process, in MB (Linux /proc)."""
    for line in Path(f"/proc/{pid}/status").read_text().splitlines():
        if line.startswith("VmRSS:"):
            return int(line.split()[1]) / 1024
    raise RuntimeError("no VmRSS")


def disk(folder: Path) -> dict:
    files = [p for p in folder.rglob("*") if p.is_file()] if folder.is_dir() else []
    return {"files": len(files), "mb": round(sum(p.stat().st_size for p in files) / 2**20, 1),
            "click_folders": sum(1 for p in (folder / "ems-demo").glob("*") if len(p.name) == 32)
            if (folder / "ems-demo").is_dir() else 0}


def timelines(rng: random.Random) -> tuple[str, list[str]]:
    """One of the demo's example timelines (JSON) and the texts the model will read."""
    from ems.demo.timeline import EXAMPLES, Row, check_rows, timeline_json

    rows = [Row(*r) for r in rng.choice(list(EXAMPLES.values()))]
    return timeline_json(rows), [t for t, _ in check_rows(rows)]


def bad_inputs() -> dict:
    """tests/test_reliability.py through pytest: how many cases, how many failed."""
    with tempfile.TemporaryDirectory() as tmp:
        report = Path(tmp) / "report.xml"
        t = time.perf_counter()
        subprocess.run([sys.executable, "-m", "pytest", "-q", "-p", "no:cacheprovider", str(REPO / "tests" / "test_reliability.py"),
                        f"--junitxml={report}"], cwd=REPO, capture_output=True, text=True)
        import xml.etree.ElementTree as ET

        suite = ET.parse(report).getroot().find("testsuite")
        cases = suite.findall("testcase")
        failed = [c.get("name") for c in cases if c.find("failure") is not None or c.find("error") is not None]
        return {"cases": len(cases), "failed": failed, "skipped": sum(c.find("skipped") is not None for c in cases),
                "seconds": round(time.perf_counter() - t, 1)}


def library_memory(n: int, checkpoint) -> dict:
    """RSS over ``n`` generations in this process."""
    from ems import MotionModel

    model = MotionModel.from_pretrained(checkpoint)
    rng = random.Random(0)
    from ems.demo.timeline import EXAMPLES, Row, check_rows

    examples = [check_rows([Row(*r) for r in rows]) for rows in EXAMPLES.values()]
    curve, t = [], time.perf_counter()
    for k in range(n):
        model.generate(rng.choice(examples), seed=k)
        if k == 9 or (k + 1) % 50 == 0:
            curve.append([k + 1, round(rss_mb(), 1)])
    warm = curve[0][1]
    return {"generations": n, "rss_after_10_mb": warm, "rss_end_mb": curve[-1][1],
            "growth_mb": round(curve[-1][1] - warm, 1), "curve": curve, "seconds": round(time.perf_counter() - t, 1)}


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def start_demo(tmp: Path, checkpoint, extra: tuple[str, ...] = ()) -> tuple[subprocess.Popen, str]:
    """A fresh ``ems demo`` (with ``extra`` arguments) using ``tmp``; its process and URL once it serves."""
    ems = shutil.which("ems") or str(Path(sys.executable).with_name("ems"))
    port = free_port()
    env = os.environ | {"TMPDIR": str(tmp), "GRADIO_TEMP_DIR": str(tmp / "gradio")}
    cmd = [ems, "demo", "--port", str(port), *extra] + (["--checkpoint", str(checkpoint)] if checkpoint else [])
    proc = subprocess.Popen(cmd, env=env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    url = f"http://127.0.0.1:{port}/"
    opener = urllib.request.build_opener(urllib.request.ProxyHandler({}))
    deadline = time.time() + 120
    while time.time() < deadline and proc.poll() is None:
        try:
            with opener.open(url, timeout=5):
                return proc, url
        except OSError:
            time.sleep(0.2)
    proc.kill()
    raise SystemExit(f"the demo did not start: {proc.communicate()[0][-2000:]}")


def request(client, timeline: str, seed: int, texts: list[str]) -> dict:
    """One API request; raises unless both GLBs parse and the texts are the ones asked for; its
    answer's numbers (``seconds``: the server's own time in the model and the files)."""
    from ems.views.glb import read_glb

    fact, full, info = client.predict(timeline, seed, False, api_name="/generate_timeline")
    for path in (fact, full):
        gltf, blob = read_glb(Path(path).read_bytes())
        if not (gltf.get("animations") and blob):
            raise AssertionError(f"{path} is not an animated GLB")
    if info["texts"] != texts:
        raise AssertionError(f"asked for {texts}, got {info['texts']}")
    return info


def concurrent_users(url: str, users: int, requests: int, tmp: Path, timeline_of=timelines) -> dict:
    """``users`` threads, each its own client making ``requests`` requests of ``timeline_of(rng)``
    (JSON, the texts the model reads) at once; every answer checked; latency quantiles."""
    from gradio_client import Client

    latencies, served, errors, lock = [], [], [], threading.Lock()

    def user(u: int) -> None:
        rng = random.Random(u)
        try:
            client = Client(url, verbose=False, download_files=str(tmp / f"user{u}"))
        except Exception as e:
            with lock:
                errors.extend([f"user {u}: client: {type(e).__name__}: {e}"] * requests)
            return
        for k in range(requests):
            timeline, texts = timeline_of(rng)
            t = time.perf_counter()
            try:
                info = request(client, timeline, 1000 * u + k, texts)
                with lock:
                    latencies.append(time.perf_counter() - t)
                    served.append(sum(info["seconds"].values()))
            except Exception as e:
                with lock:
                    errors.append(f"user {u} request {k}: {type(e).__name__}: {str(e)[:200]}")

    t = time.perf_counter()
    threads = [threading.Thread(target=user, args=(u,)) for u in range(users)]
    for th in threads:
        th.start()
    for th in threads:
        th.join()
    lat = sorted(latencies)
    q = (lambda p: round(lat[min(len(lat) - 1, int(p * len(lat)))], 2)) if lat else (lambda p: None)
    return {"users": users, "requests_each": requests, "answered": len(lat), "errors": errors,
            "p50_seconds": q(0.5), "p95_seconds": q(0.95), "max_seconds": lat and round(lat[-1], 2),
            "server_seconds_p50": served and round(sorted(served)[len(served) // 2], 3),
            "wall_seconds": round(time.perf_counter() - t, 1)}


def api_bad_inputs(url: str, tmp: Path) -> dict:
    """The bad timelines of ``tests/test_reliability.py`` through the API of the running demo."""
    from gradio_client import Client

    sys.path.insert(0, str(REPO))
    from tests.test_reliability import DEMO_API_TIMELINES as BAD_TIMELINES

    client = Client(url, verbose=False, download_files=str(tmp / "bad"))
    refused, accepted = {}, []
    for name, timeline in BAD_TIMELINES.items():
        try:
            client.predict(timeline, 0, False, api_name="/generate_timeline")
            accepted.append(name)
        except Exception as e:
            refused[name] = str(e).strip().splitlines()[-1][:160] if str(e).strip() else type(e).__name__
    timeline, texts = timelines(random.Random(1))
    request(client, timeline, 7, texts)  # still serving
    unclear = [k for k, v in refused.items() if len(v) < 15 or "Traceback" in v]
    return {"cases": len(BAD_TIMELINES), "accepted": accepted, "unclear": unclear, "messages": refused,
            "serves_after": True}


def demo_memory(url: str, pid: int, n: int, tmp: Path) -> dict:
    from gradio_client import Client

    client = Client(url, verbose=False, download_files=str(tmp / "memory"))
    rng = random.Random(2)
    curve, t = [], time.perf_counter()
    for k in range(n):
        timeline, texts = timelines(rng)
        request(client, timeline, 50_000 + k, texts)
        if k == min(9, n - 1) or (k + 1) % 50 == 0 or k == n - 1:
            curve.append([k + 1, round(rss_mb(pid), 1)])
        shutil.rmtree(tmp / "memory", ignore_errors=True)  # the client's copies, not the server's
    return {"generations": n, "rss_after_10_mb": curve[0][1], "rss_end_mb": curve[-1][1],
            "growth_mb": round(curve[-1][1] - curve[0][1], 1), "curve": curve,
            "seconds": round(time.perf_counter() - t, 1)}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--users", type=int, default=20)
    ap.add_argument("--requests", type=int, default=5)
    ap.add_argument("--generations", type=int, default=500)
    ap.add_argument("--demo-generations", type=int, default=200)
    ap.add_argument("--checkpoint")
    ap.add_argument("--skip-bad-inputs", action="store_true", help="leave out part 1 (the pytest run)")
    args = ap.parse_args(argv)
    result = {"benchmark": "reliability", "machine": f"{os.cpu_count()} CPU cores", "goal_growth_mb": GOAL_MB}
    if not args.skip_bad_inputs:
        result["bad_inputs"] = bad_inputs()
        print("bad inputs:", json.dumps(result["bad_inputs"]), flush=True)
    result["library_memory"] = library_memory(args.generations, args.checkpoint)
    print("library memory:", json.dumps(result["library_memory"]), flush=True)
    with tempfile.TemporaryDirectory() as t:
        tmp = Path(t)
        proc, url = start_demo(tmp, args.checkpoint)
        try:
            result["demo_rss_at_start_mb"] = round(rss_mb(proc.pid), 1)
            result["concurrent"] = concurrent_users(url, args.users, args.requests, tmp / "clients")
            result["concurrent"]["server_rss_after_mb"] = round(rss_mb(proc.pid), 1)
            print("concurrent:", json.dumps(result["concurrent"]), flush=True)
            result["api_bad_inputs"] = api_bad_inputs(url, tmp / "clients")
            print("API bad inputs:", json.dumps(result["api_bad_inputs"]), flush=True)
            result["demo_memory"] = demo_memory(url, proc.pid, args.demo_generations, tmp / "clients")
            shutil.rmtree(tmp / "clients", ignore_errors=True)
            from ems.demo.results import KEEP_RESULTS

            result["demo_files"] = disk(tmp) | {"bound_click_folders": KEEP_RESULTS}
            print("demo memory:", json.dumps(result["demo_memory"]), "files:", json.dumps(result["demo_files"]), flush=True)
        finally:
            proc.terminate()
            try:
                proc.wait(30)
            except subprocess.TimeoutExpired:
                proc.kill()
    c, b = result["concurrent"], result["api_bad_inputs"]
    result["goals_met"] = {
        "bad_inputs": not args.skip_bad_inputs and not result["bad_inputs"]["failed"],
        "concurrent_no_errors": not c["errors"] and c["answered"] == args.users * args.requests,
        "api_bad_inputs_refused": not b["accepted"] and not b["unclear"],
        "library_memory": result["library_memory"]["growth_mb"] <= GOAL_MB,
        "demo_memory": result["demo_memory"]["growth_mb"] <= GOAL_MB,
        "demo_files_bounded": result["demo_files"]["click_folders"] <= KEEP_RESULTS}
    from ems.io import atomic_write_bytes

    atomic_write_bytes(HERE / "results" / "reliability.json", json.dumps(result, indent=2).encode())
    print(json.dumps(result["goals_met"]))
    return 0 if all(result["goals_met"].values()) else 1


if __name__ == "__main__":
    sys.exit(main())

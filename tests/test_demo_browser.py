"""The demo served for real: its API through gradio_client, and the page in headless Chromium
(Debian's /usr/bin/chromium driven by Playwright; no browser download). The browser test saves
screenshots to test-artifacts/ at the repository root."""
import contextlib
import json
import os
import shutil
import socket
import threading
import time
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("gradio", reason="the demo needs Gradio: pip install -e '.[demo]'")

from ems.demo import build_app, launch  # noqa: E402
from ems.demo.timeline import EXAMPLES, Row, timeline_json  # noqa: E402
from ems.views.glb import read_glb  # noqa: E402

ARTIFACTS = Path(__file__).resolve().parents[1] / "test-artifacts"
CHROMIUM = os.environ.get("EMS_CHROMIUM", "/usr/bin/chromium")
CHROMIUM_ARGS = ["--no-sandbox", "--use-angle=swiftshader", "--enable-unsafe-swiftshader", "--ignore-gpu-blocklist",
                 "--disable-background-networking", "--disable-component-update", "--disable-sync",
                 "--no-first-run", "--disable-quic"]


needs_chromium = pytest.mark.skipif(not shutil.which(CHROMIUM), reason=f"no Chromium at {CHROMIUM}: apt-get install "
                                    "chromium (or set EMS_CHROMIUM); Playwright's own browser download does not work "
                                    "offline")


@contextlib.contextmanager
def opened_page(served: str, width: int, height: int):
    """Headless Chromium on the served demo in a ``width`` x ``height`` window, once the page
    shows its default example (screenshots go to ARTIFACTS)."""
    playwright = pytest.importorskip("playwright.sync_api",
                                     reason="the browser test drives Chromium with Playwright: pip install -e '.[dev]'")
    ARTIFACTS.mkdir(exist_ok=True)
    with playwright.sync_playwright() as p:
        browser = p.chromium.launch(executable_path=CHROMIUM, headless=True, args=CHROMIUM_ARGS)
        try:
            page = browser.new_page(viewport={"width": width, "height": height})
            page.goto(served)
            page.wait_for_function("() => document.querySelector('#message')?.innerText.includes('default example')",
                                   timeout=120_000)
            yield page
        finally:
            browser.close()


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


@pytest.fixture(scope="module")
def served(shipped_model):
    app = build_app(shipped_model)
    port = _free_port()
    launch(app, port=port, prevent_thread_lock=True, quiet=True)
    yield f"http://127.0.0.1:{port}/"
    app.close()


def _connects(host: str, port: int) -> bool:
    try:
        with socket.create_connection((host, port), timeout=5):
            return True
    except OSError:
        return False


def test_the_app_binds_to_localhost_by_default(served):
    """``launch`` without a host serves this machine only: the page answers on 127.0.0.1, and
    the port is shut on every other address (on Linux the whole of 127.0.0.0/8 reaches a socket
    bound to all interfaces, so 127.0.0.2 shows whether the server listens beyond 127.0.0.1)."""
    import urllib.parse
    import urllib.request

    port = urllib.parse.urlsplit(served).port
    opener = urllib.request.build_opener(urllib.request.ProxyHandler({}))
    with opener.open(served, timeout=60) as r:
        assert r.status == 200 and b"gradio" in r.read().lower()
    with socket.socket() as everywhere:  # the probe can tell: a socket on all interfaces answers there
        everywhere.bind(("0.0.0.0", 0))
        everywhere.listen()
        assert _connects("127.0.0.2", everywhere.getsockname()[1]), "127.0.0.2 does not reach this machine"
    assert not _connects("127.0.0.2", port), f"the demo on port {port} answers beyond 127.0.0.1"


def test_gradio_client_generates_a_timeline(served, tmp_path):
    from gradio_client import Client

    client = Client(served, verbose=False, download_files=str(tmp_path))
    rows = [Row(*r) for r in EXAMPLES[next(iter(EXAMPLES))]]
    fact, full, info = client.predict(timeline_json(rows), 0, True, api_name="/generate_timeline")
    for path in (fact, full):
        gltf, blob = read_glb(Path(path).read_bytes())
        assert gltf["skins"] and gltf["animations"][0]["channels"] and blob
    assert info["texts"][1] == "waves with the left hand" and info["durations"] == [3.0, 3.0, 2.0, 4.0]
    assert [s[0] for s in info["segments"]] == info["texts"]
    with pytest.raises(Exception, match="duration must be a positive"):
        client.predict(json.dumps({"texts": ["walks"], "durations": [-1]}), 0, True, api_name="/generate_timeline")


def test_the_api_refuses_bad_timelines_with_their_message(served, tmp_path):
    from gradio_client import Client

    from tests.test_reliability import DEMO_API_TIMELINES

    client = Client(served, verbose=False, download_files=str(tmp_path))
    for name, timeline in DEMO_API_TIMELINES.items():
        with pytest.raises(Exception) as e:
            client.predict(timeline, 0, True, api_name="/generate_timeline")
        message = str(e.value)
        assert len(message) > 15 and "Traceback" not in message, (name, message)
    fact, full, info = client.predict(json.dumps({"texts": ["bows"], "durations": [2]}), 0, True,
                                      api_name="/generate_timeline")
    assert info["texts"] == ["bows"]  # and it still serves


def test_the_api_lists_only_what_a_script_should_call(served):
    import urllib.request

    opener = urllib.request.build_opener(urllib.request.ProxyHandler({}))
    with opener.open(served + "gradio_api/info", timeout=60) as r:
        info = json.loads(r.read())
    assert list(info["named_endpoints"]) == ["/generate_timeline"] and not info["unnamed_endpoints"]


@pytest.fixture(scope="module")
def demo_process(tmp_path_factory):
    """The real ``ems demo`` in its own process (as a user runs it), with its own temporary folder;
    yields its URL once the model behind the page is loaded and warmed up."""
    import subprocess
    import sys

    tmp = tmp_path_factory.mktemp("demo-process")
    port = _free_port()
    ems = shutil.which("ems") or str(Path(sys.executable).with_name("ems"))
    proc = subprocess.Popen([ems, "demo", "--port", str(port)], env=os.environ | {"TMPDIR": str(tmp)},
                            stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    lines = []
    for line in proc.stdout:  # the demo says when its model is ready
        lines.append(line)
        if "ready" in line:
            break
    if proc.poll() is not None:
        pytest.fail("ems demo stopped: " + "".join(lines))
    threading.Thread(target=proc.stdout.read, daemon=True).start()  # keep its pipe drained
    yield f"http://127.0.0.1:{port}/"
    proc.terminate()
    proc.wait(30)


def test_twenty_concurrent_users(demo_process, tmp_path):
    """20 gradio_client users at once, 5 requests each, against ``ems demo`` as it is run: every
    request answered, with its own texts and two animated GLBs; none refused (the queue holds them),
    timed out or lost."""
    from gradio_client import Client

    texts = ["walks forward", "waves with the left hand", "bows", "raises both hands", "runs forward"]
    answered, errors = [], []

    def user(u: int) -> None:
        try:
            client = Client(demo_process, verbose=False, download_files=str(tmp_path / f"user{u}"))
            for k in range(5):
                asked = [texts[(u + k) % 5], texts[(u + 2 * k + 1) % 5]]
                fact, full, info = client.predict(json.dumps({"texts": asked, "durations": [1.5, 1.5]}),
                                                  100 * u + k, False, api_name="/generate_timeline")
                assert info["texts"] == asked, (asked, info["texts"])
                for path in (fact, full):
                    gltf, blob = read_glb(Path(path).read_bytes())
                    assert gltf["animations"] and blob
                answered.append((u, k))
        except Exception as e:  # reported below, with the user
            errors.append(f"user {u}: {type(e).__name__}: {e}")

    threads = [threading.Thread(target=user, args=(u,)) for u in range(20)]
    for t in threads:
        t.start()
    for t in threads:
        t.join(600)
    assert not errors, errors[:5]
    assert sorted(answered) == [(u, k) for u in range(20) for k in range(5)]


def _rig_file(folder: Path) -> Path:
    """A Mixamo-named character (the Bandai skeleton renamed), as a user would upload it."""
    import dataclasses

    from ems.data.bvh import read_bvh, write_bvh

    from .conftest import clip_path
    from benchmarks.skeletons import CONVENTIONS, renamed

    from .test_humanoid import CLIP

    b = renamed(read_bvh(clip_path(CLIP)), CONVENTIONS["Mixamo"])
    return write_bvh(folder / "character.bvh", dataclasses.replace(b, rotations=b.rotations[:1],
                                                                   positions=b.positions[:1]))


@needs_chromium
def test_the_page_in_a_browser(served, bandai_dir):
    playwright = pytest.importorskip("playwright.sync_api",
                                     reason="the browser test drives Chromium with Playwright: pip install -e '.[dev]'")
    ARTIFACTS.mkdir(exist_ok=True)
    with playwright.sync_playwright() as p:
        browser = p.chromium.launch(executable_path=CHROMIUM, headless=True, args=CHROMIUM_ARGS)
        page = browser.new_page(viewport={"width": 1400, "height": 1800})
        glbs = []
        page.on("response", lambda r: glbs.append(r.url) if r.url.endswith(".glb") and r.ok else None)
        page.goto(served)
        page.wait_for_selector("#generate", timeout=60_000)
        # the page opens on the default example, made at start-up, in both 3D viewers
        page.wait_for_function("() => document.querySelector('#message')?.innerText.includes('default example')",
                               timeout=120_000)
        deadline = time.time() + 60
        while time.time() < deadline and len(glbs) < 2:
            page.wait_for_timeout(250)
        assert sorted(u.rsplit("/", 1)[-1] for u in glbs) == ["factorized.glb", "full.glb"], glbs
        assert all("/ems-demo/example-" in u for u in glbs), glbs  # served from where it was written
        glbs.clear()
        # edit the timeline: row 2 waves with the right hand for 2.5 s; add a fifth row
        page.click("#row-1-side input")
        page.locator("[role=option][aria-label='right']:visible").first.click()
        page.fill("#row-1-seconds textarea, #row-1-seconds input", "2.5")
        page.click("#add-row")
        page.wait_for_selector("#row-4", state="visible")
        page.fill("#row-4-text textarea, #row-4-text input", "bows")
        page.fill("#row-4-seconds textarea, #row-4-seconds input", "2")
        page.wait_for_function(
            "() => [...document.querySelectorAll('#row-1-composed textarea, #row-1-composed input')]"
            ".some(e => e.value === 'waves with the right hand')", timeout=30_000)
        # a "while" row: the left hand waves over the first walk (its part from the text); the rows
        # are folded away until asked for
        assert not page.locator("#while-0-text").is_visible()
        page.locator("#while-rows").locator("button").first.click()
        page.wait_for_selector("#while-0-text", state="visible")
        page.wait_for_timeout(500)  # the opened rows settle (a value typed at once was once lost)
        page.fill("#while-0-text textarea, #while-0-text input", "waves with the left hand")
        page.fill("#while-0-start textarea, #while-0-start input", "0.5")
        page.fill("#while-0-end textarea, #while-0-end input", "3")
        page.locator("#while-0-end textarea, #while-0-end input").press("Tab")
        page.wait_for_timeout(1000)  # the editor's refresh settles: the while row is whole (no note about it)
        whole = "() => !(document.querySelector('#while-note')?.innerText || '').includes('give its')"
        try:
            page.wait_for_function(whole, timeout=30_000)
        except Exception:  # in full runs only: the page had lost the typed start (the field showed empty,
            # so the note was right); say what it holds, then type the times again
            page.screenshot(path=str(ARTIFACTS / "demo-while-note.png"), full_page=True)
            held = page.evaluate("() => ['text', 'start', 'end'].map(f => document.querySelector("
                                 "`#while-0-${f} textarea, #while-0-${f} input`)?.value)")
            note = page.inner_text("#while-note")
            print(f"the while row's note stayed {note!r} with the fields holding {held}; typing the times again")
            for field, value in (("start", "0.5"), ("end", "3")):
                page.fill(f"#while-0-{field} textarea, #while-0-{field} input", value)
                page.keyboard.press("Tab")
            page.wait_for_function(whole, timeout=30_000)
        page.click("#generate")
        try:
            page.wait_for_function("() => document.querySelector('#message')?.innerText.includes('Generated in')",
                                   timeout=120_000)
        except Exception:  # say what the page said instead
            page.screenshot(path=str(ARTIFACTS / "demo-stuck.png"), full_page=True)
            raise AssertionError("no result after Generate; the message box says: " + page.inner_text("#message"))
        # both 3D viewers fetched their GLB and drew it
        deadline = time.time() + 60
        while time.time() < deadline and not ({"factorized.glb", "full.glb"} <= {u.rsplit("/", 1)[-1] for u in glbs}):
            page.wait_for_timeout(250)
        assert {"factorized.glb", "full.glb"} <= {u.rsplit("/", 1)[-1] for u in glbs}, glbs
        page.wait_for_selector("#factorized-3d canvas", timeout=30_000)
        page.wait_for_selector("#full-3d canvas", timeout=30_000)
        message = page.inner_text("#message")
        assert "then waves with the right hand" in message and "finally, bows" in message  # the edited timeline
        assert "walks forward while waves with the left hand" in message  # the full side reads the while row
        # downloads: GLB, BVH and npz of each result; the mp4s when asked for (Generate never waits for them)
        assert ".mp4" not in page.inner_text("#factorized-files")
        page.click("#make-videos")
        page.wait_for_function("() => document.querySelector('#factorized-files')?.innerText.replace(/\\s/g, '').includes('.mp4')",
                               timeout=120_000)
        for box, stem in (("#factorized-files", "factorized"), ("#full-files", "full")):
            text = "".join(page.inner_text(box).split())  # the page breaks "factorized" / ".glb"
            for ext in ("glb", "bvh", "npz", "mp4"):
                assert f"{stem}.{ext}" in text, text
        link = page.locator("#factorized-files a[href*='factorized.bvh']").first.get_attribute("href")
        body = page.request.get(link if link.startswith("http") else served.rstrip("/") + link).body()
        assert body.startswith(b"HIERARCHY")
        # the user's own rig, uploaded (bytes): a BVH on it joins each result's downloads
        rig = _rig_file(ARTIFACTS)
        page.locator("#rig-upload").locator("xpath=..").locator("input[type=file]").set_input_files(str(rig))
        page.wait_for_function("() => document.querySelector('#message')?.innerText.includes('Rig read')",
                               timeout=60_000)
        page.wait_for_function("() => document.querySelector('#full-files')?.innerText.replace(/\\s/g, '')"
                               ".includes('full_on_your_rig.bvh')", timeout=60_000)
        link = page.locator("#factorized-files a[href*='factorized_on_your_rig.bvh']").first.get_attribute("href")
        body = page.request.get(link if link.startswith("http") else served.rstrip("/") + link).body()
        assert b"mixamorig:LeftForeArm" in body
        # where it goes: a click on the floor view adds a waypoint (at the time in its box); Generate meets it
        page.locator("#constraints").locator("button").first.click()
        floor = page.locator("#floor img").first
        floor.wait_for(timeout=60_000)
        box = floor.bounding_box()
        page.fill("#click-time input", "3")
        floor.click(position={"x": box["width"] * 0.27, "y": box["height"] * 0.45})
        page.wait_for_function("() => document.querySelector('#message')?.innerText.includes('Waypoint added')",
                               timeout=60_000)
        assert " at 3 s" in page.inner_text("#message")
        page.click("#generate")
        page.wait_for_function("() => document.querySelector('#message')?.innerText.includes('Constraints, full')",
                               timeout=180_000)
        message = page.inner_text("#message")
        assert "Constraints, factorized: 1 waypoint" in message and "Traceback" not in page.content()
        page.wait_for_timeout(1500)  # let the bodies walk a little
        page.screenshot(path=str(ARTIFACTS / "demo.png"), full_page=True)
        # a bad row: a visible message, no traceback, the results stay
        page.fill("#row-0-seconds textarea, #row-0-seconds input", "-1")
        page.click("#generate")
        page.wait_for_function("() => document.querySelector('#message')?.innerText.includes('Row 1')",
                               timeout=60_000)
        message = page.inner_text("#message")
        assert "Row 1: the duration must be a positive number of seconds" in message
        assert "Traceback" not in page.content()
        page.screenshot(path=str(ARTIFACTS / "demo-error.png"), full_page=False)
        browser.close()


@needs_chromium
@pytest.mark.parametrize("width, height", [(1440, 900), (1024, 768)])
def test_the_results_are_on_the_first_screen_beside_the_timeline(served, width, height):
    """On a laptop window the two 3D results sit beside the rows you edit: after Generate both are
    inside the first screen, without scrolling; the unused "while" rows and the constraints are folded."""
    with opened_page(served, width, height) as page:
        page.click("#generate")
        page.wait_for_function("() => document.querySelector('#message')?.innerText.includes('Generated in')",
                               timeout=120_000)
        page.wait_for_selector("#factorized-3d canvas", timeout=30_000)
        page.wait_for_timeout(1500)
        page.screenshot(path=str(ARTIFACTS / f"demo-{width}x{height}.png"), full_page=False)
        assert page.evaluate("() => window.scrollY") == 0
        for view in ("#factorized-3d", "#full-3d", "#generate", "#row-0-text"):
            box = page.locator(view).bounding_box()
            assert box is not None and box["x"] >= 0 and box["y"] >= 0, (view, box)
            assert box["x"] + box["width"] <= width + 1 and box["y"] + box["height"] <= height + 1, (view, box)
        assert not page.locator("#while-0-text").is_visible() and not page.locator("#floor").is_visible()


def _body_in_view(png: bytes) -> tuple[float, float] | None:
    """Of a 3D view's screenshot: the body's height as a share of the view's, and its middle's
    place across (0 left, 1 right), from its coloured pixels (blue left limbs, orange right limbs,
    the wooden trunk; the floor and the labels are grey, the walked path green); None if none."""
    import io

    from PIL import Image

    a = np.asarray(Image.open(io.BytesIO(png)).convert("RGB")).astype(int)[30:]  # below the view's title
    r, g, b = a[..., 0], a[..., 1], a[..., 2]
    body = (a.max(-1) - a.min(-1) > 50) & ~((g > r + 20) & (g > b + 20))
    ys, xs = np.nonzero(body)
    if len(ys) < 200:
        return None
    return (ys.max() - ys.min()) / body.shape[0], (xs.min() + xs.max()) / 2 / body.shape[1]


@needs_chromium
def test_the_views_frame_the_body_and_follow_it(served):
    """In both 3D views the body fills about half the view's height and stays in the middle while
    the default example walks about 6 m (the view's scene moves under it), at three moments."""
    with opened_page(served, 1440, 900) as page:
        for view in ("#factorized-3d", "#full-3d"):
            deadline = time.time() + 60
            while _body_in_view(page.locator(view).screenshot()) is None and time.time() < deadline:
                page.wait_for_timeout(500)
            seen = []
            for k in range(3):
                png = page.locator(view).screenshot(path=str(ARTIFACTS / f"view-{view[1:]}-{k}.png"))
                seen.append(_body_in_view(png))
                page.wait_for_timeout(2500)
            assert None not in seen, f"{view}: no body in some screenshots: {seen}"
            for fill, middle in seen:
                assert 0.35 < fill < 0.75 and 0.25 < middle < 0.75, (view, seen)


@needs_chromium
def test_a_click_behind_other_users_sees_its_place_in_the_queue(served, tmp_path):
    """While 12 API users keep the model busy, a Generate on the page waits in the queue and says
    where it stands there ("queue: 5/9") until its turn; then its result comes."""
    from gradio_client import Client

    timeline = json.dumps({"texts": ["walks forward", "bows"], "durations": [2.5, 2.5]})
    with opened_page(served, 1440, 900) as page:
        clients = [Client(served, verbose=False, download_files=str(tmp_path / f"user{u}")) for u in range(12)]
        jobs = [c.submit(timeline, 10 * u + k, False, api_name="/generate_timeline")
                for u, c in enumerate(clients) for k in range(2)]
        page.click("#generate")
        page.wait_for_function("() => /queue: \\d+\\/\\d+/.test(document.body.innerText)", timeout=30_000)
        page.screenshot(path=str(ARTIFACTS / "demo-queued.png"), full_page=False)
        page.wait_for_function("() => document.querySelector('#message')?.innerText.includes('Generated in')",
                               timeout=180_000)
        assert all(job.result(timeout=180)[2]["texts"] == ["walks forward", "bows"] for job in jobs)
    for client in clients:
        client.close()

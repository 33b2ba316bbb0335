"""What one click of the demo makes: factorized EMS and the full description of the same rows,
their files (GLB, BVH, npz; mp4 after), one row regenerated alone, and the status message.
Files go to a fresh folder per click under the system temporary folder, which Gradio serves.
"""
from __future__ import annotations

import shutil
import tempfile
import time
import uuid
from dataclasses import dataclass
from pathlib import Path

from ..errors import EmsError
from ..text import full_description
from ..limits import MAX_ACTION_SECONDS, check_seed
from .timeline import Row, TrackRow, check_row, check_rows, check_track_rows

@dataclass
class Result:
    """What one click made: the two motions and their files (a fresh folder per click)."""

    factorized: object
    full: object
    actions: list
    description: str
    folder: Path
    seconds: dict
    edits: int = 0  # rows regenerated since the last Generate (each edit draws a new seed)
    tracks: tuple = ()  # the "while" rows layered over the factorized motion (ems.motion.Track)
    constraints: tuple = ()  # waypoints, key poses, a loop (ems.constraints), met by both sides
    view_distance: float = 4.0  # how far the 3D viewers stand from the body (ems.views.glb.view_distance)

    def files(self, which: str) -> list[str]:
        """The downloads of one motion: GLB, BVH, npz, and the BVH on the user's rig once there is one."""
        rig = self.folder / f"{which}_on_your_rig.bvh"
        return [str(self.folder / f"{which}.{ext}") for ext in ("glb", "bvh", "npz")] + ([str(rig)] if rig.is_file() else [])


def check_rig(data: bytes):
    """An uploaded rig (BVH bytes) read and mapped to SMPL's joints, or one clear EmsError."""
    from ..data.joint_matching import map_skeleton
    from ..rig import read_rig

    if not data:
        raise EmsError("the rig file is empty: upload the .bvh of your character")
    rig, source = read_rig(bytes(data))
    map_skeleton(rig, None, source)
    return rig


def write_on_rig(result: Result, rig) -> None:
    """Both motions of ``result`` as BVH on ``rig`` (``*_on_your_rig.bvh`` beside the others)."""
    from ..export import save_bvh

    for which, motion in (("factorized", result.factorized), ("full", result.full)):
        save_bvh(result.folder / f"{which}_on_your_rig.bvh", motion, rig=rig)  # at the rate of the other BVH


#: click folders kept on disk at most (the oldest go first; also any older than KEEP_SECONDS)
KEEP_RESULTS = 32
KEEP_SECONDS = 3600


def results_root(root: Path | None = None) -> Path:
    """Where the demo writes its results: ``ems-demo`` under the system temporary folder. The app
    serves files from here directly (a Gradio static path), so nothing is copied a second time."""
    return Path(root or tempfile.gettempdir()) / "ems-demo"


def work_folder(root: Path | None = None) -> Path:
    """A new folder for one click's files under :func:`results_root`. The disk stays bounded:
    only the newest :data:`KEEP_RESULTS` click folders are kept, none older than an hour (a page
    still showing a removed result gets its 3D view; its downloads need a new Generate)."""
    root = results_root(root)
    root.mkdir(parents=True, exist_ok=True)
    prune(root)
    folder = root / uuid.uuid4().hex
    folder.mkdir()
    return folder


def prune(root: Path, keep: int = KEEP_RESULTS, max_age: float = KEEP_SECONDS) -> None:
    """Remove click folders (32 hex digits) beyond the newest ``keep - 1`` or older than ``max_age``
    seconds, making room for one more, and start-up examples (``example-*``) older than a day that
    a demo which did not exit cleanly left behind; other entries (saved timelines) stay."""
    folders = []
    for old in root.iterdir():
        if old.name.startswith("example-"):
            try:
                if time.time() - old.stat().st_mtime > 86400:
                    shutil.rmtree(old, ignore_errors=True)
            except OSError:
                pass
        elif len(old.name) == 32 and old.is_dir():
            try:
                folders.append((old.stat().st_mtime, old))
            except OSError:  # removed meanwhile by another click
                pass
    folders.sort(reverse=True)
    now = time.time()
    for k, (mtime, old) in enumerate(folders):
        if k >= keep - 1 or now - mtime > max_age:
            shutil.rmtree(old, ignore_errors=True)


def _write_files(motion, folder: Path, stem: str, smpl=None, constraints=(), view: bool = True) -> float:
    """The downloads (GLB with a camera that follows the body, BVH, npz) and, in ``view/`` (if
    ``view``), the GLB the 3D viewer shows (the world moving under the body: ``centred``); returns
    how far the viewer stands from the body to frame it as the download's camera does."""
    from ..export import save_bvh, save_npz
    from ..views.body import default_body
    from ..views.glb import save_glb, standing_height, view_distance

    body = default_body(motion.skeleton, smpl)
    save_glb(folder / f"{stem}.glb", motion, body=body, constraints=constraints)
    if view:
        (folder / "view").mkdir(exist_ok=True)
        save_glb(folder / "view" / f"{stem}.glb", motion, body=body, constraints=constraints, centred=True)
    save_bvh(folder / f"{stem}.bvh", motion)
    save_npz(folder / f"{stem}.npz", motion)
    return view_distance(standing_height(body))


def generate_both(model, rows: list[Row], seed=0, deterministic: bool = False, plant_feet: bool = True,
                  root: Path | None = None, folder: Path | None = None, smpl=None,
                  tracks: list[TrackRow] = (), constraints=(), views: bool = True) -> Result:
    """Factorized EMS and the full description, with their GLB / BVH / npz files (in ``folder``,
    else a new :func:`work_folder` under ``root``); the GLBs wear the SMPL body of model file
    ``smpl`` if given (:func:`ems.views.body.default_body`). ``tracks``: "while" rows, layered
    over the factorized motion (:mod:`ems.tracks`) and joined into the full description's
    paragraph ("... walks forward while waves with the left hand, ..."), so both sides are asked
    for the same thing. ``constraints``: :mod:`ems.constraints`, met by both sides. ``views``: also
    the 3D viewers' GLBs (``view/``; a script's API call, which gets the downloads, needs none)."""
    from ..constraints import check_constraints
    from ..tracks import paragraph_with_tracks

    actions = check_rows(rows)
    total = sum(s for _, s in actions)
    layered = check_track_rows(list(tracks), total)
    constraints = tuple(check_constraints(constraints, total))
    seed = _seed(seed)
    description = full_description(paragraph_with_tracks(actions, layered))
    t0 = time.perf_counter()
    fact = model.generate(actions, seed=seed, deterministic=deterministic, plant_feet=plant_feet, tracks=layered,
                          constraints=constraints)
    t1 = time.perf_counter()
    full = model.generate_full(description, total, seed=seed, deterministic=deterministic, plant_feet=plant_feet,
                               constraints=constraints)
    t2 = time.perf_counter()
    folder = Path(folder) if folder is not None else work_folder(root)
    distance = _write_files(fact, folder, "factorized", smpl, constraints, views)
    _write_files(full, folder, "full", smpl, constraints, views)
    t3 = time.perf_counter()
    return Result(fact, full, actions, description, folder,
                  {"factorized": t1 - t0, "full": t2 - t1, "files": t3 - t2}, tracks=tuple(layered),
                  constraints=constraints, view_distance=distance)


def regenerate_row(model, previous: Result, rows: list[Row], k: int, seed=0, plant_feet: bool = True,
                   root: Path | None = None, smpl=None, tracks: list[TrackRow] = ()) -> tuple[Result, str]:
    """Replace row ``k`` of the last factorized motion only (``model.regenerate``); the other
    rows and the "while" rows must be as they were generated. Returns the new result and what
    changed."""
    if previous is None:
        raise EmsError("Generate first; then a row can be regenerated on its own.")
    if previous.constraints:
        raise EmsError("This motion meets waypoints, key poses or a loop, which regenerating one row alone would "
                       "not keep; click Generate to make the whole timeline again.")
    actions = check_rows(rows)
    old = previous.actions
    if len(actions) != len(old) or any(a != b for i, (a, b) in enumerate(zip(actions, old)) if i != k):
        raise EmsError(f"Rows other than row {k + 1} changed since the last Generate; click Generate to make "
                       "the whole timeline again (regenerating a row keeps every other row as it was).")
    if tuple(check_track_rows(list(tracks), sum(s for _, s in old))) != tuple(previous.tracks):
        raise EmsError('The "while" rows changed since the last Generate; click Generate to make the whole '
                       "timeline again.")
    text, seconds = actions[k]
    if previous.tracks:
        from ..generate import tracks_an_edit_drops

        near = tracks_an_edit_drops(model, previous.factorized, k)
        if near:
            raise EmsError(f'Row {k + 1} overlaps the "while" row \'{previous.tracks[near[0]].text}\', whose motion '
                           "regenerating the row alone would drop; click Generate to make the whole timeline again.")
        if seconds != old[k][1]:
            raise EmsError(f'Row {k + 1}\'s duration changed, which would move the "while" rows after it; click '
                           "Generate to make the whole timeline again.")
    seed = _seed(seed)
    t0 = time.perf_counter()
    fact = model.regenerate(previous.factorized, k, text=text, seconds=seconds, seed=seed, plant_feet=plant_feet)
    t1 = time.perf_counter()
    folder = work_folder(root)
    distance = _write_files(fact, folder, "factorized", smpl)
    for name in ("full.glb", "view/full.glb", "full.bvh", "full.npz", "full.mp4"):  # that side did not change
        if (previous.folder / name).is_file():
            shutil.copy2(previous.folder / name, folder / name)
    result = Result(fact, previous.full, actions, previous.description, folder,
                    {"factorized": t1 - t0, "full": 0.0, "files": time.perf_counter() - t1}, tracks=previous.tracks,
                    view_distance=distance)
    return result, _what_changed(previous.factorized, fact, k, model.transform)


def _what_changed(old, new, k: int, transform) -> str:
    """Which frames of the model's features (what the edit guarantees) differ."""
    import numpy as np

    a, b = old.features(transform), new.features(transform)
    if len(a) != len(b):
        return (f"Row {k + 1} regenerated; its duration changed, so the later rows start "
                f"{(len(b) - len(a)) / new.fps:+.2f} s later (their poses are unchanged).")
    changed = np.flatnonzero(np.abs(a - b).max(1) > 0)
    if not len(changed):
        return f"Row {k + 1} regenerated: the same motion came out."
    return (f"Row {k + 1} regenerated: frames {changed[0] / new.fps:.2f}-{(changed[-1] + 1) / new.fps:.2f} s "
            f"changed (the row and its connections); every other frame is identical.")


def _seed(seed) -> int:
    """The page's seed box (a number, or text typed into it) as a seed (:func:`ems.limits.check_seed`)."""
    if isinstance(seed, str):
        try:
            seed = float(seed)
        except ValueError:
            raise EmsError(f"The seed must be a whole number, got {seed!r}.") from None
    return check_seed(0 if seed is None else seed, "The seed")


CAPTIONS = {"factorized": "EMS, factorized", "full": "the whole description at once"}


def render_video(result: Result, which: str, size: int = 300) -> str:
    """An mp4 of ``which``: "both" side by side as stick figures (the quick look, fast), or
    "factorized" / "full" alone (the downloads) as shaded bodies where pyrender can draw
    offscreen (:mod:`ems.views.mesh`), else stick figures. Made once per result folder."""
    from ..views.mesh import unavailable
    from ..views.motions import render_motions

    path = result.folder / f"{which}.mp4"
    if not result.folder.is_dir():
        raise EmsError("This result's files were cleared to keep the disk bounded (the demo keeps its "
                       f"{KEEP_RESULTS} newest results); click Generate to make it again.")
    if not path.is_file():
        names = ["factorized", "full"] if which == "both" else [which]
        view = "stick" if which == "both" or unavailable() else "mesh"
        render_motions([getattr(result, n) for n in names], path, captions=[CAPTIONS[n] for n in names], size=size,
                       view=view)
    return str(path)


def timeline_plot(rows: list[Row], tracks: list[TrackRow] = ()):
    """The rows as a timeline (a matplotlib figure), the "while" rows as a second lane; invalid
    rows are drawn as typed, "while" rows only once they are valid."""
    from ..views.timeline_chart import plot_timeline

    segs, t = [], 0.0
    for k, r in enumerate(rows, 1):
        try:
            text, s = check_row(k, r)
        except EmsError:
            try:
                s = min(max(float(r.seconds), 0.0), MAX_ACTION_SECONDS)
            except (TypeError, ValueError):
                s = 0.0
            text = f"(row {k}: fix me) {r.text or ''}".strip()
        segs.append((text, t, t + s))
        t += s
    lanes = []
    for k, row in enumerate(tracks, 1):
        try:
            lanes += check_track_rows([row], t) if row.used else []
        except EmsError:
            pass
    extra = f", {len(lanes)} while" if lanes else ""
    return plot_timeline(segs, total=max(t, 1.0), title=f"{len(rows)} rows{extra}, {t:.1f} s", tracks=lanes)


def status_markdown(result: Result, extra: str = "") -> str:
    s = result.seconds
    total = sum(s.values())
    lines = [f"**Generated in {total:.2f} s** on this machine: factorized {1000 * s['factorized']:.0f} ms, "
             f"full description {1000 * s['full']:.0f} ms, files {1000 * s['files']:.0f} ms."]
    if extra:
        lines.append(extra)
    if result.constraints:
        from ..constraints import describe_report

        for name, motion in (("factorized", result.factorized), ("full description", result.full)):
            report = (motion.generation or {}).get("constraints")
            if report:
                lines.append(f"Constraints, {name}: {describe_report(report)}."
                             + "".join(f"\n\n⚠ {w}" for w in report["warnings"]))
    lines.append(f"Full description given to the model: *{result.description}*")
    return "\n\n".join(lines)


def error_markdown(e: Exception) -> str:
    return f"⚠ **{e}**"

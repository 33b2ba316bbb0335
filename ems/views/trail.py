"""One picture of a whole timeline, as the paper's figures 1 and 4 draw it: the body at even
steps along its path, overlaid, each pose coloured by the atomic action it belongs to and paler
the earlier it is, so the order and the place of every action read at a glance.

The poses are the shaded bodies of :mod:`ems.views.mesh` (mannequin parts, rigid; or the SMPL
mesh, skinned), all in one pyrender scene over the floor of :mod:`ems.views.floor`, seen from the side of the path's main
direction and a little above, framed to hold the whole path. :func:`save_trail_png` puts several
motions (factorized EMS beside the full description) side by side, each with its caption and a
key of its actions in their colours.
"""
from __future__ import annotations

import io
from pathlib import Path
from typing import Sequence

import numpy as np

from ..errors import EmsError
from .body import Body, default_body
from .actions import BLOCKS, clip_text, current_segment

#: how much paler (towards white) the first pose is than the last
FADE = 0.65


def _linear(hex_colour: str) -> np.ndarray:
    c = np.array([int(hex_colour[k:k + 2], 16) for k in (1, 3, 5)]) / 255.0
    return np.where(c <= 0.04045, c / 12.92, ((c + 0.055) / 1.055) ** 2.4)


def _segment_of(segments, t: float) -> int:
    """The action playing at ``t`` (:func:`ems.views.actions.current_segment`); past the last, the
    last; in a gap or before the first, the first."""
    k = current_segment(segments, t)
    if k >= 0:
        return k
    return len(segments) - 1 if segments and t >= segments[-1].end else 0


def _across(path: np.ndarray, facing: np.ndarray, step: float = 0.5) -> tuple[np.ndarray, np.ndarray]:
    """The picture's horizontal axis and the way to the camera (unit x, z vectors) for poses at
    ``path`` (N, 2) facing ``facing`` (N, 2): of 36 directions, the one along which consecutive
    poses move furthest apart, each move counted up to ``step`` metres (a body's width: more
    does not separate them better), so that a walk that turns is seen across, not end-on, in
    every part; the camera on the side the body mostly faces (ties: the +z side, as the videos)."""
    moves = np.diff(path, axis=0)
    angles = np.linspace(0, np.pi, 36, endpoint=False)
    axes = np.stack([np.cos(angles), np.sin(angles)], 1)
    spread = np.minimum(np.abs(moves @ axes.T), step).sum(0) if len(moves) else np.zeros(len(axes))
    main = axes[int(np.argmax(spread))] if spread.max() > 0.3 else np.array([1.0, 0.0])
    side = np.array([-main[1], main[0]])
    towards = float((facing @ side).mean())
    if towards < -0.1 or (abs(towards) <= 0.1 and side @ np.array([np.sin(0.6), np.cos(0.6)]) < 0):
        side = -side
    return main, side


def _framing(points: np.ndarray, centre_xz: np.ndarray, side: np.ndarray, yfov: float, aspect: float,
             fill: float = 0.9) -> tuple[np.ndarray, np.ndarray, float]:
    """Eye, target and distance of the nearest camera, from ``side`` and a little above, that
    holds every point (the shown poses' joints, with room for the heads) within ``fill`` of the
    picture, the points' box centred (near poses are larger, so the box is measured as seen)."""
    from .mesh import look_at

    points = np.r_[points, points + [0.0, 0.15, 0.0]]
    direction = np.array([side[0] * 0.9, 0.44, side[1] * 0.9])
    direction /= np.linalg.norm(direction)
    t = np.tan(yfov / 2)
    for distance in np.geomspace(2.0, 80.0, 80):
        target = np.array([centre_xz[0], 0.55, centre_xz[1]])
        for _ in range(3):  # centre the points' box: move the target by its offset as seen
            pose = look_at(target + distance * direction, target)
            cam = (points - pose[:3, 3]) @ pose[:3, :3]
            if (cam[:, 2] > -0.1).any():
                break
            u, v = cam[:, 0] / -cam[:, 2] / (t * aspect), cam[:, 1] / -cam[:, 2] / t
            du, dv = (u.min() + u.max()) / 2, (v.min() + v.max()) / 2
            target = target + pose[:3, :3] @ [du * distance * t * aspect, dv * distance * t, 0.0]
        else:
            if max(np.ptp(u), np.ptp(v) * 1.0) / 2 <= fill and abs(du) < 0.05 and abs(dv) < 0.05:
                return target + distance * direction, target, distance
    return target + distance * direction, target, distance


def trail_image(motion, width: int = 800, height: int = 400, every: float = 0.5, body: Body | None = None,
                ) -> np.ndarray:
    """(height, width, 3) uint8: poses of ``motion`` every ``every`` seconds along its path."""
    from .floor import floor_image, over, rays
    from .mesh import look_at, pose, posed_surface, require

    if not every > 0:
        raise EmsError(f"every must be a positive number of seconds, got {every}")
    pyrender = require()
    body = body or default_body(motion.skeleton)
    glob, positions = pose(motion, body)
    surface = posed_surface(motion, body, glob, positions)
    frames = np.unique(np.r_[np.arange(0, motion.num_frames, max(1, int(round(every * motion.fps)))),
                             motion.num_frames - 1])
    scene = pyrender.Scene(bg_color=[0.0, 0.0, 0.0, 0.0], ambient_light=[0.4, 0.4, 0.4])
    segments = list(motion.segments)
    for n, f in enumerate(frames):
        k = _segment_of(segments, f / motion.fps)
        colour = _linear(BLOCKS[k % len(BLOCKS)]) * 0.8
        pale = FADE * (1 - n / max(len(frames) - 1, 1))
        colour = (1 - pale) * colour + pale * np.ones(3)
        vertices, normals = surface(f)
        material = pyrender.MetallicRoughnessMaterial(baseColorFactor=[*colour, 1.0], metallicFactor=0.0,
                                                      roughnessFactor=0.8)
        scene.add(pyrender.Mesh([pyrender.Primitive(positions=vertices, normals=normals, indices=body.faces,
                                                    material=material, mode=pyrender.constants.GLTF.TRIANGLES)]))
    # the camera: from the side that spreads the poses across the picture, a little above, far
    # enough to hold them all
    path = positions[frames, 0][:, [0, 2]]
    centre_xz = (path.min(0) + path.max(0)) / 2
    main, side = _across(path, glob[frames, 0, :, 2][:, [0, 2]])
    yfov = np.radians(30.0)
    eye, target, distance = _framing(positions[frames].reshape(-1, 3), centre_xz, side, yfov, width / height)
    camera = look_at(eye, target)
    scene.add(pyrender.PerspectiveCamera(yfov=yfov, aspectRatio=width / height), pose=camera)
    scene.add(pyrender.DirectionalLight(color=np.ones(3), intensity=3.0),
              pose=look_at(target + np.array([0.0, 4.0, 0.0]) + 2.5 * np.r_[side[0], 0, side[1]]
                            + np.r_[main[0], 0, main[1]], target))  # from above, in front, a little right
    renderer = pyrender.OffscreenRenderer(width, height)
    try:
        picture, _ = renderer.render(scene, flags=pyrender.RenderFlags.RGBA)
    finally:
        renderer.delete()
    haze = (distance + 4.0, distance + 16.0)  # the floor fades out well behind the path
    return over(picture, floor_image(rays(camera[:3, :3], float(eye[1]), yfov, width, height, haze), eye))


def save_trail_png(motions: Sequence, path, *, captions: Sequence[str] = (), width: int = 800, height: int = 400,
                   every: float = 0.5):
    """A PNG of each motion's trail (:func:`trail_image`) side by side, each with its caption
    above and its actions below in their colours (paler: earlier)."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure
    from matplotlib.patches import Rectangle

    from ..io import atomic_write_bytes, check_output_path

    path = check_output_path(path, (".png",))
    motions = list(motions)
    if not motions:
        raise EmsError("nothing to draw: give at least one motion")
    captions = list(captions) + [""] * (len(motions) - len(captions))
    images = [trail_image(m, width, height, every) for m in motions]
    cap, key, pad = 34, 46, 10
    W, H = len(motions) * width + (len(motions) - 1) * pad, cap + height + key
    fig = Figure(figsize=(W / 100, H / 100), dpi=100, facecolor="white")
    FigureCanvasAgg(fig)
    for n, (motion, image, caption) in enumerate(zip(motions, images, captions)):
        x0 = n * (width + pad)
        fig.text((x0 + width / 2) / W, 1 - cap / 2 / H, caption, ha="center", va="center", fontsize=13, weight="bold")
        ax = fig.add_axes([x0 / W, key / H, width / W, height / H])
        ax.imshow(image, interpolation="nearest")
        ax.set_axis_off()
        kax = fig.add_axes([(x0 + 8) / W, 8 / H, (width - 16) / W, (key - 16) / H])
        total = max(motion.duration, max([s.end for s in motion.segments], default=0.0))
        kax.set_xlim(0, total), kax.set_ylim(0, 1), kax.set_axis_off()
        for k, s in enumerate(motion.segments):
            kax.add_patch(Rectangle((s.start, 0), s.end - s.start, 1, fc=BLOCKS[k % len(BLOCKS)], ec="white", lw=1))
            chars = int((s.end - s.start) / total * (width - 16) / 6.5)
            if chars >= 3:
                kax.text((s.start + s.end) / 2, 0.5, clip_text(s.text, chars), ha="center", va="center", fontsize=9,
                         clip_on=True)
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=100)
    atomic_write_bytes(path, buf.getvalue())
    return Path(path)

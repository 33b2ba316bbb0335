"""The floor under the shaded bodies, drawn per pixel in numpy rather than by OpenGL.

The floor is the plane y = 0 and the body is always above it, so nothing on the floor ever hides
the body: the body is rendered alone over a transparent background (:mod:`ems.views.mesh`) and
laid over this picture. Per pixel, the camera ray meets the plane at a point; that point's tile
gives the checker colour, box-filtered over the pixel's footprint on the floor (the analytic
filtered checkerboard: the fraction of the footprint on "light" tiles, so far tiles blend to
grey instead of flickering), fading to the white background with distance. A soft shadow
darkens the floor under the pelvis and each foot's contacts leave a dark elliptical print.

A 400 x 400 frame took 45 ms on 2 cores with OpenGL on the CPU (Mesa's llvmpipe) drawing the
floor, footprints and shadow, and takes 27 ms with them drawn here (4.7 ms of it;
``python benchmarks/mesh_render_speed.py``).
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

TILE = 0.5                                        # metres
LIGHT = np.array([213, 216, 220], np.float32)     # display RGB of the two tiles
DARK = np.array([181, 185, 190], np.float32)
BACKGROUND = np.array([255, 255, 255], np.float32)
PRINT = np.array([70, 72, 78], np.float32)        # a footprint's colour, laid at PRINT_ALPHA
PRINT_ALPHA = 0.6
HAZE = (9.0, 22.0)                                # metres from the camera: the floor starts / ends fading


@dataclass(frozen=True)
class Footprint:
    """A dark ellipse on the floor: centre (x, z), heading (radians about y, 0 = along +z),
    half-length along the heading and half-width across it, in metres."""

    x: float
    z: float
    heading: float
    length: float = 0.11
    width: float = 0.05


@dataclass(frozen=True)
class Rays:
    """Where each pixel's ray meets the floor, for one camera orientation and height: offsets
    (H, W, 2) in x, z from the camera, the pixel's footprint width (H, W, 2) in x, z, distance
    (H, W) and which pixels see the floor at all (H, W)."""

    offset: np.ndarray    # in tiles, as are footprint and half
    footprint: np.ndarray
    half: np.ndarray      # (H, W, 2) half the footprint, and scale = 2 / footprint (per frame work)
    scale: np.ndarray
    distance: np.ndarray
    hits: np.ndarray
    base: np.ndarray      # (H, W, 3) the dark tiles' colour, faded to the background with distance
    contrast: np.ndarray  # (H, W, 3) what a light tile adds to it, faded likewise
    rotation: np.ndarray  # the camera's (3 x 3, camera to world), and its field of view
    yfov: float

    def window(self, eye: np.ndarray, x: float, z: float, reach: float) -> tuple[slice, slice] | None:
        """The rows and columns of the pixels that can see the floor within ``reach`` of (x, z)
        (the box around the corners' projections), or None if none can."""
        h, w = self.hits.shape
        corners = np.array([[x + a, 0.0, z + b] for a in (-reach, reach) for b in (-reach, reach)]) - eye
        cam = corners @ self.rotation  # world to camera: rotation transposed, applied on the right
        if (cam[:, 2] > -1e-3).any():
            return None  # (part of) it is behind the camera: skip it
        t = np.tan(self.yfov / 2)
        cols = (cam[:, 0] / -cam[:, 2] / (t * w / h) + 1) / 2 * w
        rows = (1 - cam[:, 1] / -cam[:, 2] / t) / 2 * h
        r0, r1 = max(int(rows.min()) - 1, 0), min(int(np.ceil(rows.max())) + 1, h)
        c0, c1 = max(int(cols.min()) - 1, 0), min(int(np.ceil(cols.max())) + 1, w)
        return (slice(r0, r1), slice(c0, c1)) if r0 < r1 and c0 < c1 else None


def rays(rotation: np.ndarray, height: float, yfov: float, width: int, height_px: int,
         haze: tuple[float, float] = HAZE) -> Rays:
    """:class:`Rays` of a pinhole camera (OpenGL axes: looking down -z, y up) turned by
    ``rotation`` (3 x 3, camera to world), ``height`` metres above the floor; the floor fades
    to the background from ``haze[0]`` to ``haze[1]`` metres away."""
    t = np.tan(yfov / 2)
    u = ((np.arange(width) + 0.5) / width * 2 - 1) * t * width / height_px
    v = (1 - (np.arange(height_px) + 0.5) / height_px * 2) * t
    cam = np.stack(np.broadcast_arrays(u[None, :], v[:, None], -np.ones((1, 1))), -1)  # (H, W, 3)
    world = cam @ np.asarray(rotation, float).T
    down = world[..., 1] < -1e-6
    reach = np.where(down, height / np.where(down, -world[..., 1], 1.0), 0.0)
    offset = world[..., [0, 2]] * reach[..., None]
    # the pixel's footprint: how far its floor point moves to the next pixel, across and down
    dx, dy = np.abs(np.diff(offset, axis=1, append=offset[:, -1:])), np.abs(np.diff(offset, axis=0, append=offset[-1:]))
    footprint = np.where(down[..., None], dx + dy, 1e3)
    distance = reach * np.linalg.norm(world, axis=-1)
    haze = np.where(down, np.clip((distance - haze[0]) / (haze[1] - haze[0]), 0, 1), 1.0)[..., None]
    footprint = np.maximum(footprint, 1e-4) / TILE
    return Rays((offset / TILE).astype(np.float32), footprint.astype(np.float32), (footprint / 2).astype(np.float32),
                (2 / footprint).astype(np.float32), distance.astype(np.float32), down, ((1 - haze) * DARK + haze * BACKGROUND).astype(np.float32),
                ((1 - haze) * (LIGHT - DARK)).astype(np.float32), np.asarray(rotation, float), float(yfov))


def filtered_checker(r: Rays, origin: np.ndarray) -> np.ndarray:
    """Per pixel, the fraction of its footprint on the floor (a box) that lies on light tiles
    (those whose x and z tile numbers add up to an odd number), ``origin`` (x, z, in tiles) being
    the camera's place: per axis, the mean of the +-1 square wave of period 2 tiles over the box
    (+1 on even tiles), from the difference of its antiderivative at the box's ends; the two
    axes' means multiplied give +1 on dark and -1 on light tiles."""
    def ramp(s):  # |frac(s / 2) - 1/2|, an antiderivative of the square wave (up to scale), in place
        s *= 0.5
        s -= np.floor(s)
        s -= 0.5
        return np.abs(s, out=s)

    q = r.offset + origin.astype(np.float32)
    i = ramp(q - r.half)
    i -= ramp(np.add(q, r.half, out=q))
    i *= r.scale
    c = i[..., 0] * i[..., 1]
    c *= -0.5
    c += 0.5
    return c


def floor_image(r: Rays, eye: np.ndarray, *, shadow: tuple[float, float, float] | None = None,
                prints: list[Footprint] = ()) -> np.ndarray:
    """(H, W, 3) float32 display RGB (0-255) of the floor seen from ``eye`` (x, y, z) along
    :class:`Rays` ``r``; ``shadow`` is (x, z, radius) of the soft shadow, ``prints`` the
    footprints shown."""
    origin = np.asarray(eye, float)[[0, 2]] / TILE
    colour = filtered_checker(r, origin)[..., None] * r.contrast
    colour += r.base
    if shadow is not None:
        x, z, radius = shadow
        box = r.window(np.asarray(eye, float), x, z, 1.6 * radius)
        if box is not None:
            d2 = ((r.offset[box] + (origin - [x / TILE, z / TILE]).astype(np.float32)) ** 2).sum(-1)
            d2 *= np.float32(TILE * TILE / (radius * radius))
            colour[box] *= (1 - 0.28 * np.exp(-2.0 * d2))[..., None]
    for p in prints:
        box = r.window(np.asarray(eye, float), p.x, p.z, p.length + 0.02)
        if box is None:
            continue
        c, s = np.cos(p.heading), np.sin(p.heading)
        rel = (r.offset[box] + (origin - [p.x / TILE, p.z / TILE]).astype(np.float32)) * np.float32(TILE)
        along, across = rel @ np.float32([s, c]), rel @ np.float32([c, -s])
        radial = np.sqrt((along / p.length) ** 2 + (across / p.width) ** 2)
        edge = r.footprint[box].max(-1) * (TILE / p.width)  # one pixel, in the ellipse's units
        cover = PRINT_ALPHA * np.clip((1 - radial) / np.maximum(edge, 1e-3) + 0.5, 0, 1)
        cover = np.where(r.hits[box], cover, 0.0)[..., None]
        colour[box] = (1 - cover) * colour[box] + cover * PRINT
    return colour


def over(picture: np.ndarray, floor: np.ndarray) -> np.ndarray:
    """``picture`` (H, W, 4) uint8, colour premultiplied by its alpha (a render over a transparent
    black background) laid over ``floor`` (H, W, 3): (H, W, 3) uint8. Only the rows and columns
    the picture covers are blended."""
    out = np.clip(floor + 0.5, 0, 255).astype(np.uint8)
    cover = picture[..., 3] > 0
    rows, cols = np.flatnonzero(cover.any(1)), np.flatnonzero(cover.any(0))
    if len(rows):
        box = slice(rows[0], rows[-1] + 1), slice(cols[0], cols[-1] + 1)
        p = picture[box].astype(np.float32)
        blend = p[..., :3] + (1 - p[..., 3:] / 255.0) * floor[box]
        out[box] = np.clip(blend + 0.5, 0, 255).astype(np.uint8)
    return out

"""ems.views.floor: the floor under the shaded bodies, drawn per pixel (no OpenGL): where rays
meet the floor, the box-filtered checker, shadows, footprints and laying a render over it, by
small hand-computed cases."""
from __future__ import annotations

from dataclasses import replace

import numpy as np

from ems.views.floor import (BACKGROUND, DARK, LIGHT, PRINT, TILE, Footprint, Rays, filtered_checker, floor_image,
                             over, rays)

DOWN = np.array([[1.0, 0, 0], [0, 0, 1], [0, -1, 0]])  # camera -> world: looking straight down, image up = -z


def test_rays_from_a_camera_looking_straight_down():
    # 90 degrees of view, 2 x 2 pixels, 2 m up: pixel centres are half way to the edge, so each
    # ray meets the floor 0.5 * tan(45) * 2 m = 1 m off the axis in x and z, sqrt(2^2 + 1 + 1) away
    r = rays(DOWN, 2.0, np.radians(90.0), 2, 2)
    assert r.hits.all()
    metres = r.offset * TILE
    np.testing.assert_allclose(metres[0, 0], [-1.0, -1.0], atol=1e-6)  # top left: -x, and -z (image up)
    np.testing.assert_allclose(metres[1, 1], [1.0, 1.0], atol=1e-6)
    np.testing.assert_allclose(r.distance, np.sqrt(6.0), atol=1e-5)
    # a ray at or above the horizon never meets the floor: it shows the background
    level = np.array([[1.0, 0, 0], [0, 1, 0], [0, 0, 1]])  # looking along -z, level
    r = rays(level, 1.0, np.radians(60.0), 4, 4)
    assert r.hits[2:].all() and not r.hits[:2].any()
    np.testing.assert_allclose(floor_image(r, np.array([0.0, 1.0, 0.0]))[:2], np.broadcast_to(BACKGROUND, (2, 4, 3)))


def _pixel(width_x: float, width_z: float) -> Rays:
    """One pixel whose ray meets the floor under the camera, its footprint (in tiles) as given."""
    w = np.array([[[width_x, width_z]]], np.float32)
    r = rays(DOWN, 2.0, np.radians(1.0), 1, 1)
    return replace(r, offset=np.zeros((1, 1, 2), np.float32), footprint=w, half=w / 2, scale=2 / w)


def test_the_checker_is_dark_light_by_tile_and_grey_when_a_pixel_spans_many():
    # a point-like footprint at tile centres: tile (0, 0) dark, (1, 0), (0, 1), (-1, 0) light, (1, 1) dark
    for (tx, tz), light in (((0, 0), 0.0), ((1, 0), 1.0), ((0, 1), 1.0), ((1, 1), 0.0), ((-1, 0), 1.0)):
        np.testing.assert_allclose(filtered_checker(_pixel(1e-3, 1e-3), np.array([tx + 0.5, tz + 0.5])), [[light]],
                                   atol=1e-3)
    # a footprint of 2 x 2 tiles (a whole period each way) covers exactly half light, half dark
    np.testing.assert_allclose(filtered_checker(_pixel(2.0, 2.0), np.array([0.3, 0.7])), [[0.5]], atol=1e-5)
    # half a tile wide across a tile's edge in x: half on the dark tile (0, 0), half on the light (1, 0)
    np.testing.assert_allclose(filtered_checker(_pixel(0.5, 1e-3), np.array([1.0, 0.5])), [[0.5]], atol=1e-3)
    # a quarter tile across, three quarters on the dark side: a quarter light
    np.testing.assert_allclose(filtered_checker(_pixel(0.5, 1e-3), np.array([0.875, 0.5])), [[0.25]], atol=1e-3)


def test_floor_colours_shadow_and_a_footprint():
    r = rays(DOWN, 2.0, np.radians(60.0), 64, 64, haze=(100.0, 200.0))
    eye = np.array([0.25, 2.0, 0.25])  # above the middle of tile (0, 0): the centre pixels are dark
    plain = floor_image(r, eye)
    np.testing.assert_allclose(plain[32, 32], DARK, atol=1.0)
    colours = {tuple(c) for c in plain.round().reshape(-1, 3).tolist()}
    assert {tuple(DARK.tolist()), tuple(LIGHT.tolist())} <= colours  # both tiles, at their colours
    shaded = floor_image(r, eye, shadow=(0.25, 0.25, 0.3))
    assert (shaded[32, 32] < plain[32, 32] - 20).all()  # darkest under its centre
    np.testing.assert_allclose(shaded[2, 2], plain[2, 2])  # nothing far from it
    printed = floor_image(r, eye, prints=[Footprint(0.25, 0.25, 0.0)])
    assert np.linalg.norm(printed[32, 32] - PRINT) < np.linalg.norm(plain[32, 32] - PRINT) - 40
    np.testing.assert_allclose(printed[2, 2], plain[2, 2])
    # heading 0 runs along z (image rows here): the print is longer down the picture than across
    dark = np.linalg.norm(printed - plain, axis=-1) > 5
    rows, cols = np.flatnonzero(dark.any(1)), np.flatnonzero(dark.any(0))
    assert np.ptp(rows) > 1.6 * np.ptp(cols)


def test_laying_a_premultiplied_render_over_the_floor():
    floor = np.full((2, 3, 3), 200.0, np.float32)
    picture = np.zeros((2, 3, 4), np.uint8)
    picture[0, 1] = [100, 50, 0, 255]  # opaque: the render
    picture[1, 2] = [50, 0, 0, 128]    # half covered (premultiplied): 50 + (1 - 128/255) * 200
    out = over(picture, floor)
    assert out.dtype == np.uint8 and out.shape == (2, 3, 3)
    np.testing.assert_array_equal(out[0, 1], [100, 50, 0])
    np.testing.assert_array_equal(out[1, 2], np.round([50 + 127 / 255 * 200, 127 / 255 * 200, 127 / 255 * 200]))
    np.testing.assert_array_equal(out[0, 0], [200, 200, 200])

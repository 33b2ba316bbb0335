"""Shaded mesh videos of motions, rendered offscreen with pyrender (the ``render`` extra).

The body (:mod:`ems.views.body`: the license-free capsule mannequin, or the SMPL mesh when a
model file is configured) is posed by the motion's rotations on the body's own rest skeleton,
its pelvis raised or lowered by the difference in leg length (as the GLB export does). The
mesh is posed on the CPU and drawn as one primitive a frame: the mannequin (rigid parts) and any
other skinned body by linear blend skinning, an SMPL-family body by ``smplx``
(:mod:`ems.views.smpl`), with its pose-corrective shapes. pyrender draws the body alone, over a
transparent background, and the picture is laid over the floor of :mod:`ems.views.floor` (a
checkered plane drawn per pixel in numpy: the body is always above it, so it never hides the
body), where each foot's contacts (:func:`ems.metrics.planted_feet`) leave a dark footprint from
the frame the foot plants and a soft shadow lies under the pelvis. The camera looks down from
the stick figure's angle (yaw 35°, elevation 20°) and follows the body as
:mod:`ems.views.camera` says; the timeline and captions are the stick scene's (:mod:`ems.views.stick`), the
video writers :mod:`ems.views.video`'s.

Offscreen OpenGL on a CPU-only machine: Mesa's EGL (llvmpipe) by default, or OSMesa with
``PYOPENGL_PLATFORM=osmesa``; the platform must be chosen before PyOpenGL is imported, which
:func:`require` does. A 400 x 400 frame takes ~27 ms on 2 cores
(``python benchmarks/mesh_render_speed.py``).
"""
from __future__ import annotations

import functools
import os

import numpy as np

from ..errors import EmsError
from ..skeleton import Skeleton, forward_kinematics, joint
from .body import Body, default_body, pelvis_height
from .floor import Footprint, Rays, floor_image, over, rays
from .camera import CAMERA, camera_track

YFOV = np.radians(32.0)
TARGET_HEIGHT = 0.85  # metres: the camera looks at this height above the followed point
#: from the target towards the camera: the stick figure's angle (yaw 35 degrees, elevation 20)
VIEW_DIRECTION = CAMERA[2]
INSTALL = ("pip install -e '.[render]' (pyrender-maintained) and an offscreen OpenGL: "
           "apt-get install libegl1 libgl1-mesa-dri (EGL), or libosmesa6 with PYOPENGL_PLATFORM=osmesa")


def require():
    """pyrender, imported with an offscreen platform; one clear error if it cannot be."""
    os.environ.setdefault("PYOPENGL_PLATFORM", "egl")
    try:
        import pyrender  # noqa: F401
    except ImportError as e:
        raise EmsError(f"mesh rendering needs pyrender ({e}): {INSTALL}") from None
    return pyrender


@functools.lru_cache(maxsize=1)
def unavailable() -> str | None:
    """Why shaded rendering cannot run here (no pyrender, no offscreen OpenGL), or None if it can."""
    try:
        pyrender = require()
        pyrender.OffscreenRenderer(8, 8).delete()
    except EmsError as e:
        return str(e)
    except Exception as e:  # noqa: BLE001 - any failure to make a GL context means "not here"
        return f"offscreen OpenGL failed ({type(e).__name__}: {e}); {INSTALL}"
    return None


def pose(motion, body: Body) -> tuple[np.ndarray, np.ndarray]:
    """World rotations (F, 22, 3, 3) and positions (F, 22, 3) of ``body``'s joints playing
    ``motion``: its rotations on the body's rest offsets, the pelvis height matched."""
    skel = motion.skeleton
    offsets = body.rest - body.rest[np.maximum(skel.parents, 0)]
    offsets[0] = 0.0
    root = motion.root + [0.0, body.pelvis_height - pelvis_height(skel.rest_joints()), 0.0]
    positions, glob = forward_kinematics(motion.rotations, root, Skeleton(offsets, skel.parents, skel.names),
                                         return_global=True)
    return glob, positions


def posed_surface(motion, body: Body, glob: np.ndarray, positions: np.ndarray):
    """Frame -> (vertices, normals), each (V, 3) float32, of ``body`` playing ``motion``
    (``glob``, ``positions`` from :func:`pose`): an SMPL-family body posed by ``smplx`` (all frames
    at once, with its pose-corrective shapes; normals from the faces), any other by :func:`skin`
    (normals turned with their joints)."""
    if body.smpl is not None:
        from .body import vertex_normals
        from .smpl import posed_vertices as smpl_vertices

        every = smpl_vertices(body.smpl, motion.rotations, positions[:, 0])
        return lambda f: (every[f], vertex_normals(every[f], body.faces).astype(np.float32))

    def frame(f):
        turns = np.einsum("vk,vkab->vab", body.weights, glob[f][body.joints])
        normals = np.einsum("vab,vb->va", turns, body.normals)
        normals /= np.linalg.norm(normals, axis=1, keepdims=True).clip(1e-12)
        return skin(body, glob[f], positions[f]).astype(np.float32), normals.astype(np.float32)

    return frame


def skin(body: Body, glob: np.ndarray, positions: np.ndarray) -> np.ndarray:
    """Vertex positions (V, 3) of one frame by linear blend skinning (rest frames are world-aligned)."""
    local = body.positions[:, None, :] - body.rest[body.joints]  # (V, 4, 3)
    moved = np.einsum("vkab,vkb->vka", glob[body.joints], local) + positions[body.joints]
    return np.einsum("vk,vka->va", body.weights, moved)


def look_at(eye: np.ndarray, target: np.ndarray) -> np.ndarray:
    """A camera pose (4 x 4, OpenGL: looking down -z, y up) at ``eye`` looking at ``target``."""
    back = eye - target
    back /= np.linalg.norm(back)
    right = np.cross([0.0, 1.0, 0.0], back)
    right /= np.linalg.norm(right)
    pose = np.eye(4)
    pose[:3, :3] = np.stack([right, np.cross(back, right), back], 1)
    pose[:3, 3] = eye
    return pose


def footprints(positions: np.ndarray, fps: float) -> list[tuple[int, Footprint]]:
    """One print per contact interval of each foot (:func:`ems.metrics.planted_feet`), from the ankle
    to the toe where it stood, with the frame it plants; sorted by that frame."""
    from ..contact import contact_intervals

    out = []
    for side, a, b in contact_intervals(positions, fps):
        heel, tip = positions[a:b, joint(f"{side}_ankle")].mean(0), positions[a:b, joint(f"{side}_foot")].mean(0)
        along = tip - heel
        out.append((a, Footprint((heel[0] + tip[0]) / 2, (heel[2] + tip[2]) / 2, float(np.arctan2(along[0], along[2])))))
    return sorted(out, key=lambda p: p[0])


class MeshView:
    """One motion's shaded scene; ``image(i, size)`` renders frame ``i`` as (size, size, 3) uint8."""

    def __init__(self, motion, body: Body | None = None, distance: float = 4.6):
        self.pyrender = pyrender = require()
        self.body = body or default_body(motion.skeleton)
        self.glob, self.positions = pose(motion, self.body)
        self.n_frames = motion.num_frames
        self.track = camera_track(self.positions, motion.fps)
        # the body alone over a transparent background; the floor is drawn per pixel underneath
        self.scene = pyrender.Scene(bg_color=[0.0, 0.0, 0.0, 0.0], ambient_light=[0.35, 0.35, 0.35])
        self.prints = footprints(self.positions, motion.fps)
        self.prints_shown = 0
        # the body: one mesh, posed per frame (one draw: cheaper than a node per part)
        self.body_node = None
        self.surface = posed_surface(motion, self.body, self.glob, self.positions)
        self.body_colours = self._colours(self.body.colours)
        self.camera = self.scene.add(pyrender.PerspectiveCamera(yfov=YFOV), pose=np.eye(4))
        self.light = self.scene.add(pyrender.DirectionalLight(color=np.ones(3), intensity=3.2), pose=np.eye(4))
        self.distance = distance
        self.renderers: dict[int, object] = {}
        self.rays: dict[int, Rays] = {}

    @staticmethod
    def _colours(linear: np.ndarray) -> np.ndarray:
        """Vertex colours as pyrender takes them: linear RGB (its shader applies the display gamma)."""
        return np.c_[np.clip(linear, 0, 1), np.ones(len(linear))].astype(np.float32)

    def _eye(self, f: int) -> tuple[np.ndarray, np.ndarray]:
        """The camera's place and the point it looks at in frame ``f``."""
        cx, cz = self.track[f]
        target = np.array([cx, TARGET_HEIGHT, cz])
        return target + self.distance * VIEW_DIRECTION, target

    def _set_frame(self, f: int) -> None:
        pyrender = self.pyrender
        if self.body_node is not None:
            self.scene.remove_node(self.body_node)
        vertices, normals = self.surface(f)
        body = pyrender.Primitive(positions=vertices, normals=normals, color_0=self.body_colours,
                                  indices=self.body.faces, mode=pyrender.constants.GLTF.TRIANGLES)
        self.body_node = self.scene.add(pyrender.Mesh([body]))
        eye, target = self._eye(f)
        self.scene.set_pose(self.camera, look_at(eye, target))
        self.scene.set_pose(self.light, look_at(target + np.array([1.5, 4.0, 3.0]), target))

    def floor(self, f: int, size: int) -> np.ndarray:
        """The floor of frame ``f`` (:func:`ems.views.floor.floor_image`): its footprints so far
        and the shadow under the pelvis."""
        if size not in self.rays:
            eye, target = self._eye(0)
            self.rays[size] = rays(look_at(eye, target)[:3, :3], float(eye[1]), YFOV, size, size)
        pelvis = self.positions[f, 0]
        radius = 0.32 * float(np.clip(0.9 / max(float(pelvis[1]), 0.3), 0.6, 1.2))
        self.prints_shown = self.prints_at(f)
        return floor_image(self.rays[size], self._eye(f)[0], shadow=(pelvis[0], pelvis[2], radius),
                           prints=[p for _, p in self.prints[:self.prints_shown]])

    def prints_at(self, f: int) -> int:
        """How many footprints frame ``f`` shows: those of the feet planted by then."""
        return sum(start <= f for start, _ in self.prints)

    def image(self, i: int, size: int) -> np.ndarray:
        """Frame ``i`` at ``size`` x ``size`` pixels."""
        return self._render(min(max(int(i), 0), self.n_frames - 1), size)

    def _render(self, f: int, size: int) -> np.ndarray:
        self._set_frame(f)
        try:
            if size not in self.renderers:
                self.renderers[size] = self.pyrender.OffscreenRenderer(size, size)
            picture, _ = self.renderers[size].render(self.scene, flags=self.pyrender.RenderFlags.RGBA)
        except Exception as e:  # an OpenGL context that cannot be made says so here
            raise EmsError(f"offscreen OpenGL failed ({type(e).__name__}: {e}); {INSTALL}") from None
        return over(picture, self.floor(f, size))

    def close(self) -> None:
        """Free the OpenGL contexts (pyrender's renderers)."""
        for r in self.renderers.values():
            r.delete()
        self.renderers.clear()

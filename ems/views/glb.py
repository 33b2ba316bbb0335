"""Animated glTF (GLB) of a motion: a license-free capsule mannequin skinned to the skeleton.

The browser plays the file itself (Gradio's ``gr.Model3D``, Blender, any glTF viewer), so a
motion costs one small file instead of a rendered video. What is in it (glTF 2.0):

* one node per joint of the SMPL-22 skeleton, at its rest offset; the animation drives each
  joint's local rotation and the pelvis's translation, one key per frame (LINEAR, i.e. slerp);
* the body (:mod:`ems.views.body`): by default a mannequin built from capsules, one per bone,
  each rigidly skinned to the joint it hangs from (nothing licensed is shipped); an SMPL /
  SMPL-H / SMPL-X mesh when the user has the model file. Its left limbs are blue and its right
  limbs orange, so "the left hand" can be checked at a glance;
* a checkered floor under the path, the path the pelvis took drawn on it in green (and the
  asked path of the constraints in red), and, above the body, a label of the atomic action that
  is playing (one textured quad per action, shown only during its segment: its scale is 1 then,
  1e-4 otherwise, held by pairs of LINEAR keys 1 ms apart at each change, since several viewers,
  Babylon.js's among them, loop STEP keys of scale wrongly);
* a camera that follows the body (:func:`view_distance`): the pelvis's path averaged over
  :data:`FOLLOW_SECONDS`, seen from the front and :data:`VIEW_PITCH` above, far enough that the
  body fills :data:`BODY_FILL` of the view's height. Viewers that offer a file's cameras
  (Blender, Babylon's sandbox, three.js viewers) start there.

A viewer that ignores the file's cameras and frames the whole scene (Gradio's ``Model3D``, the
demo's) would show a small body in the middle of the floor: ``centred=True`` writes the same
scene under a node ``world`` whose animation moves it back by the camera's path, so the body
stays at the origin and the floor slides under it; the demo shows that file and sets the
viewer's distance to :func:`view_distance`. Its joints carry the same animation as in the other
file; what differs is the ``world`` node and its animation, a camera that stands still, and two
points of no area that mark the scene's bounds around the body (:func:`_add_bounds`).

Rest frames are aligned with the world (as in SMPL), so a joint's inverse bind matrix is a
translation and its animated rotation is exactly ``Motion.quaternions``.
"""
from __future__ import annotations

import functools
import io
import json
import struct
from pathlib import Path

import numpy as np

from ..errors import EmsError
from .body import LEFT_BLUE, RIGHT_ORANGE, WOOD, Body, capsule, default_body, pelvis_height

MAX_LABELS = 64  # one atlas row each; longer timelines get no labels
#: how the body is seen: the vertical field of view (radians) and the pitch of Babylon.js's viewer
#: (the one Gradio's Model3D uses), which the file's camera copies
VIEW_FOV, VIEW_PITCH = 0.8, float(np.radians(15.0))
BODY_FILL = 0.5  # of the view's height, for a standing body
FOLLOW_SECONDS = 1.0  # the camera follows the pelvis's path averaged over this long
LABEL_SIZE = (2.4, 0.3)  # metres, wide and high
TRAIL = (0.16, 0.55, 0.25)  # the pelvis's path on the floor: green
LABEL_SWITCH, LABEL_HIDDEN = 1e-3, 1e-4  # seconds a label takes to switch; its scale while hidden
_F32, _U16, _U32 = 5126, 5123, 5125


def _floor(xz_min: np.ndarray, xz_max: np.ndarray, tile: float = 0.5):
    lo = np.floor((xz_min - 1.0) / tile) * tile
    hi = np.ceil((xz_max + 1.0) / tile) * tile
    xs, zs = np.arange(lo[0], hi[0], tile), np.arange(lo[1], hi[1], tile)
    pos, col, tri = [], [], []
    for a, x in enumerate(xs):
        for c, z in enumerate(zs):
            k = len(pos)
            pos += [[x, 0, z], [x + tile, 0, z], [x + tile, 0, z + tile], [x, 0, z + tile]]
            col += [[0.62] * 3 if (a + c) % 2 else [0.36] * 3] * 4
            tri += [[k, k + 2, k + 1], [k, k + 3, k + 2]]
    return np.array(pos), np.array(col), np.array(tri)


def _add_floor(b, meshes: list, nodes: list, parent: list, xz_min: np.ndarray, xz_max: np.ndarray) -> None:
    """A checkered floor under the path (x, z from ``xz_min`` to ``xz_max``, 1 m beyond) as a mesh,
    its node and the node's place in ``parent`` (a scene's or a node's children)."""
    fp, fc, ft = _floor(xz_min, xz_max)
    meshes.append({"name": "floor", "primitives": [{
        "attributes": {"POSITION": b.accessor(fp.astype(np.float32), "VEC3", 34962, bounds=True),
                       "NORMAL": b.accessor(np.tile(np.float32([0, 1, 0]), (len(fp), 1)), "VEC3", 34962),
                       "COLOR_0": b.accessor(fc.astype(np.float32), "VEC3", 34962)},
        "indices": b.accessor(ft.reshape(-1).astype(np.uint32), "SCALAR", 34963), "material": 0}]})
    nodes.append({"name": "floor", "mesh": len(meshes) - 1})
    parent.append(len(nodes) - 1)


def _add_flat(b, meshes: list, nodes: list, parent: list, name: str, line: np.ndarray, points: np.ndarray,
              colour, y: float, width: float = 0.05, radius: float = 0.14) -> None:
    """A ribbon along ``line`` (N, 2) x, z and a disc at each of ``points`` (M, 2), flat on the
    floor at height ``y``, in one colour, seen from either side: a mesh, its node, and the node's
    place in ``parent`` (a scene's or a node's children)."""
    pos, tri = [], []
    for a, c in zip(line[:-1], line[1:]):
        d = c - a
        n = np.linalg.norm(d)
        if n < 1e-6:
            continue
        side = np.array([-d[1], d[0]]) / n * width / 2
        k = len(pos)
        pos += [[*(a + side)], [*(a - side)], [*(c - side)], [*(c + side)]]
        tri += [[k, k + 1, k + 2], [k, k + 2, k + 3]]
    ring = np.linspace(0, 2 * np.pi, 17)[:-1]
    for p in points:
        k = len(pos)
        pos.append([*p])
        pos += [[p[0] + radius * np.cos(a), p[1] + radius * np.sin(a)] for a in ring]
        tri += [[k, k + 1 + i, k + 1 + (i + 1) % 16] for i in range(16)]
    if not tri:
        return
    xyz = np.array([[x, y, z] for x, z in pos], dtype=np.float32)
    faces = np.array(tri, dtype=np.uint32)
    faces = np.concatenate([faces, faces[:, ::-1]])  # seen from either side
    meshes.append({"name": name, "primitives": [{
        "attributes": {"POSITION": b.accessor(xyz, "VEC3", 34962, bounds=True),
                       "NORMAL": b.accessor(np.tile(np.float32([0, 1, 0]), (len(xyz), 1)), "VEC3", 34962),
                       "COLOR_0": b.accessor(np.tile(np.float32(colour), (len(xyz), 1)), "VEC3", 34962)},
        "indices": b.accessor(faces.reshape(-1), "SCALAR", 34963), "material": 0}]})
    nodes.append({"name": name, "mesh": len(meshes) - 1})
    parent.append(len(nodes) - 1)


def _trail(xz: np.ndarray, step: float = 0.05) -> np.ndarray:
    """The ground path ``xz`` (N, 2) thinned to points at least ``step`` apart (and its end)."""
    keep = [0]
    for k in range(1, len(xz)):
        if np.linalg.norm(xz[k] - xz[keep[-1]]) >= step:
            keep.append(k)
    if keep[-1] != len(xz) - 1:
        keep.append(len(xz) - 1)
    return xz[keep]


def follow_path(xz: np.ndarray, fps: float) -> np.ndarray:
    """Where the camera looks, (F, 2) x, z: the pelvis's ground path ``xz`` averaged over
    :data:`FOLLOW_SECONDS` (the camera keeps the body in view without the pelvis's sway)."""
    from scipy.ndimage import uniform_filter1d

    size = max(1, int(round(FOLLOW_SECONDS * fps)))
    return uniform_filter1d(np.asarray(xz, np.float64), size, axis=0, mode="nearest")


def standing_height(body: Body) -> float:
    """How tall ``body`` stands, feet on the floor (metres)."""
    return body.pelvis_height + float(body.positions[:, 1].max())


def view_distance(height: float) -> float:
    """How far from the body a camera of :data:`VIEW_FOV` stands for a body ``height`` m tall to
    fill :data:`BODY_FILL` of the view's height."""
    return float(height / (BODY_FILL * 2 * np.tan(VIEW_FOV / 2)))


def view_target_height(height: float, labels: bool = True) -> float:
    """The height the camera looks at: halfway up the scene (the floor to the body's top, or to
    its label's top), where a viewer that frames the scene's bounds looks too."""
    return 0.5 * (_label_height(height) + LABEL_SIZE[1] if labels else height)


def _label_height(height: float) -> float:
    return height + 0.15  # the label's bottom edge: above the head


LABEL_PX = (640, 80)  # an atlas row, in pixels: LABEL_SIZE's ratio
LABEL_LINE_PX = 420  # the widest a label's text grows (its box: 1.7 m), which a 1024 px page's narrow view shows


def _label_layout(draw, text: str):
    """How one label is drawn: its lines, font and width in pixels. One line as large as fits in
    :data:`LABEL_LINE_PX` (48 to 34 px), else two lines of 30 px, the second shortened with "…"."""
    from PIL import ImageFont

    for size in (48, 42, 38, 34):
        font = ImageFont.load_default(size=size)
        if draw.textlength(text, font=font) <= LABEL_LINE_PX:
            return [text], font, draw.textlength(text, font=font)
    font = ImageFont.load_default(size=30)
    words, lines = text.split(), [""]
    for word in words:
        joined = f"{lines[-1]} {word}".strip()
        if draw.textlength(joined, font=font) <= LABEL_LINE_PX or not lines[-1]:
            lines[-1] = joined
        elif len(lines) == 1:
            lines.append(word)
        else:
            lines[-1] = joined  # shortened below
    for k, line in enumerate(lines):  # a word longer than a line, or the rest of the text
        while draw.textlength(line, font=font) > LABEL_LINE_PX and len(line) > 1:
            line = line[:-2].rstrip() + "…"
        lines[k] = line
    return lines, font, max(draw.textlength(line, font=font) for line in lines)


@functools.lru_cache(maxsize=8)  # a motion's plain and centred files share it
def label_atlas(texts: tuple[str, ...]) -> tuple[bytes, tuple[float, ...]]:
    """One :data:`LABEL_PX` row per text: dark text on a light rounded box as wide as the text,
    in the middle of the row; returns the PNG and each box's width as a share of the row's."""
    from PIL import Image, ImageDraw

    w, h = LABEL_PX
    img = Image.new("RGBA", (w, h * len(texts)), (255, 255, 255, 0))
    draw = ImageDraw.Draw(img)
    shares = []
    for k, t in enumerate(texts):
        lines, font, width = _label_layout(draw, t)
        box = min(w - 4, width + 36)
        draw.rounded_rectangle([(w - box) / 2, k * h + 4, (w + box) / 2, k * h + h - 4], 14,
                               fill=(255, 255, 255, 225))
        draw.multiline_text((w / 2, k * h + h / 2), "\n".join(lines), fill=(15, 15, 15, 255), font=font,
                            anchor="mm", align="center", spacing=2)
        shares.append(box / w)
    buf = io.BytesIO()
    img.save(buf, format="PNG")
    return buf.getvalue(), tuple(shares)


class _Builder:
    """The binary buffer and the accessor / bufferView lists of a glTF file."""

    def __init__(self):
        self.blob, self.views, self.accessors = bytearray(), [], []

    def view(self, data: bytes, target: int | None = None) -> int:
        self.blob += b"\0" * (-len(self.blob) % 4)
        v = {"buffer": 0, "byteOffset": len(self.blob), "byteLength": len(data)}
        if target:
            v["target"] = target
        self.blob += data
        self.views.append(v)
        return len(self.views) - 1

    def accessor(self, array: np.ndarray, kind: str, target: int | None = None, bounds: bool = False) -> int:
        ctype = {np.float32: _F32, np.uint16: _U16, np.uint32: _U32}[array.dtype.type]
        a = {"bufferView": self.view(np.ascontiguousarray(array).tobytes(), target), "componentType": ctype,
             "count": int(len(array)), "type": kind}
        if bounds:
            flat = array.reshape(len(array), -1)
            a["min"], a["max"] = flat.min(0).tolist(), flat.max(0).tolist()
        self.accessors.append(a)
        return len(self.accessors) - 1


def motion_to_glb(motion, *, body: Body | None = None, labels: bool = True, floor: bool = True,
                  constraints=(), centred: bool = False) -> bytes:
    """The motion as an animated, skinned GLB (bytes); see the module docstring. ``body``: the
    mesh (default: the SMPL body if ``EMS_SMPL_MODEL`` names a model file, else the capsule
    mannequin on the motion's skeleton; see :mod:`ems.views.body`). ``constraints``: the
    timeline's (:mod:`ems.constraints`), whose asked path is drawn on the floor in red.
    ``centred``: the scene moves under a body kept at the origin (for viewers that frame the
    whole scene, like the demo's), the camera standing still, instead of a camera that follows
    the body through a still scene."""
    skel = motion.skeleton
    body = body or default_body(skel)
    parents, names, n_j = skel.parents, skel.names, len(skel.names)
    rest = body.rest  # the bind pose: the T-pose, pelvis at the origin
    offsets = rest - rest[np.maximum(parents, 0)]
    quats = motion.quaternions.astype(np.float32)[:, :, [1, 2, 3, 0]]  # glTF wants (x, y, z, w)
    # another body's legs are longer or shorter: its pelvis goes up or down by the difference
    root = (motion.root + [0.0, body.pelvis_height - pelvis_height(skel.rest_joints()), 0.0]).astype(np.float32)
    height = standing_height(body)
    times = (np.arange(motion.num_frames) / motion.fps).astype(np.float32)
    b = _Builder()
    # joints: node j is joint j; rest translation = offset in the parent's (world-aligned) frame
    nodes = []
    for j in range(n_j):
        node = {"name": names[j], "translation": (rest[j] if j == 0 else offsets[j]).tolist()}
        kids = [c for c in range(n_j) if parents[c] == j]
        if kids:
            node["children"] = kids
        nodes.append(node)
    ibm = np.tile(np.eye(4, dtype=np.float32), (n_j, 1, 1))
    ibm[:, 3, :3] = -rest  # column-major translation(-rest)
    prim = {"attributes": {"POSITION": b.accessor(body.positions, "VEC3", 34962, bounds=True),
                           "NORMAL": b.accessor(body.normals, "VEC3", 34962),
                           "COLOR_0": b.accessor(body.colours, "VEC3", 34962),
                           "JOINTS_0": b.accessor(body.joints, "VEC4", 34962),
                           "WEIGHTS_0": b.accessor(body.weights, "VEC4", 34962)},
            "indices": b.accessor(body.faces.reshape(-1), "SCALAR", 34963), "material": 0}
    meshes = [{"name": body.name, "primitives": [prim]}]
    materials = [{"name": "body", "pbrMetallicRoughness": {"baseColorFactor": [1, 1, 1, 1], "metallicFactor": 0.0,
                                                          "roughnessFactor": 0.7}}]
    skins = [{"joints": list(range(n_j)), "skeleton": 0,
              "inverseBindMatrices": b.accessor(ibm.reshape(n_j, 16), "MAT4")}]
    nodes.append({"name": "body", "mesh": 0, "skin": 0})
    scene = [n_j]  # the skinned body (its own transform is ignored: its joints place it)
    world = [0]  # what stands in the world: the joints, the floor, the paths, the labels
    t_in = b.accessor(times, "SCALAR", bounds=True)
    samplers = [{"input": t_in, "output": b.accessor(root, "VEC3"), "interpolation": "LINEAR"}]
    channels = [{"sampler": 0, "target": {"node": 0, "path": "translation"}}]
    for j in range(n_j):
        samplers.append({"input": t_in, "output": b.accessor(np.ascontiguousarray(quats[:, j]), "VEC4"),
                         "interpolation": "LINEAR"})
        channels.append({"sampler": len(samplers) - 1, "target": {"node": j, "path": "rotation"}})
    line, points = (None, None)
    if constraints:
        from .plan import target_path

        line, points = target_path(constraints)
    if floor:
        xz = root[:, [0, 2]] if line is None else np.concatenate([root[:, [0, 2]], line, points])
        _add_floor(b, meshes, nodes, world, xz.min(0), xz.max(0))
        _add_flat(b, meshes, nodes, world, "where the body went", _trail(root[:, [0, 2]]), np.zeros((0, 2)), TRAIL,
                  y=0.003, width=0.04)
    if line is not None:
        _add_flat(b, meshes, nodes, world, "asked path", line, points, (0.84, 0.15, 0.16), y=0.004)
    gltf = {"asset": {"version": "2.0", "generator": "ems"}, "scene": 0}
    segs = list(motion.segments)
    labelled = labels and 0 < len(segs) <= MAX_LABELS
    if labelled:
        _add_labels(b, gltf, nodes, meshes, materials, samplers, channels, world, segs, root, t_in, height,
                    float(times[-1]))
    look = follow_path(root[:, [0, 2]], motion.fps)
    _add_camera(b, gltf, nodes, samplers, channels, scene, world, look, t_in, height, labelled, centred)
    if centred:
        spread = xz if floor else root[:, [0, 2]]
        _add_bounds(b, meshes, nodes, scene, spread, look, 2 * view_target_height(height, labelled))
    gltf |= {"scenes": [{"nodes": scene}], "nodes": nodes, "meshes": meshes, "materials": materials,
             "skins": skins, "animations": [{"name": motion.name or "motion", "samplers": samplers,
                                             "channels": channels}],
             "accessors": b.accessors, "bufferViews": b.views, "buffers": [{"byteLength": len(b.blob)}]}
    return _pack(gltf, bytes(b.blob))


def _add_camera(b, gltf, nodes, samplers, channels, scene, world, look, t_in, height, labels, centred):
    """The camera that follows the body (module docstring), and where the world's nodes go: in
    the scene as they are, or (``centred``) under a node ``world`` moved back by the camera's path,
    the camera then standing still."""
    distance = view_distance(height)
    gltf["cameras"] = [{"name": "follows the body", "type": "perspective",
                        "perspective": {"yfov": VIEW_FOV, "znear": 0.05, "zfar": 1000.0}}]
    y = view_target_height(height, labels) + distance * np.sin(VIEW_PITCH)
    ahead = distance * np.cos(VIEW_PITCH)  # in front of the body: +z, where a fresh motion faces
    pitch = {"rotation": [float(-np.sin(VIEW_PITCH / 2)), 0.0, 0.0, float(np.cos(VIEW_PITCH / 2))]}
    if centred:
        nodes.append({"name": "world", "children": world})
        back = np.c_[-look[:, 0], np.zeros(len(look)), -look[:, 1]].astype(np.float32)
        samplers.append({"input": t_in, "output": b.accessor(back, "VEC3"), "interpolation": "LINEAR"})
        channels.append({"sampler": len(samplers) - 1, "target": {"node": len(nodes) - 1, "path": "translation"}})
        scene.append(len(nodes) - 1)
        nodes.append({"name": "camera", "camera": 0, "translation": [0.0, float(y), float(ahead)], **pitch})
    else:
        scene.extend(world)
        at = np.c_[look[:, 0], np.full(len(look), y), look[:, 1] + ahead].astype(np.float32)
        nodes.append({"name": "camera", "camera": 0, "translation": at[0].tolist(), **pitch})
        samplers.append({"input": t_in, "output": b.accessor(at, "VEC3"), "interpolation": "LINEAR"})
        channels.append({"sampler": len(samplers) - 1, "target": {"node": len(nodes) - 1, "path": "translation"}})
    scene.append(len(nodes) - 1)


def _add_bounds(b, meshes, nodes, scene, spread: np.ndarray, look: np.ndarray, top: float) -> None:
    """Two points, a box centred on the body from the floor to ``top`` and wider than anything
    the moving world brings into view (``spread``: its x, z; ``look``: the camera's path): a viewer
    that looks at the middle of the scene's bounds (Babylon's, Gradio's) looks at the body, on any
    path. Each point is a triangle of no area: nothing is drawn."""
    reach = float(np.abs(spread[None] - look[:, None]).max()) + 1.5  # the floor reaches 1 m (+ a tile) beyond
    corners = np.float32([[-reach, 0.0, -reach]] * 3 + [[reach, top, reach]] * 3)
    meshes.append({"name": "bounds", "primitives": [{
        "attributes": {"POSITION": b.accessor(corners, "VEC3", 34962, bounds=True)},
        "indices": b.accessor(np.arange(6, dtype=np.uint32), "SCALAR", 34963), "material": 0}]})
    nodes.append({"name": "bounds", "mesh": len(meshes) - 1})
    scene.append(len(nodes) - 1)


def _add_labels(b, gltf, nodes, meshes, materials, samplers, channels, parent, segs, root, t_in, height, end):
    """A label above the body per atomic action, visible during its segment only (``end``: the
    animation's last time)."""
    n = len(segs)
    png, shares = label_atlas(tuple(s.text for s in segs))
    image = b.view(png)
    gltf["images"] = [{"bufferView": image, "mimeType": "image/png"}]
    gltf["samplers"] = [{"magFilter": 9729, "minFilter": 9729}]
    gltf["textures"] = [{"source": 0, "sampler": 0}]
    gltf["extensionsUsed"] = ["KHR_materials_unlit"]
    materials.append({"name": "label", "alphaMode": "BLEND", "doubleSided": False,
                      "extensions": {"KHR_materials_unlit": {}},
                      "pbrMetallicRoughness": {"baseColorTexture": {"index": 0}, "metallicFactor": 0.0}})
    h = LABEL_SIZE[1]
    follow = len(nodes)  # follows the pelvis over the ground at a fixed height
    nodes.append({"name": "labels", "children": []})
    parent.append(follow)
    track = np.c_[root[:, 0], np.full(len(root), _label_height(height), np.float32), root[:, 2]].astype(np.float32)
    samplers.append({"input": t_in, "output": b.accessor(track, "VEC3"),
                     "interpolation": "LINEAR"})
    channels.append({"sampler": len(samplers) - 1, "target": {"node": follow, "path": "translation"}})
    starts = np.array([max(0.0, s.start) for s in segs])
    starts[0] = 0.0
    keys = np.c_[starts, np.r_[starts[1:] - LABEL_SWITCH, end]].reshape(-1)
    for i in range(1, len(keys)):  # strictly rising, as glTF asks, even for actions under 1 ms apart
        keys[i] = max(keys[i], keys[i - 1] + 1e-4)
    key_t = b.accessor(keys.astype(np.float32), "SCALAR", bounds=True)
    for k, s in enumerate(segs):
        top, bottom = k / n, (k + 1) / n  # this label's row of the atlas (glTF's v runs down the image)
        u0, u1 = 0.5 - shares[k] / 2, 0.5 + shares[k] / 2  # and its box, in the middle of the row
        uv = np.float32([[u0, bottom], [u1, bottom], [u1, top], [u0, top]])
        w = LABEL_SIZE[0] * shares[k]
        front = np.float32([[-w / 2, 0, 0], [w / 2, 0, 0], [w / 2, h, 0], [-w / 2, h, 0]])
        back = front[[1, 0, 3, 2]]  # the same label seen from behind, readable
        prim = {"attributes": {"POSITION": b.accessor(np.r_[front, back], "VEC3", 34962, bounds=True),
                               "TEXCOORD_0": b.accessor(np.r_[uv, uv], "VEC2", 34962)},
                "indices": b.accessor(np.uint32([0, 1, 2, 0, 2, 3, 4, 5, 6, 4, 6, 7]), "SCALAR", 34963),
                "material": len(materials) - 1}
        meshes.append({"name": f"label {k}", "primitives": [prim]})
        nodes.append({"name": f"action {k}: {s.text}"[:120], "mesh": len(meshes) - 1, "scale": [LABEL_HIDDEN] * 3})
        nodes[follow]["children"].append(len(nodes) - 1)
        scale = np.full((n, 2, 3), LABEL_HIDDEN, np.float32)  # a pair of keys per action: its start and end
        scale[k] = 1
        samplers.append({"input": key_t, "output": b.accessor(scale.reshape(-1, 3), "VEC3"), "interpolation": "LINEAR"})
        channels.append({"sampler": len(samplers) - 1, "target": {"node": len(nodes) - 1, "path": "scale"}})


def _pack(gltf: dict, blob: bytes) -> bytes:
    """The GLB container: a 12-byte header, a JSON chunk and a BIN chunk, each 4-byte aligned."""
    js = json.dumps(gltf, separators=(",", ":")).encode()
    js += b" " * (-len(js) % 4)
    blob += b"\0" * (-len(blob) % 4)
    total = 12 + 8 + len(js) + 8 + len(blob)
    return (struct.pack("<4sII", b"glTF", 2, total) + struct.pack("<I4s", len(js), b"JSON") + js
            + struct.pack("<I4s", len(blob), b"BIN\0") + blob)


def read_glb(data: bytes) -> tuple[dict, bytes]:
    """The JSON and binary chunks of a GLB (for tests and tools); raises EmsError if malformed."""
    if len(data) < 20 or data[:4] != b"glTF":
        raise EmsError("not a GLB file (no 'glTF' header)")
    _, version, total = struct.unpack_from("<4sII", data, 0)
    if version != 2 or total != len(data):
        raise EmsError(f"GLB header says version {version}, {total} bytes; the file has {len(data)}")
    n, kind = struct.unpack_from("<I4s", data, 12)
    if kind != b"JSON":
        raise EmsError("GLB's first chunk is not JSON")
    gltf = json.loads(data[20:20 + n])
    blob = b""
    if 20 + n < len(data):
        m, kind = struct.unpack_from("<I4s", data, 20 + n)
        blob = data[28 + n:28 + n + m]
    return gltf, blob


def save_glb(path, motion, **kw) -> Path:
    """Write :func:`motion_to_glb` to ``path`` atomically."""
    from ..io import atomic_write_bytes

    path = Path(path)
    if path.suffix.lower() != ".glb":
        raise EmsError(f"{path}: a GLB file name must end in .glb")
    atomic_write_bytes(path, motion_to_glb(motion, **kw))
    return path


def bvh_to_glb(bvh, metres_per_unit: float = 1.0, to_y_up: np.ndarray | None = None, name: str = "motion",
               floor: bool = True) -> bytes:
    """An animated BVH (e.g. a motion on the user's rig, :mod:`ems.rig`) as a GLB: one node per
    joint with the rig's names and hierarchy, rest offsets in metres with y up (glTF's axes: the
    rig's axes turned by ``to_y_up``, its units scaled by ``metres_per_unit``), every joint's
    local rotation and the translation of the root (and of any joint with position channels)
    animated, and a capsule per bone, rigidly skinned,
    left blue and right orange, so the file shows something in any viewer."""
    from scipy.spatial.transform import Rotation

    from ..data.joint_matching import words

    R = np.eye(3) if to_y_up is None else np.asarray(to_y_up, float)
    s = float(metres_per_unit)
    parents, n_j, F = np.asarray(bvh.parents), len(bvh.names), bvh.num_frames
    local = R[None, None] @ bvh.rotations @ R.T[None, None]  # the same motion in glTF's axes
    quats = Rotation.from_matrix(local.reshape(-1, 3, 3)).as_quat().reshape(F, n_j, 4).astype(np.float32)
    offsets = s * bvh.offsets @ R.T
    rest = np.zeros((n_j, 3))
    for j, p in enumerate(parents):
        rest[j] = offsets[j] + (rest[p] if p >= 0 else 0.0)
    roots = [j for j in range(n_j) if parents[j] < 0]
    # the root's translation, and that of any joint with position channels (a pelvis under a dummy root)
    moving = [j for j in range(n_j) if j == roots[0] or any(c.endswith("position") for c in bvh.channels[j])]
    translation = {j: (s * bvh.positions[:, j] @ R.T).astype(np.float32) for j in moving}
    height = float(np.ptp(rest, axis=0).max()) or 1.0
    b = _Builder()
    nodes = []
    for j in range(n_j):
        node = {"name": bvh.names[j], "translation": offsets[j].tolist()}
        kids = [c for c in range(n_j) if parents[c] == j]
        if kids:
            node["children"] = kids
        nodes.append(node)
    parts = []
    for j in range(n_j):
        p = parents[j]
        length = float(np.linalg.norm(rest[j] - rest[max(p, 0)]))
        if p >= 0 and length > 0.01 * height:
            side = words(bvh.names[j])[0]
            colour = LEFT_BLUE if side == "left" else RIGHT_ORANGE if side == "right" else WOOD
            parts.append((rest[p], rest[j], float(np.clip(0.12 * length, 0.006 * height, 0.03 * height)), p, colour))
    pos, nrm, col, jnt, tri, base = [], [], [], [], [], 0
    for a, c, r, attached, colour in parts:
        v, n, t = capsule(a, c, r)
        pos.append(v), nrm.append(n), tri.append(t + base), col.append(np.tile(colour, (len(v), 1)))
        jnt.append(np.full(len(v), attached))
        base += len(v)
    joints4 = np.zeros((base, 4), np.uint16)
    joints4[:, 0] = np.concatenate(jnt)
    weights = np.zeros((base, 4), np.float32)
    weights[:, 0] = 1
    prim = {"attributes": {"POSITION": b.accessor(np.concatenate(pos).astype(np.float32), "VEC3", 34962, bounds=True),
                           "NORMAL": b.accessor(np.concatenate(nrm).astype(np.float32), "VEC3", 34962),
                           "COLOR_0": b.accessor(np.concatenate(col).astype(np.float32), "VEC3", 34962),
                           "JOINTS_0": b.accessor(joints4, "VEC4", 34962),
                           "WEIGHTS_0": b.accessor(weights, "VEC4", 34962)},
            "indices": b.accessor(np.concatenate(tri).reshape(-1).astype(np.uint32), "SCALAR", 34963), "material": 0}
    meshes = [{"name": "bones", "primitives": [prim]}]
    materials = [{"name": "bones", "pbrMetallicRoughness": {"baseColorFactor": [1, 1, 1, 1], "metallicFactor": 0.0,
                                                           "roughnessFactor": 0.7}}]
    ibm = np.tile(np.eye(4, dtype=np.float32), (n_j, 1, 1))
    ibm[:, 3, :3] = -rest  # the rest frames are world-aligned: column-major translation(-rest)
    skins = [{"joints": list(range(n_j)), "skeleton": roots[0], "inverseBindMatrices": b.accessor(ibm.reshape(n_j, 16), "MAT4")}]
    nodes.append({"name": "bones", "mesh": 0, "skin": 0})
    scene = [*roots, n_j]
    t_in = b.accessor((np.arange(F) * bvh.frame_time).astype(np.float32), "SCALAR", bounds=True)
    samplers, channels = [], []
    for j in moving:
        samplers.append({"input": t_in, "output": b.accessor(translation[j], "VEC3"), "interpolation": "LINEAR"})
        channels.append({"sampler": len(samplers) - 1, "target": {"node": j, "path": "translation"}})
    for j in range(n_j):
        samplers.append({"input": t_in, "output": b.accessor(np.ascontiguousarray(quats[:, j]), "VEC4"),
                         "interpolation": "LINEAR"})
        channels.append({"sampler": len(samplers) - 1, "target": {"node": j, "path": "rotation"}})
    if floor:
        world = s * bvh.global_transforms()[1] @ R.T
        _add_floor(b, meshes, nodes, scene, world[..., [0, 2]].min((0, 1)), world[..., [0, 2]].max((0, 1)))
    gltf = {"asset": {"version": "2.0", "generator": "ems"}, "scene": 0, "scenes": [{"nodes": scene}], "nodes": nodes,
            "meshes": meshes, "materials": materials, "skins": skins,
            "animations": [{"name": name, "samplers": samplers, "channels": channels}],
            "accessors": b.accessors, "bufferViews": b.views, "buffers": [{"byteLength": len(b.blob)}]}
    return _pack(gltf, bytes(b.blob))

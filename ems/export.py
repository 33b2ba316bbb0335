"""Exports: the two public file formats other tools read, and reading them back.

``.npz`` (numpy, loads with ``allow_pickle=False``):

=================  ===============================  ==========================================
key                shape / dtype                    meaning
=================  ===============================  ==========================================
``joints``         (F, 22, 3) float32               joint positions, metres, y up, SMPL order
``fps``            () float64                       frames per second
``joint_names``    (22,) str                        SMPL joint names
``segments``       (K,) [text U512, start, end f8]  atomic actions, seconds
``tracks``         (T,) [text, start, end, parts]   actions layered over body parts (optional;
                                                    parts U128 joined by "+", ems.tracks)
``rotations``      (F, 22, 4) float32               local rotations vs the T-pose, (w, x, y, z)
``root``           (F, 3) float32                   pelvis positions, metres
``offsets``        (22, 3) float32                  the skeleton's rest offsets, metres
``parents``        (22,) int                        parent of each joint (-1 for the root)
=================  ===============================  ==========================================

``.bvh``: the SMPL-22 hierarchy in centimetres with a T-pose rest, the root with 6 channels
and every other joint with 3 rotation channels, y up, facing +z; it imports
into Blender (File > Import > Motion Capture) and reads back through :func:`ems.data.bvh.read_bvh`.
Each joint's Euler order puts its bone axis in the middle (the root: heading first), and every
channel is unwrapped over time, so no channel jumps by 360 degrees or through gimbal lock.
BVH has no place for action texts: keep the ``.npz`` (or the JSON timeline) for those.
"""
from __future__ import annotations

import io
import zipfile
from pathlib import Path

import numpy as np

from .data.bvh import Bvh, write_bvh
from .errors import EmsError
from .io import atomic_write_bytes, check_output_path
from .motion import Motion, Segment, Track
from .skeleton import JOINT_NAMES, PARENTS, Skeleton
from .tracks import PARTS

NPZ_KEYS = ("joints", "fps", "joint_names", "segments")
NPZ_SUFFIXES, BVH_SUFFIXES = (".npz",), (".bvh", ".bvh.gz")
MOTION_SUFFIXES = NPZ_SUFFIXES + BVH_SUFFIXES
SEGMENT_DTYPE = np.dtype([("text", "U512"), ("start", "f8"), ("end", "f8")])
TRACK_DTYPE = np.dtype([("text", "U512"), ("start", "f8"), ("end", "f8"), ("parts", "U128")])
_END_SITES_CM = {"head": (0, 10, 0), "left_wrist": (8, 0, 0), "right_wrist": (-8, 0, 0),
                 "left_foot": (0, 0, 5), "right_foot": (0, 0, 5)}


def save_npz(path, motion: Motion) -> Path:
    """Write ``motion`` in the ``.npz`` contract above (atomically)."""
    path = check_output_path(path, NPZ_SUFFIXES)
    segs = np.array([(s.text, s.start, s.end) for s in motion.segments], dtype=SEGMENT_DTYPE)
    arrays = dict(joints=motion.joints.astype(np.float32), fps=np.float64(motion.fps),
                  joint_names=np.array(JOINT_NAMES), segments=segs,
                  offsets=np.asarray(motion.skeleton.offsets, dtype=np.float32),
                  parents=np.asarray(motion.skeleton.parents))
    if motion.tracks:
        arrays["tracks"] = np.array([(t.text, t.start, t.end, "+".join(t.parts)) for t in motion.tracks],
                                    dtype=TRACK_DTYPE)
    if motion.has_rotations:
        arrays.update(rotations=motion.quaternions.astype(np.float32),
                      root=motion.root.astype(np.float32))
    buf = io.BytesIO()
    np.savez(buf, **arrays)
    atomic_write_bytes(path, buf.getvalue())
    return path


def load_npz(path) -> Motion:
    path = Path(path)
    try:
        with np.load(path, allow_pickle=False) as z:
            data = {k: z[k] for k in z.files}
    except FileNotFoundError:
        raise EmsError(f"{path}: no such file") from None
    except (zipfile.BadZipFile, ValueError, OSError, EOFError) as e:
        raise EmsError(f"{path} is not a readable .npz file ({e}); was it written by ems?") from None
    missing = [k for k in NPZ_KEYS if k not in data]
    if missing:
        raise EmsError(f"{path} lacks {missing}: it is not an ems motion file")
    try:
        segments = [Segment(str(t), float(a), float(b)) for t, a, b in data["segments"].tolist()]
        tracks = [Track(str(t), float(a), float(b), tuple(str(p).split("+")))
                  for t, a, b, p in data["tracks"].tolist()] if "tracks" in data else []
        unknown = sorted({p for t in tracks for p in t.parts} - set(PARTS))
        if unknown:
            raise ValueError(f"its tracks name unknown body parts {unknown}")
        skeleton = Skeleton(data["offsets"].astype(np.float64)) if "offsets" in data else None
        if "rotations" in data:
            return Motion.from_quaternions(data["rotations"], data["root"], fps=float(data["fps"]),
                                           skeleton=skeleton, segments=segments, name=path.stem, tracks=tracks)
        return Motion(joints=data["joints"], fps=float(data["fps"]), skeleton=skeleton,
                      segments=segments, name=path.stem, tracks=tracks)
    except KeyError as e:  # rotations without their root
        raise EmsError(f"{path} has rotations but lacks {e}: it is not an ems motion file") from None
    except (ValueError, TypeError, IndexError) as e:
        raise EmsError(f"{path} has malformed motion arrays ({e})") from None


def _rotation_channels(order: str) -> tuple[str, ...]:
    return tuple(f"{axis}rotation" for axis in order)


def euler_order_for_bone(skeleton: Skeleton, j: int) -> str:
    """An Euler order whose middle axis is joint j's bone axis (its child's rest offset, or its
    own for a leaf). Twist about a bone is small, so the middle angle stays far from +-90
    degrees and a bending knee or a raised arm never meets gimbal lock."""
    kids = np.flatnonzero(skeleton.parents == j)
    bone = skeleton.offsets[kids[0]] if len(kids) else skeleton.offsets[j]
    axis = "XYZ"[int(np.argmax(np.abs(bone)))]
    return {"X": "ZXY", "Y": "XYZ", "Z": "XZY"}[axis]


def motion_to_bvh(motion: Motion) -> Bvh:
    """The SMPL-22 BVH (centimetres) of a motion."""
    F = motion.num_frames
    offsets = np.asarray(motion.skeleton.offsets) * 100.0
    offsets[0] = 0.0
    positions = np.broadcast_to(offsets, (F, len(JOINT_NAMES), 3)).copy()
    positions[:, 0] = motion.root * 100.0
    channels = [("Xposition", "Yposition", "Zposition") + _rotation_channels("YXZ")] + \
               [_rotation_channels(euler_order_for_bone(motion.skeleton, j)) for j in range(1, len(JOINT_NAMES))]
    ends = {JOINT_NAMES.index(n): np.array(v, dtype=float) for n, v in _END_SITES_CM.items()}
    return Bvh(list(JOINT_NAMES), PARENTS.copy(), offsets, channels, 1.0 / motion.fps,
               motion.rotations.copy(), positions, ends)


def save_bvh(path, motion: Motion, fps: float | None = None, rig=None, joint_map=None) -> Path:
    """Write ``motion`` as a BVH (resampled with slerp to ``fps`` if given): on the SMPL-22
    hierarchy, or with ``rig`` (a BVH path, BVH bytes or a :class:`Bvh` of the user's character)
    on that rig's own hierarchy, names, rest offsets and channels (:mod:`ems.rig`)."""
    path = check_output_path(path, BVH_SUFFIXES)
    if fps is not None:
        motion = motion.resample(fps)
    if rig is None:
        return write_bvh(path, motion_to_bvh(motion))
    from .rig import motion_on_rig, read_rig

    rig, source = read_rig(rig)
    return write_bvh(path, motion_on_rig(motion, rig, _joint_map(joint_map), source))


def _joint_map(joint_map):
    if joint_map is None or isinstance(joint_map, dict):
        return joint_map
    from .data.joint_matching import read_joint_map

    return read_joint_map(joint_map)


def save_glb_on_rig(path, motion: Motion, rig, joint_map=None, rig_units: str | None = None) -> Path:
    """Write ``motion`` on the user's rig as a GLB (:func:`ems.views.glb.bvh_to_glb`): the rig's
    joints, names and rest offsets in glTF's metres and y up, a capsule per bone (``rig_units``:
    the rig's unit, ``"m"``, ``"cm"``, ``"mm"`` or ``"inch"``, when its height would mislead)."""
    from .data.joint_matching import map_skeleton
    from .rig import motion_on_rig, read_rig, rig_frame
    from .views.glb import bvh_to_glb

    path = check_output_path(path, (".glb",))
    rig, source = read_rig(rig)
    joint_map = _joint_map(joint_map)
    R, metres = rig_frame(rig, map_skeleton(rig, joint_map, source), rig_units)
    animated = motion_on_rig(motion, rig, joint_map, source)
    atomic_write_bytes(path, bvh_to_glb(animated, metres, R, name=motion.name or "motion"))
    return path


def load_motion(path, joint_map=None) -> Motion:
    """Read an ems ``.npz``, or a capture file of any humanoid skeleton (``.bvh`` / ``.bvh.gz``, or an
    ``.amc`` beside its actor's ``.asf``) the way the datasets read theirs
    (:func:`ems.data.files.clip_motion`; ``joint_map``: a dict or a JSON file of SMPL joint -> file joint)."""
    from .data.files import clip_motion, is_capture_file, stem

    path = Path(path)
    if path.name.lower().endswith(".npz"):
        return load_npz(path)
    if is_capture_file(path):
        return clip_motion(str(path), joint_map=_joint_map(joint_map), name=stem(path))
    raise EmsError(f"{path}: unknown motion file type; expected .npz, .bvh, .bvh.gz or .amc")


def check_rig_output(path) -> None:
    """A rig applies to ``.bvh``, ``.bvh.gz`` and ``.glb`` files only."""
    if not Path(path).name.lower().endswith((*BVH_SUFFIXES, ".glb")):
        raise EmsError(f"{path}: a rig (--rig) applies to .bvh, .bvh.gz or .glb output")


def read_rig_for(path, rig, rig_map=None) -> Bvh:
    """The rig (a path, BVH bytes or a :class:`Bvh`) that :func:`save` would write ``path`` on,
    read and its joints matched to SMPL's now (with ``rig_map`` where ems cannot match them
    alone), so that a bad rig fails before any work."""
    from .data.joint_matching import map_skeleton
    from .rig import read_rig

    check_rig_output(path)
    bvh, source = read_rig(rig)
    map_skeleton(bvh, _joint_map(rig_map), source)
    return bvh


def save(motion: Motion, path, fps: float = 30.0, caption: str = "", rig=None, rig_map=None,
         rig_units: str | None = None, view: str = "stick", workers: int = 1) -> Path:
    """Write ``motion`` to ``path`` by its suffix: ``.npz``, ``.bvh`` / ``.bvh.gz`` (at ``fps``),
    ``.glb`` (an animated 3D body, :mod:`ems.views.glb`) or an ``.mp4`` / ``.gif`` video at
    ``fps`` (:mod:`ems.views`, with ``caption``; ``view``: ``"stick"`` figure or shaded ``"mesh"``
    body, :mod:`ems.views.mesh`; ``workers``: processes drawing a stick-figure mp4). With ``rig`` (the BVH of the user's
    character: a path, bytes or a Bvh; ``rig_map`` its joint map if needed) a ``.bvh`` or ``.glb``
    is written on that rig (:mod:`ems.rig`; ``rig_units`` sets the GLB's scale when the rig's
    height would mislead: the ``.bvh`` is in the rig's own units whatever they are)."""
    name = Path(path).name.lower()
    if rig is not None:
        check_rig_output(path)
    if view != "stick":
        from .views import check_view

        check_view(view, path)
    if name.endswith(NPZ_SUFFIXES):
        return save_npz(path, motion)
    if name.endswith(BVH_SUFFIXES):
        return save_bvh(path, motion, fps=fps, rig=rig, joint_map=rig_map)
    if name.endswith(".glb") and rig is not None:
        return save_glb_on_rig(path, motion.resample(fps), rig, rig_map, rig_units)
    if name.endswith(".glb"):
        from .views.glb import save_glb

        return save_glb(path, motion)
    from .views import render_motions

    return render_motions([motion.resample(fps)], path, captions=[caption], view=view, workers=workers)

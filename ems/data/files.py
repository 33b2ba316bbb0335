"""One path from a capture file to a :class:`~ems.motion.Motion` on the SMPL-22 skeleton.

Capture comes as BVH (``.bvh``, ``.bvh.gz``: :mod:`ems.data.bvh`) or as Acclaim motion files
(``.amc``, each moving a skeleton of an ``.asf`` file: :mod:`ems.data.acclaim`). Either is read
into the same arrays (:class:`~ems.data.bvh.Bvh`), which :func:`ems.data.humanoid.bvh_to_motion`
maps onto SMPL-22 by what its joints are. Every data source of :mod:`ems.data` loads its clips
through :func:`clip_motion`.

An AMC file names no skeleton: :func:`find_asf` takes the ASF of its folder whose name begins
its own (``HDM_bd.asf`` for ``HDM_bd_squat1Reps_001_120.amc``; CMU's ``07.asf`` for
``07_01.amc``), or the folder's only ASF.

Capture does not always stand on height 0 (about a tenth of the HDM05 takes are 5-16 cm off).
``floor=True`` finds the floor of each clip from its feet (:func:`floor_height`) and moves the
clip onto height 0.
"""
from __future__ import annotations

import os
import re
from pathlib import Path

import numpy as np

from ..errors import EmsError
from ..motion import Motion
from ..skeleton import joint
from .bvh import Bvh, read_bvh, read_bvh_header

#: the file endings a capture file may have
SUFFIXES = (".bvh", ".bvh.gz", ".amc")
#: how high the lowest foot joint (ankle or toe) is above the floor when a foot is planted: the
#: toe joint of the retargeted Bandai-Namco body stands 4.2 cm high, HDM05's 3.5 cm
FOOT_JOINT_CLEARANCE = 0.04


def is_capture_file(path: str | os.PathLike) -> bool:
    name = str(path).lower()
    return any(name.endswith(s) for s in SUFFIXES)


def stem(path: str | os.PathLike) -> str:
    """The file name without its capture ending: ``walk.bvh.gz`` -> ``walk``."""
    name = Path(path).name
    for s in SUFFIXES:
        if name.lower().endswith(s):
            return name[:-len(s)]
    return name


def find_asf(amc: str | os.PathLike) -> Path:
    """The ASF skeleton an AMC file moves (see the module docstring); a clear error if none fits."""
    amc = Path(amc)
    asfs = sorted(p for p in amc.parent.glob("*") if p.suffix.lower() == ".asf")
    if not asfs:
        raise EmsError(f"{amc}: an AMC motion needs its actor's ASF skeleton beside it, and {amc.parent} "
                       "holds no .asf file")
    fits = [a for a in asfs if re.match(re.escape(a.stem.lower()) + r"([_\-.]|$)", amc.stem.lower())]
    if fits:
        return max(fits, key=lambda a: len(a.stem))
    if len(asfs) == 1:
        return asfs[0]
    raise EmsError(f"{amc}: cannot tell which of the {len(asfs)} ASF files of {amc.parent} it moves "
                   f"({', '.join(a.name for a in asfs[:4])}...): name the ASF so that the AMC's name "
                   "begins with it (HDM_bd.asf for HDM_bd_walk_001.amc)")


def read_capture(path: str | os.PathLike, skeleton: str | os.PathLike | None = None,
                 fps: float | None = None) -> Bvh:
    """A capture file as arrays: a BVH, or an AMC on ``skeleton`` (default :func:`find_asf`) at
    ``fps`` (default: from its name, else 120)."""
    path = Path(path)
    if path.suffix.lower() == ".amc":
        from .acclaim import read_acclaim

        return read_acclaim(path, skeleton or find_asf(path), fps)
    if fps is not None:
        raise EmsError(f"{path}: a BVH states its own frame rate; fps is only for AMC files")
    return read_bvh(path)


def capture_length(path: str | os.PathLike, fps: float | None = None) -> tuple[int, float]:
    """``(frames, frame_time)`` of a capture file, read cheaply (the header; an AMC's frame lines)."""
    path = Path(path)
    if path.suffix.lower() != ".amc":
        return read_bvh_header(path)
    from .acclaim import AcclaimError, amc_fps

    try:
        with path.open("rb") as f:
            frames = sum(1 for line in f if line.strip().isdigit())
    except OSError as e:
        raise AcclaimError(path, f"cannot be read ({e.strerror})") from None
    if not frames:
        raise AcclaimError(path, "no frames: this is not an AMC motion file (or it is empty)")
    return frames, 1.0 / amc_fps(path, fps)


def floor_height(joints: np.ndarray) -> float:
    """The floor under a clip (F, 22, 3), y up: where its lowest foot joint is in the lowest 5 % of
    frames, less :data:`FOOT_JOINT_CLEARANCE` (a jump's flight or a raised foot does not count)."""
    feet = [joint(n) for n in ("left_ankle", "right_ankle", "left_foot", "right_foot")]
    lowest = joints[:, feet, 1].min(axis=1)
    return float(np.percentile(lowest, 5)) - FOOT_JOINT_CLEARANCE


def clip_motion(path: str, start: float | None = None, end: float | None = None, joint_map: dict | None = None,
                name: str = "", skeleton: str | None = None, fps: float | None = None,
                floor: bool = False, kind: str | None = None) -> Motion:
    """A capture clip on SMPL-22: the whole file, or its ``[start, end)`` seconds; on the floor
    when ``floor`` (see the module docstring). A ``.npy`` file is joint positions of dataset
    ``kind`` (HumanML3D / KIT-ML ``new_joints/{id}.npy``: :func:`ems.data.joint_files.joints_motion`)."""
    from .humanoid import bvh_to_motion

    if str(path).lower().endswith(".npy"):  # hook (HumanML3D source): joint-position files
        from .joint_files import joints_motion

        m = joints_motion(path, kind or "humanml3d", name=name or Path(path).stem)
    else:
        m = bvh_to_motion(read_capture(path, skeleton, fps), name=name or stem(path), joint_map=joint_map)
    if start is not None:
        a, b = int(round(start * m.fps)), min(m.num_frames, int(round(end * m.fps)))
        if b - a < 2:
            raise EmsError(f"{name or path}: the span {start:g}-{end:g} s holds fewer than 2 frames of the file")
        m = m.crop(a, b)
    if floor:
        m = m.raised(-floor_height(m.joints))
    return m

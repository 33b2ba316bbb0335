"""Acclaim skeleton and motion files (ASF + AMC), read into the same arrays as a BVH.

An ASF file describes one actor's skeleton: ``:units`` (``length`` is a scale the lengths were
multiplied by, CMU's and HDM05's 0.45 turning inches into their units; ``angle`` is ``deg`` or
``rad``), ``:root`` (the order of its AMC values, e.g. ``TX TY TZ RX RY RZ``, and its ``axis``
order), ``:bonedata`` (per bone: ``direction``, ``length``, ``axis ax ay az ORDER`` and the
``dof`` it moves in) and ``:hierarchy`` (``parent child child ...`` lines). An AMC file holds
the frames: a frame number, then one line per moving bone, ``name value value ...`` in its dof
order.

A bone's rotation is ``L = C M C^-1``: ``C`` from its ``axis`` (applied in the given order,
about fixed axes: ``XYZ`` is ``Rz @ Ry @ Rx``), ``M`` from its AMC values (in its dof order, the
same way). A bone's world rotation is its parent's times ``L``, and its far end lies
``length * direction`` from its start, turned by that rotation (the convention of CMU's own
viewer). :func:`read_acclaim` returns a :class:`~ems.data.bvh.Bvh` whose joint ``k`` is bone
``k``'s start (the CMU names then say what each joint is: ``lfemur`` starts at the hip,
``ltibia`` at the knee, ``lhumerus`` at the shoulder), so everything that reads BVH,
:mod:`ems.data.humanoid` first, reads Acclaim files too. Lengths are divided by the ``length``
scale; the unit that is left (inches for CMU and HDM05) is found from the body's height, as for
any BVH.

AMC files do not state their frame rate. It is taken from ``fps`` when given, else from an
HDM05-style name ending in a take and a capture rate (``HDM_bd_squat1Reps_001_120.amc``), else it
is 120 (CMU's and HDM05's rate: CMU's ``13_24.amc`` is subject 13, take 24, at 120 fps).

>>> bvh = read_acclaim("HDM_bd_squat1Reps_001_120.amc", "HDM_bd.asf")     # doctest: +SKIP
>>> bvh.fps, bvh.names[:3]                                               # doctest: +SKIP
(120.0, ['root', 'lhipjoint', 'lfemur'])
"""
from __future__ import annotations

import os
import re
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from scipy.spatial.transform import Rotation

from ..errors import BvhError
from .bvh import Bvh

#: the frame rate of an AMC whose name does not end in one (CMU's and HDM05's)
DEFAULT_AMC_FPS = 120.0
#: the rates a ``_NNN`` at the end of an AMC's name is read as
CAPTURE_RATES = (24, 25, 30, 48, 50, 60, 100, 120, 200, 240, 250, 360, 480)
_DOFS = ("rx", "ry", "rz", "tx", "ty", "tz")


class AcclaimError(BvhError):
    """An ASF or AMC file that cannot be read: names the file and, where known, the line."""


@dataclass
class Bone:
    name: str
    direction: np.ndarray  # (3,) unit vector at rest, world frame
    length: float
    axis: np.ndarray  # (3,) degrees about x, y, z
    axis_order: str  # e.g. "XYZ"
    dofs: tuple[str, ...] = ()


@dataclass
class AsfSkeleton:
    """The content of an ASF file."""

    path: str
    length_scale: float
    degrees: bool
    root_order: tuple[str, ...]  # the root's AMC values, e.g. ("tx", "ty", "tz", "rx", "ry", "rz")
    root_axis_order: str
    root_orientation: np.ndarray  # (3,) in the file's angle unit
    bones: dict[str, Bone] = field(default_factory=dict)
    parents: dict[str, str] = field(default_factory=dict)  # bone -> parent bone (or "root")

    def order(self) -> list[str]:
        """The bones, parents before children, root first (the hierarchy's order)."""
        kids: dict[str, list[str]] = {}
        for child, parent in self.parents.items():
            kids.setdefault(parent, []).append(child)
        out, todo = [], ["root"]
        while todo:
            b = todo.pop(0)
            out.append(b)
            todo[:0] = kids.get(b, [])
        return out


def _read_text(path: Path, what: str) -> list[str]:
    try:
        raw = path.read_bytes()
    except FileNotFoundError:
        raise AcclaimError(path, f"no such {what} file") from None
    except IsADirectoryError:
        raise AcclaimError(path, f"is a directory, not an {what} file") from None
    except OSError as e:
        raise AcclaimError(path, f"cannot be read ({e.strerror})") from None
    return raw.decode("latin-1").splitlines()  # HDM05's headers hold non-UTF-8 bytes


def _floats(tokens, n: int, fail, what: str, i: int) -> list[float]:
    try:
        vals = [float(t) for t in tokens[:n]]
    except ValueError:
        vals = []
    if len(vals) != n:
        fail(f"{what} needs {n} numbers", i)
    return vals


def read_asf(path: str | os.PathLike) -> AsfSkeleton:
    """Read an ASF skeleton. Raises :class:`AcclaimError` naming the file and line."""
    path = Path(path)
    lines = _read_text(path, "ASF")

    def fail(msg, i):
        raise AcclaimError(path, msg, i + 1)

    skel = AsfSkeleton(str(path), 1.0, True, ("tx", "ty", "tz", "rx", "ry", "rz"), "XYZ", np.zeros(3))
    section, bone, seen_bonedata = None, None, False
    for i, line in enumerate(lines):
        tokens = line.split()
        if not tokens or tokens[0].startswith("#"):
            continue
        key = tokens[0].lower()
        if key.startswith(":"):
            section = key
            seen_bonedata |= section == ":bonedata"
            if section == ":name" or section == ":version":
                section = None
            continue
        if section == ":units":
            if key == "length":
                skel.length_scale = _floats(tokens[1:], 1, fail, "length", i)[0]
                if not skel.length_scale > 0:
                    fail("the length unit must be positive", i)
            elif key == "angle":
                unit = tokens[1].lower() if len(tokens) > 1 else ""
                if unit not in ("deg", "rad"):
                    fail(f"the angle unit must be deg or rad, got {unit or 'nothing'}", i)
                skel.degrees = unit == "deg"
        elif section == ":root":
            if key == "order":
                order = tuple(t.lower() for t in tokens[1:])
                if not order or any(t not in _DOFS for t in order) or len(set(order)) != len(order):
                    fail(f"the root order must list TX TY TZ RX RY RZ in some order, got {' '.join(tokens[1:])}", i)
                skel.root_order = order
            elif key == "axis":
                if len(tokens) < 2 or sorted(tokens[1].upper()) != ["X", "Y", "Z"]:
                    fail("the root axis must be an order of X, Y and Z, e.g. XYZ", i)
                skel.root_axis_order = tokens[1].upper()
            elif key == "orientation":
                skel.root_orientation = np.array(_floats(tokens[1:], 3, fail, "orientation", i))
        elif section == ":bonedata":
            if key == "begin":
                bone = {"line": i}
            elif key == "end":
                if bone is None:
                    fail("'end' without 'begin'", i)
                for need in ("name", "direction", "length", "axis"):
                    if need not in bone:
                        fail(f"bone {bone.get('name', '?')} has no '{need}'", bone["line"])
                if bone["name"] in skel.bones or bone["name"] == "root":
                    fail(f"bone {bone['name']} is defined twice", bone["line"])
                d = np.asarray(bone["direction"])
                norm = np.linalg.norm(d)
                skel.bones[bone["name"]] = Bone(bone["name"], d / norm if norm > 0 else d, bone["length"],
                                                np.asarray(bone["axis"]), bone["axis_order"], bone.get("dof", ()))
                bone = None
            elif bone is None:
                continue  # between blocks
            elif key == "name":
                if len(tokens) < 2:
                    fail("a bone needs a name", i)
                bone["name"] = tokens[1]
            elif key == "direction":
                bone["direction"] = _floats(tokens[1:], 3, fail, "direction", i)
            elif key == "length":
                bone["length"] = _floats(tokens[1:], 1, fail, "length", i)[0]
            elif key == "axis":
                bone["axis"] = _floats(tokens[1:], 3, fail, "axis", i)
                order = tokens[4].upper() if len(tokens) > 4 else "XYZ"
                if sorted(order) != ["X", "Y", "Z"]:
                    fail(f"the axis order must be an order of X, Y and Z, got {order}", i)
                bone["axis_order"] = order
            elif key == "dof":
                dofs = tuple(t.lower() for t in tokens[1:])
                if "l" in dofs:
                    fail("bone length changes (dof l) are not supported", i)
                if any(d not in _DOFS for d in dofs) or len(set(dofs)) != len(dofs):
                    fail(f"dof must list some of rx ry rz tx ty tz, got {' '.join(tokens[1:])}", i)
                bone["dof"] = dofs
        elif section == ":hierarchy":
            if key in ("begin", "end"):
                continue
            parent = tokens[0]
            if parent != "root" and parent not in skel.bones:
                fail(f"the hierarchy names {parent}, which is not a bone of :bonedata", i)
            for child in tokens[1:]:
                if child not in skel.bones:
                    fail(f"the hierarchy names {child}, which is not a bone of :bonedata", i)
                if child in skel.parents:
                    fail(f"bone {child} has two parents in the hierarchy", i)
                skel.parents[child] = parent
    if not seen_bonedata or not skel.bones:
        raise AcclaimError(path, "no :bonedata section with bones: this is not an ASF skeleton file")
    if bone is not None:
        raise AcclaimError(path, f"bone {bone.get('name', '?')} is not closed by 'end' (file truncated?)")
    orphans = [b for b in skel.bones if b not in skel.parents]
    if orphans:
        raise AcclaimError(path, f"bones missing from :hierarchy: {', '.join(orphans[:5])}")
    if len(skel.order()) != len(skel.bones) + 1:
        raise AcclaimError(path, "the :hierarchy has a loop or bones not reached from root")
    return skel


def _euler(order: str, values_xyz: np.ndarray, degrees: bool) -> np.ndarray:
    """Rotation matrices of angles about x, y, z (..., 3) applied in ``order`` about fixed axes."""
    idx = ["XYZ".index(c) for c in order.upper()]
    return Rotation.from_euler(order.lower(), values_xyz[..., idx], degrees=degrees).as_matrix()


def amc_fps(path: str | os.PathLike, fps: float | None = None) -> float:
    """An AMC's frame rate: ``fps`` when given, else the capture rate of an HDM05-style name ending in
    ``_<take>_<rate>`` (``..._001_120.amc``), else :data:`DEFAULT_AMC_FPS`."""
    if fps is not None:
        if not fps > 0:
            raise AcclaimError(path, f"the frame rate must be positive, got {fps}")
        return float(fps)
    m = re.search(r"_\d+_(\d+)$", Path(path).stem)
    return float(m.group(1)) if m and int(m.group(1)) in CAPTURE_RATES else DEFAULT_AMC_FPS


def read_amc(path: str | os.PathLike, skeleton: AsfSkeleton) -> tuple[dict[str, np.ndarray], bool, int]:
    """The frames of an AMC file: bone -> (F, values) in its dof order (the root's in its order),
    whether its angles are in degrees, and its number of frames."""
    path = Path(path)
    lines = _read_text(path, "AMC")

    def fail(msg, i):
        raise AcclaimError(path, msg, i + 1)

    degrees = skeleton.degrees
    counts = {b.name: len(b.dofs) for b in skeleton.bones.values()}
    counts["root"] = len(skeleton.root_order)
    frames: list[dict[str, list[float]]] = []
    for i, line in enumerate(lines):
        tokens = line.split()
        if not tokens or tokens[0].startswith("#"):
            continue
        if tokens[0].startswith(":"):
            word = tokens[0].upper()
            if word in (":DEGREES", ":RADIANS"):
                degrees = word == ":DEGREES"
            continue
        if len(tokens) == 1 and tokens[0].isdigit():
            frames.append({})
            continue
        if not frames:
            fail(f"expected a frame number before '{tokens[0]}': this is not an AMC motion file", i)
        name = tokens[0]
        if name not in counts:
            fail(f"'{name}' is not a bone of the skeleton {Path(skeleton.path).name} (is this the "
                 "actor's own ASF?)", i)
        if len(tokens) - 1 != counts[name]:
            fail(f"{name} has {len(tokens) - 1} values, its skeleton gives it {counts[name]} dof "
                 f"(a mismatched ASF, or a corrupt frame)", i)
        try:
            frames[-1][name] = [float(t) for t in tokens[1:]]
        except ValueError:
            fail(f"{name} has a value that is not a number", i)
    if not frames:
        raise AcclaimError(path, "no frames: this is not an AMC motion file (or it is empty)")
    moving = [n for n, c in counts.items() if c]
    out = {}
    for name in moving:
        try:
            values = np.array([f[name] for f in frames], dtype=np.float64)
        except KeyError:
            bad = next(k for k, f in enumerate(frames) if name not in f)
            raise AcclaimError(path, f"frame {bad + 1} has no values for {name} (file truncated?)") from None
        if not np.isfinite(values).all():
            raise AcclaimError(path, f"{name} has values that are not finite")
        out[name] = values
    return out, degrees, len(frames)


def read_acclaim(amc: str | os.PathLike, asf: str | os.PathLike | AsfSkeleton,
                 fps: float | None = None) -> Bvh:
    """An AMC motion on its ASF skeleton, as a :class:`~ems.data.bvh.Bvh` (see the module
    docstring): joint k at bone k's start, lengths divided by the ASF's length scale."""
    skel = asf if isinstance(asf, AsfSkeleton) else read_asf(asf)
    values, degrees, F = read_amc(amc, skel)
    order = skel.order()
    index = {b: k for k, b in enumerate(order)}
    J = len(order)
    scale = 1.0 / skel.length_scale
    parents = np.array([-1] + [index[skel.parents[b]] for b in order[1:]])
    offsets = np.zeros((J, 3))
    for k, b in enumerate(order[1:], 1):
        p = skel.parents[b]
        if p != "root":
            offsets[k] = skel.bones[p].direction * skel.bones[p].length * scale
    rotations = np.broadcast_to(np.eye(3), (F, J, 3, 3)).copy()
    positions = np.broadcast_to(offsets, (F, J, 3)).copy()

    def local(dofs, vals, axis_order, axis):
        """L = C M C^-1 of one bone (or the root) over all frames."""
        rot = np.zeros((len(vals), 3))
        for k, d in enumerate(dofs):
            if d[0] == "r":
                rot[:, "xyz".index(d[1])] = vals[:, k]
        letters = "".join(d[1] for d in dofs if d[0] == "r").upper()
        missing = "".join(c for c in "XYZ" if c not in letters)
        M = _euler(letters + missing, rot, degrees)
        C = _euler(axis_order, np.asarray(axis, float)[None], skel.degrees)[0]
        return C @ M @ C.T

    if "root" in values:
        v = values["root"]
        rotations[:, 0] = local(skel.root_order, v, skel.root_axis_order, skel.root_orientation)
        for k, d in enumerate(skel.root_order):
            if d[0] == "t":
                positions[:, 0, "xyz".index(d[1])] = v[:, k] * scale
    for b, v in values.items():
        if b == "root":
            continue
        bone, k = skel.bones[b], index[b]
        if any(d[0] == "r" for d in bone.dofs):
            rotations[:, k] = local(bone.dofs, v, bone.axis_order, bone.axis)
        t = np.zeros((F, 3))
        for c, d in enumerate(bone.dofs):
            if d[0] == "t":
                t[:, "xyz".index(d[1])] = v[:, c] * scale
        if t.any():
            C = _euler(bone.axis_order, bone.axis[None], skel.degrees)[0]
            positions[:, k] += t @ C.T
    kids = set(parents[1:].tolist())
    end_sites = {k: skel.bones[b].direction * skel.bones[b].length * scale
                 for k, b in enumerate(order) if k and k not in kids}
    channels = [("Xposition", "Yposition", "Zposition", "Xrotation", "Yrotation", "Zrotation")] + \
               [("Xrotation", "Yrotation", "Zrotation")] * (J - 1)
    return Bvh(list(order), parents, offsets, channels, 1.0 / amc_fps(amc, fps), rotations, positions, end_sites)

"""Matching a humanoid skeleton's joints to SMPL's 22 by what each joint is.

A file's joints are matched to SMPL's 22 by their names' words (side: ``Left``, ``L``, ``_l``,
``.L``, a leading ``l`` as in CMU's ``lhumerus``; part: ``UpLeg`` / ``thigh`` / ``femur`` for the
hip, ``Leg`` / ``calf`` / ``shin`` for the knee, ``ForeArm`` / ``lowerarm`` for the elbow, ...)
and by their place in the chain from the root: the elbow is the wrist's parent, the shoulder
the elbow's, the collar the shoulder's when that is not a spine joint, the pelvis the joint
where the two legs meet. So Bandai-Namco, CMU (both its ASF-converted and MotionBuilder-friendly
names), the classic Biovision example (``LeftHip``, ``LeftKnee``, ``LeftAnkle``), Mixamo (``mixamorig:``), SMPL, Unreal-mannequin-like (``pelvis``, ``thigh_l``,
``calf_l``) and Blender-style (``.L`` / ``.R``) skeletons map without a table per convention.
Fingers, twist bones, props and dummy roots are not on those chains and are ignored. A user
map (``{"left_hip": "MyThigh.L", ...}``, SMPL joint -> file joint) overrides any joint.

Joints the model needs and the skeleton lacks are placed on the bones around them, as the
Bandai-Namco ``spine3`` is: a missing third (or second) spine joint evenly between the last
spine joint and the neck, a missing collar halfway from the top of the spine to the shoulder,
a missing toe joint at the ankle's End Site (as in the classic Biovision ``LeftAnkle`` files).
"""
from __future__ import annotations

import json
import re
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..errors import EmsError
from ..skeleton import JOINT_NAMES
from .bvh import Bvh

SIDES = ("left", "right")
#: a joint name's part words (after the side is taken out) -> what the joint is
PARTS = [
    ("finger", r"(thumb|index|middle|ring|pinky|little|finger|carpal|metacarpal)"),
    ("end", r"(end|nub|site|tip)$"),
    ("twist", r"(twist|roll|helper|ik|pole|target|prop|weapon)"),
    ("wrist", r"(hand|wrist|palm)$"),
    ("elbow", r"(forearm|lowerarm|elbow|radius|ulna)"),
    ("shoulder", r"(upperarm|humerus|^arm$)"),
    ("collar", r"(clavicle|collar|shoulder)"),
    ("hip", r"(upleg|upperleg|thigh|femur|hipjoint|^hip$)"),
    ("knee", r"(lowerleg|calf|shin|knee|tibia|^leg$)"),
    ("ankle", r"(foot|ankle)$"),
    ("toe", r"(toe|toes|toebase|ball)"),
    ("head", r"head$"),
    ("neck", r"neck"),
    ("spine", r"(spine|chest|back|thorax|torso|abdomen|waist)"),
    ("pelvis", r"(hips|pelvis|^hip$|root)"),
]


SIDED = ("finger", "twist", "wrist", "elbow", "shoulder", "collar", "hip", "knee", "ankle", "toe")


def words(name: str) -> tuple[str | None, str]:
    """(side or None, the name's other words joined, lower case) of a joint name."""
    base = name.split(":")[-1].split("|")[-1]
    base = re.sub(r"^(bip0?1|b_|def[-_]|mixamorig|j_)[\s_]*", "", base, flags=re.I)
    parts = [p for p in re.split(r"[\s_.:-]+|(?<=[a-z0-9])(?=[A-Z])|(?<=[A-Z])(?=[A-Z][a-z])", base) if p]
    low = [p.lower() for p in parts]
    side = None
    for k, w in enumerate(low):
        if w in ("left", "l", "lf", "lft"):
            side, low = "left", low[:k] + low[k + 1:]
            break
        if w in ("right", "r", "rt", "rgt"):
            side, low = "right", low[:k] + low[k + 1:]
            break
    rest = re.sub(r"\d+", "", "".join(low))
    if side is None and len(rest) > 2 and rest[0] in "lr" and _part(rest[1:]) in SIDED:
        side, rest = ("left" if rest[0] == "l" else "right"), rest[1:]  # CMU's lhumerus, rfemur
    return side, rest


def _part(rest: str) -> str | None:
    for part, pattern in PARTS:
        if re.search(pattern, rest):
            return part
    return None


@dataclass(frozen=True)
class Mapping:
    """SMPL joint -> the file joint it is (an index), the two file joints it lies between
    (``(a, b, t)``: ``t`` of the way from a to b), or the End Site of a file joint (``("end", j,
    offset)``: a toe that is only an ankle's End Site), and the convention the names suggest."""

    joints: dict
    convention: str

    def positions(self, pos: np.ndarray, rot: np.ndarray | None = None) -> np.ndarray:
        """SMPL-22 positions (F, 22, 3) from a file's world joint positions (F, J, 3) and world
        rotations (F, J, 3, 3; None: the rest pose, where every rotation is the identity)."""
        out = []
        for name in JOINT_NAMES:
            j = self.joints[name]
            if isinstance(j, (int, np.integer)):
                out.append(pos[:, j])
            elif j[0] == "end":
                turn = np.broadcast_to(np.eye(3), (len(pos), 3, 3)) if rot is None else rot[:, j[1]]
                out.append(pos[:, j[1]] + np.einsum("fab,b->fa", turn, j[2]))
            else:
                out.append((1 - j[2]) * pos[:, j[0]] + j[2] * pos[:, j[1]])
        return np.stack(out, 1)


def convention(names: list[str]) -> str:
    """What the joint names look like (a report, not used for the mapping itself)."""
    joined = " ".join(names)
    if set(JOINT_NAMES) <= set(names):
        return "SMPL"
    if "mixamorig" in joined.lower():
        return "Mixamo"
    if "UpperLeg_L" in names and "Toes_L" in names:
        return "Bandai-Namco"
    if re.search(r"\b(LHipJoint|LeftUpLeg|lhumerus|lfemur)\b", joined):
        return "CMU"
    if {"LeftHip", "LeftKnee", "LeftAnkle", "LeftWrist"} <= set(names):
        return "Biovision"
    if re.search(r"\b(thigh_l|calf_l|upperarm_l)\b", joined, re.I):
        return "Unreal"
    if re.search(r"\.(L|R)\b", joined):
        return "Blender"
    return "other humanoid"


def map_skeleton(bvh: Bvh, user_map: dict | None = None, source: str = "this BVH") -> Mapping:
    """Match a BVH's joints to SMPL's 22 (see the module docstring); one clear error if it cannot."""
    names, parents = bvh.names, bvh.parents
    user_map = dict(user_map or {})
    unknown = sorted(set(user_map) - set(JOINT_NAMES))
    absent = sorted(v for v in user_map.values() if v not in names)
    if unknown or absent:
        raise EmsError(f"the joint map names {'SMPL joints that do not exist: ' + ', '.join(unknown) if unknown else ''}"
                       f"{'; ' if unknown and absent else ''}{'file joints that ' + source + ' lacks: ' + ', '.join(absent) if absent else ''}"
                       f"; the SMPL joints are {', '.join(JOINT_NAMES)}")
    if set(JOINT_NAMES) <= set(names) and not user_map:
        return Mapping({n: names.index(n) for n in JOINT_NAMES}, "SMPL")
    info = [words(n) for n in names]
    part = [_part(rest) for _, rest in info]
    length = np.linalg.norm(bvh.offsets, axis=1)

    def ancestors(j):
        out = []
        while parents[j] >= 0:
            j = int(parents[j])
            out.append(j)
        return out

    def solid_parent(j):  # the nearest ancestor that is not at the same place
        for a in ancestors(j):
            if length[j] > 1e-9:
                return a
            j = a
        return None

    found: dict = {k: names.index(v) for k, v in user_map.items()}

    def first(p, side=None):
        cands = [j for j in range(len(names)) if part[j] == p and (side is None or info[j][0] == side)]
        return min(cands, key=lambda j: len(ancestors(j))) if cands else None

    for side in SIDES:
        s = side + "_"
        wrist = found.get(s + "wrist", first("wrist", side))
        if wrist is not None:
            found.setdefault(s + "wrist", wrist)
            elbow = found.setdefault(s + "elbow", next((a for a in ancestors(wrist) if part[a] == "elbow"),
                                                       solid_parent(wrist)))
            shoulder = found.setdefault(s + "shoulder", next((a for a in ancestors(elbow) if part[a] == "shoulder"),
                                                             solid_parent(elbow)))
            up = solid_parent(shoulder)
            if up is not None and info[up][0] == side and part[up] not in ("spine", "neck", "pelvis"):
                found.setdefault(s + "collar", up)
        ankle = found.get(s + "ankle", first("ankle", side))
        if ankle is not None:
            found.setdefault(s + "ankle", ankle)
            knee = found.setdefault(s + "knee", next((a for a in ancestors(ankle) if part[a] == "knee"),
                                                     solid_parent(ankle)))
            found.setdefault(s + "hip", next((a for a in ancestors(knee) if part[a] == "hip" and length[a] > 1e-9),
                                             solid_parent(knee)))
            toes = [j for j in range(len(names)) if ankle in ancestors(j) and part[j] not in ("end", "twist")]
            toe = next((j for j in toes if part[j] == "toe"), toes[0] if toes else None)
            if toe is not None:
                found.setdefault(s + "foot", toe)
            elif ankle in bvh.end_sites and np.linalg.norm(bvh.end_sites[ankle]) > 1e-9:
                found.setdefault(s + "foot", ("end", ankle, np.asarray(bvh.end_sites[ankle], float)))
    limbs = ("left_wrist", "right_wrist", "left_ankle", "right_ankle", "left_hip", "right_hip")
    head = found.get("head", first("head"))
    if all(n in found for n in limbs) and head is not None:
        found["head"] = head
        legs = [{found[s + "_hip"], *ancestors(found[s + "_hip"])} for s in SIDES]
        pelvis = found.setdefault("pelvis", max(legs[0] & legs[1], key=lambda j: len(ancestors(j)), default=None))
        necks = [a for a in ancestors(head) if part[a] == "neck"]  # the lowest is SMPL's neck (CMU has two)
        neck = found.setdefault("neck", necks[-1] if necks else solid_parent(head))
        if pelvis is not None and neck is not None:
            chain = [a for a in reversed(ancestors(neck)) if pelvis in ancestors(a) and length[a] > 1e-9]
            if chain and length[neck] <= 1e-9 and all(length[a] <= 1e-9 for a in ancestors(neck)[:ancestors(neck).index(chain[-1])]):
                chain = chain[:-1]  # the neck sits where the last spine joint is (CMU's Spine1 / Neck)
            _place_spine(found, chain, pelvis, neck)
            for side in SIDES:  # a missing collar: halfway from the top of the spine to the shoulder
                if side + "_collar" not in found and side + "_shoulder" in found:
                    found[side + "_collar"] = (_as_index(found["spine3"]), found[side + "_shoulder"], 0.5)
    missing = [n for n in JOINT_NAMES if found.get(n) is None]
    if missing:
        start = {n: (names[found[n]] if isinstance(found.get(n), (int, np.integer)) else "FILE JOINT NAME")
                 for n in JOINT_NAMES}
        raise EmsError(f"{source}: cannot tell which of its joints are the SMPL joints {', '.join(missing)} "
                       f"(its joints: {', '.join(names)}). Write a joint map, a JSON file of SMPL joint -> "
                       f"joint name, and pass it as joint_map; start from: {json.dumps(start)}")
    return Mapping({n: found[n] for n in JOINT_NAMES}, convention(names))


def _place_spine(found: dict, chain: list[int], pelvis: int, neck: int) -> None:
    """spine1-3 from the spine joints between the pelvis and the neck (bottom up); the ones a
    skeleton lacks evenly between its last spine joint and the neck (Bandai's spine3 halfway)."""
    n = len(chain)
    if n >= 3:
        picks = [chain[0], chain[(n - 1) // 2], chain[-1]]
    elif n == 2:
        picks = [chain[0], chain[1], (chain[1], neck, 0.5)]
    elif n == 1:
        picks = [chain[0], (chain[0], neck, 1 / 3), (chain[0], neck, 2 / 3)]
    else:
        picks = [(pelvis, neck, 0.25), (pelvis, neck, 0.5), (pelvis, neck, 0.75)]
    for name, pick in zip(("spine1", "spine2", "spine3"), picks):
        found.setdefault(name, pick)


def _as_index(j):
    return j if isinstance(j, (int, np.integer)) else j[0]


def read_joint_map(path) -> dict:
    """A user joint map: a JSON object of SMPL joint -> file joint name."""
    path = Path(path)
    try:
        data = json.loads(path.read_text(encoding="utf-8"))
    except FileNotFoundError:
        raise EmsError(f"{path}: no such joint map file") from None
    except (UnicodeDecodeError, json.JSONDecodeError) as e:
        raise EmsError(f"{path} is not valid JSON ({e})") from None
    if not isinstance(data, dict) or not all(isinstance(k, str) and isinstance(v, str) for k, v in data.items()):
        raise EmsError(f'{path} must hold a JSON object of SMPL joint -> file joint name, e.g. {{"left_hip": "LThigh"}}')
    return data

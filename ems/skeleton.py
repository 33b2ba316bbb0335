"""The model's skeleton: SMPL's 22 body joints (docs/data.md), forward and inverse kinematics.

Every motion in ``ems`` lives on this skeleton: joint order and parents are SMPL's, y is up,
units are metres, the rest pose is a T-pose facing +z with the body's left on +x, and every
joint frame is aligned with the world in the rest pose (as in SMPL). A :class:`Skeleton` adds
the rest offsets (bone vectors in the parent's frame); the Bandai-Namco skeleton retargeted
onto this layout (:mod:`ems.data.retarget`) is the default one.
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

JOINT_NAMES = (
    "pelvis", "left_hip", "right_hip", "spine1", "left_knee", "right_knee", "spine2",
    "left_ankle", "right_ankle", "spine3", "left_foot", "right_foot", "neck", "left_collar",
    "right_collar", "head", "left_shoulder", "right_shoulder", "left_elbow", "right_elbow",
    "left_wrist", "right_wrist",
)
PARENTS = np.array([-1, 0, 0, 0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 9, 9, 12, 13, 14, 16, 17, 18, 19])
NUM_JOINTS = len(JOINT_NAMES)
LEFT = tuple(i for i, n in enumerate(JOINT_NAMES) if n.startswith("left_"))
RIGHT = tuple(i for i, n in enumerate(JOINT_NAMES) if n.startswith("right_"))
#: joint index -> its mirror image (left <-> right, centre joints map to themselves)
MIRROR = np.array([JOINT_NAMES.index(n.replace("left_", "@").replace("right_", "left_")
                                     .replace("@", "right_")) for n in JOINT_NAMES])
FEET = tuple(JOINT_NAMES.index(n) for n in ("left_ankle", "right_ankle", "left_foot", "right_foot"))


#: rest offsets (m) of the Bandai-Namco actors' skeleton retargeted onto SMPL-22
#: (ems.data.retarget.smpl_skeleton of any Bandai clip; tests check the two agree)
BANDAI_OFFSETS = [
    [0.0, 0.0, 0.0], [0.064694, -0.021925, 0.0], [-0.064694, -0.021925, 0.0], [0.0, 0.157357, 0.0],
    [0.0, -0.390811, 0.0], [-2.3e-05, -0.390811, 0.000402], [0.0, 0.089846, -0.004062],
    [0.0, -0.409854, 0.0], [0.0, -0.409854, 0.0], [0.0, 0.081887, 0.0], [0.0, 0.0, 0.117543],
    [0.0, 0.0, 0.117543], [0.0, 0.081887, 0.0], [0.049804, 0.048055, -0.002427],
    [-0.049804, 0.048058, -0.002427], [0.0, 0.064567, 0.0], [0.053481, 0.0, 0.0],
    [-0.053481, 0.0, 0.0], [0.243286, 0.0, 0.0], [-0.243289, -3e-06, 0.0], [0.222916, 0.0, 0.0],
    [-0.222915, 1e-06, 0.0],
]


def joint(name: str) -> int:
    """Index of an SMPL joint by name, e.g. ``joint("left_wrist") == 20``."""
    return JOINT_NAMES.index(name)


@dataclass(frozen=True, eq=False)
class Skeleton:
    """Rest offsets (J, 3) in metres of the SMPL-22 layout (``offsets[0]`` is unused)."""

    offsets: np.ndarray
    parents: np.ndarray = field(default_factory=lambda: PARENTS.copy())
    names: tuple = JOINT_NAMES

    def __post_init__(self):
        if np.shape(self.offsets) != (len(self.names), 3):
            raise ValueError(f"skeleton offsets must be ({len(self.names)}, 3), got {np.shape(self.offsets)}")

    @property
    def bone_lengths(self) -> np.ndarray:
        return np.linalg.norm(self.offsets[1:], axis=-1)

    def rest_joints(self) -> np.ndarray:
        """Joint positions (J, 3) of the T-pose with the pelvis at the origin."""
        return forward_kinematics(np.broadcast_to(np.eye(3), (1, len(self.names), 3, 3)),
                                  np.zeros((1, 3)), self)[0]

    def to_dict(self) -> dict:
        return {"offsets": np.asarray(self.offsets).round(6).tolist(), "names": list(self.names),
                "parents": np.asarray(self.parents).tolist()}

    @classmethod
    def from_dict(cls, d: dict) -> "Skeleton":
        return cls(np.asarray(d["offsets"], dtype=np.float64), np.asarray(d["parents"]), tuple(d["names"]))

    def mirrored(self) -> "Skeleton":
        """The skeleton reflected in x (left <-> right): offsets of a joint's mirror, x negated."""
        off = self.offsets[MIRROR] * np.array([-1.0, 1.0, 1.0])
        return Skeleton(off, self.parents, self.names)


DEFAULT_SKELETON = Skeleton(np.array(BANDAI_OFFSETS))


def skeleton_from_joints(joints: np.ndarray, template: Skeleton | None = None,
                         iterations: int = 30) -> Skeleton:
    """A rigid rest skeleton for joint positions (F, 22, 3), T-pose oriented like ``template``.

    Bone lengths are the medians measured in ``joints``. Single bones keep the template's
    T-pose directions (IK reproduces them whatever they are). Sibling bones (the pelvis's hips and
    spine1, spine3's neck and collars) also need the right angles between them, which differ
    from dataset to dataset: they are fitted by generalized Procrustes over the frames, then
    turned as one rigid set to best match the template's directions, so "rest" still means the
    template's T-pose.
    """
    template = template or DEFAULT_SKELETON
    p = template.parents
    lengths = np.median(np.linalg.norm(joints[:, 1:] - joints[:, p[1:]], axis=-1), axis=0)
    dirs = template.offsets[1:] / np.linalg.norm(template.offsets[1:], axis=-1, keepdims=True)
    offsets = np.concatenate([np.zeros((1, 3)), dirs * lengths[:, None]])
    for j in range(len(p)):
        kids = np.flatnonzero(p == j)
        if len(kids) < 2:
            continue
        seen = joints[:, kids] - joints[:, j:j + 1]  # (F, K, 3)
        rest = offsets[kids].copy()
        for _ in range(iterations):
            r = _align(np.broadcast_to(rest, seen.shape), seen)  # rest -> seen, per frame
            new = np.einsum("fba,fkb->fka", r, seen).mean(0)  # seen brought back to rest
            new *= lengths[kids - 1, None] / np.maximum(np.linalg.norm(new, axis=-1, keepdims=True), 1e-12)
            done = np.abs(new - rest).max() < 1e-9
            rest = new
            if done:
                break
        turn = _align(rest[None], offsets[kids][None])[0]  # the fitted set, T-pose oriented
        offsets[kids] = rest @ turn.T
    return Skeleton(offsets, p.copy(), template.names)


def forward_kinematics(rotations, root, skeleton: Skeleton, return_global: bool = False):
    """Joint positions from local rotations (..., J, 3, 3) and root positions (..., 3).

    Works on numpy arrays and torch tensors. With ``return_global`` also returns the world
    rotations (..., J, 3, 3).
    """
    is_np = isinstance(rotations, np.ndarray)
    if is_np:
        offsets = np.asarray(skeleton.offsets, dtype=rotations.dtype)
        stack = np.stack
    else:
        import torch

        offsets = torch.as_tensor(skeleton.offsets, dtype=rotations.dtype, device=rotations.device)
        stack = torch.stack
    glob = [None] * len(skeleton.parents)
    pos = [None] * len(skeleton.parents)
    for j, p in enumerate(skeleton.parents):
        if p < 0:
            glob[j], pos[j] = rotations[..., j, :, :], root
        else:
            glob[j] = glob[p] @ rotations[..., j, :, :]
            pos[j] = pos[p] + (glob[p] @ offsets[j][:, None])[..., 0]
    joints = stack(pos, -2)
    return (joints, stack(glob, -3)) if return_global else joints


def _align(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Rotations (..., 3, 3) best mapping vector sets a -> b (..., K, 3) (Kabsch, no reflection).

    For K == 1 this is the shortest-arc rotation from a to b.
    """
    if a.shape[-2] == 1:
        u = a[..., 0, :] / np.linalg.norm(a[..., 0, :], axis=-1, keepdims=True)
        v = b[..., 0, :] / np.linalg.norm(b[..., 0, :], axis=-1, keepdims=True)
        axis = np.cross(u, v)
        c = (u * v).sum(-1)[..., None, None]
        k = np.zeros(axis.shape + (3,))
        k[..., 0, 1], k[..., 0, 2], k[..., 1, 2] = -axis[..., 2], axis[..., 1], -axis[..., 0]
        k[..., 1, 0], k[..., 2, 0], k[..., 2, 1] = axis[..., 2], -axis[..., 1], axis[..., 0]
        opposite = c[..., 0, 0] < -1 + 1e-8
        out = np.eye(3) + k + k @ k / (1 + np.where(opposite, 1.0, c[..., 0, 0]))[..., None, None]
        if opposite.any():  # 180 degrees: rotate about any axis perpendicular to u
            perp = np.cross(u[opposite], np.array([1.0, 0.0, 0.0]))
            weak = np.linalg.norm(perp, axis=-1) < 1e-6
            perp[weak] = np.cross(u[opposite][weak], np.array([0.0, 1.0, 0.0]))
            perp /= np.linalg.norm(perp, axis=-1, keepdims=True)
            out[opposite] = 2 * perp[..., :, None] * perp[..., None, :] - np.eye(3)
        return out
    h = np.swapaxes(a, -1, -2) @ b
    u, _, vt = np.linalg.svd(h)
    d = np.sign(np.linalg.det(np.swapaxes(vt, -1, -2) @ np.swapaxes(u, -1, -2)))
    fix = np.ones(u.shape[:-1])
    fix[..., -1] = d
    return np.swapaxes(vt, -1, -2) @ (fix[..., :, None] * np.swapaxes(u, -1, -2))


def inverse_kinematics(joints: np.ndarray, skeleton: Skeleton) -> np.ndarray:
    """Local rotations (F, J, 3, 3) that pose ``skeleton`` like ``joints`` (F, J, 3).

    Each joint's world rotation aligns its rest bones to the observed ones (Kabsch over all its
    children, the shortest arc for one child); leaves keep their parent's rotation. Positions of
    every joint with rigid children are reproduced exactly; twist about a single bone is not
    observable from positions, so it is chosen minimal (as HumanML3D's IK does).
    """
    F, J = joints.shape[:2]
    children = [np.flatnonzero(skeleton.parents == j) for j in range(J)]
    glob = np.empty((F, J, 3, 3))
    local = np.empty((F, J, 3, 3))
    for j in range(J):  # parents come before children
        p = skeleton.parents[j]
        parent_glob = np.broadcast_to(np.eye(3), (F, 3, 3)) if p < 0 else glob[:, p]
        kids = children[j]
        if len(kids) == 0:
            glob[:, j] = parent_glob
        else:
            rest = np.broadcast_to(skeleton.offsets[kids], (F, len(kids), 3))
            seen = joints[:, kids] - joints[:, j:j + 1]
            # express observed bones in the parent's frame, then align rest -> observed
            seen_local = np.einsum("fba,fkb->fka", parent_glob, seen)
            r = _align(rest, seen_local)
            glob[:, j] = parent_glob @ r
        local[:, j] = np.swapaxes(parent_glob, -1, -2) @ glob[:, j]
    return local

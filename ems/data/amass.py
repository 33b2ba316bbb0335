"""AMASS motions (SMPL-H G ``*.npz``, docs/data.md) as SMPL-22 :class:`~ems.motion.Motion` objects.

A file holds ``poses`` (T, 156) axis-angle (3 global orientation, 63 for body joints 1-21 in
SMPL order, then the hands, ignored here), ``trans`` (T, 3) metres, ``betas``, ``gender`` and
``mocap_framerate``. AMASS is z up; ``ems`` is y up, so the world is turned by -90 degrees
about x (AMASS +z -> ems +y, AMASS +y -> ems -z), which left-multiplies the global orientation
and rotates ``trans``. SMPL's joint frames are world-aligned in its rest pose, as in ``ems``'s
T-pose, so the body axis-angles are the local rotations as they are.

The pelvis. SMPL rotates the body about the pelvis joint, so the pelvis sits at
``trans + J0(betas)``, J0 being the rest pelvis of the subject's shape (not rotated by the
global orientation). J0 needs the license-gated SMPL-H model: give ``body_model`` (a SMPL-H
``model.npz``, or a folder holding ``{gender}/model.npz`` as AMASS's ``smplh`` folder does) and
the root is the exact pelvis; without it the root is ``trans`` itself, off from the pelvis by
that constant per-subject J0 (height and a fixed horizontal shift), which changes no rotation
and no velocity. Joints come from forward kinematics on ``ems``'s default skeleton, not the
subject's body shape. Files are read with ``allow_pickle=False``, always.
"""
from __future__ import annotations

from pathlib import Path

import numpy as np
from scipy.spatial.transform import Rotation

from ..errors import DataNotFound, EmsError
from ..motion import Motion
from ..skeleton import NUM_JOINTS

#: AMASS (z up) -> ems (y up): -90 degrees about x
Z_UP_TO_Y_UP = np.array([[1.0, 0.0, 0.0], [0.0, 0.0, 1.0], [0.0, -1.0, 0.0]])
BODY_POSE = 3 * NUM_JOINTS  # global orientation + 21 body joints = 66 numbers


def _read_npz(path: Path, what: str) -> dict:
    """The arrays of an ``.npz``; arrays that only unpickling could read are left out."""
    if not path.is_file():
        raise DataNotFound(f"{what} {path} does not exist.")
    out = {}
    try:
        with np.load(path, allow_pickle=False) as z:
            for k in z.files:
                try:
                    out[k] = z[k]
                except ValueError:  # an object array: ems never unpickles
                    pass
    except (ValueError, OSError, EOFError) as e:
        raise EmsError(f"{path}: not a readable .npz file ({e}).") from None
    return out


def _gender(value) -> str:
    g = np.asarray(value).reshape(-1)[0] if np.size(value) else ""
    return (g.decode() if isinstance(g, bytes) else str(g)).strip().lower()


def pelvis_offset(body_model, betas: np.ndarray, gender: str = "neutral") -> np.ndarray:
    """The rest pelvis J0 (3,) of a SMPL-H body of shape ``betas``, in the model's frame:
    ``J_regressor[0] @ (v_template + shapedirs @ betas)``."""
    path = Path(body_model).expanduser()
    if path.is_dir():
        path = path / gender / "model.npz"
    m = _read_npz(path, "SMPL-H body model")
    try:
        v, dirs, reg = m["v_template"], m["shapedirs"], m["J_regressor"]
    except KeyError as e:
        raise EmsError(f"{path}: not a SMPL-H model file (no {e.args[0]!r}).") from None
    b = np.zeros(dirs.shape[-1])
    n = min(len(b), len(np.ravel(betas)))
    b[:n] = np.ravel(betas)[:n]
    return reg[0] @ (v + dirs @ b)


def load_amass(path, fps: float | None = None, *, body_model=None) -> Motion:
    """An AMASS ``*.npz`` as a y-up SMPL-22 motion at its mocap rate, or resampled to ``fps``.

    The root is the pelvis if ``body_model`` is given, else ``trans`` (see the module notes).
    """
    path = Path(path).expanduser()
    d = _read_npz(path, "AMASS file")
    for key in ("poses", "trans"):
        if key not in d:
            raise EmsError(f"{path}: not an AMASS motion file: no {key!r} array readable without unpickling "
                           f"(it has {', '.join(sorted(d)) or 'nothing'}).")
    poses, trans = np.asarray(d["poses"], dtype=np.float64), np.asarray(d["trans"], dtype=np.float64)
    if poses.ndim != 2 or poses.shape[1] < BODY_POSE or poses.shape[1] % 3 or len(poses) < 1:
        raise EmsError(f"{path}: 'poses' must be (T, 156) axis-angles (at least {BODY_POSE} per frame), "
                       f"got {poses.shape}.")
    if trans.shape != (len(poses), 3):
        raise EmsError(f"{path}: 'trans' must be ({len(poses)}, 3) like 'poses', got {trans.shape}.")
    rate_key = next((k for k in ("mocap_framerate", "mocap_frame_rate") if k in d), None)
    rate = float(np.ravel(d[rate_key])[0]) if rate_key and np.size(d[rate_key]) == 1 else float("nan")
    if not (np.isfinite(rate) and rate > 0):
        raise EmsError(f"{path}: 'mocap_framerate' must be one positive number of frames per second, "
                       f"got {d.get(rate_key, 'nothing')!r}.")
    if not (np.isfinite(poses[:, :BODY_POSE]).all() and np.isfinite(trans).all()):
        raise EmsError(f"{path}: 'poses' or 'trans' holds NaN or infinite values.")
    T = len(poses)
    rotations = Rotation.from_rotvec(poses[:, :BODY_POSE].reshape(-1, 3)).as_matrix()
    rotations = rotations.reshape(T, NUM_JOINTS, 3, 3)
    rotations[:, 0] = Z_UP_TO_Y_UP @ rotations[:, 0]
    root = trans
    if body_model is not None:
        gender = _gender(d.get("gender", "neutral"))
        root = trans + pelvis_offset(body_model, d.get("betas", np.zeros(0)), gender)
    m = Motion(rotations, root @ Z_UP_TO_Y_UP.T, fps=rate, name=path.stem)
    return m if fps is None else m.resample(fps)

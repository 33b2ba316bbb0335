"""A motion: one object, several lazily computed views (features <-> rotations <-> joints).

>>> m = Motion(rotations, root, fps=30)                  # doctest: +SKIP
>>> m.joints.shape                                      # (F, 22, 3), computed on first use
>>> m.resample(12.5).features()                         # the model's representation
>>> Motion.from_features(f, transform).joints           # and back
>>> ems.export.save(m, "out.bvh")                        # writers and renderers live outside: ems.export, ems.views

A motion is built from local rotations + root positions (the primary form), from features, or
from joint positions alone (e.g. HumanML3D's ``new_joints``), in which case rotations are
recovered by inverse kinematics on first use. Every view is computed once and cached; motions
are treated as immutable (methods return new motions).
"""
from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property
from typing import Iterable, Sequence

import numpy as np

from .errors import EmsError
from .rotations import interpolate_linear, interpolate_quats, matrix_to_quat, quat_to_matrix, \
    continuous_quats, resample_times, rot_y
from .skeleton import DEFAULT_SKELETON, NUM_JOINTS, Skeleton, forward_kinematics, \
    inverse_kinematics, skeleton_from_joints


def same_rate(a: float, b: float) -> bool:
    """Frame rates equal up to the rounding of a file's frame time."""
    return abs(a - b) <= 1e-5 * max(a, b)


@dataclass(frozen=True)
class Segment:
    """An atomic action of a motion: its text and its time span in seconds."""

    text: str
    start: float
    end: float

    @property
    def duration(self) -> float:
        return self.end - self.start

    def shifted(self, dt: float) -> "Segment":
        return Segment(self.text, self.start + dt, self.end + dt)


@dataclass(frozen=True)
class Track:
    """An action layered over part of the body while the main timeline plays (:mod:`ems.tracks`):
    its text, its time span in seconds from the timeline's start, and the body parts it owns
    (names of :data:`ems.tracks.PARTS`)."""

    text: str
    start: float
    end: float
    parts: tuple[str, ...]

    @property
    def duration(self) -> float:
        return self.end - self.start

    def shifted(self, dt: float) -> "Track":
        return Track(self.text, self.start + dt, self.end + dt, self.parts)

    def to_json(self) -> dict:
        return {"text": self.text, "start": self.start, "end": self.end, "parts": list(self.parts)}


def as_tracks(items: Iterable) -> tuple[Track, ...]:
    """Tracks from Track objects or (text, start, end, parts) tuples (parts: names, or one name);
    the parts are checked where tracks are layered (:func:`ems.tracks.check_tracks`)."""
    out = []
    for t in items:
        if not isinstance(t, Track):
            text, start, end, parts = t
            t = Track(str(text), float(start), float(end), (parts,) if isinstance(parts, str) else tuple(parts))
        out.append(t)
    return tuple(out)


def as_segments(items: Iterable) -> tuple[Segment, ...]:
    """Segments from Segment-like objects (``.text``, ``.start``, ``.end``) or (text, start, end) tuples."""
    return tuple(s if isinstance(s, Segment) else
                 Segment(str(s.text), float(s.start), float(s.end)) if hasattr(s, "text") else
                 Segment(str(s[0]), float(s[1]), float(s[2])) for s in items)


class Motion:
    """A motion on the SMPL-22 skeleton (y up, metres) at ``fps`` frames per second."""

    def __init__(self, rotations: np.ndarray | None = None, root: np.ndarray | None = None, *,
                 fps: float, skeleton: Skeleton | None = None, segments: Sequence = (),
                 joints: np.ndarray | None = None, name: str = "", tracks: Sequence[Track] = (),
                 known_features: tuple | None = None, generation: dict | None = None):
        """``known_features``: ``(transform, features)`` these rotations were decoded from, returned by
        :meth:`features` as they are (bit for bit) for a transform of the same settings.
        ``generation``: how a generated motion was made (seed, deterministic, plant_feet), else None.
        ``tracks``: the body-part tracks layered over it (:class:`Track`), shown beside its segments."""
        if rotations is None and joints is None:
            raise ValueError("a Motion needs rotations and root positions, or joint positions")
        if rotations is not None:
            rotations = np.asarray(rotations, dtype=np.float64)
            if rotations.ndim != 4 or rotations.shape[1:] != (NUM_JOINTS, 3, 3):
                raise ValueError(f"rotations must be (F, {NUM_JOINTS}, 3, 3), got {rotations.shape}")
            root = np.asarray(root, dtype=np.float64)
            if root.shape != (len(rotations), 3):
                raise ValueError(f"root must be ({len(rotations)}, 3), got {root.shape}")
            self.__dict__["rotations"] = rotations
            self.__dict__["root"] = root
        if joints is not None:
            joints = np.asarray(joints, dtype=np.float64)
            if joints.ndim != 3 or joints.shape[1:] != (NUM_JOINTS, 3):
                raise ValueError(f"joints must be (F, {NUM_JOINTS}, 3), got {joints.shape}")
            self.__dict__["joints"] = joints
        if not fps > 0:
            raise ValueError(f"fps must be positive, got {fps}")
        self.fps = float(fps)
        self._has_rotations = rotations is not None  # the primary form; views computed later don't change it
        self._skeleton = skeleton
        self.segments = as_segments(segments)
        self.tracks = as_tracks(tracks)
        self.name = name
        self.generation = generation
        self._known_features = known_features
        if self.num_frames < 1:
            raise EmsError("a motion needs at least one frame")

    # -- construction ----------------------------------------------------------------------
    @classmethod
    def from_features(cls, features: np.ndarray, transform, *, skeleton: Skeleton | None = None,
                      segments: Sequence = (), name: str = "", generation: dict | None = None,
                      tracks: Sequence[Track] = ()) -> "Motion":
        """The motion described by raw (unnormalised) features, starting at the origin."""
        rotations, root = transform.motion_parts(features)
        return cls(rotations, root, fps=transform.fps, skeleton=skeleton, segments=segments, name=name, tracks=tracks,
                   known_features=(transform, np.asarray(features, dtype=np.float64)), generation=generation)

    @classmethod
    def from_quaternions(cls, quats: np.ndarray, root: np.ndarray, **kw) -> "Motion":
        return cls(quat_to_matrix(np.asarray(quats, dtype=np.float64)), root, **kw)

    def derive(self, *, rotations=None, root=None, joints=None, **fields) -> "Motion":
        """This motion with some parts replaced and every other field kept (shared, not copied):
        ``fps``, ``skeleton``, ``segments``, ``tracks``, ``name``, ``generation`` (how it was made,
        also after a crop, a new frame rate or a move: so a constrained motion stays one, and is not
        edited one action at a time), and the decoded features while the poses are this motion's own. New poses are ``rotations`` with ``root``,
        or ``joints``; a new ``skeleton`` or ``fps`` also gives other poses, so no features are kept."""
        args = dict(fps=self.fps, skeleton=self._skeleton, segments=self.segments, name=self.name,
                    tracks=self.tracks, generation=self.generation) | fields
        same_poses = rotations is None and joints is None and "skeleton" not in fields and "fps" not in fields
        if rotations is None and joints is None:
            if self.has_rotations:
                rotations, root = self.rotations, self.root
            else:
                joints = self.joints
        if same_poses and "known_features" not in fields:
            args["known_features"] = self._known_features
        return Motion(rotations, root, joints=joints, **args)

    def with_segments(self, segments: Sequence) -> "Motion":
        return self.derive(segments=as_segments(segments))

    def with_tracks(self, tracks: Sequence[Track]) -> "Motion":
        return self.derive(tracks=as_tracks(tracks))

    # -- views -----------------------------------------------------------------------------
    @property
    def has_rotations(self) -> bool:
        """Was the motion made from rotations (True) or from joint positions alone (False)?"""
        return self._has_rotations

    @property
    def num_frames(self) -> int:
        return len(self.__dict__["rotations" if self._has_rotations else "joints"])

    @property
    def duration(self) -> float:
        """Seconds covered by the frames: ``num_frames / fps`` (each frame lasts 1/fps)."""
        return self.num_frames / self.fps

    @property
    def skeleton(self) -> Skeleton:
        if self._skeleton is None:
            self._skeleton = (skeleton_from_joints(self.__dict__["joints"])
                              if not self.has_rotations else DEFAULT_SKELETON)
        return self._skeleton

    @cached_property
    def joints(self) -> np.ndarray:
        """Joint positions (F, 22, 3), metres, y up, SMPL order."""
        return forward_kinematics(self.rotations, self.root, self.skeleton)

    @cached_property
    def rotations(self) -> np.ndarray:
        """Local joint rotations (F, 22, 3, 3) relative to the T-pose (IK if built from joints)."""
        return inverse_kinematics(self.__dict__["joints"], self.skeleton)

    @cached_property
    def root(self) -> np.ndarray:
        """Root (pelvis) positions (F, 3)."""
        return self.__dict__["joints"][:, 0].copy()

    @cached_property
    def quaternions(self) -> np.ndarray:
        """Local rotations as unit quaternions (F, 22, 4) ``(w, x, y, z)``, continuous in time."""
        return continuous_quats(matrix_to_quat(self.rotations))

    @cached_property
    def heading(self) -> np.ndarray:
        """Where the body faces, per frame: the pelvis's yaw (radians, unwrapped), low-pass
        filtered as in :mod:`ems.features` so that the stride's sway does not swing it."""
        from .features import HEADING_SMOOTHING, smoothed_heading

        return smoothed_heading(self.rotations[:, 0], self.fps, HEADING_SMOOTHING)

    @cached_property
    def local_joints(self) -> np.ndarray:
        """Joints in the body frame (F, 22, 3): minus the root's ground position, turned by
        minus the heading; y stays height above the ground plane."""
        j = self.joints - self.root[:, None] * np.array([1.0, 0.0, 1.0])
        return np.einsum("fab,fjb->fja", rot_y(-self.heading), j)

    def features(self, transform=None) -> np.ndarray:
        """Raw features (F, 136) (see :mod:`ems.features`); the transform's fps must match."""
        from .features import FeatureTransform

        transform = transform or FeatureTransform(fps=self.fps)
        known = self._known_features
        if known is not None and known[0].same_features(transform):
            return known[1]
        if not same_rate(transform.fps, self.fps):
            raise EmsError(f"this motion is at {self.fps:g} fps but the feature transform expects "
                           f"{transform.fps:g} fps: call motion.resample({transform.fps:g}) first")
        f = transform.features(self.rotations, self.root)
        self._known_features = (transform, f)
        return f

    @property
    def known_features(self) -> tuple | None:
        """``(transform, raw features)`` computed or decoded so far, or None."""
        return self._known_features

    # -- editing ---------------------------------------------------------------------------
    def resample(self, fps: float) -> "Motion":
        """The same motion at another frame rate: slerp for rotations, linear for positions."""
        if same_rate(fps, self.fps):
            return self
        pos = resample_times(self.num_frames, self.fps, fps)
        end = len(pos) / fps
        segs = [Segment(s.text, s.start, min(s.end, end)) for s in self.segments if s.start < end]
        tracks = [Track(t.text, t.start, min(t.end, end), t.parts) for t in self.tracks if t.start < end]
        if self.has_rotations:
            q = interpolate_quats(self.quaternions, pos)
            return self.derive(rotations=quat_to_matrix(q), root=interpolate_linear(self.root, pos), fps=fps,
                                 segments=segs, tracks=tracks)
        return self.derive(joints=interpolate_linear(self.joints, pos), fps=fps, segments=segs, tracks=tracks)

    def crop(self, start: int, end: int | None = None) -> "Motion":
        """Frames ``start:end``, with segments clipped and shifted to the new start."""
        end = self.num_frames if end is None else end
        if not 0 <= start < end <= self.num_frames:
            raise EmsError(f"cannot crop frames {start}:{end} of a {self.num_frames}-frame motion")
        t0, t1 = start / self.fps, end / self.fps
        segs = [Segment(s.text, max(s.start, t0) - t0, min(s.end, t1) - t0)
                for s in self.segments if s.end > t0 and s.start < t1]
        tracks = [Track(t.text, max(t.start, t0) - t0, min(t.end, t1) - t0, t.parts)
                  for t in self.tracks if t.end > t0 and t.start < t1]
        if self.has_rotations:
            return self.derive(rotations=self.rotations[start:end], root=self.root[start:end], segments=segs,
                                 tracks=tracks)
        return self.derive(joints=self.joints[start:end], segments=segs, tracks=tracks)

    def placed(self, position=(0.0, 0.0), heading: float = 0.0) -> "Motion":
        """Rigidly moved on the ground so that frame 0's root is at ``position`` (x, z) and its
        heading is ``heading`` radians (root height unchanged)."""
        turn = rot_y(heading - self.heading[0])
        root = (self.root - self.root[0] * np.array([1, 0, 1])) @ turn.T
        root[:, [0, 2]] += np.asarray(position, dtype=np.float64)
        if self.has_rotations:
            rot = self.rotations.copy()
            rot[:, 0] = turn @ rot[:, 0]
            return self.derive(rotations=rot, root=root)
        j = (self.joints - self.root[:1] * np.array([1, 0, 1])) @ turn.T
        j[..., [0, 2]] += np.asarray(position, dtype=np.float64)
        return self.derive(joints=j)

    def raised(self, height: float) -> "Motion":
        """Moved up by ``height`` metres (down when negative): e.g. onto a floor found below it."""
        if self.has_rotations:
            return self.derive(rotations=self.rotations, root=self.root + np.array([0.0, height, 0.0]))
        return self.derive(joints=self.joints + np.array([0.0, height, 0.0]))

    def __repr__(self) -> str:
        what = "rotations" if self.has_rotations else "joints"
        return (f"Motion({self.name + ', ' if self.name else ''}{self.num_frames} frames at {self.fps:g} fps, "
                f"{self.duration:.2f} s, {what}, {len(self.segments)} segments)")

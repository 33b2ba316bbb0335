"""Metrics: APE and AVE exactly as the TEMOS protocol (docs/metrics.md), plus motion-quality measures.

APE / AVE compare generated joints with ground-truth joints (y up, metres) after each
sequence is canonicalised on its own (no Procrustes): floor by a soft minimum of the feet,
trajectory and heading integrated from their frame differences starting at the origin with a
canonical heading, and the local pose turned into the body frame. Then, over a test set:

* APE: mean over all frames of the L2 error of the root (3-vector), the ground trajectory
  (2-vector), each local joint and each global joint ("mean local" / "mean global" average
  over joints);
* AVE: the L2 distance between generated and ground-truth per-coordinate variances over time
  (``sum (x - mean)^2 / (L - 1)``), averaged over sequences (and joints).

Motion-quality measures used by the model card (:func:`foot_skating`, :func:`foot_swing`,
:func:`wave_oscillation`, :func:`planar_speed`, :func:`heading_change`) work on any joints;
:func:`wrist_wave_distance`, :func:`foot_height_range` and :func:`facing_drift` are the same
physical quantities as the fidelity issue defines them (global positions, no body frame).
"""
from __future__ import annotations

import numpy as np

from .config import MODEL_FPS
from .errors import EmsError
from .skeleton import FEET, joint
from .tuning import MAX_VERTICAL_SPEED, PLANTED_MAX_HEIGHT, STILL_SPEED

COLUMNS = ("APE root", "APE traj", "APE local", "APE global", "AVE root", "AVE traj", "AVE local", "AVE global")
L_HIP, R_HIP, L_SHOULDER, R_SHOULDER = (joint(n) for n in ("left_hip", "right_hip", "left_shoulder", "right_shoulder"))


def softmin(x: np.ndarray, softness: float = 0.5) -> float:
    """TEMOS's soft minimum: ``-(max(-x) + log(softness + exp(min(-x) - max(-x))))``."""
    nx = -np.asarray(x, dtype=np.float64)
    return float(-(nx.max() + np.log(softness + np.exp(nx.min() - nx.max()))))


def canonicalize(joints: np.ndarray) -> dict:
    """One sequence (F, 22, 3) -> root (F, 3), traj (F, 2), local (F, 21, 3), global (F, 22, 3)."""
    j = np.asarray(joints, dtype=np.float64).copy()
    if j.ndim != 3 or j.shape[1:] != (22, 3):
        raise EmsError(f"APE/AVE need joints of shape (frames, 22, 3), got {j.shape}")
    # 1. floor
    j[..., 1] -= softmin(j[:, FEET, 1].min(1))
    # 2. trajectory and local pose
    root_y = j[:, 0, 1]
    traj = j[:, 0, [0, 2]]
    local = j[:, 1:].copy()
    local[..., 0] -= traj[:, None, 0]
    local[..., 2] -= traj[:, None, 1]
    vel = np.zeros_like(traj)
    vel[1:] = np.diff(traj, axis=0)
    # 3. heading from the hips and shoulders
    across = (j[:, R_HIP] - j[:, L_HIP]) + (j[:, R_SHOULDER] - j[:, L_SHOULDER])
    fwd = np.stack([-across[:, 2], across[:, 0]], -1)
    fwd /= np.maximum(np.linalg.norm(fwd, axis=-1, keepdims=True), 1e-12)
    angle = np.arctan2(fwd[:, 0], fwd[:, 1])
    vel_angle = np.zeros_like(angle)
    vel_angle[1:] = np.diff(angle)
    # 4. body frame: rotate local x, z and the trajectory velocity by the inverse heading
    c, s = np.cos(-angle), np.sin(-angle)
    rot = lambda x, z, c, s: (c * x + s * z, -s * x + c * z)
    lx, lz = rot(local[..., 0], local[..., 2], c[:, None], s[:, None])
    vx, vz = rot(vel[:, 0], vel[:, 1], c, s)
    # 5. integrate back from the origin with a canonical heading
    a = np.cumsum(vel_angle)
    a = a - a[0]
    ca, sa = np.cos(a), np.sin(a)
    gvx, gvz = rot(vx, vz, ca, -sa)
    t = np.cumsum(np.stack([gvx, gvz], -1), axis=0)
    t = t - t[0]
    gx, gz = rot(lx, lz, ca[:, None], -sa[:, None])
    glob = np.concatenate([np.stack([t[:, 0], root_y, t[:, 1]], -1)[:, None],
                           np.stack([gx + t[:, None, 0], local[..., 1], gz + t[:, None, 1]], -1)], 1)
    return {"root": glob[:, 0], "traj": t, "local": np.stack([lx, local[..., 1], lz], -1), "global": glob}


class APEAVE:
    """Accumulates APE / AVE over (generated, ground truth) pairs of joint sequences."""

    def __init__(self):
        self.frames = 0
        self.sums = {k: 0.0 for k in ("root", "traj", "local", "global")}
        self.ave: dict[str, list[float]] = {k: [] for k in ("root", "traj", "local", "global")}

    def add(self, generated: np.ndarray, ground_truth: np.ndarray) -> None:
        L = min(len(generated), len(ground_truth))
        if L < 2:
            raise EmsError("APE/AVE need at least 2 frames in both sequences (AVE divides by L - 1)")
        g, t = canonicalize(generated[:L]), canonicalize(ground_truth[:L])
        self.frames += L
        for k in self.sums:
            err = np.linalg.norm(g[k] - t[k], axis=-1)  # (L,) or (L, J)
            self.sums[k] += float(err.mean(-1).sum() if err.ndim == 2 else err.sum())
            var = lambda x: ((x - x.mean(0)) ** 2).sum(0) / (L - 1)
            d = np.linalg.norm(var(g[k]) - var(t[k]), axis=-1)
            self.ave[k].append(float(np.mean(d)))

    def result(self) -> dict:
        if not self.frames:
            raise EmsError("no sequences were added")
        out = {f"APE {k}": self.sums[k] / self.frames for k in self.sums}
        out |= {f"AVE {k}": float(np.mean(v)) for k, v in self.ave.items()}
        return {c: out[c] for c in COLUMNS}


def ape_ave(pairs) -> dict:
    """APE / AVE of an iterable of (generated joints, ground-truth joints)."""
    acc = APEAVE()
    for g, t in pairs:
        acc.add(g, t)
    return acc.result()


# ----------------------------------------------------------------------------- motion quality



def lower_toes(joints: np.ndarray) -> np.ndarray:
    """(F, 2) booleans: is the left / right toe the lower of the two (both where they are level):
    the foot a body stands on."""
    heights = joints[:, [joint("left_foot"), joint("right_foot")], 1]
    return heights == heights.min(1, keepdims=True)


def planted_feet(joints: np.ndarray, fps: float, max_height: float = PLANTED_MAX_HEIGHT, still_speed: float = STILL_SPEED,
             max_vertical_speed: float | None = MAX_VERTICAL_SPEED) -> np.ndarray:
    """(F, 2) booleans: is the left / right foot planted in each frame: the one planted-foot rule of
    ``ems`` (the foot cleanup of :mod:`ems.contact`, the footprints of the views, the benchmarks).
    Planted: the toe at most ``max_height`` above the ground and either the lower toe
    (:func:`lower_toes`), not rising or falling faster than ``max_vertical_speed``, or barely
    moving (``still_speed``: standing on both feet);
    ``max_vertical_speed=None``: the lower toe near the ground is planted however it moves (the
    rule of checkpoints trained before it, ``EMSConfig.cleanup_skips_moving_toes`` off)."""
    toes = joints[:, [joint("left_foot"), joint("right_foot")]]
    low = toes[:, :, 1] <= max_height
    lower = lower_toes(joints)
    speed = np.zeros(toes.shape[:2])
    speed[1:] = np.linalg.norm(np.diff(toes[:, :, [0, 2]], axis=0), axis=-1) * fps
    speed[0] = speed[min(1, len(speed) - 1)]
    vertical = np.zeros(toes.shape[:2])  # central differences; the end frames take their neighbour's
    if max_vertical_speed is None:
        max_vertical_speed = np.inf
    elif len(toes) > 2:
        vertical[1:-1] = np.abs(toes[2:, :, 1] - toes[:-2, :, 1]) * fps / 2
        vertical[0], vertical[-1] = vertical[1], vertical[-2]
    return low & ((lower & (vertical <= max_vertical_speed)) | (speed <= still_speed))


def foot_skating(joints: np.ndarray, fps: float) -> float:
    """Foot skating (m/s): the mean horizontal speed of the lower of the two toe joints
    (:func:`lower_toes`), frame by frame. In real walking the lower toe is the planted foot and barely moves; a
    gliding generated walk slides it at body speed."""
    toes = joints[:, [joint("left_foot"), joint("right_foot")]]
    lower = lower_toes(joints).argmax(1)  # the left where they are level
    ground = toes[np.arange(len(toes)), lower][:, [0, 2]]
    same = lower[1:] == lower[:-1]  # the speed of one foot, not a jump between feet
    v = np.linalg.norm(np.diff(ground, axis=0), axis=-1) * fps
    return float(v[same].mean()) if same.any() else 0.0


def foot_swing(joints: np.ndarray, fps: float = MODEL_FPS) -> float:
    """How far the feet swing: the mean over both ankles of the standard deviation of their
    forward-backward position relative to the pelvis, in the body frame (m)."""
    from .motion import Motion

    lj = Motion(joints=joints, fps=fps).local_joints
    return float(np.mean([lj[:, joint(n), 2].std() for n in ("left_ankle", "right_ankle")]))


def wrist_rise(joints: np.ndarray, wrist) -> float:
    """How far a wrist rises above where it starts (m): its highest point minus its height at
    frame 0 (``wrist``: a joint index or name). The side control's test: for "waves with the left
    hand" the left wrist should rise more than the right."""
    w = joint(wrist) if isinstance(wrist, str) else int(wrist)
    return float(joints[:, w, 1].max() - joints[0, w, 1])


def wave_oscillation(joints: np.ndarray, wrist: str, fps: float) -> float:
    """Hand-wave oscillation (m): the standard deviation of the wrist's body-frame position
    after removing a 1 s moving average, summed over the horizontal axes and height."""
    from scipy.ndimage import uniform_filter1d

    from .motion import Motion

    lj = Motion(joints=joints, fps=fps).local_joints[:, joint(wrist)]
    hf = lj - uniform_filter1d(lj, max(1, int(round(fps))), axis=0, mode="nearest")
    return float(np.linalg.norm(hf.std(0)))


def wrist_wave_distance(joints: np.ndarray, wrist: str, fps: float, window: float = 1.0) -> float:
    """Hand-wave amplitude (m), as the fidelity issue measures it: the mean over frames of the
    distance of the wrist's global position from its own centred moving average over ``window``
    seconds (an odd number of frames: ``window * fps`` rounded, plus one if even), over the frames whose whole
    window lies inside the motion. A steady drift of the wrist (the body walking) is no wave: the
    average follows it. A motion shorter than the window is measured from its mean position."""
    p = np.asarray(joints, np.float64)[:, joint(wrist)]
    n = int(round(window * fps)) | 1
    if len(p) < n:
        return float(np.linalg.norm(p - p.mean(0), axis=-1).mean())
    c = np.cumsum(np.vstack([np.zeros((1, 3)), p]), axis=0)
    average = (c[n:] - c[:-n]) / n  # row t: frames t .. t + n - 1, centred on t + n // 2
    h = n // 2
    return float(np.linalg.norm(p[h:len(p) - h] - average, axis=-1).mean())


def dominant_frequency(signal: np.ndarray, fps: float, band: tuple[float, float] = (0.5, 4.0)) -> float:
    """The strongest frequency (Hz) in ``band`` of a motion signal (T,) or (T, k): each column's
    mean removed, a Hann window, the power spectra summed over columns (zero-padded to 8x the
    length, so that the peak is read between the bins of a short clip). 0 for a still signal."""
    x = np.asarray(signal, np.float64)
    x = x[:, None] if x.ndim == 1 else x
    x = (x - x.mean(0)) * np.hanning(len(x))[:, None]
    n = 8 * len(x)
    power = (np.abs(np.fft.rfft(x, n=n, axis=0)) ** 2).sum(1)
    freq = np.fft.rfftfreq(n, 1.0 / fps)
    inside = (freq >= band[0]) & (freq <= band[1])
    if not inside.any() or power[inside].max() <= 1e-12:
        return 0.0
    return float(freq[inside][np.argmax(power[inside])])


def wave_frequency(joints: np.ndarray, wrist: str, fps: float) -> float:
    """How fast a hand waves (Hz): :func:`dominant_frequency` of the wrist's body-frame position
    (real Bandai-Namco waves: about 1.7 Hz)."""
    from .motion import Motion

    return dominant_frequency(Motion(joints=joints, fps=fps).local_joints[:, joint(wrist)], fps)


def stride_frequency(joints: np.ndarray, fps: float) -> float:
    """Strides per second (Hz): :func:`dominant_frequency` of the ankles' forward-backward
    position relative to the pelvis in the body frame (each foot swings once per stride)."""
    from .motion import Motion

    lj = Motion(joints=joints, fps=fps).local_joints
    return dominant_frequency(lj[:, [joint("left_ankle"), joint("right_ankle")], 2], fps)


def foot_height_range(joints: np.ndarray, feet: tuple[str, ...] = ("left_foot", "right_foot")) -> float:
    """How high the feet swing (m), as the fidelity issue measures it: the mean over both feet of
    the 95th minus the 5th percentile of the foot's height over the motion. ``feet`` defaults to
    the toe joints (SMPL's ``*_foot``); ``("left_ankle", "right_ankle")`` measures the ankles."""
    y = np.asarray(joints, np.float64)[:, [joint(f) for f in feet], 1]
    return float(np.mean(np.percentile(y, 95, axis=0) - np.percentile(y, 5, axis=0)))


def planar_speed(joints: np.ndarray, fps: float) -> float:
    """Mean ground speed of the pelvis (m/s): its path length over the motion, measured every
    0.5 s (so that the stride's sway does not count, and a curved path counts fully)."""
    step = max(1, int(round(0.5 * fps)))
    path = joints[::step, 0][:, [0, 2]]
    if len(path) < 2:
        return 0.0
    d = np.linalg.norm(np.diff(path, axis=0), axis=1).sum()
    return float(d / ((len(path) - 1) * step / fps))


def facing(joints: np.ndarray) -> np.ndarray:
    """Heading (radians, unwrapped) from the hips and shoulders, as in APE's canonicalisation;
    + is counter-clockwise seen from above (a left turn)."""
    across = (joints[:, R_HIP] - joints[:, L_HIP]) + (joints[:, R_SHOULDER] - joints[:, L_SHOULDER])
    return np.unwrap(np.arctan2(across[:, 2], -across[:, 0]))  # facing +z is 0, as ems.rotations


def heading_change(joints: np.ndarray) -> float:
    """Total change of facing direction (degrees, + = left), ends averaged over 0.25 of the motion."""
    h = facing(joints)
    k = max(1, len(h) // 8)
    return float(np.degrees(h[-k:].mean() - h[:k].mean()))


def facing_drift(joints: np.ndarray, fps: float, ends: float = 1.0) -> float:
    """Absolute change of facing over the motion (degrees): the mean :func:`facing` over its last
    ``ends`` seconds minus that over its first ``ends`` seconds. Averaging over about a gait cycle
    takes out the stride's sway of the hips and shoulders (5-10 degrees either way each step).
    A turn anywhere between the two windows counts fully; a steady drift counts from the middle of
    the first window to the middle of the last (4 of 5 s, with the default 1 s windows)."""
    h = facing(joints)
    k = max(1, min(len(h) // 2, int(round(ends * fps))))
    return float(abs(np.degrees(h[-k:].mean() - h[:k].mean())))


def displacement_along_facing(joints: np.ndarray) -> float:
    """Ground displacement (m) along the initial facing direction (negative = backwards)."""
    h0 = facing(joints[:3]).mean()
    fwd = np.array([np.sin(h0), np.cos(h0)])
    return float((joints[-1, 0, [0, 2]] - joints[0, 0, [0, 2]]) @ fwd)


# ----------------------------------------------------------------------------- distributions (table 3)

def frechet_distance(a: np.ndarray, b: np.ndarray) -> float:
    """Fréchet distance between Gaussians fitted to two feature sets (N, D):
    ``|mu_a - mu_b|^2 + tr(S_a + S_b - 2 (S_a S_b)^(1/2))`` (FID, with the recogniser's features)."""
    from scipy import linalg

    a, b = np.asarray(a, np.float64), np.asarray(b, np.float64)
    if len(a) < 2 or len(b) < 2:
        raise EmsError("FID needs at least 2 feature vectors on each side")
    mu = a.mean(0) - b.mean(0)
    sa, sb = np.atleast_2d(np.cov(a, rowvar=False)), np.atleast_2d(np.cov(b, rowvar=False))
    root = linalg.sqrtm(sa @ sb)
    if not np.isfinite(root).all():  # near-singular covariances: regularise as the FID reference does
        eps = np.eye(len(sa)) * 1e-6
        root = linalg.sqrtm((sa + eps) @ (sb + eps))
    return float(mu @ mu + np.trace(sa) + np.trace(sb) - 2 * np.trace(np.real(root)))


def top_k_accuracy(logits: np.ndarray, labels: np.ndarray, k: int = 1) -> float:
    """Share of rows whose true label is among the k highest logits."""
    top = np.argsort(-np.asarray(logits), axis=1)[:, :k]
    return float(np.mean([l in row for l, row in zip(np.asarray(labels), top)]))


def diversity(features: np.ndarray, pairs: int = 200, seed: int = 0) -> float:
    """ACTOR's diversity: mean distance between ``pairs`` random pairs of different samples."""
    f = np.asarray(features, np.float64)
    if len(f) < 2:
        raise EmsError("diversity needs at least 2 samples")
    rng = np.random.default_rng(seed)
    i = rng.integers(len(f), size=pairs)
    j = (i + rng.integers(1, len(f), size=pairs)) % len(f)  # j != i
    return float(np.linalg.norm(f[i] - f[j], axis=1).mean())


def multimodality(features: np.ndarray, labels, pairs: int = 20, seed: int = 0) -> float:
    """ACTOR's multimodality: for each label with at least 2 samples, the mean distance between
    ``pairs`` random pairs of its samples; then the mean over labels."""
    f, labels = np.asarray(features, np.float64), np.asarray(labels)
    per = []
    for k, l in enumerate(sorted(set(labels.tolist()))):
        g = f[labels == l]
        if len(g) >= 2:
            per.append(diversity(g, pairs, seed + k))
    if not per:
        raise EmsError("multimodality needs a label with at least 2 samples")
    return float(np.mean(per))


# ----------------------------------------------------------------------------- transitions (FlowMDM)

def jerk_curve(joints: np.ndarray, fps: float) -> np.ndarray:
    """Per-frame jerk (m/s^3): the third finite difference of every joint's position times fps^3,
    its norm averaged over joints; frame t of the curve is centred between frames t and t+3."""
    j = np.asarray(joints, np.float64)
    if len(j) < 4:
        return np.zeros(0)
    third = np.diff(j, n=3, axis=0) * fps ** 3
    return np.linalg.norm(third, axis=-1).mean(-1)


def transition_jerk(joints: np.ndarray, boundaries, fps: float, seconds: float = 0.5) -> dict:
    """Peak jerk (PJ, m/s^3) and area under the jerk curve (AUJ, m/s^2) within ``seconds`` of
    each action boundary (a frame index), averaged over boundaries (after FlowMDM)."""
    curve = jerk_curve(joints, fps)
    w = max(1, int(round(seconds * fps)))
    peaks, areas = [], []
    for b in boundaries:
        lo, hi = max(0, int(b) - 1 - w), min(len(curve), int(b) - 1 + w)  # curve[t] spans frames t..t+3
        if hi > lo:
            seg = curve[lo:hi]
            peaks.append(float(seg.max()))
            areas.append(float(seg.sum() / fps))
    if not peaks:
        return {"peak_jerk": float("nan"), "area_under_jerk": float("nan"), "boundaries": 0}
    return {"peak_jerk": float(np.mean(peaks)), "area_under_jerk": float(np.mean(areas)), "boundaries": len(peaks)}

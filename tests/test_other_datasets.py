"""HumanML3D / KIT-ML files as stored (real fixture + generated KIT clip): joints, captions, KIT's
MMM mapping. The data-source side (clips, splits, preparing, training) is tests/test_humanml3d_source.py."""
from __future__ import annotations

import shutil

import numpy as np
import pytest

from ems.data.files import floor_height
from ems.data.humanml3d import MMM_FOR_SMPL, MMM_JOINTS, HumanML3D
from ems.errors import DataNotFound, EmsError
from ems.features import FeatureTransform
from ems.motion import Motion
from ems.skeleton import JOINT_NAMES, forward_kinematics, joint

from .conftest import HUMANML3D_FIXTURE

CLIP = "012314"


@pytest.fixture(scope="module")
def hml():
    if not (HUMANML3D_FIXTURE / "new_joints" / f"{CLIP}.npy").is_file():
        pytest.skip(f"the HumanML3D fixture is not at {HUMANML3D_FIXTURE} (set EMS_TEST_SHARED_DATA to the "
                    "shared/data folder)")
    return HumanML3D(HUMANML3D_FIXTURE)


@pytest.fixture(scope="module")
def real_joints(hml):
    return hml.joints(CLIP)


# ----------------------------------------------------------------------------- HumanML3D (real)

def test_real_clip_is_8_5_seconds_of_smpl_joints_at_20_fps(hml):
    m = hml.motion(CLIP)
    assert (m.fps, m.num_frames, m.duration, m.joints.shape) == (20.0, 170, 8.5, (170, 22, 3))


def test_real_clip_ik_then_fk_reproduces_the_joints(hml):
    # HumanML3D's new_joints are forward kinematics of one rigid skeleton (bone lengths vary by
    # < 1e-6 m in this clip), so IK on the fitted skeleton must give them back to float32
    # rounding (~1e-6 m; measured max 1.8e-6 m). 0.1 mm leaves room and is far below the
    # 7 cm that template sibling directions (skeleton_from_joints) leave at the hips.
    m = hml.motion(CLIP)
    fk = forward_kinematics(m.rotations, m.root, m.skeleton)
    assert np.linalg.norm(fk - m.joints, axis=-1).max() < 1e-4


def test_real_clip_ems_features_invert_to_the_same_motion(hml):
    m = hml.motion(CLIP)
    t = FeatureTransform(fps=m.fps)
    back = Motion.from_features(m.features(t), t, skeleton=m.skeleton)
    assert np.abs(back.joints - m.placed().joints).max() < 1e-5  # placed: features start at 0, facing +z


def test_real_clip_dataset_features_agree_with_its_joints(hml, real_joints):
    # HumanML3D's 263-d vector: [3] root height, [4:67] the other 21 joints' positions (heights kept)
    f = hml.clip_features(CLIP)
    heights = np.concatenate([f[:, 3:4], f[:, 4:67].reshape(-1, 21, 3)[..., 1]], axis=1)
    assert np.allclose(heights, real_joints[..., 1], atol=1e-6)


def test_real_statistics_match_the_263_d_features(hml):
    mean, std = hml.statistics()
    z = (hml.clip_features(CLIP) - mean) / std
    assert mean.shape == std.shape == (263,) and np.abs(z).mean() < 5


def test_real_clip_has_no_captions_so_motion_has_no_segments_and_texts_says_which_file(hml):
    with pytest.raises(DataNotFound, match=f"texts/{CLIP}.txt"):
        hml.texts(CLIP)


def test_real_folder_lists_its_clips_but_has_no_split_files(hml):
    assert hml.ids() == [CLIP] == hml.names()
    with pytest.raises(DataNotFound, match="train.txt"):
        hml.ids("train")


def test_missing_clip_and_folder_are_data_not_found(hml, tmp_path):
    with pytest.raises(DataNotFound, match="nope"):
        hml.motion("nope")
    with pytest.raises(DataNotFound, match="new_joints"):
        HumanML3D(tmp_path)


# ----------------------------------------------------------------------------- captions

@pytest.fixture
def captioned(hml, tmp_path):
    """The real clip in a copy of the layout, with captions in HumanML3D's line format."""
    (tmp_path / "new_joints").mkdir()
    (tmp_path / "texts").mkdir()
    shutil.copy(HUMANML3D_FIXTURE / "new_joints" / f"{CLIP}.npy", tmp_path / "new_joints")
    (tmp_path / "texts" / f"{CLIP}.txt").write_text(
        "a person walks forward then turns around.#a/DET person/NOUN walk/VERB forward/ADV then/ADV "
        "turn/VERB around/ADP#0.0#0.0\n"
        "\n"
        "this line has no fields\n"
        "someone kicks with the #1 leg.#someone/PRON kick/VERB#1.5#4.0\n"
        "a man waves.#a/DET man/NOUN wave/VERB#nan#nan\n"
        "a bad span.#a/DET bad/ADJ span/NOUN#5.0#2.0\n"
        "running past the end.#run/VERB#6.0#30.0\n")
    (tmp_path / "train.txt").write_text(f"{CLIP}\nmissing_one\n")
    return HumanML3D(tmp_path)


def test_captions_parse_with_whole_clip_spans_resolved_and_bad_lines_skipped(captioned):
    got = [(s.text, s.start, s.end) for s in captioned.texts(CLIP)]
    assert got == [("a person walks forward then turns around.", 0.0, 8.5),
                   ("someone kicks with the #1 leg.", 1.5, 4.0),
                   ("a man waves.", 0.0, 8.5),
                   ("running past the end.", 6.0, 8.5)]


def test_motion_segment_is_the_first_caption_over_the_clip(captioned):
    assert [(s.text, s.start, s.end) for s in captioned.motion(CLIP).segments] == \
        [("a person walks forward then turns around.", 0.0, 8.5)]


def test_caption_file_with_nothing_readable_names_file_and_line(captioned):
    (captioned.root / "texts" / f"{CLIP}.txt").write_text("\njust words\n")
    with pytest.raises(EmsError, match=rf"{CLIP}\.txt: .*line 2"):
        captioned.texts(CLIP)


def test_split_lists_only_the_clips_present(captioned):
    assert captioned.ids("train") == [CLIP]


def test_resampled_clip_keeps_its_caption_segment(captioned):
    m = captioned.motion(CLIP, fps=12.5)
    assert m.fps == 12.5 and m.segments[0].end == pytest.approx(m.duration)  # clipped to the 106 frames


# ----------------------------------------------------------------------------- KIT-ML (generated)

SMPL_OF_MMM = {mmm: smpl for smpl, mmm in MMM_FOR_SMPL.items()}


def on_floor(smpl_joints: np.ndarray) -> np.ndarray:
    """Joints moved onto the floor their feet stand on, as the data source loads every clip."""
    return smpl_joints - np.array([0.0, floor_height(smpl_joints), 0.0])
DIRECT = [joint(n) for n in MMM_FOR_SMPL]


def as_mmm(smpl_joints: np.ndarray, swap_sides: bool = False) -> np.ndarray:
    """An MMM-21 clip (millimetres) from SMPL joints (metres); heels (LMrot) behind the ankles."""
    out = []
    for name in MMM_JOINTS:
        if swap_sides and name[0] in "LR":
            name = {"L": "R", "R": "L"}[name[0]] + name[1:]
        if name in SMPL_OF_MMM:
            out.append(smpl_joints[:, joint(SMPL_OF_MMM[name])])
        else:
            side = "left" if name[0] == "L" else "right"
            ankle, toe = smpl_joints[:, joint(f"{side}_ankle")], smpl_joints[:, joint(f"{side}_foot")]
            out.append(ankle - 0.3 * (toe - ankle) - np.array([0.0, 0.04, 0.0]))
    return 1000.0 * np.stack(out, axis=1)


def kit_folder(path, smpl_joints, swap_sides=False):
    (path / "new_joints").mkdir(parents=True)
    np.save(path / "new_joints" / "00001.npy", as_mmm(smpl_joints, swap_sides).astype(np.float32))
    return HumanML3D(path, kind="kit")


def test_kit_clip_becomes_an_smpl_motion_in_metres_at_12_5_fps(real_joints, tmp_path):
    m = kit_folder(tmp_path, real_joints).motion("00001")
    assert m.fps == 12.5 and np.abs(m.joints[:, DIRECT] - on_floor(real_joints)[:, DIRECT]).max() < 1e-5


def test_kit_sides_are_read_from_the_body_not_the_names(real_joints, tmp_path):
    named = kit_folder(tmp_path / "a", real_joints).motion("00001")
    swapped = kit_folder(tmp_path / "b", real_joints, swap_sides=True).motion("00001")
    assert np.allclose(swapped.joints, named.joints)


def test_kit_interpolated_collars_are_within_6_cm_of_smpls(real_joints, tmp_path):
    # MMM has no collars: the centroid of spine3, neck and shoulder stands in (at most 3.4 cm
    # off on the left, 5.2 cm on the right here; the other side's shoulder would be ~10 cm off)
    m = kit_folder(tmp_path, real_joints).motion("00001")
    collars = [joint("left_collar"), joint("right_collar")]
    assert np.linalg.norm(m.joints[:, collars] - on_floor(real_joints)[:, collars], axis=-1).max() < 0.06


def test_kit_ik_reproduces_the_rigid_lower_body(real_joints, tmp_path):
    # below spine3 every joint is an MMM joint or a midpoint of two, and those bones are rigid;
    # above it, the interpolated collars move with the shoulders (max 3.7 cm here)
    m = kit_folder(tmp_path, real_joints).motion("00001")
    fk = forward_kinematics(m.rotations, m.root, m.skeleton)
    lower = [joint(n) for n in JOINT_NAMES if "hip" in n or "knee" in n or "ankle" in n or "foot" in n]
    assert np.linalg.norm(fk - m.joints, axis=-1)[:, lower].max() < 1e-4


def test_kit_features_must_be_251_wide(real_joints, tmp_path):
    kit = kit_folder(tmp_path, real_joints)
    (tmp_path / "new_joint_vecs").mkdir()
    np.save(tmp_path / "new_joint_vecs" / "00001.npy", np.zeros((170, 263), np.float32))
    with pytest.raises(EmsError, match="251"):
        kit.clip_features("00001")


def test_humanml3d_joints_file_with_kit_joints_is_refused(real_joints, tmp_path):
    kit_folder(tmp_path, real_joints)
    with pytest.raises(EmsError, match="22, 3"):
        HumanML3D(tmp_path).motion("00001")

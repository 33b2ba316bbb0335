"""Acclaim ASF/AMC files: hand-made skeletons with known answers, then the real HDM05 clips."""
from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from ems.data.acclaim import AcclaimError, amc_fps, read_acclaim, read_amc, read_asf
from ems.data.files import clip_motion, find_asf, floor_height, read_capture
from ems.errors import EmsError
from ems.skeleton import joint

ASF = """# a two-bone arm
:version 1.10
:name test
:units
  mass 1.0
  length {length}
  angle {angle}
:root
   order TX TY TZ RX RY RZ
   axis XYZ
   position 0 0 0
   orientation 0 0 0
:bonedata
  begin
     id 1
     name upper
     direction 1 0 0
     length 2
     axis 0 0 0 XYZ
    dof {dof}
    limits (-180 180)
           (-180 180)
  end
  begin
     id 2
     name lower
     direction 0 1 0
     length 3
     axis {axis}
    dof rx
    limits (-180 180)
  end
:hierarchy
  begin
    root upper
    upper lower
  end
"""


def write_pair(tmp_path: Path, frames: list[str], *, length="1.0", angle="deg", dof="rx rz", axis="0 0 0 XYZ",
               header=":FULLY-SPECIFIED\n:DEGREES\n", name="arm_01.amc") -> tuple[Path, Path]:
    asf = tmp_path / "arm.asf"
    asf.write_text(ASF.format(length=length, angle=angle, dof=dof, axis=axis))
    amc = tmp_path / name
    amc.write_text(header + "".join(f"{k + 1}\n{f}\n" for k, f in enumerate(frames)))
    return asf, amc


def ends(bvh) -> np.ndarray:
    """World positions of every joint and of the leaf's end, frame 0."""
    rot, pos = bvh.global_transforms()
    leaf = max(bvh.end_sites)
    return np.vstack([pos[0], pos[0, leaf] + rot[0, leaf] @ bvh.end_sites[leaf]])


def test_rest_pose_puts_each_bone_at_its_parents_end(tmp_path):
    asf, amc = write_pair(tmp_path, ["root 1 2 3 0 0 0\nupper 0 0\nlower 0"])
    b = read_acclaim(amc, asf)
    assert b.names == ["root", "upper", "lower"]
    # root at (1, 2, 3); upper starts there; lower starts 2 along x; its end 3 further along y
    np.testing.assert_allclose(ends(b), [[1, 2, 3], [1, 2, 3], [3, 2, 3], [3, 5, 3]], atol=1e-12)


def test_a_bone_turns_its_own_end_and_its_children(tmp_path):
    # upper turns 90 degrees about z: its end (2, 0, 0) goes to (0, 2, 0); lower's (0, 3, 0) to (-3, 0, 0)
    asf, amc = write_pair(tmp_path, ["root 0 0 0 0 0 0\nupper 0 90\nlower 0"])
    np.testing.assert_allclose(ends(read_acclaim(amc, asf)), [[0, 0, 0], [0, 0, 0], [0, 2, 0], [-3, 2, 0]],
                               atol=1e-12)


def test_the_axis_frame_conjugates_the_rotation(tmp_path):
    # lower's axis is turned 90 degrees about z, so its rx turns about the world's y axis:
    # its direction (0, 1, 0) lies on that axis and does not move
    asf, amc = write_pair(tmp_path, ["root 0 0 0 0 0 0\nupper 0 0\nlower 45"], axis="0 0 90 XYZ")
    np.testing.assert_allclose(ends(read_acclaim(amc, asf))[-1], [2, 3, 0], atol=1e-12)
    # with no axis turn, rx 90 takes it from +y to +z
    asf, amc = write_pair(tmp_path, ["root 0 0 0 0 0 0\nupper 0 0\nlower 90"])
    np.testing.assert_allclose(ends(read_acclaim(amc, asf))[-1], [2, 0, 3], atol=1e-12)


def test_dof_order_is_the_order_of_rotation(tmp_path):
    # "rx rz": x first, then z about fixed axes (R = Rz @ Rx); "rz rx": R = Rx @ Rz
    frames = ["root 0 0 0 0 0 0\nupper 90 90\nlower 0"]
    a = ends(read_acclaim(*reversed(write_pair(tmp_path, frames, dof="rx rz"))))
    b = ends(read_acclaim(*reversed(write_pair(tmp_path, frames, dof="rz rx"))))
    np.testing.assert_allclose(a[2], [0, 2, 0], atol=1e-12)   # Rz(90) Rx(90) (2,0,0) = (0,2,0)
    np.testing.assert_allclose(b[2], [0, 0, 2], atol=1e-12)   # Rx(90) Rz(90) (2,0,0) = (0,0,2)


def test_units_radians_and_length_scale(tmp_path):
    deg = ends(read_acclaim(*reversed(write_pair(tmp_path, ["root 0 0 0 0 0 0\nupper 0 90\nlower 0"]))))
    rad = ends(read_acclaim(*reversed(write_pair(tmp_path, ["root 0 0 0 0 0 0\nupper 0 1.5707963267948966\nlower 0"],
                                                 angle="rad", header=":FULLY-SPECIFIED\n:RADIANS\n"))))
    np.testing.assert_allclose(rad, deg, atol=1e-12)
    # CMU's "length 0.45": the file's numbers are 0.45 times the real ones, root translation too
    scaled = ends(read_acclaim(*reversed(write_pair(tmp_path, ["root 0.45 0 0 0 0 0\nupper 0 0\nlower 0"],
                                                    length="0.45"))))
    np.testing.assert_allclose(scaled[-1], [1 + 2 / 0.45, 3 / 0.45, 0], atol=1e-9)


def test_frame_rate_from_the_name_or_given(tmp_path):
    assert amc_fps(tmp_path / "HDM_bd_squat1Reps_001_120.amc") == 120
    assert amc_fps(tmp_path / "walk_01_60.amc") == 60
    assert amc_fps(tmp_path / "07_01.amc") == 120  # CMU: "_01" is a trial number, not a rate
    assert amc_fps(tmp_path / "13_24.amc") == 120  # ... and so is "_24", although 24 fps is a rate
    assert amc_fps(tmp_path / "07_01.amc", 30) == 30
    asf, amc = write_pair(tmp_path, ["root 0 0 0 0 0 0\nupper 0 0\nlower 0"] * 3, name="arm_01_60.amc")
    assert read_acclaim(amc, asf).fps == 60
    assert read_acclaim(amc, asf, fps=25).num_frames == 3


@pytest.mark.parametrize("frames, message", [
    (["root 0 0 0 0 0 0\nupper 0\nlower 0"], "upper has 1 values, its skeleton gives it 2 dof"),
    (["root 0 0 0 0 0 0\nupper 0 0\nlower 0\nforearm 3"], "'forearm' is not a bone of the skeleton"),
    (["root 0 0 0 0 0 0\nupper 0 x\nlower 0"], "not a number"),
    (["root 0 0 0 0 0 0\nupper 0 0\nlower 0", "root 0 0 0 0 0 0\nupper 0 0"], "frame 2 has no values for lower"),
])
def test_a_mismatched_or_corrupt_amc_names_file_and_problem(tmp_path, frames, message):
    asf, amc = write_pair(tmp_path, frames)
    with pytest.raises(AcclaimError, match=message) as e:
        read_acclaim(amc, asf)
    assert str(amc) in str(e.value)


def test_a_corrupt_asf_or_the_wrong_file_is_refused(tmp_path):
    asf, amc = write_pair(tmp_path, ["root 0 0 0 0 0 0\nupper 0 0\nlower 0"])
    with pytest.raises(AcclaimError, match="no :bonedata section"):
        read_asf(amc)  # an AMC given as the skeleton
    bad = tmp_path / "bad.asf"
    bad.write_text(asf.read_text().replace("    upper lower\n", ""))
    with pytest.raises(AcclaimError, match="bones missing from :hierarchy: lower"):
        read_asf(bad)
    with pytest.raises(AcclaimError, match="this is not an AMC motion file"):
        read_amc(asf, read_asf(asf))  # the ASF given as the motion
    empty = tmp_path / "empty.amc"
    empty.write_text(":FULLY-SPECIFIED\n:DEGREES\n")
    with pytest.raises(AcclaimError, match="no frames"):
        read_amc(empty, read_asf(asf))
    with pytest.raises(AcclaimError, match="no such ASF file"):
        read_asf(tmp_path / "none.asf")


def test_an_amc_finds_its_actors_skeleton(tmp_path):
    for name in ("HDM_bd.asf", "HDM_bk.asf", "HDM_bd_walk_001_120.amc", "HDM_bk_walk_001_120.amc"):
        (tmp_path / name).write_text("")
    assert find_asf(tmp_path / "HDM_bk_walk_001_120.amc").name == "HDM_bk.asf"
    (tmp_path / "other_01.amc").write_text("")
    with pytest.raises(EmsError, match="cannot tell which of the 2 ASF files"):
        find_asf(tmp_path / "other_01.amc")
    lonely = tmp_path / "cmu"
    lonely.mkdir()
    (lonely / "07.asf").write_text("")
    assert find_asf(lonely / "take.amc").name == "07.asf"


def test_floor_height_ignores_flight_and_raised_feet():
    from ems.skeleton import DEFAULT_SKELETON

    stand = DEFAULT_SKELETON.rest_joints()
    low = stand[[joint("left_ankle"), joint("right_ankle"), joint("left_foot"), joint("right_foot")], 1].min()
    frames = np.repeat(stand[None], 100, axis=0) - np.array([0, low + 0.12, 0])  # standing 12 cm below 0...
    frames[60:80, :, 1] += 0.5  # ... with a 0.5 m jump in the middle
    assert floor_height(frames) == pytest.approx(-0.12 - 0.04, abs=1e-9)


# ----------------------------------------------------------------------------- real HDM05 clips

def _clip(hdm05_dir: Path, cls: str, actor: str = "mm") -> Path:
    return sorted(hdm05_dir.glob(f"HDM_{actor}_{cls}_*.amc"))[0]


def test_real_skeletons_read_as_cmu_inches_y_up(hdm05_dir):
    from ems.data.humanoid import smpl_joints

    for actor in ("bd", "bk", "dg", "mm"):
        for amc in sorted(hdm05_dir.glob(f"HDM_{actor}_*.amc")):  # every clip, bent-over and lying ones too
            _, reading = smpl_joints(read_capture(amc), source=str(amc))
            assert (reading.convention, reading.up, reading.unit, reading.fps) == ("CMU", "y", "inch", 120.0), amc.name


def test_real_sides_are_anatomical(hdm05_dir):
    kick = clip_motion(_clip(hdm05_dir, "kickLFront1Reps"), floor=True).joints
    grab = clip_motion(_clip(hdm05_dir, "grabHighR"), floor=True).joints
    assert kick[:, joint("left_ankle"), 1].max() > kick[:, joint("right_ankle"), 1].max() + 0.3
    assert grab[:, joint("right_wrist"), 1].max() > grab[:, joint("left_wrist"), 1].max() + 0.2


def test_real_squat_jump_and_lie_down_do_what_they_say(hdm05_dir):
    squat = clip_motion(_clip(hdm05_dir, "squat1Reps"), floor=True).joints
    pelvis = squat[:, 0, 1]
    assert 0.35 < pelvis[0] - pelvis.min() < 0.7  # falls about 0.5 m ...
    assert abs(pelvis[-1] - pelvis[0]) < 0.08  # ... and stands up again
    jump = clip_motion(_clip(hdm05_dir, "hopBothLegs1hops"), floor=True).joints
    feet = jump[:, [joint("left_foot"), joint("right_foot"), joint("left_ankle"), joint("right_ankle")], 1].min(1)
    assert feet.max() > 0.15 and jump[:, 0, 1].max() > jump[0, 0, 1] + 0.15  # both feet leave the floor
    lie = clip_motion(_clip(hdm05_dir, "lieDownFloor"), floor=True).joints
    assert lie[0, joint("head"), 1] > 1.3 and lie[-1, joint("head"), 1] < 0.2


def test_every_real_clip_stands_on_the_floor(hdm05):
    """Some takes stand 5-16 cm below height 0 in the files; each is moved onto the floor, so that
    every clip starts standing like a body on the floor: toes a few cm up, pelvis at hip height."""
    names = [n for n in hdm05.names() if hdm05.clips[n].content != "jump"]  # one cut jump starts in flight
    starts = np.stack([hdm05.motion(name).joints[0] for name in names])
    toes = starts[:, [joint("left_foot"), joint("right_foot")], 1].min(1)
    assert (toes > 0.0).all() and (toes < 0.12).all(), toes.round(3)
    assert np.median(toes) == pytest.approx(0.045, abs=0.01)
    assert 0.85 < np.median(starts[:, 0, 1]) < 1.05 and (starts[:, 0, 1] > 0.5).all()  # a sneak starts crouched


def test_hdm05_splits_by_actor_and_labels_by_class(hdm05):
    assert {hdm05.clips[n].actor for n in hdm05.names(split="test")} == {"mm"}
    assert {hdm05.clips[n].actor for n in hdm05.names(split="val")} == {"dg"}
    assert {hdm05.clips[n].actor for n in hdm05.names(split="train")} == {"bd", "bk"}
    assert len(hdm05) == 232 and len(hdm05.contents) == 11
    from ems.data.labels import CONTENTS

    assert set(hdm05.contents) <= set(CONTENTS)
    name = hdm05.names(content="squat")[0]
    assert hdm05.describe(name) == CONTENTS["squat"][0]


def test_cli_reads_an_acclaim_folder_and_refuses_a_corrupt_file(hdm05_dir, tmp_path):
    run = lambda *a: subprocess.run([sys.executable, "-m", "ems.cli", *a], capture_output=True, text=True)  # noqa: E731
    info = run("data", "info", "--data-dir", str(hdm05_dir))
    assert info.returncode == 0, info.stderr
    assert "232 clips" in info.stdout and "CC BY-SA 3.0" in info.stdout and "HDM_mm.asf" in info.stdout
    # a user's own CMU-style folder: one ASF, a corrupt AMC and a labels file
    folder = tmp_path / "mine"
    folder.mkdir()
    (folder / "07.asf").write_bytes((hdm05_dir / "HDM_bd.asf").read_bytes())
    good = _clip(hdm05_dir, "squat1Reps", "bd").read_text(encoding="latin-1")
    (folder / "07_01.amc").write_text(good, encoding="latin-1")
    (folder / "07_02.amc").write_text(good.replace("lfemur", "lthighbone", 1), encoding="latin-1")
    (folder / "labels.csv").write_text("file,text\n07_01.amc,squats\n07_02.amc,squats again\n")
    out = tmp_path / "x.npz"
    ok = run("data", "export", "07_01", "--out", str(out), "--data-dir", str(folder))
    assert ok.returncode == 0, ok.stderr
    bad = run("data", "export", "07_02", "--out", str(tmp_path / "y.npz"), "--data-dir", str(folder))
    assert bad.returncode != 0 and "07_02.amc" in bad.stderr and "'lthighbone' is not a bone" in bad.stderr
    assert "Traceback" not in bad.stderr and len(bad.stderr.strip().splitlines()) == 1

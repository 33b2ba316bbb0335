"""Every parser a user reaches, fuzzed (hypothesis): each input either works or gets one clear
message (an :class:`ems.errors.EmsError`, exit status 2 on the command line), never a traceback
and never a partial file. Data-free: the files are written here, small and synthetic.

Cases per test are :data:`CASES` (``EMS_FUZZ_CASES`` sets another number; the defaults keep the
unit tier under a minute), the same ones every run unless ``EMS_FUZZ_RANDOM=1``;
``pytest tests/test_fuzz.py --hypothesis-show-statistics`` counts them.
"""
from __future__ import annotations

import io
import json
import os
import string

import numpy as np
import pytest

hypothesis = pytest.importorskip("hypothesis", reason="the fuzz tests need hypothesis: pip install -e '.[dev]'")
from hypothesis import HealthCheck, example, given, settings, strategies as st  # noqa: E402

from ems.errors import EmsError  # noqa: E402

from .test_acclaim import ASF as ACCLAIM_ASF  # noqa: E402

CASES = int(os.environ.get("EMS_FUZZ_CASES", "150"))
#: the same cases every run (CI), unless ``EMS_FUZZ_RANDOM=1`` asks for new ones (a longer hunt)
FUZZ = settings(max_examples=CASES, deadline=None, derandomize=os.environ.get("EMS_FUZZ_RANDOM") != "1",
                suppress_health_check=[HealthCheck.function_scoped_fixture, HealthCheck.too_slow])

#: what people type: words, numbers of every form, separators, a few non-ASCII characters
TYPED = st.text(alphabet=st.sampled_from(string.ascii_letters + string.digits + " :.-+_#eE,;/\\\"'[]{}" + "éü☺\t"),
                max_size=40)
NUMBERISH = st.one_of(st.integers(-10**25, 10**25).map(str), st.floats(allow_nan=True, allow_infinity=True).map(str),
                      st.sampled_from(["", " ", "nan", "inf", "-inf", "1e400", "3.", ".5", "0x10", "1_000", "two"]), TYPED)
JSON = st.recursive(st.none() | st.booleans() | st.integers(-10**20, 10**20) | st.floats(allow_nan=False) | TYPED,
                    lambda inner: st.lists(inner, max_size=5) | st.dictionaries(TYPED, inner, max_size=5), max_leaves=20)


def _works_or_says(fn, *args):
    """Call ``fn``: a result, or None after one clear EmsError (any other exception fails the test)."""
    try:
        return fn(*args)
    except EmsError as e:
        assert str(e).strip() and "Traceback" not in str(e)
        return None


# ----------------------------------------------------------------------------- command-line values

@FUZZ
@given(TYPED, NUMBERISH)
def test_an_action_is_text_and_seconds_or_one_message(text, seconds):
    from ems.limits import check_actions
    from ems.timeline import parse_action

    parsed = _works_or_says(parse_action, f"{text}:{seconds}")
    if parsed is not None:
        assert isinstance(parsed[1], float) and np.isfinite(parsed[1])
        _works_or_says(check_actions, [parsed])


@FUZZ
@given(TYPED, NUMBERISH, NUMBERISH, st.one_of(st.none(), TYPED, st.sampled_from(["left_arm", "legs", "both_arms+legs"])))
def test_a_while_track_is_four_fields_or_one_message(text, start, end, parts):
    from ems.timeline import parse_track
    from ems.tracks import check_tracks

    item = f"{text}:{start}:{end}" + (f":{parts}" if parts is not None else "")
    parsed = _works_or_says(parse_track, item)
    if parsed is not None:
        _works_or_says(check_tracks, [parsed], 10.0)


@FUZZ
@given(st.one_of(st.integers(-10**30, 10**30), st.floats(allow_nan=True, allow_infinity=True), NUMBERISH, st.booleans()))
def test_a_seed_is_in_the_generators_range_or_one_message(seed):
    from ems.limits import MAX_SEED, check_seed

    s = _works_or_says(check_seed, seed)
    if s is not None:
        assert isinstance(s, int) and 0 <= s <= MAX_SEED


@FUZZ
@given(NUMBERISH, NUMBERISH, NUMBERISH, st.one_of(st.none(), NUMBERISH),
       st.sampled_from(["left_wrist", "right_ankle", "left_hand", "nose", "", "LEFT_WRIST"]))
def test_waypoint_and_reach_forms_are_parsed_or_refused(t, x, z, facing, joint):
    from ems.constraints import check_constraints
    from ems.constraints.arguments import parse_reach, parse_waypoint

    w = _works_or_says(parse_waypoint, f"{t}:{x}:{z}" + ("" if facing is None else f":{facing}"))
    r = _works_or_says(parse_reach, f"{t}:{joint}:{x}:{z}:{x}")
    _works_or_says(check_constraints, [c for c in (w, r) if c is not None], 8.0)


def _cli(argv) -> int:
    from ems.cli import main

    try:
        return main([str(a) for a in argv])
    except SystemExit as e:  # argparse's own usage error
        return int(e.code)


@FUZZ
@given(st.lists(st.tuples(TYPED, NUMBERISH), min_size=1, max_size=3), st.one_of(st.none(), NUMBERISH),
       st.one_of(st.none(), st.tuples(TYPED, NUMBERISH, NUMBERISH)), st.one_of(st.none(), TYPED),
       st.sampled_from(["x.npz", "x.bvh", "x.glb", "x.mp4", "x.txt", "x"]))
def test_ems_generate_takes_any_values_with_one_message_and_no_file(tmp_path, capsys, actions, seed, track, units, out):
    """Bad values fail before the model loads; good ones reach the checkpoint, which is missing
    here: either way exit 2, one ``ems: error:`` line (or argparse's usage), no file."""
    argv = ["generate", "--checkpoint", tmp_path / "no-such-checkpoint", "--out", tmp_path / out]
    for text, seconds in actions:
        argv += ["--action", f"{text}:{seconds}"]
    if seed is not None:
        argv += ["--seed", seed]
    if track is not None:
        argv += ["--while", ":".join(map(str, track))]
    if units is not None:
        argv += ["--rig-units", units]
    capsys.readouterr()
    assert _cli(argv) == 2
    err = capsys.readouterr().err
    assert "Traceback" not in err and err.strip()
    assert err.count("ems: error:") == 1 or "usage:" in err
    assert not (tmp_path / out).exists() and not list(tmp_path.glob("*.tmp*"))


# ----------------------------------------------------------------------------- files

@FUZZ
@given(st.one_of(JSON.map(lambda d: json.dumps(d)), st.binary(max_size=200), TYPED,
                 st.fixed_dictionaries({"texts": st.lists(st.one_of(TYPED, JSON), max_size=4),
                                        "durations": st.lists(st.one_of(NUMBERISH, JSON), max_size=4)},
                                       optional={"tracks": JSON, "constraints": JSON, "rows": JSON}).map(json.dumps)))
def test_a_timeline_file_is_read_or_refused_with_one_message(data):
    from ems.limits import check_actions
    from ems.timeline import parse_timeline

    timeline = _works_or_says(parse_timeline, data)
    if timeline is not None and timeline.actions:
        _works_or_says(check_actions, timeline.actions)


@FUZZ
@given(st.one_of(JSON.map(json.dumps), st.binary(max_size=120), TYPED))
def test_a_joint_map_file_is_read_or_refused(tmp_path, data):
    from ems.data.joint_matching import read_joint_map

    path = tmp_path / "map.json"
    path.write_bytes(data if isinstance(data, bytes) else data.encode("utf-8", "surrogatepass"))
    got = _works_or_says(read_joint_map, path)
    assert got is None or (isinstance(got, dict) and all(isinstance(v, str) for v in got.values()))


@FUZZ
@given(st.one_of(st.lists(st.fixed_dictionaries({"file": TYPED, "label": st.one_of(TYPED, JSON)},
                                                  optional={"start": NUMBERISH, "end": NUMBERISH,
                                                            "split": TYPED}), max_size=4).map(json.dumps),
                 st.lists(st.lists(st.one_of(TYPED, NUMBERISH), max_size=5), max_size=5).map(
                     lambda rows: "\n".join(",".join(r) for r in rows)),
                 st.binary(max_size=120)),
       st.sampled_from(["labels.json", "labels.csv"]))
def test_a_labels_file_is_read_or_refused(tmp_path, data, name):
    from ems.data.capture import read_labels

    path = tmp_path / name
    path.write_bytes(data if isinstance(data, bytes) else data.encode("utf-8", "surrogatepass"))
    _works_or_says(read_labels, path)


def _small_bvh_text() -> str:
    from ems.data.bvh import bvh_text
    from ems.export import motion_to_bvh
    from ems.motion import Motion

    rng = np.random.default_rng(0)
    rot = np.tile(np.eye(3), (3, 22, 1, 1)) + 0.0 * rng.normal(size=(3, 22, 3, 3))
    return bvh_text(motion_to_bvh(Motion(rot, np.zeros((3, 3)), fps=30.0)))


BVH = _small_bvh_text()


@st.composite
def mutated(draw, text: str):
    """A text with a few of its lines replaced, removed, duplicated or cut, or its tokens changed."""
    lines = text.split("\n")
    for _ in range(draw(st.integers(1, 4))):
        k = draw(st.integers(0, len(lines) - 1))
        how = draw(st.sampled_from(["drop", "dup", "cut", "token", "replace"]))
        if how == "drop":
            del lines[k]
        elif how == "dup":
            lines.insert(k, lines[k])
        elif how == "cut":
            lines[k] = lines[k][:draw(st.integers(0, max(0, len(lines[k]) - 1)))]
        elif how == "token":
            tokens = lines[k].split() or [""]
            tokens[draw(st.integers(0, len(tokens) - 1))] = draw(NUMBERISH)
            lines[k] = " ".join(tokens)
        else:
            lines[k] = draw(TYPED)
        if not lines:
            lines = [""]
    return "\n".join(lines)


@FUZZ
@given(mutated(BVH))
def test_a_bvh_file_is_read_or_refused_with_its_line(tmp_path, text):
    from ems.data.bvh import read_bvh
    from ems.data.humanoid import bvh_to_motion

    path = tmp_path / "m.bvh"
    path.write_text(text)
    bvh = _works_or_says(read_bvh, path)
    if bvh is not None:
        _works_or_says(bvh_to_motion, bvh)


ASF = ACCLAIM_ASF.format(length="1.0", angle="deg", dof="rx rz", axis="0 0 0 XYZ")  # tests/test_acclaim.py's arm
AMC = ":FULLY-SPECIFIED\n:DEGREES\n1\nroot 1 2 3 0 0 0\nupper 10 20\nlower 5\n2\nroot 1 2 3 0 0 5\nupper 12 20\nlower 6\n"


@FUZZ
@given(mutated(ASF), mutated(AMC))
def test_asf_and_amc_files_are_read_or_refused_with_their_line(tmp_path, asf, amc):
    from ems.data.acclaim import read_acclaim

    (tmp_path / "arm.asf").write_text(asf)
    (tmp_path / "arm_01.amc").write_text(amc)
    _works_or_says(read_acclaim, tmp_path / "arm_01.amc", tmp_path / "arm.asf")


def _npz(path, arrays: dict, part: int):
    """``arrays`` written to ``path`` as an .npz, of which only the first 1 / ``part`` is kept."""
    buf = io.BytesIO()
    np.savez(buf, **arrays)
    data = buf.getvalue()
    path.write_bytes(data[: len(data) // part])
    return path


@FUZZ
@given(st.dictionaries(st.sampled_from(["joints", "fps", "joint_names", "segments", "rotations", "root", "x"]),
                       st.one_of(st.integers(-5, 5).map(lambda n: np.zeros((max(n, 0), 22, 3))),
                                 st.floats(allow_nan=True, allow_infinity=True).map(np.float64),
                                 st.lists(TYPED, max_size=3).map(np.array),
                                 st.integers(0, 4).map(lambda n: np.full((n, 3), np.nan))), max_size=5),
       st.booleans())
@example({"joints": np.zeros((2, 22, 3)), "fps": np.float64(30), "joint_names": np.array([]),  # found by fuzzing:
          "segments": np.array([]), "rotations": np.zeros((2, 22, 4))}, False)   # rotations without a root
def test_an_npz_motion_is_read_or_refused(tmp_path, arrays, garble):
    from ems.export import load_npz

    _works_or_says(load_npz, _npz(tmp_path / "m.npz", arrays, 2 if garble else 1))


@FUZZ
@given(st.dictionaries(st.sampled_from(["v_template", "f", "weights", "J_regressor", "kintree_table", "shapedirs",
                                        "posedirs", "other"]),
                       st.one_of(st.integers(0, 6).map(lambda n: np.zeros((n, 3))),
                                 st.integers(0, 3).map(lambda n: np.zeros((2, n), dtype=np.int64)),
                                 st.floats(allow_nan=True).map(np.float64)), max_size=8),
       st.booleans())
def test_an_smpl_model_file_is_read_or_refused(tmp_path, arrays, garble):
    from ems.views.body import smpl_body

    _works_or_says(smpl_body, _npz(tmp_path / "smpl.npz", arrays, 3 if garble else 1))


def test_the_fuzz_files_are_valid_to_begin_with(tmp_path):
    """The unmutated BVH, ASF and AMC above are read: the fuzzing starts from working files."""
    from ems.data.acclaim import read_acclaim
    from ems.data.bvh import read_bvh

    (tmp_path / "m.bvh").write_text(BVH)
    assert read_bvh(tmp_path / "m.bvh").num_frames == 3
    (tmp_path / "arm.asf").write_text(ASF)
    (tmp_path / "arm_01.amc").write_text(AMC)
    assert read_acclaim(tmp_path / "arm_01.amc", tmp_path / "arm.asf").names == ["root", "upper", "lower"]


def test_a_seed_out_of_range_is_one_message_in_every_entry_point(tmp_path, capsys):
    from tests.test_units import stub_model

    with pytest.raises(EmsError, match="between 0 and 2147483647"):
        stub_model().generate([("walks", 2.0)], seed=10**20)
    with pytest.raises(EmsError, match="between 0 and 2147483647, got -1"):
        stub_model().generate_full("walks", 2.0, seed=-1)
    assert _cli(["generate", "--action", "walks:3", "--seed", "99999999999999999999", "--out", tmp_path / "x.npz"]) == 2
    assert "--seed must be between 0 and 2147483647" in capsys.readouterr().err and not (tmp_path / "x.npz").exists()

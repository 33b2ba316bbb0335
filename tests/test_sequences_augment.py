"""Splits, multi-action sequences, and the synthetic samples of paper 3.3, on real clips."""
from __future__ import annotations

import numpy as np
import pytest

from ems.augment import change_speed, mirror
from ems.data.bandai import split_of
from ems.data.sequences import LONG_SECONDS, SequenceBuilder, parse_sequence_id
from ems.errors import EmsError
from ems.skeleton import joint
from ems.text.edits import FAST_WORDS, SLOW_WORDS


def test_every_clip_is_in_exactly_one_split(dataset):
    parts = [set(dataset.names(split=s)) for s in ("train", "val", "test")]
    assert sum(map(len, parts)) == len(dataset) and not (parts[0] & parts[1] or parts[0] & parts[2] or parts[1] & parts[2])
    assert 0.05 < len(parts[2]) / len(dataset) < 0.15


def test_splits_depend_only_on_the_name():
    # a contract: these must never change, or results stop being comparable across versions
    assert [split_of(n) for n in ("dataset-2_walk_normal_001", "dataset-2_run_active_010",
                                  "dataset-1_bow_happy_001")] == ["test", "train", "train"]
    assert split_of("dataset-2_raise-up-both-hands_normal_059") == "test"


@pytest.fixture(scope="module")
def test_builder(dataset, prepared):
    return SequenceBuilder(dataset, prepared, "test")


def test_sequences_are_deterministic(dataset, prepared, test_builder):
    again = SequenceBuilder(dataset, prepared, "test")
    assert [test_builder.spec(i) for i in range(5)] == [again.spec(i) for i in range(5)]
    a, b = test_builder.build(3).motion, again.build(3).motion
    np.testing.assert_array_equal(a.joints, b.joints)
    assert test_builder.spec(0) != SequenceBuilder(dataset, prepared, "test", seed=1).spec(0)


def test_sequences_use_clips_of_their_split_only(dataset, test_builder):
    for i in range(20):
        spec = test_builder.spec(i)
        assert 2 <= len(spec.clips) <= 8
        assert {dataset.clips[c].split for c in spec.clips} == {"test"}


def test_segments_tile_the_sequence(test_builder):
    m = test_builder.build(1).motion
    starts = [s.start for s in m.segments]
    ends = [s.end for s in m.segments]
    assert starts[0] == 0 and ends[-1] == pytest.approx(m.duration)
    assert starts[1:] == pytest.approx(ends[:-1]) and all(s.duration > 0.5 for s in m.segments)


def test_each_clip_continues_where_the_previous_ended(test_builder):
    m = test_builder.build(1).motion
    step = np.linalg.norm(np.diff(m.joints, axis=0), axis=-1).max(-1)  # largest joint move per frame
    boundary = [int(round(s.start * m.fps)) for s in m.segments[1:]]
    # no jump at a join: the moves around each boundary are like those inside clips
    assert step[boundary].max() < np.percentile(step, 99.5) * 1.5
    assert np.linalg.norm(np.diff(m.root[:, [0, 2]], axis=0), axis=1).max() < 0.5  # m per frame


def test_long_set_is_over_twenty_seconds(dataset, prepared):
    long = SequenceBuilder(dataset, prepared, "long")
    assert all(long.build(i).motion.duration > LONG_SECONDS for i in range(5))


def test_sequence_ids_parse_and_reject():
    assert parse_sequence_id("long:12") == ("long", 12)
    with pytest.raises(EmsError, match="SPLIT:INDEX"):
        parse_sequence_id("tset:0")


def test_mirroring_twice_is_the_identity(dataset):
    m = dataset.motion("dataset-2_wave-left-hand_normal_001", fps=12.5)
    np.testing.assert_allclose(mirror(mirror(m)).joints, m.joints, atol=1e-9)


def test_mirrored_left_wave_raises_the_right_hand_and_says_so(dataset):
    m = dataset.motion("dataset-2_wave-left-hand_normal_001", fps=12.5).with_segments(
        [("waves with the left hand", 0, 7.0)])
    mm = mirror(m)
    lw, rw = joint("left_wrist"), joint("right_wrist")
    assert mm.joints[:, rw, 1].max() > mm.joints[:, lw, 1].max() + 0.5
    assert mm.segments[0].text == "waves with the right hand"


def _descriptor(motion):
    j = motion.local_joints
    return np.concatenate([j.mean(0).ravel(), j.std(0).ravel()])


def test_mirrored_left_hand_waves_are_closer_to_real_right_hand_waves(dataset):
    left = [dataset.motion(n, fps=12.5) for n in dataset.names(content="wave-left-hand")[::4]]
    right = np.stack([_descriptor(dataset.motion(n, fps=12.5)) for n in dataset.names(content="wave-right-hand")[::4]])
    left_d = np.stack([_descriptor(m) for m in left])
    mirrored = np.stack([_descriptor(mirror(m)) for m in left])
    closer = np.linalg.norm(mirrored - right.mean(0), axis=1) < np.linalg.norm(mirrored - left_d.mean(0), axis=1)
    assert closer.mean() >= 0.9


def test_faster_means_fewer_frames_for_the_same_path(dataset):
    m = dataset.motion("dataset-2_walk_normal_001", fps=12.5).with_segments([("walks forward", 0, 7.0)])
    fast, slow = change_speed(m, 2.0, rng=0), change_speed(m, 0.5, rng=0)
    assert abs(fast.num_frames - m.num_frames / 2) <= 1 and abs(slow.num_frames - m.num_frames * 2) <= 2
    dist = lambda x: np.linalg.norm(x.root[-1, [0, 2]] - x.root[0, [0, 2]])
    assert dist(fast) == pytest.approx(dist(m), rel=0.03)
    speed = lambda x: dist(x) / x.duration
    assert speed(fast) > 1.8 * speed(m) > 1.8 * 1.8 * speed(slow)
    assert any(w in fast.segments[0].text for w in FAST_WORDS) and any(w in slow.segments[0].text for w in SLOW_WORDS)
    assert fast.segments[0].end == pytest.approx(3.5)


def test_speed_ratio_must_be_positive(dataset):
    m = dataset.motion("dataset-2_walk_normal_001", fps=12.5)
    with pytest.raises(EmsError, match="positive"):
        change_speed(m, 0.0)


def test_tiny_split_still_builds(dataset, prepared):
    class Few:  # a data folder with only a handful of clips in the split
        clips = dataset.clips

        def names(self, split=None):
            return dataset.names(split="val")[:3]

        def describe(self, name, rng=None):
            return dataset.describe(name, rng)

    builder = SequenceBuilder(Few(), prepared, "val")
    assert all(len(builder.spec(i).clips) <= 3 for i in range(10))


def test_no_content_twice_in_a_row(test_builder, dataset):
    for i in range(30):
        contents = [dataset.clips[c].content for c in test_builder.spec(i).clips]
        assert all(a != b for a, b in zip(contents, contents[1:]))


def test_a_run_slows_down_into_a_standing_action(dataset, prepared):
    from ems.data.sequences import join_features

    run = prepared.clip_features("dataset-2_run_active_010")
    stand = prepared.clip_features("dataset-2_raise-up-left-hand_normal_001")
    f, _ = join_features([run, stand], ["runs", "raises the left hand"], prepared.fps, 0.3)
    decel = lambda x: -np.diff(np.linalg.norm(x[:, 1:3], axis=1)).min() * prepared.fps  # m/s^2
    # no harder than the strides inside the run itself (a fixed 0.3 s fade measured 14.9 m/s^2 here)
    assert decel(f) < 1.25 * decel(run)

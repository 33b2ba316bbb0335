"""Tests for ems.text: clip descriptions (3.1), synthetic text (3.3), prompts and Fig. 3 segments."""
from __future__ import annotations

import doctest
import hashlib
import importlib
import json
import re

import numpy as np
import pytest

from ems.errors import EmsError
from ems.text import (CONTENTS, STYLES, Label, add_speed, all_descriptions, atomic_text, compose,
                      describe, full_description, names_side, prompt_heads, segment_labels,
                      simultaneous, swap_sides, vocabulary)
from ems.text.edits import SPEED_PATTERN, FAST_WORDS, SLOW_WORDS
from ems.data.labels import DATASET_CONTENTS

BANDAI, HDM05 = DATASET_CONTENTS["bandai-namco"], DATASET_CONTENTS["hdm05"]
#: the HDM05 classes (shared/data/hdm05-subset/README.md) and their content labels, as fixed
HDM05_CLASSES = {
    "squat1Reps": "squat", "hopBothLegs1hops": "jump", "depositFloorR": "put-down-right-hand",
    "grabHighR": "reach-up-right-hand", "kickLFront1Reps": "kick-left-leg",
    "elbowToKnee1RepsLelbowStart": "elbow-to-knee", "lieDownFloor": "lie-down",
    "jogLeftCircle4StepsRstart": "jog-circle-left", "rotateArmsBothBackward1Reps": "circle-arms-backward",
    "sneak2StepsLStart": "sneak", "throwBasketball": "throw-ball"}
#: the sided HDM05 labels with no twin in CONTENTS: their other side comes from mirrored samples
UNTWINNED = ("put-down-right-hand", "reach-up-right-hand", "kick-left-leg", "jog-circle-left")

from .conftest import D1, D2, cfg_labels


def unprefixed(labels) -> set[str]:
    """``dataset-2_wave-left-hand`` -> ``wave-left-hand``."""
    return {label.split("_", 1)[1] for label in labels}


def segments(labels, **kw):
    return [(s.text, s.start, s.end) for s in segment_labels(labels, **kw)]


# ----------------------------------------------------------------------------- paper 3.1

def test_fig1_sentence_follows_section_3_1_wording():
    actions = ["walks forward", "lifts things up", "turns around", "walks back"]
    assert full_description(actions) == (
        "The person firstly walks forward, then lifts things up, then turns around, "
        "finally, walks back.")


def test_prompt_heads_strip_subjects_and_capitals():
    heads = prompt_heads(["A person walks forward.", "Someone turns around", "The man sits"])
    assert heads == ["The person firstly walks forward", "then turns around", "finally, sits"]


def test_prompt_head_of_a_single_action():
    assert prompt_heads(["a woman jumps"]) == ["The person jumps"]


def test_full_description_of_nothing_is_an_error():
    with pytest.raises(EmsError):
        full_description([])


def test_atomic_text_keeps_acronyms():
    assert atomic_text("T-pose") == "t-pose" and atomic_text("TPOSE held") == "TPOSE held"


@pytest.mark.parametrize("texts, expected", [
    (["kicks"], "kicks"),
    (["kicks", "throws"], "kicks while throws"),
    (["A", "B", "C"], "a and b while c"),
    (["waves", "talks", "nods", "walks"], "waves, talks, and nods while walks"),
    (["a1", "a2", "a3", "a4", "a5"], "a1, a2, a3, and a4 while a5"),
])
def test_simultaneous_follows_the_papers_pattern(texts, expected):
    assert simultaneous(texts) == expected


# ----------------------------------------------------------------------------- Fig. 3 segmentation

def test_nested_label_splits_the_outer_one():
    assert segments([Label("walk", 0, 10), Label("wave", 3, 5)]) == [
        ("walk", 0.0, 3.0), ("wave while walk", 3.0, 5.0), ("walk", 5.0, 10.0)]


def test_three_overlapping_labels_put_the_longest_running_last():
    got = segments([Label("walk", 0, 10), Label("wave", 3, 5), Label("talk", 2, 8)])
    assert got == [("walk", 0.0, 2.0), ("talk while walk", 2.0, 3.0),
                   ("wave and talk while walk", 3.0, 5.0), ("talk while walk", 5.0, 8.0),
                   ("walk", 8.0, 10.0)]


def test_staggered_overlap():
    assert segments([Label("walk", 0, 4), Label("run", 3, 6)]) == [
        ("walk", 0.0, 3.0), ("run while walk", 3.0, 4.0), ("run", 4.0, 6.0)]


def test_equal_start_the_later_ending_label_is_the_background():
    assert segments([Label("wave", 0, 2), Label("walk", 0, 5)]) == [
        ("wave while walk", 0.0, 2.0), ("walk", 2.0, 5.0)]


def test_touching_labels_stay_separate():
    assert segments([Label("walk", 0, 5), Label("run", 5, 9)]) == [
        ("walk", 0.0, 5.0), ("run", 5.0, 9.0)]


def test_touching_labels_with_the_same_text_merge():
    assert segments([Label("walk", 0, 5), Label("Walk", 5, 9)]) == [("walk", 0.0, 9.0)]


def test_overlapping_duplicates_are_written_once():
    assert segments([Label("walk", 0, 5), Label("walk", 3, 8)]) == [("walk", 0.0, 8.0)]


def test_gaps_are_dropped():
    assert segments([Label("walk", 0, 3), Label("run", 5, 8)]) == [
        ("walk", 0.0, 3.0), ("run", 5.0, 8.0)]


def test_gaps_get_gap_text_when_given():
    assert segments([Label("walk", 0, 3), Label("run", 5, 8)], gap_text="stands still") == [
        ("walk", 0.0, 3.0), ("stands still", 3.0, 5.0), ("run", 5.0, 8.0)]


def test_a_boundary_sliver_joins_the_longer_neighbour():
    got = segments([Label("walk", 0, 5), Label("run", 4.98, 10)], min_duration=0.1)
    assert got == [("walk", 0.0, 4.98), ("run", 4.98, 10.0)]


def test_a_short_segment_between_equal_neighbours_merges_them():
    got = segments([Label("walk", 0, 10), Label("wave", 4, 4.05)], min_duration=0.1)
    assert got == [("walk", 0.0, 10.0)]


def test_an_isolated_short_label_is_kept():
    got = segments([Label("walk", 0, 3), Label("clap", 5, 5.05)], min_duration=0.1)
    assert got == [("walk", 0.0, 3.0), ("clap", 5.0, 5.05)]


def test_segments_tile_the_labelled_time_without_overlap():
    rng = np.random.default_rng(0)
    labels = []
    for i in range(12):
        start = float(rng.uniform(0, 20))
        labels.append(Label(f"action {i}", start, start + float(rng.uniform(0.5, 6))))
    out = segment_labels(labels)
    covered = sum(s.duration for s in out)
    union = segment_labels([Label("x", l.start, l.end) for l in labels])
    assert all(a.end <= b.start for a, b in zip(out, out[1:])) and covered == pytest.approx(
        sum(s.duration for s in union))


def test_segment_labels_accepts_triples():
    assert segments([("walk", 0, 1)]) == [("walk", 0.0, 1.0)]


@pytest.mark.parametrize("start, end", [(5, 3), (2, 2), (0, float("inf")), (float("nan"), 1)])
def test_invalid_label_times_are_errors(start, end):
    with pytest.raises(EmsError):
        segment_labels([("walk", start, end)])


def test_negative_min_duration_is_an_error():
    with pytest.raises(EmsError):
        segment_labels([Label("walk", 0, 1)], min_duration=-1)


# ----------------------------------------------------------------------------- describe

def test_every_bandai_content_label_has_descriptions(bandai_dir):
    labels = cfg_labels("content")
    assert all(len(all_descriptions(label)) >= 3 for label in labels)
    # no content of the data without texts, none made up
    assert unprefixed(labels) == set(BANDAI) == set(CONTENTS) - set(HDM05)


def test_the_labels_come_from_two_datasets():
    assert HDM05 == tuple(HDM05_CLASSES.values())
    assert len(BANDAI) == 25 and len(HDM05) == 11 and not set(BANDAI) & set(HDM05)
    assert list(CONTENTS) == [*BANDAI, *HDM05]  # Bandai-Namco's first, in their old order


def test_the_bandai_namco_phrasings_are_the_shipped_models():
    # the shipped model was trained on exactly these texts: adding labels must not touch them
    bandai = json.dumps({label: CONTENTS[label] for label in BANDAI})
    assert hashlib.sha256(bandai.encode()).hexdigest() == (
        "0d115ba60338682db0559e89987066b56c40b728da0742f5008931094aff1b4d")


def test_each_hdm05_label_has_eight_to_ten_paraphrases():
    assert {label: len(CONTENTS[label]) for label in HDM05 if not 8 <= len(CONTENTS[label]) <= 10} == {}


def test_hdm05_canonical_phrasings():
    assert [describe(label, subject="") for label in HDM05] == [
        "squats down and stands up again", "jumps in place",
        "puts an object down on the floor with the right hand",
        "reaches up high with the right hand and takes something", "kicks forward with the left leg",
        "touches an elbow to the opposite knee", "lies down on the floor", "jogs in a circle to the left",
        "circles both arms backward", "sneaks forward in a crouch", "throws a basketball with both hands"]


def test_no_phrasing_belongs_to_two_labels_even_mirrored():
    owner: dict[str, str] = {}
    clashes = []
    for label, texts in CONTENTS.items():
        # a mirrored text belongs to the twin label, or (no twin) to the label itself
        mirrored = swap_sides(label) if swap_sides(label) in CONTENTS else label
        for text, who in [*((t, label) for t in texts), *((swap_sides(t), mirrored) for t in texts)]:
            if owner.setdefault(text, who) != who:
                clashes.append((text, owner[text], who))
    assert clashes == []


@pytest.mark.parametrize("label", UNTWINNED)
def test_untwinned_sided_labels_name_their_side_in_every_text_and_mirror_to_the_other(label):
    side = "left" if "left" in label else "right"
    other = "right" if side == "left" else "left"
    assert swap_sides(label) not in CONTENTS
    for text in CONTENTS[label]:
        assert re.search(rf"\b{side}\b", text) and not re.search(rf"\b{other}\b", text), text
        mirror = swap_sides(text)
        assert re.search(rf"\b{other}\b", mirror) and not re.search(rf"\b{side}\b", mirror), mirror
        assert mirror.replace(other, side) == text and swap_sides(mirror) == text


def test_unsided_hdm05_texts_name_no_side_not_even_the_elbow_to_knee_start():
    assert [t for label in HDM05 if label not in UNTWINNED for t in CONTENTS[label] if names_side(t)] == []
    assert all("opposite" in t or "elbow-to-knee" in t or "cross" in t for t in CONTENTS["elbow-to-knee"])


def test_the_left_leg_kick_is_not_the_sideless_kick():
    assert all("left" in t for t in CONTENTS["kick-left-leg"]) and not any(names_side(t) for t in CONTENTS["kick"])
    assert not set(CONTENTS["kick"]) & set(CONTENTS["kick-left-leg"])


def test_every_bandai_style_label_is_known(bandai_dir):
    labels = cfg_labels("style")
    assert all(describe("walk", label) for label in labels)
    assert unprefixed(labels) == set(STYLES)


def test_every_clip_file_name_can_be_described(bandai_dir):
    names = [p.name for d in (D1, D2) for p in d.glob("*.bvh.gz")]
    pairs = {tuple(n.split("_")[1:3]) for n in names}
    assert len(names) > 2500 and all(describe(content, style) for content, style in pairs)


def test_each_content_has_seven_to_ten_paraphrases():
    assert all(7 <= len(v) <= 10 for v in CONTENTS.values())


def test_paraphrases_are_unique_and_the_canonical_ones_unchanged():
    assert all(len(set(v)) == len(v) for v in CONTENTS.values())
    # what describe() says without a seed (the prompts and the shipped text features rely on it)
    assert [describe(k, subject="") for k in ("walk", "run", "dash", "walk-back", "walk-turn-left",
                                              "wave-left-hand", "raise-up-right-hand")] == [
        "walks forward", "runs forward", "dashes forward", "walks backward",
        "walks and turns left", "waves with the left hand", "raises the right hand"]


def test_each_style_but_normal_has_several_phrases():
    assert STYLES["normal"] == () and all(
        len(v) >= 3 for k, v in STYLES.items() if k != "normal")


def test_normal_style_adds_nothing():
    assert describe("wave-left-hand", "normal", subject="") == "waves with the left hand"


def test_canonical_description():
    assert describe("dataset-2_wave-left-hand", "dataset-2_active") == (
        "a person waves with the left hand energetically")


def test_prefix_is_optional():
    assert describe("dataset-1_bow", "dataset-1_sad", 3) == describe("bow", "sad", 3)


def test_seeded_descriptions_are_reproducible():
    assert [describe("run", "tired", s) for s in range(10)] == [
        describe("run", "tired", np.random.default_rng(s)) for s in range(10)]


def test_seeds_give_several_paraphrases():
    texts = {describe("raise-up-left-hand", "elderly", s, subject="") for s in range(40)}
    assert len(texts) >= 6


def test_subject_is_varied_or_given():
    assert describe("bow", subject="a dancer") == "a dancer bows"


def test_unknown_content_names_it_and_lists_known_ones():
    with pytest.raises(EmsError, match=r"'moonwalk'.*wave-left-hand"):
        describe("moonwalk")


def test_unknown_style_is_an_error():
    with pytest.raises(EmsError, match="zombie"):
        describe("walk", "zombie")


def test_all_descriptions_are_unique_and_stable():
    texts = all_descriptions("wave-right-hand", "happy", subject="")
    assert len(texts) == len(set(texts)) == len(CONTENTS["wave-right-hand"]) * len(STYLES["happy"])
    assert texts == all_descriptions(
        "wave-right-hand", "happy", subject="")


def test_texts_name_a_side_exactly_when_the_label_does():
    wrong = [t for label in CONTENTS for t in all_descriptions(label, subject="")
             if names_side(t) != ("left" in label or "right" in label)]
    assert wrong == []


def test_both_hands_labels_say_both():
    assert all("both" in t for t in CONTENTS["wave-both-hands"] + CONTENTS["raise-up-both-hands"])


def test_style_phrases_name_no_side():
    assert not any(names_side(p) for v in STYLES.values() for p in v)


def test_no_template_says_a_speed():
    phrases = [p for v in list(CONTENTS.values()) + list(STYLES.values()) for p in v]
    assert [p for p in phrases if SPEED_PATTERN.search(p)] == []


@pytest.mark.parametrize("left, right", [("walk-left", "walk-right"),
                                         ("walk-turn-left", "walk-turn-right"),
                                         ("wave-left-hand", "wave-right-hand"),
                                         ("raise-up-left-hand", "raise-up-right-hand")])
def test_mirrored_templates_are_the_twin_labels_templates(left, right):
    assert [swap_sides(t) for t in CONTENTS[left]] == list(CONTENTS[right])


def test_vocabulary_lists_every_control(bandai_dir):
    v = vocabulary()
    assert (v["sides"], v["speeds"]) == (["left", "right", "both"], ["slowly", "quickly", "fast"])
    # exactly the labels of the two datasets, each one usable
    assert v["contents"] == list(CONTENTS) == [*BANDAI, *HDM05]
    assert sorted(BANDAI) == sorted(unprefixed(cfg_labels("content")))
    assert sorted(v["styles"]) == sorted(unprefixed(cfg_labels("style")))
    assert all(describe(c, s) for c in v["contents"] for s in v["styles"])
    assert all(compose("waves", side=side) != "waves" for side in v["sides"])
    assert all(compose("walks", speed=speed) == f"walks {speed}" for speed in v["speeds"])


# ----------------------------------------------------------------------------- mirroring (3.3)

def test_swap_sides_mirrors_the_new_side_phrases():
    assert swap_sides("waves a hand, the left one") == "waves a hand, the right one"
    assert swap_sides("walks ahead while bearing right") == "walks ahead while bearing left"


def test_swap_sides_of_the_papers_example():
    assert swap_sides("kicks the ball with left foot") == "kicks the ball with right foot"


def test_swap_sides_keeps_case_and_hyphens():
    assert swap_sides("Left hand, RIGHT-hand, right-hand, leftwards") == (
        "Right hand, LEFT-hand, left-hand, rightwards")


def test_swap_sides_round_trip():
    text = "raises the Left hand, then kicks with the right foot and steps leftward"
    assert swap_sides(swap_sides(text)) == text


def test_swap_sides_leaves_other_words_alone():
    text = "the leftover bright light, all right, right away, copyright"
    assert swap_sides(text) == text


def test_swap_sides_reverses_turning_direction():
    assert swap_sides("turns clockwise, then counter-clockwise") == (
        "turns counterclockwise, then clockwise")


def test_names_side():
    assert [names_side(t) for t in ("waves the left hand", "turns Right", "waves", "bright")] == [
        True, True, False, False]


# ----------------------------------------------------------------------------- speed (3.3)

def test_faster_motion_gets_a_fast_word():
    assert all(add_speed("walks forward", 2.0, s)[len("walks forward "):] in FAST_WORDS
               for s in range(10))


def test_every_fast_and_slow_word_occurs():
    assert {add_speed("walks", 2.0, s) for s in range(60)} == {f"walks {w}" for w in FAST_WORDS}
    assert {add_speed("walks", 0.5, s) for s in range(60)} == {f"walks {w}" for w in SLOW_WORDS}


def test_the_canonical_speed_words_come_without_rng():
    assert [add_speed("walks", 2.0) for _ in range(3)] == ["walks quickly"] * 3
    assert [add_speed("walks", 0.5) for _ in range(3)] == ["walks slowly"] * 3


@pytest.mark.parametrize("phrase", [*FAST_WORDS, *SLOW_WORDS, "briskly", "hurriedly", "unhurriedly",
                                    "at a leisurely pace", "at a brisk pace", "at a slow pace"])
def test_speed_words_are_recognised_whole(phrase):
    assert [m.group(0) for m in SPEED_PATTERN.finditer(f"walks {phrase} sadly")] == [phrase]


@pytest.mark.parametrize("seed", range(6))
def test_re_timing_twice_never_doubles_the_speed(seed):
    once = add_speed("walks forward like an old person", 2.0, seed)
    twice = add_speed(once, 0.5, seed + 1)
    assert len(SPEED_PATTERN.findall(twice)) == 1 and twice.endswith("like an old person")
    assert twice.replace(SPEED_PATTERN.search(twice).group(0), "").split() == "walks forward like an old person".split()


def test_slower_motion_gets_slowly():
    assert add_speed("walks forward", 0.5) == "walks forward slowly"


def test_unchanged_speed_adds_nothing():
    assert add_speed("walks forward", 1.0) == "walks forward"


def test_conflicting_speed_word_is_replaced():
    assert add_speed("runs quickly", 0.4) == "runs slowly"


def test_all_conflicting_speed_words_go():
    assert add_speed("runs quickly and fast", 0.5) == "runs slowly"


def test_speed_goes_before_a_trailing_style():
    assert add_speed("A person waves with the left hand happily.", 3) == (
        "A person waves with the left hand quickly and happily.")


def test_speed_before_a_phrase_style():
    assert add_speed("walks like an elderly person", 0.3) == "walks slowly like an elderly person"


@pytest.mark.parametrize("ratio", [0, -1, float("nan"), "fast"])
def test_absurd_speed_ratio_is_an_error(ratio):
    with pytest.raises(EmsError):
        add_speed("walks", ratio)


# ----------------------------------------------------------------------------- compose (demo rows)

@pytest.mark.parametrize("text, controls, expected", [
    ("waves", dict(side="left", speed="quickly"), "waves with the left hand quickly"),
    ("waves", dict(side="both"), "waves with both hands"),
    ("kicks", dict(side="left"), "kicks with the left foot"),
    ("kicks the ball", dict(side="right", speed="slowly"), "kicks the ball with the right foot slowly"),
    ("hops", dict(side="right"), "hops on the right foot"),
    ("raises", dict(side="both"), "raises both hands"),
    ("raises up", dict(side="left"), "raises the left hand up"),
    ("walks forward", dict(side="left"), "walks forward to the left"),
    ("turns left", dict(side="right"), "turns right"),
    ("waves with the left hand", dict(side="right"), "waves with the right hand"),
    ("waves with the left hand", dict(side="both"), "waves with both hands"),
    ("raises both hands", dict(side="left"), "raises the left hand"),
    ("kicks with left foot", dict(side="right"), "kicks with right foot"),
    ("runs quickly", dict(speed="slowly"), "runs slowly"),
    ("walks briskly", dict(speed="slowly"), "walks slowly"),
    ("walks at a leisurely pace", dict(speed="fast"), "walks fast"),
    ("walks rapidly", dict(speed="quickly"), "walks quickly"),
    ("walks", dict(speed="fast", style="tired"), "walks fast and wearily"),
    ("walks sadly", dict(style="old"), "walks like an old person"),
    ("walks sadly", dict(style="normal"), "walks"),
    ("a person waves happily", dict(side="left", speed="slowly"),
     "a person waves with the left hand slowly and happily"),
])
def test_compose(text, controls, expected):
    assert compose(text, **controls) == expected


def test_compose_refuses_both_for_a_direction():
    with pytest.raises(EmsError, match="both"):
        compose("turns left", side="both")


@pytest.mark.parametrize("controls", [dict(side="middle"), dict(speed="very"), dict(style="zombie")])
def test_compose_rejects_unknown_controls(controls):
    with pytest.raises(EmsError):
        compose("waves", **controls)


# ----------------------------------------------------------------------------- docstrings

@pytest.mark.parametrize("module", ["ems.text.describe", "ems.text.controls", "ems.text.prompts"])
def test_docstring_examples_hold(module):
    # importlib: the package attribute ems.text.describe is the function, not the module
    result = doctest.testmod(importlib.import_module(module))
    assert result.attempted > 0 and result.failed == 0

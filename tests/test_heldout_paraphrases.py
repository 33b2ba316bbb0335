"""The held-out paraphrase set (ems.text.heldout) stays out of everything training can say.

Training texts (ems.data.sequences / ems.data.atoms): ``describe(content, style, rng,
subject="")`` for a clip, behind a prompt head (``prompt_heads``: "The person", "The person
firstly", "then", "finally,"); its synthetic twin mirrors it (``swap_sides``) or re-times it
(``add_speed`` with a fast or slow word); whole sequences are ``full_description`` paragraphs of
those heads. We enumerate a superset of that: every content x paraphrase x style phrase, bare
and with each subject, under every head, mirrored, and with every speed word through
add_speed's own code path. CONTENTS holds both datasets' labels (Bandai-Namco's and HDM05's),
so the enumeration covers both (HDM05 clips have no style; every style is a superset).
"""
from __future__ import annotations

import re
from collections import Counter

import numpy as np
import pytest

from ems.text import CONTENTS, STYLES, add_speed, all_descriptions, atomic_text, names_side, prompt_heads
from ems.text.edits import FAST_WORDS, SLOW_WORDS, swap_sides
from ems.text.describe import SUBJECTS
from ems.data.labels import DATASET_CONTENTS
from ems.text.heldout import (ACTION_LABELS, CONTROLS, HELDOUT, HELDOUT_ONLY_WORDS, MIRRORED_ACTION_LABELS,
                              PAIRED_CONTROLS, HeldOutText, action_label, heldout_texts, pairs)
from ems.errors import EmsError

JOIN_WORDS = ("then", "finally", "firstly")  # how full_description's parts begin


def normalise(text: str) -> str:
    """Lower case, punctuation to spaces, whitespace folded."""
    return " ".join(re.sub(r"[^a-z0-9\s]", " ", text.lower()).split())


def seeds_picking_each(count: int) -> list[int]:
    """Seeds whose first ``integers(count)`` draw is 0, 1, ..., count - 1 (add_speed's choice)."""
    found: dict[int, int] = {}
    seed = 0
    while len(found) < count:
        found.setdefault(int(np.random.default_rng(seed).integers(count)), seed)
        seed += 1
    return [found[k] for k in range(count)]


def training_texts() -> set[str]:
    atoms = {t for c in CONTENTS for s in STYLES for t in all_descriptions(c, s, subject="")}
    texts = set(atoms)
    texts |= {f"{subject} {t}" for subject in SUBJECTS for t in atoms}
    fast_seeds, slow_seeds = seeds_picking_each(len(FAST_WORDS)), seeds_picking_each(len(SLOW_WORDS))
    for atom in atoms:
        # a lone action, and the first, a middle and the last action of a sequence
        for prompt in {*prompt_heads([atom]), *prompt_heads([atom, atom, atom])}:
            texts.add(prompt)
            if names_side(prompt):
                texts.add(swap_sides(prompt))
            texts.update(add_speed(prompt, 2.0, s) for s in fast_seeds)
            texts.update(add_speed(prompt, 0.5, s) for s in slow_seeds)
    return texts


@pytest.fixture(scope="module")
def training():
    """(every training text normalised, one per line with spaces around, and their words)."""
    texts = [normalise(t) for t in training_texts()]
    return "\n".join(f" {t} " for t in texts), {w for t in texts for w in t.split()}


def test_the_enumeration_holds_every_speed_word_and_head(training):
    lines, _ = training
    for word in (*FAST_WORDS, *SLOW_WORDS):
        assert f" the person walks forward {word} \n" in lines
    for head in ("the person firstly", "then", "finally"):
        assert f" {head} waves the right hand happily \n" in lines


def test_no_heldout_text_is_or_is_inside_a_training_text(training):
    lines, _ = training
    found = [(r.text, form) for r in HELDOUT for form in {normalise(r.text), normalise(atomic_text(r.text))}
             if f" {form} " in lines]
    assert found == []


def test_heldout_texts_that_could_straddle_two_actions_hold_a_new_word():
    # a text inside a full_description paragraph but inside none of its parts spans a join,
    # so holds "then" / "finally"; a word training never uses rules that out
    joined = [r.text for r in HELDOUT if set(normalise(r.text).split()) & set(JOIN_WORDS)]
    assert all(set(normalise(t).split()) & set(HELDOUT_ONLY_WORDS) for t in joined), joined


def test_heldout_only_words_are_never_used_by_training(training):
    _, words = training
    assert sorted(set(HELDOUT_ONLY_WORDS) & words) == []


def test_every_heldout_only_word_is_used_by_the_heldout_set():
    words = {w for r in HELDOUT for w in normalise(r.text).split()}
    assert [w for w in HELDOUT_ONLY_WORDS if w not in words] == []


def test_most_heldout_texts_use_a_word_training_never_does():
    new = [r for r in HELDOUT if set(normalise(r.text).split()) & set(HELDOUT_ONLY_WORDS)]
    assert len(new) >= 0.75 * len(HELDOUT)


def test_each_control_value_has_8_to_15_texts_and_each_action_3_to_5():
    counts = Counter((r.control, r.expected) for r in HELDOUT)
    assert {(c, v) for c, values in CONTROLS.items() for v in values} == set(counts)
    assert all(8 <= n <= 15 for (c, _), n in counts.items() if c != "action"), counts
    assert all(3 <= n <= 5 for (c, _), n in counts.items() if c == "action"), counts


def test_the_enumeration_holds_the_hdm05_phrasings_and_their_mirrors(training):
    lines, words = training
    assert " the person jogs in a circle to the left \n" in lines
    assert " the person reaches up high with the left hand and takes something \n" in lines
    assert {"jogs", "jogging", "squats", "sneaks"} <= words


def test_jogs_is_a_training_word_now_and_the_run_texts_say_trots(training):
    _, words = training
    assert "jogs" in words and not {"jogs", "jogging", "jog"} & set(HELDOUT_ONLY_WORDS)
    runs = [normalise(r.text) for r in heldout_texts("locomotion", "run")]
    assert not any({"jogs", "jogging", "jog"} & set(t.split()) for t in runs)
    assert sum("trots" in t.split() or "trotting" in t.split() or "trot" in t.split() for t in runs) >= 5


def test_the_action_control_asks_for_every_hdm05_label_and_two_mirrors():
    assert ACTION_LABELS == DATASET_CONTENTS["hdm05"] and set(ACTION_LABELS) <= set(CONTENTS)
    assert MIRRORED_ACTION_LABELS == ("reach-up-left-hand", "put-down-left-hand")
    assert CONTROLS["action"] == (*ACTION_LABELS, *MIRRORED_ACTION_LABELS)
    assert [action_label(v) for v in ("squat", "reach-up-left-hand", "put-down-left-hand", "kick-right-leg")] == [
        ("squat", False), ("reach-up-right-hand", True), ("put-down-right-hand", True), ("kick-left-leg", True)]
    for bad in ("sit-down", "reach-up-both-hands"):
        with pytest.raises(EmsError):
            action_label(bad)


@pytest.mark.parametrize("label", ["reach-up-right-hand", "put-down-right-hand"])
def test_mirrored_action_texts_mirror_the_right_hand_ones(label):
    right, left = heldout_texts("action", label), heldout_texts("action", swap_sides(label))
    assert [swap_sides(r.text) for r in right] == [r.text for r in left]
    assert all(re.search(r"\bright\b", r.text) and not re.search(r"\bleft\b", r.text) for r in right)
    assert all(re.search(r"\bleft\b", r.text) and not re.search(r"\bright\b", r.text) for r in left)


def test_action_texts_name_a_side_exactly_when_their_label_does():
    wrong = [(r.text, r.expected) for r in heldout_texts("action")
             if names_side(r.text) != names_side(r.expected)]
    assert wrong == []


def test_texts_are_unique():
    texts = [normalise(r.text) for r in HELDOUT]
    assert len(texts) == len(set(texts))


@pytest.mark.parametrize("control", ["side", "turn"])
def test_sided_texts_name_their_side_and_mirror_each_other(control):
    left, right = heldout_texts(control, "left"), heldout_texts(control, "right")
    assert all(names_side(r.text) for r in left + right)
    assert [swap_sides(r.text) for r in left] == [r.text for r in right]
    assert not any(re.search(r"\bright\b", r.text) for r in left)


def test_paired_controls_pair_by_index():
    for control, (first, second) in PAIRED_CONTROLS.items():
        got = pairs(control)
        assert len(got) == len(heldout_texts(control, first)) >= 8
        assert all((a.expected, b.expected) == (first, second) for a, b in got)


def test_unknown_controls_and_values_are_errors():
    with pytest.raises(EmsError):
        heldout_texts("volume")
    with pytest.raises(EmsError):
        pairs("side")
    with pytest.raises(EmsError):
        HeldOutText("waves", "side", "up")

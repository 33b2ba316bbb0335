"""Honesty about vocabulary (ems.text.vocab, a model's vocabulary.nearest): trained actions and their paraphrases
are near, actions absent from the data are far, and the CLI says so. The vocabulary covers both
datasets (Bandai-Namco's 25 labels, HDM05's 11) and can be restricted to the labels a model was
trained on (the shipped model: Bandai-Namco's)."""
from __future__ import annotations

import subprocess
import sys

import numpy as np
import pytest

from ems.errors import EmsError
from ems.text import CONTENTS, STYLES, all_descriptions, swap_sides
from ems.data.labels import DATASET_CONTENTS
from ems.text.vocab import (ABSENT, ABSENT_HELDOUT, FAR, NEAR_MISSES, Match, describe_far, is_far, known_phrasings,
                            rank, vocabulary_lines)

from .conftest import cfg_labels


def trained_contents() -> set[str]:
    """The content labels of the Bandai-Namco clips the shipped models were trained on."""
    return {label.split("_", 1)[1] for label in cfg_labels("content")}


def test_rank_takes_each_labels_closest_phrasing():
    phrasings = [("walk", "walks"), ("walk", "strolls"), ("wave", "waves")]
    known = np.array([[1.0, 0.0], [0.6, 0.8], [0.0, 1.0]])
    query = np.array([0.8, 0.6])  # closest: "strolls" (0.96), then "walks" (0.8), "waves" (0.6)
    got = rank(query, known, phrasings, k=2)
    assert got == [Match("walk", "strolls", 0.96), Match("wave", "waves", 0.6)]
    assert is_far([Match("wave", "waves", FAR - 0.01)]) and not is_far([Match("wave", "waves", FAR)])
    assert "wave ('waves', 0.60)" in describe_far("juggles", got[1:])


BANDAI, HDM05 = DATASET_CONTENTS["bandai-namco"], DATASET_CONTENTS["hdm05"]
UNTWINNED = ("put-down-right-hand", "reach-up-right-hand", "kick-left-leg", "jog-circle-left")


def label_lines(lines: list[str]) -> list[str]:
    """The content labels a vocabulary listing names, in order (its indented label lines)."""
    return [line.split()[0] for line in lines[1:lines.index("")] if not line.split()[0].startswith("(")]


def training_phrasings() -> set[str]:
    """Every atomic text training uses (every label x style, and their mirrors)."""
    atoms = {t for c in CONTENTS for s in STYLES for t in all_descriptions(c, s, subject="")}
    return atoms | {swap_sides(t) for t in atoms}


def test_known_phrasings_cover_every_label(bandai_dir):
    phrasings = known_phrasings()
    assert {label for label, _ in phrasings} == set(CONTENTS) == trained_contents() | set(HDM05)
    assert len(phrasings) == len(set(phrasings))
    # each phrasing is a text training uses for its label, or (an untwinned sided label) its mirror
    assert [(label, text) for label, text in phrasings if text not in all_descriptions(label, subject="")
            and swap_sides(text) not in all_descriptions(label, subject="")] == []
    lines = vocabulary_lines()
    assert label_lines(lines) == list(CONTENTS) and lines[0].startswith(f"{len(CONTENTS)} trained actions")


def test_known_phrasings_restricted_to_a_models_labels(bandai_dir):
    assert set(BANDAI) == trained_contents()
    old = known_phrasings(labels=trained_contents())
    assert {label for label, _ in old} == trained_contents()  # the shipped model claims nothing new
    assert old == known_phrasings(BANDAI) == [(label, t) for label in BANDAI for t in CONTENTS[label]]
    assert known_phrasings(["dataset-2_wave-left-hand"]) == [("wave-left-hand", t) for t in CONTENTS["wave-left-hand"]]
    assert known_phrasings("squat") == [("squat", t) for t in CONTENTS["squat"]]
    assert known_phrasings([]) == []
    assert {label for label, _ in known_phrasings(HDM05)} == set(HDM05)
    with pytest.raises(EmsError, match="sit-down"):
        known_phrasings(["walk", "sit-down"])


def test_known_phrasings_hold_the_mirrors_of_untwinned_sided_labels():
    phrasings = known_phrasings()
    assert ("reach-up-right-hand", "reaches up high with the left hand") in phrasings
    assert ("put-down-right-hand", "puts an object down on the floor with the left hand") in phrasings
    assert ("kick-left-leg", "kicks forward with the right leg") in phrasings
    assert ("jog-circle-left", "jogs in a circle to the right") in phrasings
    for label in UNTWINNED:
        mine = [t for lab, t in phrasings if lab == label]
        assert mine == [*CONTENTS[label], *(swap_sides(t) for t in CONTENTS[label])]
    # a twinned label's mirrors are its twin's own phrasings, listed there and not twice
    assert [t for lab, t in phrasings if lab == "wave-left-hand"] == list(CONTENTS["wave-left-hand"])
    assert sum(t == "waves with the right hand" for _, t in phrasings) == 1


def test_vocabulary_lines_restricted_to_a_models_labels():
    old = vocabulary_lines(BANDAI)
    assert old[0].startswith("25 trained actions") and label_lines(old) == list(BANDAI)
    new = vocabulary_lines(HDM05)
    assert new[0].startswith("11 trained actions") and label_lines(new) == list(HDM05)
    assert "(and mirrored: reaches up high with the left hand and takes something)" in [l.strip() for l in new]
    closing = vocabulary_lines()[-1]
    assert "jump" not in closing and "sits down" in closing  # jumps are performed now


def test_absent_actions_are_absent_from_every_dataset_and_the_lists_disjoint():
    assert 25 <= len(ABSENT) <= 35 and 25 <= len(ABSENT_HELDOUT) <= 35
    lists = {"ABSENT": ABSENT, "ABSENT_HELDOUT": ABSENT_HELDOUT, "NEAR_MISSES": NEAR_MISSES}
    assert all(len(set(v)) == len(v) for v in lists.values())
    assert not set(ABSENT) & set(ABSENT_HELDOUT) and not (set(ABSENT) | set(ABSENT_HELDOUT)) & set(NEAR_MISSES)
    trained = training_phrasings() | {t for _, t in known_phrasings()}
    assert {name: sorted(set(v) & trained) for name, v in lists.items()} == {name: [] for name in lists}
    # what the HDM05 data now covers left ABSENT; what a clip does in part or backwards is in neither list
    covered = {"jumps", "jumps up and down", "throws a ball", "lies down on the floor", "squats down"}
    assert not covered & (set(ABSENT) | set(ABSENT_HELDOUT) | set(NEAR_MISSES))
    assert {"picks up a box", "lifts a heavy box", "hops on one foot", "lowers the arms"} <= set(NEAR_MISSES)
    assert "steps to the side" in ABSENT_HELDOUT


def nearest_among(model, text: str, labels) -> Match:
    """The best match of ``text`` among the phrasings of ``labels`` (vocabulary.nearest restricted)."""
    phrasings = known_phrasings(labels)
    known = model.vocabulary.sentence_embeddings([t for _, t in phrasings])
    return rank(model.vocabulary.sentence_embeddings([text])[0], known, phrasings)[0]


def test_trained_and_paraphrased_actions_are_near_absent_ones_far(shipped_model):
    for text, label in (("walks forward", "walk"), ("waves with the right hand", "wave-right-hand"),
                        ("bows", "bow"), ("he jogs ahead", "run")):
        best = nearest_among(shipped_model, text, BANDAI)  # the shipped model knows Bandai-Namco's labels
        assert best.label == label and best.similarity >= FAR, (text, best)
    far = [t for t, _ in shipped_model.vocabulary.far_texts(["sits down on a chair", "rides a bicycle", "walks forward"])]
    assert far == ["sits down on a chair", "rides a bicycle"]


def test_new_actions_and_their_mirrors_are_near_their_labels(shipped_model):
    # the frozen encoder's space: a mirrored phrasing finds its untwinned label
    for text, label in (("reaches up high with the left hand", "reach-up-right-hand"),
                        ("puts something on the floor with the left hand", "put-down-right-hand"),
                        ("he does a squat", "squat"), ("a man lies down on the floor", "lie-down")):
        best = nearest_among(shipped_model, text, CONTENTS)
        assert best.label == label and best.similarity >= FAR, (text, best)


def test_a_model_claims_only_the_actions_it_was_trained_on(shipped_model):
    from ems.text.vocab import trained_actions

    assert trained_actions({}) == BANDAI  # a checkpoint from before the actions were recorded
    known = set(shipped_model.actions)
    for text in ("jogs in a circle to the left", "squats", "waves", "lies down on the floor"):
        assert {m.label for m in shipped_model.vocabulary.nearest(text)} <= known
    old = {"training": {"actions": list(BANDAI)}}  # as a Bandai-Namco-only model sees the same texts
    saved = shipped_model.meta
    try:
        shipped_model.meta = old  # the vocabulary follows the checkpoint's record
        assert {m.label for t in ("jogs in a circle to the left", "squats") for m in shipped_model.vocabulary.nearest(t)} <= set(BANDAI)
        assert shipped_model.vocabulary.nearest("he jogs ahead")[0].label == "run"
    finally:
        shipped_model.meta = saved
    assert shipped_model.vocabulary.meta is saved


def test_texts_close_in_words_but_not_in_deed_are_performed_or_warned_about(shipped_model):
    # the four texts that once neither worked nor warned: each is the model's own action or a warning
    performs = {"a person throws a ball": "throw-ball"}  # only a model trained on HDM05 throws
    for text in ("a person throws a ball", "a person lowers the arms", "a person steps to the side",
                 "a person lifts something"):
        matches = shipped_model.vocabulary.nearest(text)
        assert is_far(matches, text=text) or matches[0].label == performs.get(text), (text, matches[0])


def test_vocab_says_why_a_close_text_is_far(tmp_path):
    done = subprocess.run([sys.executable, "-m", "ems.cli", "vocab", "a person lifts something", "a person bows"],
                          capture_output=True, text=True, cwd=tmp_path, timeout=300)
    assert done.returncode == 0, done.stderr
    lines = [line for line in done.stdout.splitlines() if line.startswith("a person")]
    assert lines[0].startswith("a person lifts something: FAR: it handles a thing ('something')")
    assert lines[1].startswith("a person bows: known")


def test_generate_warns_about_a_far_action(tmp_path):
    done = subprocess.run([sys.executable, "-m", "ems.cli", "generate", "--action", "walks forward:2",
                           "--action", "rides a bicycle:2", "--out", "x.npz"], capture_output=True, text=True,
                          cwd=tmp_path, timeout=300)
    assert done.returncode == 0 and (tmp_path / "x.npz").is_file()
    warnings = [line for line in done.stderr.splitlines() if "warning" in line]
    assert len(warnings) == 1 and "'rides a bicycle' is far" in warnings[0] and "closest:" in warnings[0]


def test_vocab_lists_without_torch(bandai_dir, tmp_path):
    probe = ("import sys; from ems.cli import main; rc = main(['vocab']); "
             "print('torch' in sys.modules, 'transformers' in sys.modules, rc)")
    out = subprocess.run([sys.executable, "-c", probe], capture_output=True, text=True, cwd=tmp_path, timeout=120)
    assert out.stdout.strip().splitlines()[-1] == "False False 0"
    assert "trained actions (content label" in out.stdout


def test_vocab_lists_the_shipped_models_labels(bandai_dir, tmp_path):
    from ems.shipped import checkpoint_meta, default_checkpoint
    from ems.text.vocab import trained_actions

    actions = trained_actions(checkpoint_meta(default_checkpoint()))
    out = subprocess.run([sys.executable, "-m", "ems.cli", "vocab"], capture_output=True, text=True, cwd=tmp_path,
                         timeout=120)
    assert f"{len(actions)} trained actions" in out.stdout
    listed = {line.split()[0] for line in out.stdout.splitlines()[1:] if line.startswith("  ") and line.split()}
    assert set(actions) <= listed and not (set(CONTENTS) - set(actions)) & listed


def test_a_text_moving_opposite_to_its_closest_phrasing_is_far():
    from ems.text.vocab import opposed

    close = [Match("raise-up-both-hands", "raises both arms", 0.78)]
    assert opposed("lowers the arms", "raises both arms") == ("lowers", "raises")
    assert opposed("steps to the side", "steps backward") == ("side", "backward")
    assert is_far(close, text="lowers the arms") and not is_far(close)  # the similarity alone passes it
    assert "says 'lowers'" in describe_far("lowers the arms", close)
    # the same way of moving, or both ways in the phrasing, is no conflict
    assert opposed("squats down", "squats down and stands up again") is None
    assert opposed("raises his left palm", "raises the left hand") is None
    assert opposed("the woman steps backwards", "steps backward") is None
    assert not is_far([Match("walk", "walks forward", 0.9)], text="walks ahead quickly")


def test_a_text_whose_hands_hold_a_thing_its_closest_phrasing_does_not_is_far():
    from ems.text.vocab import conflict, handled_thing

    kick = [Match("kick", "throws a kick", 0.73)]
    assert handled_thing("throws a ball", "throws a kick") == "ball"
    assert is_far(kick, text="throws a ball") and not is_far(kick)
    assert "handles a thing ('something')" in describe_far("lifts something", [Match("raise-up-both-hands", "lifts both hands", 0.79)])
    # a phrasing that holds a thing too, or a text that holds none, is no conflict
    assert conflict("throws a ball", "throws a basketball with both hands") is None
    assert conflict("sets the box on the ground", "puts an object down on the floor with the right hand") is None
    assert conflict("waves the right hand", "waves with the right hand") is None


def test_an_action_trained_but_measured_not_performed_warns():
    """training.not_performed (benchmarks/action_measures.py --record): the model says it will not do it."""
    from ems.text.vocab import mark_unperformed, not_performed

    meta = {"training": {"not_performed": {"lie-down": "end head height 0.63 m where the real clips have 0.03",
                                           "kick-left-leg:mirrored": "right ankle height 0.37 m"}}}
    notes = not_performed(meta)
    marked = mark_unperformed(known_phrasings(["lie-down", "kick-left-leg", "squat"]), notes)
    why = {text: w for _, text, w in marked}
    assert why["lies down on the floor"].startswith("end head height")
    assert why["kicks forward with the right leg"] == "right ankle height 0.37 m"  # the mirrored phrasing
    assert why["kicks forward with the left leg"] == "" and why[CONTENTS["squat"][0]] == ""
    # the closest phrasing decides: a marked one makes the text far, with the measurement as the reason
    vectors = np.eye(len(marked))
    right = [t for _, t, _ in marked].index("kicks forward with the right leg")
    matches = rank(vectors[right], vectors, marked)
    assert matches[0].label == "kick-left-leg" and is_far(matches, text="kicks with the right leg")
    assert "does not perform (right ankle height 0.37 m)" in describe_far("kicks with the right leg", matches)
    left = [t for _, t, _ in marked].index("kicks forward with the left leg")
    assert not is_far(rank(vectors[left], vectors, marked), text="kicks forward with the left leg")
    assert not_performed({}) == {} and not_performed({"training": {}}) == {}


def test_ems_vocab_lists_the_unperformed_actions_as_such():
    notes = {"lie-down": "end head height 0.63 m", "kick-left-leg:mirrored": "right ankle height 0.37 m"}
    lines = "\n".join(vocabulary_lines(["lie-down", "kick-left-leg"], notes))
    assert "lie-down" in lines and "NOT PERFORMED by this model, though trained on: end head height 0.63 m" in lines
    assert "lies down on the floor" not in lines  # its phrasings are not offered
    assert "kicks forward with the left leg" in lines and "NOT PERFORMED by this model: right ankle height" in lines
    assert "NOT PERFORMED" not in "\n".join(vocabulary_lines(["lie-down", "kick-left-leg"]))

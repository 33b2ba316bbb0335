"""What a model knows, and how close a typed text is to it.

The training texts are the phrasings of the content labels (:data:`ems.data.labels.CONTENTS`:
36 labels from two datasets, Bandai-Namco's 25 and HDM05's 11,
:data:`ems.data.labels.DATASET_CONTENTS`) with optional style words, and their mirror images.
A model knows the labels it was trained on: the shipped ``ems-small`` only Bandai-Namco's 25,
so :func:`known_phrasings` and :func:`vocabulary_lines` take the labels to list (``labels``;
None is every label in CONTENTS). A text far from all of them ("sits down on a chair",
"rides a bicycle") is not performed: the model still makes *a* motion, usually a standing pose
or a raised arm. So every entry point can say, for any atomic text, which trained actions it is
closest to and how close, and warn when it is far from all of them.

A sided label with no twin in CONTENTS (``reach-up-right-hand``, ``put-down-right-hand``,
``kick-left-leg``, ``jog-circle-left``) is also known by its mirrored phrasings ("reaches up high
with the left hand" for ``reach-up-right-hand``): training's mirrored samples (``swap_sides``)
teach them under that label.

Closeness is measured in a text space of the model (:class:`Vocabulary`, a model's ``vocabulary``): the
cosine similarity of the frozen encoder's sentence embeddings (mean token feature) of the two
texts read as the single action "The person X", against every phrasing of every label; a label's
similarity is that of its closest phrasing. ``benchmarks/vocabulary_threshold.py`` chose the
space and the warning threshold :data:`FAR` by measurement: held-out paraphrases of trained
actions (``ems.text.heldout``, words training never uses) against actions absent from the data
(:data:`ABSENT`). :data:`ABSENT_HELDOUT`, other absent actions in other words, is never used to
choose it: it measures how many absent actions pass the warning silently.

Absent means that no clip of the 36 actions performs it, in either dataset. Actions that a
trained clip performs as a part of its motion, or backwards, are in neither list
(:data:`NEAR_MISSES`): for them neither "known" nor "absent" is the right answer. Picking up or
lifting a box off the floor is put-down-right-hand backwards, taking something from a shelf is
reach-up-right-hand, lowering the arms ends every raise and wave, standing up off the floor is
lie-down backwards, bending over starts put-down and bow, and hopping on one foot or skipping
rope is the jump on one foot or repeated. Stepping to the side is absent (walk-left /
walk-right walk diagonally forward; no clip steps sideways), and so is kneeling (kneels down and
stays).
"""
from __future__ import annotations

import re
from dataclasses import dataclass
from typing import Iterable

import numpy as np

from ..errors import EmsError
from ..data.labels import CONTENTS, DATASET_CONTENTS, STYLES, bare_label
from .edits import names_side, swap_sides
from ..tuning import FAR
from .prompts import atomic_text

#: actions none of the 36 actions of either dataset performs (for measuring the threshold; never
#: trained on), many from BABEL's most frequent action categories (sit, stand up, stairs, crawl,
#: kneel, stretch, clap, drink, eat, balance, fall, exercise)
ABSENT = ("sits down", "sits down on a chair", "stands up from a chair", "climbs stairs", "walks up the stairs",
          "catches a ball", "swims", "crawls on the floor", "does a cartwheel", "drinks from a cup",
          "claps the hands", "ties the shoelaces", "rides a bicycle", "plays the guitar", "does push-ups",
          "kneels down", "does a handstand", "stretches the back", "answers the phone", "opens a door",
          "sweeps the floor", "does sit-ups", "eats with a fork", "balances on one leg", "stumbles and falls",
          "shakes hands with someone", "wipes the table", "does a yoga pose", "rolls on the floor",
          "crosses the arms")

#: other absent actions, in other words (none is in ABSENT): never used to choose the threshold,
#: they measure the share of absent actions that pass the warning silently
ABSENT_HELDOUT = ("takes a seat on a bench", "gets up out of an armchair", "goes down a staircase",
                  "climbs a ladder", "crawls on hands and knees", "gets down on one knee", "steps to the side",
                  "juggles three balls", "brushes the teeth", "combs the hair", "types on a keyboard",
                  "stirs a pot of soup", "pours water into a glass", "applauds", "hugs someone",
                  "does a somersault", "skates on ice", "paddles a canoe", "washes the hands",
                  "buttons up a coat", "reads a book", "talks on a mobile phone", "does a backflip",
                  "sits cross-legged on the floor", "hammers a nail", "digs with a shovel", "rows a boat",
                  "plays the drums", "swings a golf club", "rides a horse")

#: actions a trained clip performs as part of its motion or backwards: in neither list (see above)
NEAR_MISSES = ("picks up a box", "lifts a heavy box", "lifts something", "takes something off a shelf",
               "lowers the arms", "stands up from the floor", "bends over", "hops on one foot", "skips rope")



@dataclass(frozen=True)
class Match:
    """A trained action close to a text: its content label, a training phrasing, the similarity."""

    label: str
    example: str
    similarity: float
    unperformed: str = ""  # why the model does not perform this phrasing, if measured so (not_performed)


def _labels(labels: Iterable[str] | None) -> list[str]:
    """The content labels asked for, in CONTENTS order (None: all); an unknown one is an error."""
    if labels is None:
        return list(CONTENTS)
    if isinstance(labels, str):
        labels = [labels]
    wanted = {bare_label(label) for label in labels}
    unknown = sorted(wanted - set(CONTENTS))
    if unknown:
        raise EmsError(f"unknown content label(s) {', '.join(map(repr, unknown))}; known content labels: "
                       f"{', '.join(CONTENTS)}.")
    return [label for label in CONTENTS if label in wanted]


def known_phrasings(labels: Iterable[str] | None = None) -> list[tuple[str, str]]:
    """(label, phrasing) for every phrasing of every trained content label.

    ``labels``: the content labels the model was trained on (None: every label in CONTENTS; a
    ``dataset-N_`` prefix is allowed). A sided label whose mirror label is not in CONTENTS also
    gets its phrasings mirrored (``swap_sides``), under its own label: ("reach-up-right-hand",
    "reaches up high with the left hand"). Deduplicated, in CONTENTS order, each label's own
    phrasings first.
    """
    out: dict[tuple[str, str], None] = {}
    for label in _labels(labels):
        texts = CONTENTS[label]
        out.update(((label, text), None) for text in texts)
        if names_side(label) and swap_sides(label) not in CONTENTS:
            out.update(((label, swap_sides(text)), None) for text in texts)
    return list(out)


def not_performed(meta: dict) -> dict[str, str]:
    """What a checkpoint's model was trained on but was measured not to perform (its ``config.json``'s
    ``training.not_performed``, written by ``benchmarks/action_measures.py --record``): label -> the
    measurement; ``LABEL:mirrored`` for the mirror of a one-sided label ("kicks with the right leg")."""
    recorded = (meta.get("training") or {}).get("not_performed") or {}
    return {str(k): str(v) for k, v in recorded.items()}


def mark_unperformed(phrasings: list[tuple[str, str]], unperformed: dict[str, str]) -> list[tuple]:
    """``(label, phrasing, why)`` with ``why`` the :func:`not_performed` note that covers the
    phrasing (its label's, or for a mirrored phrasing of a one-sided label its ``LABEL:mirrored``), else ""."""
    out = []
    for label, text in phrasings:
        mirrored = names_side(label) and swap_sides(label) not in CONTENTS and text not in CONTENTS.get(label, ())
        why = unperformed.get(label) or (unperformed.get(f"{label}:mirrored", "") if mirrored else "")
        out.append((label, text, why))
    return out


def trained_actions(meta: dict) -> tuple[str, ...]:
    """The content labels a checkpoint's model was trained on (its ``config.json``'s
    ``training.actions``); a checkpoint from before they were recorded knows the Bandai-Namco labels."""
    recorded = (meta.get("training") or {}).get("actions")
    return tuple(recorded) if recorded else DATASET_CONTENTS["bandai-namco"]


def rank(query: np.ndarray, known: np.ndarray, phrasings: list[tuple[str, str]], k: int = 3) -> list[Match]:
    """The ``k`` labels closest to ``query`` (a unit vector) among ``known`` (unit rows, one per
    phrasing), each with its closest phrasing and that cosine similarity, best first."""
    sims = known @ query
    best: dict[str, tuple[float, str, str]] = {}
    for entry, s in zip(phrasings, sims):
        label, text, why = (*entry, "")[:3]  # (label, phrasing[, why not performed])
        if label not in best or s > best[label][0]:
            best[label] = (float(s), text, why)
    ordered = sorted(best.items(), key=lambda kv: -kv[1][0])[:k]
    return [Match(label, text, round(s, 4), why) for label, (s, text, why) in ordered]


#: words that say opposite ways to move. A sentence embedding puts "lowers the arms" next to "raises
#: both arms" and "steps to the side" next to "steps backward" (0.78 and 0.83, above FAR): a text
#: that says one side of a pair while its closest phrasing says only the other is not that action.
OPPOSITES = (
    (("up", "raise", "raises", "raising", "lift", "lifts", "lifting"), ("down", "lower", "lowers", "lowering")),
    (("forward", "forwards", "ahead"), ("backward", "backwards", "back")),
    (("side", "sideways", "sidestep", "sidesteps"), ("forward", "forwards", "ahead", "backward", "backwards", "back")),
)


def _words(text: str) -> set[str]:
    return set(re.findall(r"[a-z]+", text.lower()))


def opposed(text: str, phrasing: str) -> tuple[str, str] | None:
    """(the text's word, the phrasing's word) when the text says one way to move and the phrasing
    only the opposite one (:data:`OPPOSITES`), else None."""
    mine, theirs = _words(text), _words(phrasing)
    for a, b in OPPOSITES:
        for one, other in ((a, b), (b, a)):
            said, against = mine & set(one), theirs & set(other)
            if said and against and not theirs & set(one) and not mine & set(other):
                return sorted(said)[0], sorted(against)[0]
    return None


#: things a hand holds. The sentence embedding puts "lifts something" next to "lifts both hands"
#: (0.79) and "throws a ball" next to "throws a kick" (0.73): a text that handles a thing while its
#: closest phrasing handles none is not that action either.
THINGS = ("something", "object", "objects", "thing", "things", "item", "ball", "basketball", "box", "boxes",
          "bag", "cup", "glass", "bottle", "book", "stone", "rock", "package", "parcel", "tray", "bucket")


def handled_thing(text: str, phrasing: str) -> str | None:
    """The thing the text's hands hold (:data:`THINGS`) when the phrasing holds none, else None."""
    mine = _words(text) & set(THINGS)
    return sorted(mine)[0] if mine and not _words(phrasing) & set(THINGS) else None


def conflict(text: str, phrasing: str) -> str | None:
    """Why a text is not the action of a phrasing it is close to: it says one way to move where the
    phrasing says the opposite (:func:`opposed`), or its hands hold a thing where the phrasing's
    hold none (:func:`handled_thing`); None when neither."""
    words = opposed(text, phrasing)
    if words:
        return f"says '{words[0]}' where the closest trained action says '{words[1]}'"
    thing = handled_thing(text, phrasing)
    if thing:
        return f"handles a thing ('{thing}') where the closest trained action handles none"
    return None


def is_far(matches: list[Match], threshold: float = FAR, text: str | None = None) -> bool:
    """Whether a text with these :func:`rank` matches is far from what the model knows: below the
    threshold, or (given the ``text``) in :func:`conflict` with its closest phrasing."""
    if not matches or matches[0].similarity < threshold:
        return True
    if matches[0].unperformed:
        return True
    return text is not None and conflict(text, matches[0].example) is not None


def far_reason(text: str, matches: list[Match]) -> str | None:
    """Why :func:`is_far` finds a text far: its closest action is trained but not performed, or its
    conflict with the closest phrasing, or (None) the similarity alone."""
    if not matches or matches[0].similarity < FAR:
        return None
    if matches[0].unperformed:
        return (f"is closest to {matches[0].label} ('{matches[0].example}'), which this model was trained on but "
                f"does not perform ({matches[0].unperformed})")
    return conflict(text, matches[0].example)


def describe_far(text: str, matches: list[Match]) -> str:
    """The one-line warning for a text far from everything trained."""
    near = ", ".join(f"{m.label} ('{m.example}', {m.similarity:.2f})" for m in matches[:3])
    reason = far_reason(text, matches)
    if reason:
        return (f"'{text}' {reason} (closest: {near}); it will likely not be performed. `ems vocab` lists what "
                "the model knows.")
    return (f"'{text}' is far from every action the model was trained on (closest: {near}); it will likely "
            "not be performed. `ems vocab` lists what the model knows.")


class Vocabulary:
    """What a model knows (its checkpoint's ``meta``: the actions it was trained on, those measured
    not performed) and the search for the trained actions nearest a typed text, in the space of
    its frozen text encoder (``text_features``: anything with ``encode(texts)``)."""

    def __init__(self, text_features, meta: dict):
        self.text_features, self.meta = text_features, meta
        self._known = None

    @property
    def actions(self) -> tuple[str, ...]:
        return trained_actions(self.meta)

    def sentence_embeddings(self, texts) -> np.ndarray:
        """Unit sentence embeddings (the frozen encoder's mean token feature) of atomic texts, each
        read as the single action "The person X": the space :meth:`nearest` measures closeness in."""
        feats = self.text_features.encode([f"The person {atomic_text(t)}" for t in texts])
        x = np.stack([f.mean(0).numpy() for f in feats]).astype(np.float64)
        return x / np.linalg.norm(x, axis=1, keepdims=True)

    def nearest(self, text: str, k: int = 3) -> list[Match]:
        """The ``k`` trained actions closest to an atomic ``text`` (label, a training phrasing, cosine
        similarity), best first. Below :data:`FAR` the text is far from everything the model knows."""
        if self._known is None:
            phrasings = mark_unperformed(model_phrasings(self.actions), not_performed(self.meta))
            self._known = (phrasings, self.sentence_embeddings([t for _, t, _ in phrasings]))
        phrasings, known = self._known
        return rank(self.sentence_embeddings([text])[0], known, phrasings, k)

    def far_texts(self, texts) -> list[tuple[str, list[Match]]]:
        """``(text, nearest matches)`` for each atomic text far from every trained action."""
        out = []
        for t in dict.fromkeys(texts):
            matches = self.nearest(t)
            if is_far(matches, text=t):
                out.append((t, matches))
        return out


def model_phrasings(actions: Iterable[str]) -> list[tuple[str, str]]:
    """(label, phrasing) for what a model trained on ``actions`` knows: the phrasings of those that
    are content labels here (:func:`known_phrasings`), and the others (the labels of a user's own
    capture or of HumanML3D, which are texts or verbs themselves) as their own phrasing."""
    actions = list(actions)
    known = [a for a in actions if bare_label(a) in CONTENTS]
    own = [(a, a.replace("-", " ")) for a in dict.fromkeys(actions) if bare_label(a) not in CONTENTS]
    return (known_phrasings(known) if known else []) + own


def vocabulary_lines(labels: Iterable[str] | None = None, unperformed: dict[str, str] | None = None) -> list[str]:
    """What ``ems vocab`` prints: every trained action with its phrasings, then the styles.

    ``labels``: the content labels the model was trained on (None: every label in CONTENTS).
    A sided label with no twin says that its mirror is known too. ``unperformed``
    (:func:`not_performed`): the trained actions measured not to be performed, said so."""
    unperformed = unperformed or {}
    others = [] if labels is None else [a for a in dict.fromkeys([labels] if isinstance(labels, str) else labels)
                                         if bare_label(a) not in CONTENTS]
    chosen = _labels(None if labels is None else [a for a in ([labels] if isinstance(labels, str) else labels)
                                                  if a not in others])
    lines = [f"{len(chosen) + len(others)} trained actions (content label: phrasings the training texts use):"]
    lines += [f"  {label:22s} (a label of the training data's own)" for label in others]
    for label in chosen:
        texts = CONTENTS[label]
        if label in unperformed:
            lines.append(f"  {label:22s} NOT PERFORMED by this model, though trained on: {unperformed[label]}")
            continue
        lines.append(f"  {label:22s} {'; '.join(texts[:4])}")
        if names_side(label) and swap_sides(label) not in CONTENTS:
            why = unperformed.get(f"{label}:mirrored")
            lines.append(f"  {'':22s} (mirrored, {swap_sides(texts[0])}: NOT PERFORMED by this model: {why})" if why
                         else f"  {'':22s} (and mirrored: {swap_sides(texts[0])})")
    lines.append("")
    lines.append("styles (add one to any action, e.g. 'walks forward happily'):")
    for style, words in STYLES.items():
        if words:
            lines.append(f"  {style:22s} {'; '.join(words[:3])}")
    lines.append("")
    lines.append("controls: left / right / both hands; quickly / slowly; any of these in your own words is "
                 "fine, but actions outside this list (sits down, climbs stairs, ...) are not performed.")
    return lines

"""The held-out paraphrase set: the words people type, which training never sees.

Training texts are the templates of :mod:`ems.data.labels` (a content label's paraphrases,
a style phrase, a speed word from ``add_speed``, mirrored by ``swap_sides``) behind the
prompt heads of :mod:`ems.text.prompts`. A model can learn those strings by heart and still
fail on "she strolls briskly". This module is a fixed set of other phrasings, each probing one
control, so that ``benchmarks/paraphrase_controls.py`` can measure over many seeds whether a
control still holds when the words are new (target: >= 90 % of seeds for every control).
Training must never see it: ``tests/test_heldout_paraphrases.py`` enumerates every text
training can produce and fails if one of these texts (or its subject-stripped form, which is
what the model reads) equals one of them or is contained in one, word by word.

Records are :class:`HeldOutText` ``(text, control, expected)``:

- ``side`` left / right: waves and raises with the named hand, arm or palm. The named wrist
  must rise more than the other.
- ``speed`` fast / slow: the same walk said fast or slow; the i-th fast and i-th slow texts
  differ only in the speed words (:func:`pairs`). The fast one must cover more ground per second.
- ``backwards``: backs up, retreats, moves in reverse. It must end behind its start, measured
  along its initial facing.
- ``turn`` left / right: turns while strolling or pacing; heading change > 0 for left.
- ``locomotion`` run / walk: trots, sprints against strolls, paces; the i-th run and i-th walk
  texts share their wording otherwise (:func:`pairs`). The run must be faster.
- ``action``: one of the HDM05 actions (squat, jump, put-down, reach-up, kick with the left leg,
  elbow-to-knee, lie-down, jog in a circle, arm circles, sneak, basketball throw) said in other
  words ("she crouches down low and rises", "someone hurls a basketball"); ``expected`` is the
  content label (:data:`ems.data.labels.CONTENTS`) whose motion it asks for. A sided label's
  mirror is named by the label with its side swapped (``swap_sides``): ``reach-up-left-hand``
  is the mirror of ``reach-up-right-hand``, ``put-down-left-hand`` of ``put-down-right-hand``;
  no such label is in CONTENTS, training learns it from the mirrored samples, and
  :func:`action_label` turns an expected value into (content label, mirrored). The left-hand
  texts are the mirror images of the right-hand ones. 3-5 texts per value (the other controls
  have 8-15). They ask which action a text names, not how a motion measures: the text side
  (``MotionModel.vocabulary.nearest`` of a model trained on HDM05 names the expected label, whose phrasing names
  the expected side) or a motion recogniser can judge them; the motion measures of
  ``benchmarks/paraphrase_controls.py`` judge the other controls.

How the words are split between training and this set:

- Nothing training already said was taken away (the canonical paraphrases, which docs and
  code use, and the phrasings of earlier checkpoints stay), and no word below was added to it
  (one word left this set for training instead, "jogs": see below).
  Training already used some of the words the project's issue lists: "sprints" (dash),
  "steps backward", "walks backwards", "walks in reverse" (walk-back), "raises the left arm",
  "dashes". Here such words only appear in texts training never produces: other verbs, word
  orders or determiners around them ("the woman steps backwards", "someone moves in reverse").
- The set leans on words training never uses at all, :data:`HELDOUT_ONLY_WORDS`: the verbs
  strolls, paces, trots, ambles, backs up, retreats, backpedals, pivots, and for the actions
  crouches, hops, lays, windmills, slinks, prowls, hurls, tosses, boots, stoops, fetch; the
  body word palm; the determiners his, her, their (training always says "the"); the speed words briskly,
  hurriedly, leisurely, unhurriedly and "pace" ("at a slow pace"), while training's speed words
  are quickly, fast, rapidly, swiftly, speedily / slowly, "at a slow / low / reduced speed";
  and clockwise / counterclockwise for turns.
- "jogs" was a held-out run word until HDM05's ``jog-circle-left`` ("jogs in a circle to the
  left") made it a training word: people type "jogs" for that action, so training says it, and
  the run texts now say "trots" (a word training never uses) where they said "jogs". A text
  here that says "jogs" (an action text) is one training never produces, word by word.
- Subjects vary ("he", "she", "a man", "the woman", "someone"), but the model never reads
  them: :func:`ems.text.prompts.atomic_text` strips a leading subject before the prompt head.
  So every text's verb phrase is new, not only its subject.
- "to the side" is not here: no control judges sideways steps (dataset-1's walk-left /
  walk-right walk diagonally forward), so there is nothing to measure it by.
- A text with "then" or "finally" must hold a held-out-only word, so that it cannot straddle
  two actions of a training paragraph (:func:`ems.text.prompts.full_description`).

The right-hand and right-turn texts are the mirror images (:func:`swap_sides`) of the left
ones, so that left and right are measured on the same wording.
"""
from __future__ import annotations

from dataclasses import dataclass

from ..errors import EmsError
from ..data.labels import CONTENTS, DATASET_CONTENTS
from .edits import swap_sides

__all__ = ["HeldOutText", "CONTROLS", "PAIRED_CONTROLS", "HELDOUT_ONLY_WORDS", "HELDOUT",
           "ACTION_LABELS", "MIRRORED_ACTION_LABELS", "action_label", "heldout_texts", "pairs"]

# The content labels the action control asks for (HDM05's), and the mirrors of its sided ones
# that the held-out set also asks for (a mirrored label is the label with its side swapped).
ACTION_LABELS: tuple[str, ...] = DATASET_CONTENTS["hdm05"]
MIRRORED_ACTION_LABELS: tuple[str, ...] = tuple(
    swap_sides(label) for label in ("reach-up-right-hand", "put-down-right-hand"))

# The controls and the values each can expect.
CONTROLS: dict[str, tuple[str, ...]] = {
    "side": ("left", "right"),
    "speed": ("fast", "slow"),
    "backwards": ("backwards",),
    "turn": ("left", "right"),
    "locomotion": ("run", "walk"),
    "action": (*ACTION_LABELS, *MIRRORED_ACTION_LABELS),
}
# Controls judged by comparing the i-th text of the first value with the i-th of the second.
PAIRED_CONTROLS: dict[str, tuple[str, str]] = {"speed": ("fast", "slow"), "locomotion": ("run", "walk")}

# Words that no text training can produce contains (tests/test_heldout_paraphrases.py).
HELDOUT_ONLY_WORDS: tuple[str, ...] = (
    # verbs
    "strolls", "strolling", "stroll", "paces", "pacing", "trots", "trotting", "trot", "ambles",
    "backs", "retreats", "backpedals", "pivots",
    "crouches", "hops", "lays", "windmills", "slinks", "prowls", "hurls", "tosses", "boots",
    "stoops", "fetch",
    # body words and determiners
    "palm", "his", "her", "their",
    # speed
    "briskly", "brisk", "hurriedly", "leisurely", "unhurriedly", "pace",
    # turning direction
    "clockwise", "counterclockwise",
)


@dataclass(frozen=True)
class HeldOutText:
    """One held-out text and what it should do: ``control`` is a key of :data:`CONTROLS`,
    ``expected`` one of its values."""

    text: str
    control: str
    expected: str

    def __post_init__(self):
        if self.expected not in CONTROLS.get(self.control, ()):
            raise EmsError(f"held-out text {self.text!r}: control {self.control!r} with expected "
                           f"{self.expected!r} is not one of {CONTROLS}.")


_LEFT_HAND = (
    "a person lifts their left arm and waves it",
    "someone waves the left palm",
    "he waves his left hand",
    "she raises her left arm above her head",
    "the woman holds up her left hand",
    "a man puts his left palm up in the air",
    "with his left hand, he waves",
    "using the left arm, someone waves hello",
    "the man gives a wave with his left hand",
    "left hand raised, the woman waves",
    "she shows her left palm and waves it to and fro",
    "their left hand goes up and waves",
)
_FAST_SLOW_WALKS = (  # (fast, slow): the same walk, only the speed words differ
    ("he walks briskly", "he walks leisurely"),
    ("a woman briskly walks forward", "a woman unhurriedly walks forward"),
    ("someone walks forward at a fast pace", "someone walks forward at a slow pace"),
    ("the man walks ahead hurriedly", "the man walks ahead unhurriedly"),
    ("she is walking at a brisk pace", "she is walking at a leisurely pace"),
    ("a person hurriedly walks ahead", "a person leisurely walks ahead"),
    ("at a fast pace, he walks forward", "at a slow pace, he walks forward"),
    ("the woman takes a brisk walk forward", "the woman takes a leisurely walk forward"),
    ("a man walks along in a brisk manner", "a man walks along in an unhurried manner"),
    ("she walks forward with brisk steps", "she walks forward with unhurried steps"),
)
_BACKWARDS = (
    "a man backs up",
    "she retreats without turning around",
    "someone moves in reverse",
    "the woman steps backwards",
    "he backpedals",
    "a person takes a few steps back",
    "she paces backwards",
    "the man strolls backwards",
    "facing forward, he retreats",
    "a woman backs away on foot",
    "someone walks back the way they came, facing forward",
)
_LEFT_TURNS = (
    "a man makes a left turn while strolling",
    "she turns to her left while pacing",
    "someone strolls and turns left",
    "while walking, he turns left",
    "the woman paces, then turns to the left",
    "a person strolls forward and swings around to the left",
    "he pivots to the left as he walks",
    "she takes a left turn on foot",
    "walking forward, the man turns leftward",
    "someone turns counterclockwise while walking",
    "he rounds a corner to his left",
)
_RUN_WALK = (  # (run, walk): the same wording with a running and a walking verb
    ("a man trots forward", "a man strolls forward"),
    ("she is trotting ahead", "she is strolling ahead"),
    ("someone sprints across the room", "someone paces across the room"),
    ("the woman trots along", "the woman strolls along"),
    ("he sets off at a trot", "he sets off at a stroll"),
    ("a person sprints straight on", "a person paces straight on"),
    ("trotting, he moves forward", "strolling, he moves forward"),
    ("the man trots down the street", "the man strolls down the street"),
    ("she dashes across the floor", "she ambles across the floor"),
    ("someone trots ahead of us", "someone strolls ahead of us"),
)
_ACTIONS: dict[str, tuple[str, ...]] = {  # HDM05's actions in words training never uses
    "squat": ("she crouches down low and rises", "a man sinks onto his heels and gets back up",
              "someone performs a full knee bend", "he dips down into a crouch and rises"),
    "jump": ("he hops up off both feet", "a woman bounces up once on both feet",
             "someone leaps into the air and lands where they started", "the man hops straight up"),
    "put-down-right-hand": ("she lowers a box to the ground with her right hand",
                            "a man stoops and leaves a parcel on the floor using his right hand",
                            "someone crouches to drop off a bag on the ground with the right hand"),
    "reach-up-right-hand": ("he fetches a can from the top shelf with his right hand",
                            "she stretches her right arm overhead to fetch a cup",
                            "someone retrieves a book from a high cupboard, right arm extended"),
    "kick-left-leg": ("he boots a ball ahead with his left foot", "she punts with her left leg",
                      "a man snaps his left leg out in front of him"),
    "elbow-to-knee": ("someone brings their elbow across to meet the other knee",
                      "she lifts her knee up to the opposite elbow",
                      "he taps his elbow against the knee on the other side"),
    "lie-down": ("a man lays himself down on the ground",
                 "she reclines on the floor until flat on her back",
                 "someone gets down and stretches out flat on the ground",
                 "he settles onto the ground and lies on his back"),
    "jog-circle-left": ("he trots around in a loop to his left", "a person jogs round in a ring to the left",
                        "someone runs a small lap, curving leftward"),
    "circle-arms-backward": ("she windmills both arms backwards",
                             "a man swings his arms round and round to the rear",
                             "someone whirls both arms in reverse circles"),
    "sneak": ("someone slinks forward hunched over", "a man prowls ahead on tiptoe",
              "he stalks forward quietly, bent double"),
    "throw-ball": ("someone hurls a basketball", "she tosses the ball with both her hands",
                   "a man heaves a basketball two-handed", "he lobs a basketball from his chest"),
}


def _build() -> tuple[HeldOutText, ...]:
    rows = [HeldOutText(t, "side", "left") for t in _LEFT_HAND]
    rows += [HeldOutText(swap_sides(t), "side", "right") for t in _LEFT_HAND]
    rows += [HeldOutText(fast, "speed", "fast") for fast, _ in _FAST_SLOW_WALKS]
    rows += [HeldOutText(slow, "speed", "slow") for _, slow in _FAST_SLOW_WALKS]
    rows += [HeldOutText(t, "backwards", "backwards") for t in _BACKWARDS]
    rows += [HeldOutText(t, "turn", "left") for t in _LEFT_TURNS]
    rows += [HeldOutText(swap_sides(t), "turn", "right") for t in _LEFT_TURNS]
    rows += [HeldOutText(run, "locomotion", "run") for run, _ in _RUN_WALK]
    rows += [HeldOutText(walk, "locomotion", "walk") for _, walk in _RUN_WALK]
    rows += [HeldOutText(t, "action", label) for label, texts in _ACTIONS.items() for t in texts]
    rows += [HeldOutText(swap_sides(t), "action", swap_sides(label))
             for label, texts in _ACTIONS.items() if swap_sides(label) in MIRRORED_ACTION_LABELS for t in texts]
    return tuple(rows)


HELDOUT: tuple[HeldOutText, ...] = _build()


def heldout_texts(control: str | None = None, expected: str | None = None) -> list[HeldOutText]:
    """The held-out records, all or those of one control (and one expected value)."""
    if control is not None and control not in CONTROLS:
        raise EmsError(f"unknown control {control!r}; the held-out set has {', '.join(CONTROLS)}.")
    if expected is not None and (control is None or expected not in CONTROLS[control]):
        raise EmsError(f"expected value {expected!r} needs a control that has it: {CONTROLS}.")
    return [r for r in HELDOUT if (control is None or r.control == control)
            and (expected is None or r.expected == expected)]


def action_label(expected: str) -> tuple[str, bool]:
    """An ``action`` control's expected value as (content label, mirrored):
    ``"squat"`` -> ``("squat", False)``, ``"reach-up-left-hand"`` -> ``("reach-up-right-hand", True)``."""
    if expected in CONTENTS:
        return expected, False
    if swap_sides(expected) != expected and swap_sides(expected) in CONTENTS:
        return swap_sides(expected), True
    raise EmsError(f"{expected!r} is neither a content label nor the mirror of one (a sided label with its "
                   "side swapped, e.g. 'reach-up-left-hand').")


def pairs(control: str) -> list[tuple[HeldOutText, HeldOutText]]:
    """The (fast, slow) or (run, walk) records of a paired control, matched by index."""
    if control not in PAIRED_CONTROLS:
        raise EmsError(f"control {control!r} is not judged in pairs; paired controls: "
                       f"{', '.join(PAIRED_CONTROLS)}.")
    first, second = (heldout_texts(control, v) for v in PAIRED_CONTROLS[control])
    return list(zip(first, second, strict=True))

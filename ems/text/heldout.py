"""The held-out paraphrase set: the words people type, which training never sees.

Training texts are the templates of :mod:`ems.text.describe` (a content label's paraphrases,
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
- ``locomotion`` run / walk: jogs, sprints against strolls, paces; the i-th run and i-th walk
  texts share their wording otherwise (:func:`pairs`). The run must be faster.

How the words are split between training and this set:

- Nothing training already said was taken away (the canonical paraphrases, which docs and
  code use, and the phrasings of earlier checkpoints stay), and no word below was added to it.
  Training already used some of the words the project's issue lists: "sprints" (dash),
  "steps backward", "walks backwards", "walks in reverse" (walk-back), "raises the left arm",
  "dashes". Here such words only appear in texts training never produces: other verbs, word
  orders or determiners around them ("the woman steps backwards", "someone moves in reverse").
- The set leans on words training never uses at all, :data:`HELDOUT_ONLY_WORDS`: the verbs
  strolls, paces, jogs, ambles, backs up, retreats, backpedals, pivots; the body word palm;
  the determiners his, her, their (training always says "the"); the speed words briskly,
  hurriedly, leisurely, unhurriedly and "pace" ("at a slow pace"), while training's speed words
  are quickly, fast, rapidly, swiftly, speedily / slowly, "at a slow / low / reduced speed";
  and clockwise / counterclockwise for turns.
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
from .describe import swap_sides

__all__ = ["HeldOutText", "CONTROLS", "PAIRED_CONTROLS", "HELDOUT_ONLY_WORDS", "HELDOUT",
           "heldout_texts", "pairs"]

# The controls and the values each can expect.
CONTROLS: dict[str, tuple[str, ...]] = {
    "side": ("left", "right"),
    "speed": ("fast", "slow"),
    "backwards": ("backwards",),
    "turn": ("left", "right"),
    "locomotion": ("run", "walk"),
}
# Controls judged by comparing the i-th text of the first value with the i-th of the second.
PAIRED_CONTROLS: dict[str, tuple[str, str]] = {"speed": ("fast", "slow"), "locomotion": ("run", "walk")}

# Words that no text training can produce contains (tests/test_heldout_paraphrases.py).
HELDOUT_ONLY_WORDS: tuple[str, ...] = (
    # verbs
    "strolls", "strolling", "stroll", "paces", "pacing", "jogs", "jogging", "jog", "ambles",
    "backs", "retreats", "backpedals", "pivots",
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
    ("a man jogs forward", "a man strolls forward"),
    ("she is jogging ahead", "she is strolling ahead"),
    ("someone sprints across the room", "someone paces across the room"),
    ("the woman jogs along", "the woman strolls along"),
    ("he goes for a jog", "he goes for a stroll"),
    ("a person sprints straight on", "a person paces straight on"),
    ("jogging, he moves forward", "strolling, he moves forward"),
    ("the man jogs down the street", "the man strolls down the street"),
    ("she dashes across the floor", "she ambles across the floor"),
    ("someone jogs ahead of us", "someone strolls ahead of us"),
)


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


def pairs(control: str) -> list[tuple[HeldOutText, HeldOutText]]:
    """The (fast, slow) or (run, walk) records of a paired control, matched by index."""
    if control not in PAIRED_CONTROLS:
        raise EmsError(f"control {control!r} is not judged in pairs; paired controls: "
                       f"{', '.join(PAIRED_CONTROLS)}.")
    first, second = (heldout_texts(control, v) for v in PAIRED_CONTROLS[control])
    return list(zip(first, second, strict=True))

"""Natural-language descriptions of motion clips, and the text side of paper section 3.3.

The paper (section 3.1) replaces bare action labels ("kick", "walk") by natural descriptions,
so that the text encoder sees language, not tags. The content labels come from two datasets:
the 25 of Bandai-Namco (clips carry a content label and a style label,
``cfg/content_label.txt`` / ``style_label.txt``, each prefixed ``dataset-N_``) and 11 of
HDM05 (one motion class per clip, whose content label ``ems.data.hdm05`` gives; its clips have
no style, i.e. style "normal"). :data:`DATASET_CONTENTS` says which labels come from which
dataset, so that a model's vocabulary can be limited to the labels it was trained on
(:mod:`ems.text.vocab`). :func:`describe` turns a content and style pair into a varied English
sentence:

>>> describe("dataset-2_wave-left-hand", "active")
'a person waves with the left hand energetically'
>>> describe("wave-left-hand", "active", subject="")          # atomic-action form
'waves with the left hand energetically'

Section 3.3 builds synthetic samples by mirroring (left <-> right in the text,
:func:`swap_sides`) and by re-timing (a speed adverb, :func:`add_speed`). :func:`compose`
attaches body side, speed and style controls to an atomic action text for the demo.

Choices, checked against the motion data (forward kinematics of the clips):

- dataset-1 ``walk-back`` walks backwards (facing forward); ``walk-left`` / ``walk-right`` walk
  diagonally forward to the body's left / right without turning. dataset-2 ``walk-turn-left``
  turns about +90 degrees (counter-clockwise seen from above). ``left`` is the anatomical side.
- HDM05 ``kickLFront1Reps`` (label ``kick-left-leg``) kicks forward with the left leg; it is
  not Bandai's ``kick``, which names no side. ``jogLeftCircle4StepsRstart``
  (``jog-circle-left``) jogs along a circle to the body's left (its mirror circles to the right).
  ``elbowToKnee1RepsLelbowStart`` starts with the left elbow, but its label ``elbow-to-knee``
  and its texts name no side (the exercise uses both, and a mirrored clip starts with the right).
- A label that names no body side gets descriptions that name none either (dataset-1 ``bye``,
  ``byebye``, ``respond``, ``kick`` ... are performed with particular hands or feet, but the
  label does not say which, and a mirrored clip would contradict a guessed side). A label that
  names a side ("right hand", "left leg", "circle to the left") names it in every text, written
  so that ``swap_sides`` gives the mirrored clip's text (a mirrored right-hand reach is a
  left-hand reach); such a label with no twin in :data:`CONTENTS` (``reach-up-right-hand``,
  ``put-down-right-hand``, ``kick-left-leg``, ``jog-circle-left``) learns its other side only
  from the mirrored samples.
- No template and no style phrase contains a speed adverb: speed is said only by
  :func:`add_speed` / :func:`compose`, so that "slowly" always means what the clip does.
- Templates of a left label and of its right twin are exact mirrors (``swap_sides``), so a
  mirrored sample's text is one the real data also uses.
- Each label has 7-10 paraphrases (tenses, word orders, synonyms; HDM05's 8-10), and add_speed several fast and
  slow words (``FAST_WORDS`` / ``SLOW_WORDS``), so that the text side learns phrasings rather
  than strings. None of them uses a word of the held-out paraphrase set
  (:mod:`ems.text.heldout`), which measures whether the controls hold for words people type
  that training never showed.
"""
from __future__ import annotations

import math
import re
from typing import Sequence

import numpy as np

from ..errors import EmsError

__all__ = [
    "CONTENTS", "DATASET_CONTENTS", "STYLES", "SPEEDS", "SIDES", "describe", "all_descriptions",
    "vocabulary", "swap_sides", "names_side", "add_speed", "compose", "bare_label",
]

# Verb phrases in the third person singular, without a subject. The first is the canonical one.
# The labels of both datasets: Bandai-Namco's 25 (dataset-1, dataset-2), then HDM05's 11.
# Words of the held-out paraphrase set (ems.text.heldout.HELDOUT_ONLY_WORDS: "strolls", "trots",
# "palm", "his", "briskly", ...) must never appear here; tests/test_heldout_paraphrases.py checks.
# The Bandai-Namco entries are unchanged since the shipped model was trained on them.
CONTENTS: dict[str, tuple[str, ...]] = {
    # --- dataset-1 ---
    "walk": ("walks forward", "walks", "walks straight ahead", "walks ahead", "walks along",
             "takes a walk forward", "is walking forward", "moves forward on foot",
             "goes forward at a walk"),
    "run": ("runs forward", "runs", "runs straight ahead", "runs ahead", "runs along",
            "is running forward", "moves forward at a run", "goes for a run forward"),
    "dash": ("dashes forward", "sprints forward", "makes a dash forward", "sprints ahead",
             "rushes forward", "races forward", "is dashing forward", "charges straight ahead"),
    "walk-back": ("walks backward", "walks backwards", "steps backward", "walks in reverse",
                  "moves backward while facing forward", "is walking backward",
                  "takes steps backward", "walks backward without turning around",
                  "goes backward on foot"),
    "walk-left": ("walks diagonally to the left", "walks forward and to the left",
                  "walks toward the front left", "walks forward, drifting to the left",
                  "walks forward at an angle to the left", "is walking diagonally to the left",
                  "heads diagonally forward to the left", "walks ahead while bearing left"),
    "walk-right": ("walks diagonally to the right", "walks forward and to the right",
                   "walks toward the front right", "walks forward, drifting to the right",
                   "walks forward at an angle to the right", "is walking diagonally to the right",
                   "heads diagonally forward to the right", "walks ahead while bearing right"),
    "bow": ("bows", "takes a bow", "bows at the waist", "bends forward in a bow", "makes a bow",
            "gives a bow", "is bowing", "bows the upper body forward"),
    "bye": ("waves goodbye", "says goodbye with a wave", "waves a hand to say goodbye",
            "gives a goodbye wave", "waves farewell", "bids farewell with a wave",
            "is waving goodbye"),
    "guide": ("gestures to show the way", "guides someone with a hand gesture",
              "shows someone the way", "points the way with an open hand",
              "is showing someone the way", "directs someone with an open hand",
              "indicates the direction with a hand"),
    "byebye": ("waves bye-bye", "waves bye-bye to someone", "says bye-bye with a wave",
               "gives a bye-bye wave", "is waving bye-bye", "waves a hand bye-bye",
               "does a bye-bye wave"),
    "respond": ("raises a hand to respond", "responds by raising a hand",
                "answers with a raised hand", "puts a hand up in reply",
                "lifts a hand in response", "replies by raising a hand",
                "is raising a hand to respond"),
    "call": ("calls out to someone", "calls someone over", "calls out",
             "calls to someone with a gesture", "is calling out to someone",
             "beckons someone over", "signals someone to come over"),
    "punch": ("throws a punch", "punches", "punches forward", "strikes with a punch",
              "delivers a punch", "is punching", "punches the air"),
    "kick": ("kicks", "throws a kick", "kicks forward", "does a kick", "delivers a kick",
             "is kicking", "kicks the air", "kicks out"),
    "slash": ("slashes", "makes a slashing motion", "slashes as if with a sword",
              "swings an imaginary blade", "is slashing", "slashes the air",
              "makes a sword slash"),
    "dance-long": ("dances", "performs a long dance", "dances for a while",
                   "does a long dance routine", "is dancing", "dances at length",
                   "keeps on dancing"),
    "dance-short": ("dances briefly", "performs a short dance", "does a short dance",
                    "dances a short routine", "does a brief dance", "dances for a moment",
                    "performs a brief dance routine"),
    # --- dataset-2 (walk and run are shared with dataset-1) ---
    "walk-turn-left": ("walks and turns left", "turns left while walking",
                       "walks forward and turns to the left",
                       "makes a left turn while walking",
                       "walks and makes a quarter turn to the left",
                       "walks, turning to the left", "is walking and turning left",
                       "walks and changes direction to the left"),
    "walk-turn-right": ("walks and turns right", "turns right while walking",
                        "walks forward and turns to the right",
                        "makes a right turn while walking",
                        "walks and makes a quarter turn to the right",
                        "walks, turning to the right", "is walking and turning right",
                        "walks and changes direction to the right"),
    "wave-both-hands": ("waves with both hands", "waves both hands",
                        "raises both hands and waves", "waves both hands in the air",
                        "is waving with both hands", "lifts both hands and waves them",
                        "waves with both hands raised"),
    "wave-left-hand": ("waves with the left hand", "waves the left hand",
                       "raises the left hand and waves", "waves the left hand in the air",
                       "waves a hand, the left one", "lifts the left hand and waves it",
                       "is waving with the left hand", "waves with the left hand raised"),
    "wave-right-hand": ("waves with the right hand", "waves the right hand",
                        "raises the right hand and waves", "waves the right hand in the air",
                        "waves a hand, the right one", "lifts the right hand and waves it",
                        "is waving with the right hand", "waves with the right hand raised"),
    "raise-up-both-hands": ("raises both hands", "raises both hands up", "lifts both hands up",
                            "puts both hands up", "raises both arms", "lifts both hands",
                            "is raising both hands", "holds both hands up"),
    "raise-up-left-hand": ("raises the left hand", "raises the left hand up",
                           "lifts the left hand up", "puts the left hand up",
                           "raises the left arm", "lifts the left hand",
                           "is raising the left hand", "holds the left hand up"),
    "raise-up-right-hand": ("raises the right hand", "raises the right hand up",
                            "lifts the right hand up", "puts the right hand up",
                            "raises the right arm", "lifts the right hand",
                            "is raising the right hand", "holds the right hand up"),
    # --- HDM05 ---
    "squat": ("squats down and stands up again", "does a squat", "does a deep squat",
              "squats and rises again", "bends the knees deeply and stands up again",
              "is doing a squat", "lowers into a squat and comes back up", "squats once",
              "sinks down into a squat and stands again"),
    "jump": ("jumps in place", "jumps", "jumps up off both feet", "does a jump in place",
             "jumps once on the spot", "leaps straight up and lands again",
             "springs up off both feet", "is jumping in place", "makes a small jump in place"),
    "put-down-right-hand": ("puts an object down on the floor with the right hand",
                            "bends down and puts something on the floor with the right hand",
                            "places an object on the floor with the right hand",
                            "sets something down on the floor with the right hand",
                            "bends over and sets an object on the ground with the right hand",
                            "with the right hand, puts something down on the floor",
                            "is putting an object on the floor with the right hand",
                            "uses the right hand to put an object down on the floor",
                            "deposits an object on the floor with the right hand"),
    "reach-up-right-hand": ("reaches up high with the right hand and takes something",
                            "reaches up with the right hand", "reaches up high with the right hand",
                            "grabs something from up high with the right hand",
                            "stretches the right arm up and takes something",
                            "reaches overhead with the right hand to take an object",
                            "takes something from a high shelf with the right hand",
                            "is reaching up with the right hand",
                            "reaches for something high up with the right hand",
                            "grabs an object overhead with the right hand"),
    "kick-left-leg": ("kicks forward with the left leg", "kicks with the left leg",
                      "kicks the left leg forward", "does a front kick with the left leg",
                      "kicks once with the left foot", "is kicking forward with the left leg",
                      "delivers a forward kick with the left leg",
                      "swings the left leg forward in a kick", "kicks out in front with the left foot"),
    "elbow-to-knee": ("touches an elbow to the opposite knee",
                      "brings an elbow down to the opposite knee", "does an elbow-to-knee exercise",
                      "touches each elbow to the opposite knee in turn",
                      "lifts a knee to meet the opposite elbow",
                      "is touching an elbow to the opposite knee", "does a standing cross crunch",
                      "twists to touch an elbow to the opposite knee",
                      "raises a knee and touches it with the opposite elbow"),
    "lie-down": ("lies down on the floor", "lies down", "gets down and lies on the floor",
                 "lies down flat on the floor", "lowers the body to lie on the floor",
                 "goes from standing to lying on the floor", "is lying down on the floor",
                 "lies down on the ground", "gets down onto the floor and lies flat",
                 "ends up lying on the floor"),
    "jog-circle-left": ("jogs in a circle to the left", "jogs around a circle to the left",
                        "jogs along a curve to the left", "jogs in a circle, turning left",
                        "runs in a small circle to the left", "is jogging in a circle to the left",
                        "takes a few jogging steps around to the left",
                        "jogs in a curve toward the left", "circles to the left at a jog",
                        "goes around in a circle to the left, jogging"),
    "circle-arms-backward": ("circles both arms backward", "rotates both arms backward",
                             "swings both arms around backward",
                             "makes a backward circle with both arms", "circles the arms backward once",
                             "rolls both arms backward in a circle", "is circling both arms backward",
                             "does a backward arm circle with both arms",
                             "turns both arms in a circle backward"),
    "sneak": ("sneaks forward in a crouch", "sneaks", "sneaks forward", "takes two sneaking steps",
              "creeps forward in a crouch", "is sneaking forward", "creeps along stealthily",
              "steals forward with crouched steps", "moves forward quietly in a crouch",
              "sneaks ahead, bent low"),
    "throw-ball": ("throws a basketball with both hands", "throws a ball with both hands",
                   "throws a basketball", "throws the ball two-handed", "is throwing a basketball",
                   "throws a basketball using both hands", "makes a two-handed throw of a basketball",
                   "launches a ball with both hands", "gives a ball a two-handed throw"),
}

# Which content labels each dataset has (a model trained on some of them knows only those).
# HDM05's motion classes map to these in ems.data.hdm05.CLASSES (squat1Reps -> squat, ...).
_HDM05 = ("squat", "jump", "put-down-right-hand", "reach-up-right-hand", "kick-left-leg", "elbow-to-knee",
          "lie-down", "jog-circle-left", "circle-arms-backward", "sneak", "throw-ball")
DATASET_CONTENTS: dict[str, tuple[str, ...]] = {
    "bandai-namco": tuple(label for label in CONTENTS if label not in _HDM05),
    "hdm05": _HDM05,
}

# Adverbial phrases appended after the verb phrase. "normal" adds nothing.
STYLES: dict[str, tuple[str, ...]] = {
    "normal": (),
    "happy": ("happily", "cheerfully", "in a happy way", "joyfully"),
    "sad": ("sadly", "in a sad way", "gloomily", "with a sad air"),
    "angry": ("angrily", "in an angry way", "with anger", "furiously"),
    "proud": ("proudly", "with pride", "in a proud way", "with the chest held high"),
    "not-confident": ("timidly", "without confidence", "hesitantly", "in an unconfident way"),
    "masculinity": ("in a masculine manner", "in a masculine way", "manfully",
                    "in a strongly masculine style"),
    "feminine": ("in a feminine manner", "in a feminine way", "femininely",
                 "in a graceful, feminine style"),
    "childish": ("like a child", "childishly", "in a childlike way", "like a little kid"),
    "old": ("like an old person", "like an elderly person", "in an old person's way",
            "stiffly like an old person"),
    "tired": ("wearily", "tiredly", "in a tired way", "as if tired"),
    "active": ("energetically", "actively", "in an energetic way", "vigorously",
               "with energy"),
    "musical": ("like in a musical", "theatrically, as in a musical",
                "like a musical performer", "in a musical-theatre style"),
    "giant": ("like a giant", "like a huge, heavy giant", "in a giant's lumbering way",
              "like a lumbering giant"),
    "chimpira": ("like a thug", "like a street punk", "in a thuggish way",
                 "with the swagger of a punk", "like a delinquent"),
    # dataset-2 styles not in dataset-1
    "elderly": ("like an elderly person", "like an old person", "in an elderly way",
                "stiffly like an elderly person"),
    "exhausted": ("as if exhausted", "wearily", "in an exhausted way", "with exhaustion"),
    "masculine": ("in a masculine manner", "in a masculine way", "manfully",
                  "in a strongly masculine style"),
    "youthful": ("youthfully", "in a youthful way", "like a young person",
                 "with youthful energy"),
}

SIDES: tuple[str, ...] = ("left", "right", "both")
SPEEDS: tuple[str, ...] = ("slowly", "quickly", "fast")   # paper 3.3: "fast", "quickly", "slowly"
# What add_speed writes for a re-timed clip (the first when no rng is given). The held-out set
# (ems.text.heldout) says speed with other words: briskly, hurriedly, leisurely, unhurriedly,
# "at a ... pace"; none of those may be added here.
# Adverbs, "at a ... speed" and "with ... steps": the same speed said in the forms people type, so
# that T_enc learns the idea rather than five words (docs/training.md, "The speed words").
FAST_WORDS: tuple[str, ...] = ("quickly", "fast", "rapidly", "swiftly", "speedily", "at a high speed",
                               "at a quick speed", "with quick steps", "in a rush")
SLOW_WORDS: tuple[str, ...] = ("slowly", "at a slow speed", "at a low speed", "at a reduced speed",
                               "lazily", "casually", "calmly", "with slow steps", "at a gentle speed")
SUBJECTS: tuple[str, ...] = ("a person", "someone", "the person")

_PREFIX_RE = re.compile(r"^dataset-\d+_")
# Speed expressions that add_speed / compose replace: every word add_speed writes, and the
# adverbs and "at a ... pace / speed" phrases people type (the held-out set's among them).
SPEED_PATTERN = re.compile(
    r"\b(?:slowly|quickly|fast|rapidly|swiftly|speedily|sluggishly|briskly|hurriedly|unhurriedly"
    r"|lazily|casually|calmly|in a rush"
    r"|leisurely(?!\s+(?:walk|stroll|pace|manner|way)\b)"
    r"|with (?:quick|slow|brisk|fast|rapid) steps"
    r"|at an? (?:slow|fast|quick|rapid|high|low|reduced|gentle|brisk|leisurely) (?:pace|speed))\b",
    re.IGNORECASE,
)
# A side word: left/right(ward/wards), but not the idioms "right away", "right now", "all right".
_SIDE_RE = re.compile(
    r"\b(left|right)(wards?)?\b(?<!\ball right)(?!\s+(?:away|now)\b)", re.IGNORECASE
)
_CLOCK_RE = re.compile(r"\b(?:(counter|anti)-?)?(clockwise)\b", re.IGNORECASE)


# ----------------------------------------------------------------------------- labels

def bare_label(label: str) -> str:
    """``"dataset-2_wave-left-hand"`` -> ``"wave-left-hand"`` (labels are used without prefix)."""
    return _PREFIX_RE.sub("", str(label).strip())


def _content(label: str) -> str:
    name = bare_label(label)
    if name not in CONTENTS:
        raise EmsError(
            f"unknown content label {label!r}; known content labels: {', '.join(CONTENTS)} "
            "(with or without a 'dataset-N_' prefix)."
        )
    return name


def _style(label: str) -> str:
    name = bare_label(label)
    if name not in STYLES:
        raise EmsError(
            f"unknown style label {label!r}; known style labels: {', '.join(STYLES)} "
            "(with or without a 'dataset-N_' prefix)."
        )
    return name


def _as_rng(rng) -> np.random.Generator | None:
    if rng is None or isinstance(rng, np.random.Generator):
        return rng
    if isinstance(rng, (int, np.integer)) and not isinstance(rng, bool):
        return np.random.default_rng(int(rng))
    raise EmsError(f"rng must be None, an integer seed or a numpy Generator, not {rng!r}.")


def _pick(options: Sequence[str], rng: np.random.Generator | None) -> str:
    return options[0] if rng is None else options[int(rng.integers(len(options)))]


# ----------------------------------------------------------------------------- describe

def describe(content: str, style: str = "normal", rng=None, *, subject: str | None = None) -> str:
    """A natural description of a clip with this content and style label (paper 3.1).

    ``rng`` None gives the canonical (first) paraphrase; an int seed or a numpy Generator picks a
    paraphrase, a style phrase and (when ``subject`` is None) a subject at random.
    ``subject=""`` returns the bare verb phrase used for atomic actions in a sequence; any other
    string is used as the subject. Unknown labels raise :class:`EmsError`.
    """
    verb_phrase_options = CONTENTS[_content(content)]
    style_options = STYLES[_style(style)]
    gen = _as_rng(rng)
    text = _pick(verb_phrase_options, gen)
    if style_options:
        text = f"{text} {_pick(style_options, gen)}"
    if subject is None:
        subject = _pick(SUBJECTS, gen)
    subject = subject.strip()
    return f"{subject} {text}" if subject else text


def all_descriptions(content: str, style: str = "normal", subject: str | None = None) -> list[str]:
    """Every paraphrase x style phrase, deduplicated, in a stable order (paraphrase-major).

    ``subject`` None means "a person"; ``""`` gives bare verb phrases.
    """
    verb_phrases = CONTENTS[_content(content)]
    style_phrases = STYLES[_style(style)] or ("",)
    subject = "a person" if subject is None else subject.strip()
    out: dict[str, None] = {}
    for verb_phrase in verb_phrases:
        for style_phrase in style_phrases:
            text = f"{verb_phrase} {style_phrase}".strip()
            out[f"{subject} {text}" if subject else text] = None
    return list(out)


def vocabulary() -> dict[str, list[str]]:
    """The choices the demo offers: content and style labels, body sides and speed words."""
    return {
        "contents": list(CONTENTS),
        "styles": list(STYLES),
        "sides": list(SIDES),
        "speeds": list(SPEEDS),
    }


# ----------------------------------------------------------------------------- mirroring (3.3)

def _match_case(word: str, like: str) -> str:
    if like.isupper() and len(like) > 1:
        return word.upper()
    if like[:1].isupper():
        return word[:1].upper() + word[1:]
    return word


def swap_sides(text: str) -> str:
    """Mirror a description (paper 3.3): left <-> right, clockwise <-> counterclockwise.

    Whole words only, case kept ("Left" -> "Right", "LEFT" -> "RIGHT"), also inside
    "left-hand" and "leftwards"; "right away", "right now" and "all right" are left alone.
    Mirroring a motion also reverses its turning direction, hence the clockwise swap
    ("counter-clockwise" / "anticlockwise" become "clockwise", "clockwise" becomes
    "counterclockwise").
    """
    def side(m: re.Match) -> str:
        word = "right" if m.group(1).lower() == "left" else "left"
        return _match_case(word, m.group(1)) + (m.group(2) or "")

    def clock(m: re.Match) -> str:
        if m.group(1):                              # counter-/anti-clockwise -> clockwise
            return _match_case("clockwise", m.group(0))
        return _match_case("counterclockwise", m.group(0))

    return _CLOCK_RE.sub(clock, _SIDE_RE.sub(side, text))


def names_side(text: str) -> bool:
    """Does the text name a body side or turning direction, i.e. would mirroring change it?

    True exactly when ``swap_sides(text) != text``.
    """
    return bool(_SIDE_RE.search(text) or _CLOCK_RE.search(text))


# ----------------------------------------------------------------------------- speed (3.3)

def _all_style_phrases() -> list[str]:
    phrases = {p for options in STYLES.values() for p in options}
    return sorted(phrases, key=len, reverse=True)


_STYLE_PHRASES = _all_style_phrases()


def _split_trailing_style(text: str) -> tuple[str, str, str]:
    """``"waves happily."`` -> ``("waves", "happily", ".")``: core, style phrase, punctuation."""
    stripped = text.rstrip()
    punct = ""
    while stripped and stripped[-1] in ".!":
        punct = stripped[-1] + punct
        stripped = stripped[:-1].rstrip()
    low = stripped.lower()
    for phrase in _STYLE_PHRASES:
        if low.endswith(" " + phrase) or low == phrase:
            return stripped[: len(stripped) - len(phrase)].rstrip(" ,"), stripped[-len(phrase):], punct
    return stripped, "", punct


def _join(core: str, style_phrase: str, punct: str) -> str:
    """Core + style phrase: "walks slowly" + "sadly" reads "walks slowly and sadly"."""
    if not style_phrase:
        return core + punct
    if not core:
        return style_phrase + punct
    one_adverb = " " not in style_phrase and style_phrase.lower().endswith("ly")
    ends_with_speed = bool(re.search(SPEED_PATTERN.pattern + r"$", core, re.IGNORECASE))
    glue = " and " if one_adverb and ends_with_speed else " "
    return f"{core}{glue}{style_phrase}{punct}"


def _set_speed(core: str, word: str) -> str:
    """Replace the speed expressions in ``core`` by ``word``, or append it if there is none."""
    found = list(SPEED_PATTERN.finditer(core))
    if not found:
        return f"{core} {word}".strip()
    first = found[0]
    out = core[: first.start()] + _match_case(word, first.group(0)) + core[first.end():]
    if len(found) > 1:                               # drop any further, now redundant, ones
        head, tail = out[: first.start() + len(word)], out[first.start() + len(word):]
        tail = SPEED_PATTERN.sub("", tail)
        tail = re.sub(r"\s+and\s*(?=[,.]|$)", "", tail)
        out = re.sub(r"\s{2,}", " ", head + tail).rstrip()
    return out


def add_speed(text: str, ratio: float, rng=None) -> str:
    """Say the speed of a re-timed clip (paper 3.3).

    ``ratio`` is how many times faster the motion is played: ratio > 1 (fewer frames) adds one
    of ``FAST_WORDS`` ("quickly", "fast", "rapidly", ...), ratio < 1 one of ``SLOW_WORDS``
    ("slowly", "at a slow speed", ...), chosen with ``rng`` (the first, "quickly" / "slowly",
    when rng is None); ratio == 1 returns the text unchanged. A speed word already in the text is
    replaced, never contradicted; the word goes before a trailing style phrase
    ("waves quickly and happily").
    """
    try:
        ratio = float(ratio)
    except (TypeError, ValueError):
        raise EmsError(f"speed ratio must be a number, not {ratio!r}.") from None
    if not math.isfinite(ratio) or ratio <= 0:
        raise EmsError(f"speed ratio must be a positive finite number, not {ratio}.")
    if ratio == 1:
        return text
    word = _pick(FAST_WORDS if ratio > 1 else SLOW_WORDS, _as_rng(rng))
    core, style_phrase, punct = _split_trailing_style(text)
    return _join(_set_speed(core, word), style_phrase, punct)


# ----------------------------------------------------------------------------- compose

_FOOT_VERBS = {"kick", "stomp", "stamp", "step", "tap"}
_STAND_VERBS = {"hop", "stand", "balance", "jump"}           # "on the left foot"
_DIRECTION_VERBS = {"walk", "run", "jog", "dash", "sprint", "turn", "move", "go", "sidestep",
                    "strafe", "shuffle", "crawl", "lean", "look", "spin", "rotate", "pivot",
                    "veer", "head", "stroll", "march"}
_OBJECT_VERBS = {"raise", "lift", "shake", "swing", "extend", "stretch", "put"}   # "raises the left hand"
_PARTICLES = {"up", "out", "high", "forward", "aside"}
_PLURAL = {"hand": "hands", "arm": "arms", "foot": "feet", "leg": "legs"}
_SINGULAR = {v: k for k, v in _PLURAL.items()}
_LIMB_RE = re.compile(
    r"\b(?:(the)\s+)?(left|right)[\s-]+(hands?|arms?|foot|feet|legs?)\b"
    r"|\bboth[\s-]+(hands|arms|feet|legs)\b",
    re.IGNORECASE,
)


def _lemma(word: str) -> str:
    w = word.lower().strip(",.")
    for cand in (w, w[:-1], w[:-2], w[:-3], w[:-3] + "e", w[:-4]):   # kicks, dashes, waving, running
        if cand in _FOOT_VERBS | _STAND_VERBS | _DIRECTION_VERBS | _OBJECT_VERBS:
            return cand
    return w


def _limb_phrase(side: str, limb: str, with_article: bool = True) -> str:
    if side == "both":
        return f"both {_PLURAL[limb]}"
    return f"the {side} {limb}" if with_article else f"{side} {limb}"


def _set_side(core: str, side: str) -> str:
    m = _LIMB_RE.search(core)
    if m:                                            # a limb with a side: replace the side
        word = (m.group(3) or m.group(4)).lower()
        limb = _SINGULAR.get(word, word)
        with_article = bool(m.group(1)) or bool(m.group(4))
        return core[: m.start()] + _limb_phrase(side, limb, with_article) + core[m.end():]
    if _SIDE_RE.search(core):                        # a direction ("turns left"): swap or refuse
        if side == "both":
            raise EmsError(
                f"{core!r} names a direction, not a hand or foot: side 'both' does not apply; "
                "choose left or right, or describe the hands or feet."
            )
        current = _SIDE_RE.search(core).group(1).lower()
        return core if current == side else swap_sides(core)
    words = core.split()
    lemmas = [_lemma(w) for w in words]
    for i, lemma in enumerate(lemmas):
        if lemma in _FOOT_VERBS:
            return f"{core} with {_limb_phrase(side, 'foot')}"
        if lemma in _STAND_VERBS:
            return f"{core} on {_limb_phrase(side, 'foot')}"
        if lemma in _DIRECTION_VERBS:
            if side == "both":
                raise EmsError(
                    f"{core!r} is a movement or turn: side 'both' does not apply; "
                    "choose left or right."
                )
            return f"{core} to the {side}"
        if lemma in _OBJECT_VERBS and all(w.lower() in _PARTICLES for w in words[i + 1:]):
            rest = " ".join(words[i + 1:])
            return " ".join([*words[: i + 1], _limb_phrase(side, "hand"), rest]).strip()
    return f"{core} with {_limb_phrase(side, 'hand')}"


def compose(text: str, *, side: str | None = None, speed: str | None = None,
            style: str | None = None) -> str:
    """Attach the demo's controls to an atomic action text.

    >>> compose("waves", side="left", speed="quickly")
    'waves with the left hand quickly'
    >>> compose("kicks", side="both")
    'kicks with both feet'
    >>> compose("waves with the left hand", side="right", style="happy")
    'waves with the right hand happily'

    ``side`` (left / right / both) replaces a side the text already names, or adds "with the
    left hand" (feet for kick/stomp/step, "on the left foot" for hop/stand, "to the left" for
    walk/run/turn, "raises the left hand" for raise/lift). ``speed`` is one of ``SPEEDS`` and
    replaces any speed word there. ``style`` is a style label; it replaces a trailing style
    phrase ("normal" removes it) and uses the label's canonical phrase.
    """
    if side is not None and side not in SIDES:
        raise EmsError(f"side must be one of {', '.join(SIDES)}, not {side!r}.")
    if speed is not None and speed not in SPEEDS:
        raise EmsError(f"speed must be one of {', '.join(SPEEDS)}, not {speed!r}.")
    core, style_phrase, punct = _split_trailing_style(text.strip())
    if not core:
        raise EmsError("the action text is empty; type what the person does, e.g. 'waves'.")
    if side is not None:
        core = _set_side(core, side)
    if speed is not None:
        core = _set_speed(core, speed)
    if style is not None:
        options = STYLES[_style(style)]
        style_phrase = options[0] if options else ""
    return _join(core, style_phrase, punct)

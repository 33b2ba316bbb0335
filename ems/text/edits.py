"""The text side of paper section 3.3: a synthetic sample's text from its source's.

Section 3.3 builds synthetic samples by mirroring a clip (left <-> right, and the turning
direction: :func:`swap_sides`) and by re-timing it (a speed word: :func:`add_speed`). No
paraphrase of :mod:`ems.data.labels` says a speed, so "slowly" always means what the clip does;
``FAST_WORDS`` / ``SLOW_WORDS`` are several ways to say it, so that the text side learns the idea
rather than two strings, and none is a word of the held-out paraphrase set (:mod:`ems.text.heldout`).
"""
from __future__ import annotations

import math
import re

from ..data.labels import STYLES
from ..errors import EmsError
from .describe import as_rng, pick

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
SIDE_PATTERN = re.compile(
    r"\b(left|right)(wards?)?\b(?<!\ball right)(?!\s+(?:away|now)\b)", re.IGNORECASE
)
_CLOCK_RE = re.compile(r"\b(?:(counter|anti)-?)?(clockwise)\b", re.IGNORECASE)


# ----------------------------------------------------------------------------- mirroring (3.3)

def match_case(word: str, like: str) -> str:
    """``word`` in the case of ``like`` ("Left" -> "Right", "LEFT" -> "RIGHT")."""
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
        return match_case(word, m.group(1)) + (m.group(2) or "")

    def clock(m: re.Match) -> str:
        if m.group(1):                              # counter-/anti-clockwise -> clockwise
            return match_case("clockwise", m.group(0))
        return match_case("counterclockwise", m.group(0))

    return _CLOCK_RE.sub(clock, SIDE_PATTERN.sub(side, text))


def names_side(text: str) -> bool:
    """Does the text name a body side or turning direction, i.e. would mirroring change it?

    True exactly when ``swap_sides(text) != text``.
    """
    return bool(SIDE_PATTERN.search(text) or _CLOCK_RE.search(text))


# ----------------------------------------------------------------------------- speed (3.3)

def _all_style_phrases() -> list[str]:
    phrases = {p for options in STYLES.values() for p in options}
    return sorted(phrases, key=len, reverse=True)


_STYLE_PHRASES = _all_style_phrases()


def split_trailing_style(text: str) -> tuple[str, str, str]:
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


def join_style(core: str, style_phrase: str, punct: str) -> str:
    """Core + style phrase: "walks slowly" + "sadly" reads "walks slowly and sadly"."""
    if not style_phrase:
        return core + punct
    if not core:
        return style_phrase + punct
    one_adverb = " " not in style_phrase and style_phrase.lower().endswith("ly")
    ends_with_speed = bool(re.search(SPEED_PATTERN.pattern + r"$", core, re.IGNORECASE))
    glue = " and " if one_adverb and ends_with_speed else " "
    return f"{core}{glue}{style_phrase}{punct}"


def set_speed(core: str, word: str) -> str:
    """Replace the speed expressions in ``core`` by ``word``, or append it if there is none."""
    found = list(SPEED_PATTERN.finditer(core))
    if not found:
        return f"{core} {word}".strip()
    first = found[0]
    out = core[: first.start()] + match_case(word, first.group(0)) + core[first.end():]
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
    word = pick(FAST_WORDS if ratio > 1 else SLOW_WORDS, as_rng(rng))
    core, style_phrase, punct = split_trailing_style(text)
    return join_style(set_speed(core, word), style_phrase, punct)

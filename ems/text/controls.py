"""The demo's controls on an atomic action text: body side, speed and style (:func:`compose`)."""
from __future__ import annotations

import re

from ..data.labels import CONTENTS, STYLES, style_label
from ..errors import EmsError
from .edits import SIDE_PATTERN, SPEEDS, join_style, set_speed, split_trailing_style, swap_sides

SIDES: tuple[str, ...] = ("left", "right", "both")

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
    if SIDE_PATTERN.search(core):                        # a direction ("turns left"): swap or refuse
        if side == "both":
            raise EmsError(
                f"{core!r} names a direction, not a hand or foot: side 'both' does not apply; "
                "choose left or right, or describe the hands or feet."
            )
        current = SIDE_PATTERN.search(core).group(1).lower()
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
    core, style_phrase, punct = split_trailing_style(text.strip())
    if not core:
        raise EmsError("the action text is empty; type what the person does, e.g. 'waves'.")
    if side is not None:
        core = _set_side(core, side)
    if speed is not None:
        core = set_speed(core, speed)
    if style is not None:
        options = STYLES[style_label(style)]
        style_phrase = options[0] if options else ""
    return join_style(core, style_phrase, punct)


def vocabulary() -> dict[str, list[str]]:
    """The choices the demo offers: content and style labels, body sides and speed words."""
    return {
        "contents": list(CONTENTS),
        "styles": list(STYLES),
        "sides": list(SIDES),
        "speeds": list(SPEEDS),
    }

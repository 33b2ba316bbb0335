"""Natural-language descriptions of motion clips (paper section 3.1).

The paper replaces bare action labels ("kick", "walk") by natural descriptions, so that the
text encoder sees language, not tags. :func:`describe` turns a content and style label pair
(:mod:`ems.data.labels`: the datasets' label tables and their paraphrases) into a varied English
sentence:

>>> describe("dataset-2_wave-left-hand", "active")
'a person waves with the left hand energetically'
>>> describe("wave-left-hand", "active", subject="")          # atomic-action form
'waves with the left hand energetically'

The text side of section 3.3 (mirroring and re-timing a text) is :mod:`ems.text.edits`; the
demo's side, speed and style controls (and the choices it offers) are :mod:`ems.text.controls`.
"""
from __future__ import annotations

from typing import Sequence

import numpy as np

from ..data.labels import CONTENTS, STYLES, content_label, style_label
from ..errors import EmsError

SUBJECTS: tuple[str, ...] = ("a person", "someone", "the person")


def as_rng(rng) -> np.random.Generator | None:
    """None (the canonical choice), a numpy Generator, or one seeded by an integer."""
    if rng is None or isinstance(rng, np.random.Generator):
        return rng
    if isinstance(rng, (int, np.integer)) and not isinstance(rng, bool):
        return np.random.default_rng(int(rng))
    raise EmsError(f"rng must be None, an integer seed or a numpy Generator, not {rng!r}.")


def pick(options: Sequence[str], rng: np.random.Generator | None) -> str:
    """The first option without ``rng``, else one at random."""
    return options[0] if rng is None else options[int(rng.integers(len(options)))]


def describe(content: str, style: str = "normal", rng=None, *, subject: str | None = None) -> str:
    """A natural description of a clip with this content and style label (paper 3.1).

    ``rng`` None gives the canonical (first) paraphrase; an int seed or a numpy Generator picks a
    paraphrase, a style phrase and (when ``subject`` is None) a subject at random.
    ``subject=""`` returns the bare verb phrase used for atomic actions in a sequence; any other
    string is used as the subject. Unknown labels raise :class:`EmsError`.
    """
    verb_phrase_options = CONTENTS[content_label(content)]
    style_options = STYLES[style_label(style)]
    gen = as_rng(rng)
    text = pick(verb_phrase_options, gen)
    if style_options:
        text = f"{text} {pick(style_options, gen)}"
    if subject is None:
        subject = pick(SUBJECTS, gen)
    subject = subject.strip()
    return f"{subject} {text}" if subject else text


def all_descriptions(content: str, style: str = "normal", subject: str | None = None) -> list[str]:
    """Every paraphrase x style phrase, deduplicated, in a stable order (paraphrase-major).

    ``subject`` None means "a person"; ``""`` gives bare verb phrases.
    """
    verb_phrases = CONTENTS[content_label(content)]
    style_phrases = STYLES[style_label(style)] or ("",)
    subject = "a person" if subject is None else subject.strip()
    out: dict[str, None] = {}
    for verb_phrase in verb_phrases:
        for style_phrase in style_phrases:
            text = f"{verb_phrase} {style_phrase}".strip()
            out[f"{subject} {text}" if subject else text] = None
    return list(out)

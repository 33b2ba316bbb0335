"""What a caller may ask for: the input limits and the checks that enforce them, and the cores it may use.

Every entry point (``MotionModel.generate`` and its siblings, the command line, the demo) runs these
checks before any work, with one clear message for each kind of bad input. Kept free of torch
so that the command line and the demo can check a request before a model is loaded.
"""
from __future__ import annotations

import math

from .errors import EmsError

#: input limits (docs/model.md; every entry point enforces them)
MAX_ACTIONS = 256
MIN_ACTION_SECONDS, MAX_ACTION_SECONDS = 0.5, 10.0
MAX_TOTAL_SECONDS = 30 * 60.0
MAX_FULL_SECONDS = 60.0
MAX_TEXT_CHARS = 300  # an atomic action
MAX_DESCRIPTION_CHARS = 2000  # a whole description (full-description mode)
#: seeds are whole numbers 0 .. MAX_SEED (every stream derived from one stays inside the generator's range)
MAX_SEED = 2**31 - 1


def usable_cores() -> int:
    """The CPU cores this process may run on (its affinity where the system says, else all)."""
    import os

    return len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else (os.cpu_count() or 1)


def number(value, what: str, unit: str = "") -> float:
    """``value`` as a finite float, or one clear error naming ``what`` (and the ``unit`` it is in,
    e.g. "seconds"): the one number parser of every entry point."""
    noun = f"a number of {unit}" if unit else "a number"
    try:
        x = float(value)
    except (TypeError, ValueError):
        raise EmsError(f"{what} must be {noun}, got {value!r}") from None
    if not math.isfinite(x):
        raise EmsError(f"{what} must be a finite number{' of ' + unit if unit else ''}, got {value!r}")
    return x


def check_seed(seed, what: str = "the seed") -> int | None:
    """``seed`` as a whole number from 0 to :data:`MAX_SEED` (None: the default, seed 0), or one clear
    error. A negative seed is refused, not folded onto another: two seeds never draw the same noise."""
    if seed is None:
        return None
    if isinstance(seed, bool):
        raise EmsError(f"{what} must be a whole number, got {seed!r}")
    try:
        s = int(seed) if isinstance(seed, int) or hasattr(seed, "__index__") else float(seed)
    except (TypeError, ValueError, OverflowError):
        raise EmsError(f"{what} must be a whole number, got {seed!r}") from None
    if isinstance(s, float):
        if not math.isfinite(s) or s != int(s):
            raise EmsError(f"{what} must be a whole number, got {seed!r}")
        s = int(s)
    if not 0 <= s <= MAX_SEED:
        raise EmsError(f"{what} must be between 0 and {MAX_SEED}, got {s}")
    return s


def bounded_list(items, noun: str, limit: int, form: str) -> list:
    """``items`` as a list of at most ``limit`` (``noun``: "actions", "tracks", ...), or one clear
    error: not a list of ``form``, or more than the limit."""
    try:
        out = list(items)
    except TypeError:
        raise EmsError(f"{noun} must be a list of {form}") from None
    if len(out) > limit:
        raise EmsError(f"{len(out)} {noun} is more than the limit of {limit}")
    return out


def is_number(text) -> bool:
    """Does ``text`` read as a finite number (a field of a command-line form)?"""
    try:
        number(text, "")
    except EmsError:
        return False
    return True


def check_text(text, what: str = "an action", limit: int = MAX_TEXT_CHARS) -> str:
    if not isinstance(text, str):
        raise EmsError(f"{what} must be text, got {type(text).__name__}")
    text = " ".join(text.split())
    if not text:
        raise EmsError(f"{what} has an empty text: describe the motion, e.g. 'walks forward'")
    if len(text) > limit:
        raise EmsError(f"{what} is {len(text)} characters long; the limit is {limit}")
    return text


def check_seconds(seconds, what: str, low: float = MIN_ACTION_SECONDS, high: float = MAX_ACTION_SECONDS) -> float:
    try:
        s = float(seconds)
    except (TypeError, ValueError):
        raise EmsError(f"{what}: the duration must be a number of seconds, got {seconds!r}") from None
    if not math.isfinite(s) or s <= 0:
        raise EmsError(f"{what}: the duration must be a positive number of seconds, got {seconds!r}")
    if not low <= s <= high:
        hint = "; split a longer action into several" if s > high else ""
        raise EmsError(f"{what}: {s:g} s is outside the supported range {low:g}-{high:g} s{hint}")
    return s


def check_actions(actions) -> list[tuple[str, float]]:
    """Validate ``[(text, seconds), ...]`` against the input limits; one clear error if not."""
    actions = bounded_list(actions, "actions", MAX_ACTIONS, "(text, seconds) pairs")
    if not actions:
        raise EmsError("give at least one action, e.g. [('walks forward', 3.0)]")
    out = []
    for k, a in enumerate(actions, 1):
        if not isinstance(a, (tuple, list)) or len(a) != 2:
            raise EmsError(f"action {k} must be a (text, seconds) pair, got {a!r}")
        out.append((check_text(a[0], f"action {k}"), check_seconds(a[1], f"action {k}")))
    total = sum(s for _, s in out)
    if total > MAX_TOTAL_SECONDS:
        raise EmsError(f"the actions add up to {total:g} s, more than the limit of {MAX_TOTAL_SECONDS:g} s")
    return out

"""Text side of EMS: clip descriptions (paper 3.1), synthetic-text edits (paper 3.3), the demo's
controls and prompts (paper 3.1). The datasets' label tables are :mod:`ems.data.labels`."""
from ..data.labels import CONTENTS, STYLES, bare_label
from .controls import SIDES, compose, vocabulary
from .describe import all_descriptions, describe
from .edits import SPEEDS, add_speed, names_side, swap_sides
from .prompts import (Label, atomic_text, context, contexts, full_description, prompt_heads, segment_labels,
                      simultaneous)

__all__ = [
    "CONTENTS", "STYLES", "SIDES", "SPEEDS", "describe", "all_descriptions", "vocabulary",
    "bare_label", "swap_sides", "names_side", "add_speed", "compose",
    "Label", "atomic_text", "prompt_heads", "context", "contexts", "full_description", "simultaneous", "segment_labels",
]

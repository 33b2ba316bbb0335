"""The datasets' labels and their English phrasings: the label tables of Bandai-Namco and HDM05.

A clip carries a content label (what the body does) and a style label (how). Bandai-Namco's 25
contents and its styles come from its ``cfg/content_label.txt`` / ``style_label.txt``, each
prefixed ``dataset-N_``; HDM05's 11 content labels are what :data:`ems.data.hdm05.CLASSES` maps its
motion classes to (its clips have no style: "normal"). :data:`CONTENTS` gives each content label
its paraphrases (third person singular verb phrases, the first the canonical one), :data:`STYLES`
each style its adverbial phrases, and :data:`DATASET_CONTENTS` which labels come from which
dataset, so that a model's vocabulary can be limited to the labels it was trained on
(:mod:`ems.text.vocab`). The sentences are written from these by :mod:`ems.text.describe`.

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
  :func:`ems.text.edits.add_speed` / :func:`ems.text.controls.compose`, so that "slowly" always means what the clip does.
- Templates of a left label and of its right twin are exact mirrors (``ems.text.edits.swap_sides``), so a
  mirrored sample's text is one the real data also uses.
- Each label has 7-10 paraphrases (tenses, word orders, synonyms; HDM05's 8-10), and add_speed several fast and
  slow words (``FAST_WORDS`` / ``SLOW_WORDS``), so that the text side learns phrasings rather
  than strings. None of them uses a word of the held-out paraphrase set
  (:mod:`ems.text.heldout`), which measures whether the controls hold for words people type
  that training never showed.
"""
from __future__ import annotations

import re

from ..errors import EmsError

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
HDM05_CONTENTS = ("squat", "jump", "put-down-right-hand", "reach-up-right-hand", "kick-left-leg", "elbow-to-knee",
          "lie-down", "jog-circle-left", "circle-arms-backward", "sneak", "throw-ball")
DATASET_CONTENTS: dict[str, tuple[str, ...]] = {
    "bandai-namco": tuple(label for label in CONTENTS if label not in HDM05_CONTENTS),
    "hdm05": HDM05_CONTENTS,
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

_PREFIX_RE = re.compile(r"^dataset-\d+_")


def bare_label(label: str) -> str:
    """``"dataset-2_wave-left-hand"`` -> ``"wave-left-hand"`` (labels are used without prefix)."""
    return _PREFIX_RE.sub("", str(label).strip())


def _known(label: str, table: dict, kind: str) -> str:
    """The bare label of ``label`` if ``table`` has it, else one :class:`EmsError` listing them."""
    name = bare_label(label)
    if name not in table:
        raise EmsError(f"unknown {kind} label {label!r}; known {kind} labels: {', '.join(table)} "
                       "(with or without a 'dataset-N_' prefix).")
    return name


def content_label(label: str) -> str:
    """The bare content label of ``label``; an unknown one raises :class:`EmsError`."""
    return _known(label, CONTENTS, "content")


def style_label(label: str) -> str:
    """The bare style label of ``label``; an unknown one raises :class:`EmsError`."""
    return _known(label, STYLES, "style")

"""The numbers that tune generation, in one place: each was chosen by a measurement (named beside
it), and each module that uses one imports it from here.

Training's numbers are the config's (:class:`ems.config.EMSConfig` and its presets); these are the
ones generation, the foot cleanup, the constraints and the vocabulary check use whatever the
checkpoint. Input limits (how long, how many) are :mod:`ems.limits`.
"""
from __future__ import annotations

# -- the planted foot and its cleanup (ems.metrics.planted_feet, ems.contact) ---------------------
#: m: a toe at most this high above the ground may be planted
PLANTED_MAX_HEIGHT = 0.10
#: m/s: a toe moving slower than this over the ground is planted (standing on both feet)
STILL_SPEED = 0.25
#: m/s: the lower toe counts as planted only while it rises or falls slower than this; a running
#: foot touching down or pushing off is still moving (docs/model.md, "Generation"; chosen by
#: ``benchmarks/foot_cleanup.py``)
MAX_VERTICAL_SPEED = 0.3
#: the share of a leg's length over which the cleanup's IK eases the hip-ankle distance to full reach
SOFT_REACH = 0.04

# -- body-part tracks (ems.tracks) -----------------------------------------------------------------
#: seconds over which a track eases in at its start and out at its end (at most half of it)
TRACK_BLEND_SECONDS = 0.6

# -- constraints: what a request may ask (ems.constraints) -----------------------------------------
#: the fastest a person's pelvis crosses the floor (m/s): about a sprinter's top speed. A request
#: that needs more between two of its constraints (or from the start) is refused.
MAX_GROUND_SPEED = 10.0
#: the fastest a joint moves relative to the pelvis (m/s): 1.2 x the fastest in the Bandai-Namco
#: punches, kicks and slashes at the model's frame rate (a kick's toe, 10.0 m/s: benchmarks/constraints.py,
#: "fastest_joint_in_capture"); two key poses further apart than this allows in their time are refused
MAX_JOINT_SPEED = 12.0

# -- constraints: the latent search (ems.constraints.search) ---------------------------------------
#: Adam steps, their learning rate on eps, and the weight of the prior term (chosen by
#: benchmarks/constraints.py: docs/constraints.md, "What is search and what is correction")
SEARCH_STEPS = 30
SEARCH_LEARNING_RATE = 0.1
SEARCH_PRIOR_WEIGHT = 0.05
#: a facing's squared error is 2 (1 - cos) radians^2, weighted so that 1 rad counts as 0.5 m
SEARCH_FACING_WEIGHT = 0.25
SEARCH_LOOP_WEIGHT = 0.05
#: the weight of the feet's sliding in a search with root targets: free to move the root alone, it
#: finds latents whose pelvis glides over still legs (without root targets the term is left out:
#: it would reward standing still)
SEARCH_SKATE_WEIGHT = 5.0

# -- constraints: the exact correction (ems.constraints.exact) -------------------------------------
#: seconds over which the loop's seam is spread at the end of the motion
LOOP_BLEND_SECONDS = 1.0
#: seconds on each side of a key pose / reach target over which it is eased in and out
KEY_BLEND_SECONDS = 0.5
#: seconds on each side of a facing target over which the body turns to it from its path's direction
FACING_BLEND_SECONDS = 1.0
#: a dense path is met exactly at a point every this many seconds (and at its ends); between them
#: the pelvis keeps its own sway
PATH_KNOT_SECONDS = 0.5
#: m/s: the body turns with its corrected path only while it moves at least this fast
TURN_WITH_PATH_SPEED = 0.3
#: m/s: a root correction faster than this makes the feet slide; the result says so
MAX_CORRECTION_SPEED = 0.6

# -- what the model knows (ems.text.vocab) ---------------------------------------------------------
#: below this similarity to every trained phrasing a text is "far": chosen by
#: ``benchmarks/vocabulary_threshold.py`` on held-out paraphrases against absent actions, a step below
#: the best balanced accuracy to leave room for phrasings unlike the held-out set (docs/model.md)
FAR = 0.70

"""The ``ems`` command line's arguments (:func:`build_parser`); what each command does is in its module."""
from __future__ import annotations

import argparse

from ..config import VIEWS
from ..data.body_frame import UNITS

#: --checkpoint takes a folder or the name of a shipped model (ems.shipped.checkpoint_folder)
CHECKPOINT_HELP = ("checkpoint folder, or a shipped model by name (ems-small, ems-base, ems-small-hdm05); "
                   "default: $EMS_CHECKPOINT or ems-small")


def add_data_dir(p: argparse.ArgumentParser) -> None:
    p.add_argument("--data-dir", action="append", help="folder holding the Bandai-Namco datasets, HDM05 clips, or "
                   "BVH or ASF/AMC files of any humanoid skeleton (default: $EMS_DATA_DIR); give it again for "
                   "several folders at once")
    p.add_argument("--labels", help="labels file of a BVH folder (default: its labels.csv or labels.json)")
    p.add_argument("--joint-map", help="JSON map of SMPL joint -> file joint for a skeleton ems cannot read alone")
    p.add_argument("--cache-dir", help="where prepared clips are cached (default: $EMS_CACHE_DIR or ~/.cache/ems)")


def add_target(p: argparse.ArgumentParser, suffixes: str) -> None:
    p.add_argument("name", nargs="?", help="clip name, e.g. dataset-2_wave-left-hand_normal_001")
    p.add_argument("--sequence", help="a multi-action sequence instead of a clip: SPLIT:INDEX, e.g. test:0 or long:0")
    p.add_argument("--seed", type=int, default=0, help="seed of the sequence set (default 0)")
    p.add_argument("--out", required=True, help=f"output file ({suffixes})")
    add_data_dir(p)


def add_view(p: argparse.ArgumentParser) -> None:
    p.add_argument("--view", choices=VIEWS, default="stick",
                   help="video of a stick figure (fast, the default) or a shaded body (mesh: needs the render extra)")


def add_rig(p: argparse.ArgumentParser) -> None:
    p.add_argument("--rig", metavar="RIG.bvh", help="write the .bvh or .glb on your character's skeleton (its BVH: "
                   "hierarchy, joint names, rest offsets, channels)")
    p.add_argument("--rig-map", metavar="MAP.json", help="JSON map of SMPL joint -> rig joint, for a rig ems cannot "
                   "read alone")
    p.add_argument("--rig-units", choices=list(UNITS), help="the rig's unit, for the .glb's scale "
                   "(default: read from its height; a child-sized rig in cm would read as inches)")


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="ems", description="Elaborative Motion Synthesis (text to 3D human motion).")
    sub = parser.add_subparsers(dest="command", required=True)
    data = sub.add_parser("data", help="inspect, preview and export the motion data")
    dsub = data.add_subparsers(dest="data_command", required=True)
    info = dsub.add_parser("info", help="counts per content / style / split, and durations")
    info.add_argument("--json", action="store_true", help="print the summary as JSON")
    add_data_dir(info)
    prep = dsub.add_parser("prepare", help="convert every clip to the model's representation (cached)")
    add_data_dir(prep)
    prev = dsub.add_parser("preview", help="render a clip or a sequence to a stick-figure video")
    add_target(prev, ".mp4 or .gif")
    prev.add_argument("--fps", type=float, default=30.0, help="video frame rate (default 30)")
    add_view(prev)
    prev.add_argument("--timeline", help="also write a timeline plot of the atomic actions (.png, .svg or .pdf)")
    exp = dsub.add_parser("export", help="export a clip or a sequence to .bvh or .npz")
    add_target(exp, ".bvh, .bvh.gz or .npz")
    exp.add_argument("--fps", type=float, default=30.0, help="frame rate of the file (default 30)")
    add_rig(exp)
    gen = sub.add_parser("generate", help="text to motion with a trained checkpoint")
    what = gen.add_mutually_exclusive_group(required=True)
    what.add_argument("--action", action="append", metavar="TEXT:SECONDS",
                      help="an atomic action and its duration; repeat in order (factorized EMS)")
    what.add_argument("--full", metavar="TEXT", help="a whole description decoded at once (needs --seconds)")
    what.add_argument("--json", metavar="FILE", help='a timeline {"texts": [...], "durations": [...]} and optionally '
                      '"tracks": [{"text", "start", "end", "parts"}, ...] and "constraints": [{"type": "waypoint", '
                      '"time", "x", "z"}, ...] (docs/constraints.md)')
    gen.add_argument("--while", dest="tracks", action="append", metavar="TEXT:START:END[:PARTS]",
                     help="an action layered over body parts from START to END seconds of the timeline, e.g. "
                          "'waves with the left hand:1:4:left_arm'; PARTS: left_arm, right_arm, both_arms, "
                          "upper_body, legs, joined by + (default: from the text); repeat for more")
    place = gen.add_argument_group("constraints", "where the body goes and how it ends (docs/constraints.md): x and z "
                                   "in metres on the floor, in the frame of the first frame (the body starts at x = z = "
                                   "0 facing +z, its left on +x), y up, times in seconds from the start")
    place.add_argument("--waypoint", dest="waypoints", action="append", metavar="T:X:Z[:FACING]",
                       help="the pelvis over (X, Z) at T seconds, optionally facing FACING degrees (0 = +z, 90 = +x, "
                            "the start's left); repeat for more")
    place.add_argument("--path", metavar="FILE", help="a dense path: JSON [[t, x, z], ...] or CSV lines t,x,z")
    place.add_argument("--key-pose", dest="key_poses", action="append", metavar="T:FILE#FRAME",
                       help="hold the pose of frame FRAME of a .bvh/.npz file at T seconds; repeat for more")
    place.add_argument("--reach", dest="reaches", action="append", metavar="T:JOINT:X:Y:Z",
                       help="a wrist or ankle (left_wrist, right_wrist, left_ankle, right_ankle) at (X, Y, Z) at T "
                            "seconds; repeat for more")
    place.add_argument("--loop", action="store_true", help="end in the pose and velocity of the start, to repeat "
                                                          "without a seam")
    gen.add_argument("--seconds", type=float, help="duration of --full")
    gen.add_argument("--edit", metavar="PREV.npz", help="regenerate one action of this motion (with --index and one --action)")
    gen.add_argument("--index", type=int, help="which action --edit replaces (0-based)")
    gen.add_argument("--checkpoint", help=CHECKPOINT_HELP)
    gen.add_argument("--seed", type=int, default=0, help="random seed (default 0)")
    gen.add_argument("--deterministic", action="store_true", help="decode z = mu instead of sampling")
    gen.add_argument("--no-plant-feet", dest="plant_feet", action="store_false",
                     help="keep the decoder's raw output (no foot contact cleanup, see ems.contact)")
    gen.add_argument("--fps", type=float, default=30.0, help="frame rate of .bvh/.mp4/.gif output (default 30)")
    add_view(gen)
    gen.add_argument("--out", required=True, help="output: .npz, .bvh, .bvh.gz, .glb (animated 3D body), .mp4 or .gif")
    add_rig(gen)
    from ..config import add_arguments

    tr = sub.add_parser("train", help="train EMS (see ems.train)")
    add_arguments(tr)
    pr = sub.add_parser("train-prior", help="pretrain the transition prior of the natural loss")
    pr.add_argument("--config", default="small")
    add_data_dir(pr)
    pr.add_argument("--out", required=True, help="folder for prior.safetensors + prior.json")
    rc = sub.add_parser("train-recognizer", help="train the action recogniser behind FID and Acc (ems evaluate)")
    add_data_dir(rc)
    rc.add_argument("--out", required=True, help="folder for recognizer.safetensors + recognizer.json")
    rc.add_argument("--steps", type=int, default=1500, help="training steps (default 1500)")
    rc.add_argument("--seed", type=int, default=0)
    ev = sub.add_parser("evaluate", help="APE/AVE, FID, Acc, diversity, transition jerk of a checkpoint")
    ev.add_argument("--checkpoint", help=CHECKPOINT_HELP)
    add_data_dir(ev)
    ev.add_argument("--split", default="test", choices=("test", "long", "all", "val"),
                    help="test sequences, long (> 20 s) ones, or sequences of all clips of the data dir")
    ev.add_argument("--sequences", type=int, default=50, help="how many sequences (default 50; long: a fifth)")
    ev.add_argument("--seed", type=int, default=0, help="seed of the sampled motions (diversity)")
    ev.add_argument("--recognizer", help="recogniser folder (default: the shipped checkpoints_stub/recognizer)")
    ev.add_argument("--json", metavar="FILE", help="write every number here (.json)")
    from ..demo.app import add_arguments as add_demo_arguments

    voc = sub.add_parser("vocab", help="what the shipped model knows: its actions, phrasings and styles")
    voc.add_argument("texts", nargs="*", metavar="TEXT", help="atomic texts to place: the trained actions closest to each")
    voc.add_argument("--checkpoint", help=CHECKPOINT_HELP)
    demo = sub.add_parser("demo", help="the browser demo: compose atomic actions, compare with the full description")
    add_demo_arguments(demo)
    return parser

"""The ``ems`` command line.

    ems data info     [--data-dir DIR] [--json]
    ems data prepare  [--data-dir DIR]
    ems data preview  NAME | --sequence test:0  --out FILE.mp4|.gif [--timeline FILE.png] [--data-dir DIR]
    ems data export   NAME | --sequence test:0  --out FILE.bvh|.npz [--data-dir DIR]
    ems generate      --action "walks forward:3" --action "waves with the left hand:2" ... --out FILE
    ems generate      --full "a person walks forward, then ..." --seconds 11 --out FILE
    ems generate      --json timeline.json --seed 3 --out FILE.mp4
    ems generate      --action "walks forward:4" --while "waves with the left hand:0.5:3.5:left_arm" --out FILE
    ems generate      --edit prev.npz --index 2 --action "turns left:2" --out FILE
    ems train         --config small --data-dir DIR --out runs/small   |   ems train --resume runs/small
    ems train-prior   --config small --data-dir DIR --out runs/prior
    ems vocab         [TEXT ...]   (what the model knows; with texts: the trained actions closest to each)
    ems demo          [--host 127.0.0.1] [--port 7860] [--share] [--checkpoint DIR | ems-small-hdm05]

The data folder comes from ``--data-dir`` or ``EMS_DATA_DIR``. Errors a user can fix print one
line saying what was wrong and what to do, and exit with status 2.
"""
from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

from .errors import EmsError
from .limits import is_number
from .shipped import checkpoint_folder, default_recognizer


#: --checkpoint takes a folder or the name of a shipped model (ems.shipped.checkpoint_folder)
CHECKPOINT_HELP = ("checkpoint folder, or a shipped model by name (ems-small, ems-base, ems-small-hdm05); "
                   "default: $EMS_CHECKPOINT or ems-small")

def _add_data_dir(p: argparse.ArgumentParser) -> None:
    p.add_argument("--data-dir", action="append", help="folder holding the Bandai-Namco datasets, HDM05 clips, or "
                   "BVH or ASF/AMC files of any humanoid skeleton (default: $EMS_DATA_DIR); give it again for "
                   "several folders at once")
    p.add_argument("--labels", help="labels file of a BVH folder (default: its labels.csv or labels.json)")
    p.add_argument("--joint-map", help="JSON map of SMPL joint -> file joint for a skeleton ems cannot read alone")
    p.add_argument("--cache-dir", help="where prepared clips are cached (default: $EMS_CACHE_DIR or ~/.cache/ems)")


def _add_target(p: argparse.ArgumentParser, suffixes: str) -> None:
    p.add_argument("name", nargs="?", help="clip name, e.g. dataset-2_wave-left-hand_normal_001")
    p.add_argument("--sequence", help="a multi-action sequence instead of a clip: SPLIT:INDEX, e.g. test:0 or long:0")
    p.add_argument("--seed", type=int, default=0, help="seed of the sequence set (default 0)")
    p.add_argument("--out", required=True, help=f"output file ({suffixes})")
    _add_data_dir(p)


def _add_view(p: argparse.ArgumentParser) -> None:
    p.add_argument("--view", choices=["stick", "mesh"], default="stick",
                   help="video of a stick figure (fast, the default) or a shaded body (mesh: needs the render extra)")


def _add_rig(p: argparse.ArgumentParser) -> None:
    p.add_argument("--rig", metavar="RIG.bvh", help="write the .bvh or .glb on your character's skeleton (its BVH: "
                   "hierarchy, joint names, rest offsets, channels)")
    p.add_argument("--rig-map", metavar="MAP.json", help="JSON map of SMPL joint -> rig joint, for a rig ems cannot "
                   "read alone")
    p.add_argument("--rig-units", choices=["m", "cm", "mm", "inch"], help="the rig's unit, for the .glb's scale "
                   "(default: read from its height; a child-sized rig in cm would read as inches)")


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="ems", description="Elaborative Motion Synthesis (text to 3D human motion).")
    sub = parser.add_subparsers(dest="command", required=True)
    data = sub.add_parser("data", help="inspect, preview and export the motion data")
    dsub = data.add_subparsers(dest="data_command", required=True)
    info = dsub.add_parser("info", help="counts per content / style / split, and durations")
    info.add_argument("--json", action="store_true", help="print the summary as JSON")
    _add_data_dir(info)
    prep = dsub.add_parser("prepare", help="convert every clip to the model's representation (cached)")
    _add_data_dir(prep)
    prev = dsub.add_parser("preview", help="render a clip or a sequence to a stick-figure video")
    _add_target(prev, ".mp4 or .gif")
    prev.add_argument("--fps", type=float, default=30.0, help="video frame rate (default 30)")
    _add_view(prev)
    prev.add_argument("--timeline", help="also write a timeline plot of the atomic actions (.png, .svg or .pdf)")
    exp = dsub.add_parser("export", help="export a clip or a sequence to .bvh or .npz")
    _add_target(exp, ".bvh, .bvh.gz or .npz")
    exp.add_argument("--fps", type=float, default=30.0, help="frame rate of the file (default 30)")
    _add_rig(exp)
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
    _add_view(gen)
    gen.add_argument("--out", required=True, help="output: .npz, .bvh, .bvh.gz, .glb (animated 3D body), .mp4 or .gif")
    _add_rig(gen)
    from .config import add_arguments

    tr = sub.add_parser("train", help="train EMS (see ems.train)")
    add_arguments(tr)
    pr = sub.add_parser("train-prior", help="pretrain the transition prior of the natural loss")
    pr.add_argument("--config", default="small")
    _add_data_dir(pr)
    pr.add_argument("--out", required=True, help="folder for prior.safetensors + prior.json")
    rc = sub.add_parser("train-recognizer", help="train the action recogniser behind FID and Acc (ems evaluate)")
    _add_data_dir(rc)
    rc.add_argument("--out", required=True, help="folder for recognizer.safetensors + recognizer.json")
    rc.add_argument("--steps", type=int, default=1500, help="training steps (default 1500)")
    rc.add_argument("--seed", type=int, default=0)
    ev = sub.add_parser("evaluate", help="APE/AVE, FID, Acc, diversity, transition jerk of a checkpoint")
    ev.add_argument("--checkpoint", help=CHECKPOINT_HELP)
    _add_data_dir(ev)
    ev.add_argument("--split", default="test", choices=("test", "long", "all", "val"),
                    help="test sequences, long (> 20 s) ones, or sequences of all clips of the data dir")
    ev.add_argument("--sequences", type=int, default=50, help="how many sequences (default 50; long: a fifth)")
    ev.add_argument("--seed", type=int, default=0, help="seed of the sampled motions (diversity)")
    ev.add_argument("--recognizer", help="recogniser folder (default: the shipped checkpoints_stub/recognizer)")
    ev.add_argument("--json", metavar="FILE", help="write every number here (.json)")
    from .demo.app import add_arguments as add_demo_arguments

    voc = sub.add_parser("vocab", help="what the shipped model knows: its actions, phrasings and styles")
    voc.add_argument("texts", nargs="*", metavar="TEXT", help="atomic texts to place: the trained actions closest to each")
    voc.add_argument("--checkpoint", help=CHECKPOINT_HELP)
    demo = sub.add_parser("demo", help="the browser demo: compose atomic actions, compare with the full description")
    add_demo_arguments(demo)
    return parser


def _load_model(path):
    from .checkpoint import load_model

    return load_model(path)


def parse_action(item: str) -> tuple[str, float]:
    text, sep, seconds = str(item).rpartition(":")
    if not sep or not text.strip():
        raise EmsError(f"--action needs TEXT:SECONDS, e.g. 'walks forward:3', got '{item}'")
    try:
        return text.strip(), float(seconds)
    except ValueError:
        raise EmsError(f"--action '{item}': '{seconds}' is not a number of seconds") from None


def parse_track(item: str):
    """``TEXT:START:END[:PARTS]`` -> a track tuple (checked later by :func:`ems.tracks.check_tracks`)."""
    from .tracks import PARTS

    fields = str(item).rsplit(":", 3)
    parts = None
    if len(fields) == 4 and not is_number(fields[3]):
        parts = fields.pop()
    elif len(fields) == 4:  # a ':' inside the text: put it back
        fields = [fields[0] + ":" + fields[1], fields[2], fields[3]]
    if len(fields) != 3 or not fields[0].strip() or not all(is_number(f) for f in fields[1:]):
        raise EmsError(f"--while needs TEXT:START:END[:PARTS], e.g. 'waves with the left hand:1:4:left_arm' "
                       f"(PARTS: {', '.join(PARTS)}), got '{item}'")
    return fields[0].strip(), float(fields[1]), float(fields[2]), parts


def cmd_generate(args) -> int:
    from .export import MOTION_SUFFIXES, load_motion, save
    from .io import check_output_path

    out = check_output_path(args.out, MOTION_SUFFIXES + (".glb", ".mp4", ".gif"))
    if not (0 < args.fps <= 240):
        raise EmsError(f"--fps must be between 0 and 240, got {args.fps:g}")
    if args.full is not None and args.seconds is None:
        raise EmsError("--full needs --seconds, the duration of the whole motion")
    if args.edit and (args.index is None or not args.action or len(args.action) != 1):
        raise EmsError("--edit needs --index I and exactly one --action TEXT:SECONDS")
    actions = [parse_action(a) for a in args.action] if args.action else None
    tracks = [parse_track(t) for t in args.tracks or []]
    from .constraints import check_constraints
    from .constraints.arguments import from_arguments

    constraints = from_arguments(args)
    if args.json:
        from .constraints.arguments import read_constraint
        from .timeline import read_timeline

        timeline = read_timeline(args.json)
        actions, tracks = timeline.actions, timeline.tracks + tracks
        constraints = [read_constraint(c, f"{args.json}: constraint {k}", Path(args.json).parent)
                       for k, c in enumerate(timeline.constraints, 1)] + constraints
    if tracks and (args.full is not None or args.edit):
        raise EmsError("--while layers actions over a factorized timeline (--action or --json), not over "
                       f"{'--full' if args.full is not None else '--edit'}")
    if constraints and args.edit:
        raise EmsError("constraints apply to a whole timeline (--action, --json or --full), not to --edit of one action")
    if actions:
        from .limits import check_actions
        from .tracks import check_tracks

        actions = check_actions(actions)  # every text and duration, before the model is loaded
        tracks = check_tracks(tracks, sum(s for _, s in actions))
        constraints = check_constraints(constraints, sum(s for _, s in actions))
    elif args.full is not None and constraints:
        from .limits import MAX_FULL_SECONDS, MIN_ACTION_SECONDS, check_seconds

        constraints = check_constraints(constraints, check_seconds(args.seconds, "--seconds", MIN_ACTION_SECONDS,
                                                                   MAX_FULL_SECONDS))
    rig = _read_rig(args, out)  # a bad rig fails before the model is loaded
    _check_view(args, out)
    previous = load_motion(args.edit) if args.edit else None
    model = _load_model(args.checkpoint)
    if actions:
        from .text.vocab import describe_far

        for text, matches in model.vocabulary.far_texts([text for text, _ in actions] + [t.text for t in tracks]):
            print(f"ems: warning: {describe_far(text, matches)}", file=sys.stderr)
    t = time.perf_counter()
    if previous is not None:
        (text, seconds), = actions
        motion = model.regenerate(previous, args.index, text=text, seconds=seconds, seed=args.seed,
                                  deterministic=args.deterministic, plant_feet=args.plant_feet)
        caption = f"edited action {args.index}: {text}"
    elif args.full is not None:
        motion = model.generate_full(args.full, args.seconds, seed=args.seed, deterministic=args.deterministic,
                                     plant_feet=args.plant_feet, constraints=constraints)
        caption = "full description"
    else:
        motion = model.generate(actions, seed=args.seed, deterministic=args.deterministic, plant_feet=args.plant_feet,
                                tracks=tracks, constraints=constraints)
        caption = f"EMS, {len(actions)} actions" + (f", {len(tracks)} layered" if tracks else "")
    seconds = time.perf_counter() - t
    report = (motion.generation or {}).get("constraints")
    if report:
        for line in report["warnings"]:
            print(f"ems: warning: {line}", file=sys.stderr)
        from .constraints import describe_report

        print(f"constraints: {describe_report(report)}")
    save(motion, out, args.fps, caption, rig=rig, rig_map=args.rig_map, rig_units=args.rig_units, view=args.view)
    on = f", on {args.rig}" if rig is not None else ""
    layered = f", {len(motion.tracks)} layered" if motion.tracks else ""
    print(f"wrote {out} ({motion.duration:.1f} s, {len(motion.segments)} actions{layered}{on}, "
          f"generated in {seconds:.2f} s)")
    return 0


def _check_view(args, out) -> None:
    """``--view mesh`` only for a video, and only where it can render (said before any work)."""
    if args.view == "stick":
        return
    if not str(out).lower().endswith((".mp4", ".gif")):
        raise EmsError(f"--view {args.view} makes a video; --out is {out} (use .mp4 or .gif)")
    from .views.mesh import unavailable

    reason = unavailable()
    if reason:
        raise EmsError(f"--view mesh cannot render here: {reason}")


def _read_rig(args, out):
    """The rig of ``--rig`` (checked: a BVH whose joints ems can read, with ``--rig-map``), or None."""
    if args.rig is None:
        if args.rig_map or args.rig_units:
            raise EmsError(f"{'--rig-map' if args.rig_map else '--rig-units'} needs --rig, the BVH of your character")
        return None
    from .export import BVH_SUFFIXES

    if not str(out).lower().endswith((*BVH_SUFFIXES, ".glb")):
        raise EmsError(f"--rig writes .bvh, .bvh.gz or .glb; --out is {out}")
    from .data.humanoid import map_skeleton, read_joint_map
    from .rig import read_rig

    rig, source = read_rig(args.rig)
    map_skeleton(rig, read_joint_map(args.rig_map) if args.rig_map else None, source)
    return rig


def cmd_train(args) -> int:
    from .config import config_from_args

    if not args.resume:
        config_from_args(args)  # a bad --config or --set fails here, before torch is imported
    from .train import run

    run(args)
    return 0


def cmd_train_prior(args) -> int:
    from .config import preset

    cfg = preset(args.config)
    ds = _dataset(args)
    from .prior_training import train_prior

    prepared = ds.prepared(fps=cfg.fps, progress=True)
    names = ds.names(split="train")
    train_prior(cfg, prepared, prepared.fit_transform(names), names, Path(args.out))
    print(f"wrote {args.out}/prior.safetensors")
    return 0


def cmd_train_recognizer(args) -> int:
    if args.steps < 1:
        raise EmsError(f"--steps must be at least 1, got {args.steps}")
    ds = _dataset(args)
    from .recognition import train_recognizer

    prepared = ds.prepared(progress=True)
    r = train_recognizer(ds, prepared, steps=args.steps, seed=args.seed, out=Path(args.out))
    if r.meta["test_top1"] is None:
        print(f"wrote {args.out} ({r.meta['train_seconds']} s); the data has no test clips, so its accuracy "
              "is not measured (a capture folder needs 8 clips, or a split column, for a test split)")
    else:
        print(f"wrote {args.out}: accuracy on real test clips top-1 {r.meta['test_top1']:.3f}, "
              f"top-5 {r.meta['test_top5']:.3f} ({r.meta['train_seconds']} s)")
    return 0


def cmd_evaluate(args) -> int:
    import hashlib

    from .io import atomic_write_bytes, check_output_path

    out = check_output_path(args.json, (".json",)) if args.json else None
    if args.sequences < 2:
        raise EmsError(f"--sequences must be at least 2, got {args.sequences}")
    from .data.sources import data_dirs
    from .evaluate import evaluate_sequences
    from .recognition import ActionRecognizer

    ckpt = checkpoint_folder(args.checkpoint)
    model = _load_model(ckpt)
    recognizer = ActionRecognizer.load(args.recognizer or default_recognizer())
    ds = _dataset(args)
    prepared = ds.prepared(fps=model.transform.fps, progress=True)
    count = max(2, args.sequences // 5) if args.split == "long" else args.sequences
    t = time.perf_counter()
    result = evaluate_sequences(model, ds, prepared, recognizer, args.split, count, args.seed)
    result = {"checkpoint": str(ckpt), "checkpoint_sha256": hashlib.sha256((ckpt / "model.safetensors").read_bytes()).hexdigest(),
              "data_dir": data_dirs(ds), "split": args.split,
              "recognizer_test_top1": recognizer.meta.get("test_top1"), **result,
              "seconds": round(time.perf_counter() - t, 1)}
    text = json.dumps(result, indent=2)
    if out:
        atomic_write_bytes(out, text.encode())
        print(f"wrote {out}")
    print(text)
    return 0


def _dataset(args):
    """The data of ``--data-dir`` (one or several folders); a mix is drawn by the shares of the
    ``small`` preset, the shares the shipped models were trained with."""
    from .config import preset
    from .data.sources import open_motion_data

    return open_motion_data(args.data_dir, cache_dir=args.cache_dir, labels=getattr(args, "labels", None),
                            joint_map=getattr(args, "joint_map", None), shares=preset("small").data_shares)


def _target_motion(args):
    """The clip (at 30 fps, from its BVH) or the sequence (built at the model rate) asked for."""
    if bool(args.name) == bool(args.sequence):
        raise EmsError("give either a clip NAME or --sequence SPLIT:INDEX (not both, not neither)")
    if not (0 < args.fps <= 240):
        raise EmsError(f"--fps must be between 0 and 240, got {args.fps:g}")
    if args.seed < 0:
        raise EmsError(f"--seed must be 0 or more, got {args.seed}")
    ds = _dataset(args)
    if args.name:
        ds.info(args.name)  # a clear error for an unknown name
        m = ds.motion(args.name)
        text = ds.describe(args.name)
        return m.with_segments([(text, 0.0, m.duration)]), f"{args.name}: {text}"
    from .data.sequences import SequenceBuilder, parse_sequence_id

    kind, index = parse_sequence_id(args.sequence)
    seq = SequenceBuilder(ds, ds.prepared(progress=True), kind, seed=args.seed).build(index)
    return seq.motion, f"{seq.spec.name} ({len(seq.texts)} actions, {seq.motion.duration:.1f} s)"


def cmd_info(args) -> int:
    s = _dataset(args).summary()
    if args.json:
        print(json.dumps(s, indent=2))
        return 0
    if "sources" not in s:
        return _print_summary(s)
    print(f"{s['clips']} clips, {s['hours']:.2f} h, in {len(s['sources'])} data folders, drawn in training by "
          "shares " + ", ".join(f"{k} {v:.0%}" for k, v in s["shares"].items()))
    for key, part in s["sources"].items():
        print(f"\n== {key}")
        _print_summary(part)
    return 0


def _print_summary(s: dict) -> int:
    """What ``ems data info`` prints of one data source's summary."""
    print(f"{s['clips']} clips, {s['hours']:.2f} h, in {s['data_dir']}")
    for folder, found in s["skeletons"].items():
        for k in found:
            where = folder if folder.lower().endswith(".asf") else folder + "/"  # an actor's skeleton, or a folder
            print(f"  {where}: {k['files']} file{'s' if k['files'] != 1 else ''}, {k['convention']} skeleton, {k['up']} up, {k['units']}, "
                  f"{k['fps']:g} fps")
    if "labels" in s:
        print(f"labels: {s['labels']}")
        if s["unlabelled_files"]:
            print(f"  {len(s['unlabelled_files'])} files have no label and are left out: "
                  + ", ".join(s["unlabelled_files"][:5]) + (" ..." if len(s["unlabelled_files"]) > 5 else ""))
    print(f"clip length: min {s['clip_seconds']['min']} s, mean {s['clip_seconds']['mean']} s, "
          f"max {s['clip_seconds']['max']} s")
    print("splits:  " + ", ".join(f"{k} {v} ({s['split_seconds'][k] / 60:.0f} min)" for k, v in s["splits"].items()))
    for key in ("contents", "styles"):
        if key == "styles" and "labels" in s and len(s[key]) <= 1:
            continue  # a capture folder's labels name no styles
        print(f"{key}:{'clips':>43s}  minutes")
        for k, v in s[key].items():
            print(f"  {k:40s} {v:5d}  {s[key[:-1] + '_seconds'][k] / 60:7.1f}")
    for problem in s["unreadable"]:
        print(f"skipped an unreadable clip: {problem}")
    for key, what in (("skipped_classes", "classes ems has no label for, skipped"),
                      ("unnamed_files", "files whose names are not of the dataset, skipped"),
                      ("short_spans", "captioned spans under 1 s, left out"),
                      ("not_in_split_files", "clips in no split file, left out")):
        if s.get(key):
            items = s[key] if isinstance(s[key], list) else [f"{k} ({v})" for k, v in s[key].items()]
            print(f"{what}: {len(items)}: " + ", ".join(map(str, items[:5])) + (" ..." if len(items) > 5 else ""))
    print(s["license"])
    return 0


def cmd_prepare(args) -> int:
    ds = _dataset(args)
    t = time.perf_counter()
    p = ds.prepared(progress=True)
    print(f"{len(p)} clips, {len(p.features)} frames at {p.fps:g} fps ready in {time.perf_counter() - t:.1f} s")
    return 0


def cmd_preview(args) -> int:
    from .io import check_output_path

    out = check_output_path(args.out, (".mp4", ".gif"))  # before any work: a typo costs nothing
    if args.timeline:
        check_output_path(args.timeline, (".png", ".svg", ".pdf"))
    _check_view(args, out)
    motion, caption = _target_motion(args)
    t = time.perf_counter()
    from .export import save

    save(motion, out, args.fps, caption, view=args.view)
    print(f"wrote {out} ({motion.duration:.1f} s of motion, {time.perf_counter() - t:.1f} s to render)")
    if args.timeline:
        from .views import plot_timeline

        plot_timeline(motion.segments, args.timeline, total=motion.duration, title=caption)
        print(f"wrote {args.timeline}")
    return 0


def cmd_export(args) -> int:
    from .export import MOTION_SUFFIXES, save
    from .io import check_output_path

    out = check_output_path(args.out, MOTION_SUFFIXES)
    rig = _read_rig(args, out)
    motion, _ = _target_motion(args)
    motion = motion.resample(args.fps)
    save(motion, out, args.fps, rig=rig, rig_map=args.rig_map, rig_units=args.rig_units)
    print(f"wrote {out} ({motion.num_frames} frames at {motion.fps:g} fps)")
    return 0


def cmd_vocab(args) -> int:
    from .limits import check_text
    from .text.vocab import FAR, far_reason, is_far, vocabulary_lines

    texts = [check_text(t, f"text {k}") for k, t in enumerate(args.texts, 1)]
    if not texts:  # the checkpoint's config.json says what it knows: no model to load
        from .shipped import checkpoint_meta
        from .text.vocab import not_performed, trained_actions

        meta = checkpoint_meta(checkpoint_folder(args.checkpoint))
        print("\n".join(vocabulary_lines(trained_actions(meta), not_performed(meta))))
        return 0
    model = _load_model(args.checkpoint)
    for text in texts:
        matches = model.vocabulary.nearest(text)
        reason = far_reason(text, matches)  # None for a text far by similarity alone
        verdict = ("known" if not is_far(matches) and not reason else f"FAR: it {reason}" if reason
                   else "FAR from every trained action")
        print(f"{text}: {verdict} (similarity {matches[0].similarity:.2f}" + (")" if reason else f"; below {FAR:.2f} is far)"))
        for m in matches:
            print(f"  {m.similarity:.2f}  {m.label:22s} e.g. '{m.example}'")
    return 0


def cmd_demo(args) -> int:
    from .demo.app import serve

    serve(args)
    return 0


COMMANDS = {("data", "info"): cmd_info, ("data", "prepare"): cmd_prepare,
            ("data", "preview"): cmd_preview, ("data", "export"): cmd_export,
            ("generate", None): cmd_generate, ("train", None): cmd_train, ("train-prior", None): cmd_train_prior,
            ("train-recognizer", None): cmd_train_recognizer, ("evaluate", None): cmd_evaluate,
            ("vocab", None): cmd_vocab, ("demo", None): cmd_demo}


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    command = COMMANDS[(args.command, getattr(args, f"{args.command}_command", None))]
    try:
        return command(args)
    except EmsError as e:
        print(f"ems: error: {e}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("ems: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())

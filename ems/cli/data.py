"""``ems data``: ``info``, ``prepare``, ``preview`` and ``export`` of a clip or a sequence."""
from __future__ import annotations

import json
import time

from ..errors import EmsError
from ..limits import check_seed
from .common import dataset, rig_of


def target_motion(args):
    """The clip (at 30 fps, from its BVH) or the sequence (built at the model rate) asked for."""
    if bool(args.name) == bool(args.sequence):
        raise EmsError("give either a clip NAME or --sequence SPLIT:INDEX (not both, not neither)")
    if not (0 < args.fps <= 240):
        raise EmsError(f"--fps must be between 0 and 240, got {args.fps:g}")
    check_seed(args.seed, "--seed")
    ds = dataset(args)
    if args.name:
        ds.info(args.name)  # a clear error for an unknown name
        m = ds.motion(args.name)
        text = ds.describe(args.name)
        return m.with_segments([(text, 0.0, m.duration)]), f"{args.name}: {text}"
    from ..data.sequences import SequenceBuilder, parse_sequence_id

    kind, index = parse_sequence_id(args.sequence)
    seq = SequenceBuilder(ds, ds.prepared(progress=True), kind, seed=args.seed).build(index)
    return seq.motion, f"{seq.spec.name} ({len(seq.texts)} actions, {seq.motion.duration:.1f} s)"


def cmd_info(args) -> int:
    s = dataset(args).summary()
    if args.json:
        print(json.dumps(s, indent=2))
        return 0
    if "sources" not in s:
        return print_summary(s)
    print(f"{s['clips']} clips, {s['hours']:.2f} h, in {len(s['sources'])} data folders, drawn in training by "
          "shares " + ", ".join(f"{k} {v:.0%}" for k, v in s["shares"].items()))
    for key, part in s["sources"].items():
        print(f"\n== {key}")
        print_summary(part)
    return 0


def print_summary(s: dict) -> int:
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
    ds = dataset(args)
    t = time.perf_counter()
    p = ds.prepared(progress=True)
    print(f"{len(p)} clips, {len(p.features)} frames at {p.fps:g} fps ready in {time.perf_counter() - t:.1f} s")
    return 0


def cmd_preview(args) -> int:
    from ..io import check_output_path

    out = check_output_path(args.out, (".mp4", ".gif"))  # before any work: a typo costs nothing
    if args.timeline:
        check_output_path(args.timeline, (".png", ".svg", ".pdf"))
    if args.view != "stick":  # a shaded view: only for a video, and only where it renders (said now)
        from ..views import check_view

        check_view(args.view, out)
    motion, caption = target_motion(args)
    t = time.perf_counter()
    from ..export import save

    save(motion, out, args.fps, caption, view=args.view)
    print(f"wrote {out} ({motion.duration:.1f} s of motion, {time.perf_counter() - t:.1f} s to render)")
    if args.timeline:
        from ..views import plot_timeline

        plot_timeline(motion.segments, args.timeline, total=motion.duration, title=caption)
        print(f"wrote {args.timeline}")
    return 0


def cmd_export(args) -> int:
    from ..export import MOTION_SUFFIXES, save
    from ..io import check_output_path

    out = check_output_path(args.out, MOTION_SUFFIXES)
    rig = rig_of(args, out)
    motion, _ = target_motion(args)
    motion = motion.resample(args.fps)
    save(motion, out, args.fps, rig=rig, rig_map=args.rig_map, rig_units=args.rig_units)
    print(f"wrote {out} ({motion.num_frames} frames at {motion.fps:g} fps)")
    return 0

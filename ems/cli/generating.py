"""``ems generate``: a timeline (``--action``, ``--json``, ``--while``, constraints), a full
description (``--full``) or the edit of one action (``--edit``) to a file."""
from __future__ import annotations

import sys
import time
from pathlib import Path

from ..errors import EmsError
from .common import load_model, rig_of


def cmd_generate(args) -> int:
    from ..export import MOTION_SUFFIXES, load_motion, save
    from ..io import check_output_path
    from ..limits import check_seed
    from ..timeline import parse_action, parse_track

    out = check_output_path(args.out, MOTION_SUFFIXES + (".glb", ".mp4", ".gif"))
    if not (0 < args.fps <= 240):
        raise EmsError(f"--fps must be between 0 and 240, got {args.fps:g}")
    check_seed(args.seed, "--seed")
    if args.full is not None and args.seconds is None:
        raise EmsError("--full needs --seconds, the duration of the whole motion")
    if args.edit and (args.index is None or not args.action or len(args.action) != 1):
        raise EmsError("--edit needs --index I and exactly one --action TEXT:SECONDS")
    actions = [parse_action(a) for a in args.action] if args.action else None
    tracks = [parse_track(t) for t in args.tracks or []]
    from ..constraints import check_constraints
    from ..constraints.arguments import from_arguments

    constraints = from_arguments(args)
    if args.json:
        from ..constraints.arguments import read_constraint
        from ..timeline import read_timeline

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
        from ..limits import check_actions
        from ..tracks import check_tracks

        actions = check_actions(actions)  # every text and duration, before the model is loaded
        tracks = check_tracks(tracks, sum(s for _, s in actions))
        constraints = check_constraints(constraints, sum(s for _, s in actions))
    elif args.full is not None and constraints:
        from ..limits import MAX_FULL_SECONDS, MIN_ACTION_SECONDS, check_seconds

        constraints = check_constraints(constraints, check_seconds(args.seconds, "--seconds", MIN_ACTION_SECONDS,
                                                                   MAX_FULL_SECONDS))
    rig = rig_of(args, out)  # a bad rig fails before the model is loaded
    if args.view != "stick":  # a shaded view: only for a video, and only where it renders (said now)
        from ..views import check_view

        check_view(args.view, out)
    previous = load_motion(args.edit) if args.edit else None
    model = load_model(args.checkpoint)
    if actions:
        from ..text.vocab import describe_far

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
        from ..constraints import describe_report

        print(f"constraints: {describe_report(report)}")
    from ..views.video import frame_workers  # a one-off command: the cores draw the video's frames

    save(motion, out, args.fps, caption, rig=rig, rig_map=args.rig_map, rig_units=args.rig_units, view=args.view,
         workers=frame_workers(round(motion.duration * args.fps)))
    on = f", on {args.rig}" if rig is not None else ""
    layered = f", {len(motion.tracks)} layered" if motion.tracks else ""
    print(f"wrote {out} ({motion.duration:.1f} s, {len(motion.segments)} actions{layered}{on}, "
          f"generated in {seconds:.2f} s)")
    return 0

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

The parser is :mod:`ems.cli.parser`; each group of commands has its module: ``generate``
(:mod:`ems.cli.generating`), the data commands (:mod:`ems.cli.data`), training and evaluation
(:mod:`ems.cli.training`), ``vocab`` and ``demo`` (:mod:`ems.cli.apps`).
"""
from __future__ import annotations

import sys

from ..errors import EmsError
from .apps import cmd_demo, cmd_vocab
from .data import cmd_export, cmd_info, cmd_prepare, cmd_preview
from .generating import cmd_generate
from .parser import build_parser
from .training import cmd_evaluate, cmd_train, cmd_train_prior, cmd_train_recognizer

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


__all__ = ["COMMANDS", "build_parser", "main"]

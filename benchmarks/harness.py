"""What every benchmark shares: its arguments, the thread count, the model and the data it measures,
and writing its results atomically beside the others.

    from harness import Benchmark

    bench = Benchmark(__doc__, "wave_rates.json", checkpoint="checkpoints_stub/ems-small", data="bandai-namco",
                      seeds=20)
    args = bench.parse(argv)            # --checkpoint, --data-dir, --threads, --seeds, --out, and its own
    model = bench.model(args)           # the checkpoint asked for (default: the shipped default model)
    ...
    bench.write(args, result)           # JSON, atomically, to --out (benchmarks/results/wave_rates.json)

The thread count defaults to 1 (timings and results that do not depend on the machine's other
jobs); ``--threads`` sets another. Benchmarks are run from the repository root or from anywhere:
the results folder and the data folder are found from this file.
"""
from __future__ import annotations

import argparse
import json
import os
from pathlib import Path

HERE = Path(__file__).resolve().parent
REPO = HERE.parent
RESULTS = HERE / "results"
#: the shared data folder of the workplace and CI (../shared/data), unless $EMS_DATA_DIR says otherwise
SHARED_DATA = REPO.parent / "shared" / "data"


def data_folder(name: str = "bandai-namco") -> Path:
    """A data folder: ``$EMS_DATA_DIR`` for Bandai-Namco when set, else ``../shared/data/NAME``."""
    if name == "bandai-namco" and os.environ.get("EMS_DATA_DIR"):
        return Path(os.environ["EMS_DATA_DIR"])
    return SHARED_DATA / name


class Benchmark:
    """One benchmark's command line (``doc``: its module text, whose first line is the description)
    and its results file (``result``: a name under ``benchmarks/results``; None: the script names
    it, ``--out`` defaults to None). ``checkpoint``: a ``--checkpoint`` argument, True for the shipped
    default model, a folder or name for another default, or ``"required"``."""

    def __init__(self, doc: str | None, result: str | None, *, checkpoint: bool | str = False,
                 data: str | None = None, seeds: int | None = None, threads: int = 1):
        self.parser = argparse.ArgumentParser(description=(doc or "").strip().split("\n")[0],
                                              formatter_class=argparse.RawDescriptionHelpFormatter)
        if checkpoint == "required":
            self.parser.add_argument("--checkpoint", required=True, help="a checkpoint folder or a shipped model's name")
        elif checkpoint:
            default = None if checkpoint is True else str(checkpoint)
            self.parser.add_argument("--checkpoint", default=default, help="a checkpoint folder or a shipped model's "
                                     f"name (default: {default or 'the shipped default model'})")
        if data:
            self.parser.add_argument("--data-dir", default=str(data_folder(data)),
                                     help=f"the data folder (default: {data_folder(data)})")
        if seeds is not None:
            self.parser.add_argument("--seeds", type=int, default=seeds, help=f"seeds per case (default {seeds})")
        self.parser.add_argument("--threads", type=int, default=threads,
                                 help=f"torch threads (default {threads})")
        self.parser.add_argument("--out", default=str(RESULTS / result) if result else None,
                                 help=f"results file (default: benchmarks/results/{result or 'named by the run'})")

    def add_argument(self, *args, **kw):
        return self.parser.add_argument(*args, **kw)

    def parse(self, argv=None) -> argparse.Namespace:
        """The arguments, and torch's thread count set from ``--threads`` (if torch is used at all)."""
        args = self.parser.parse_args(argv)
        if args.threads < 1:
            self.parser.error(f"--threads must be at least 1, got {args.threads}")
        import torch

        torch.set_num_threads(args.threads)
        return args

    @staticmethod
    def model(args):
        """The checkpoint of ``--checkpoint`` (a folder or a shipped name; default: the shipped default)."""
        from ems.checkpoint import load_model

        return load_model(getattr(args, "checkpoint", None))

    @staticmethod
    def write(args, result, text: str | None = None) -> Path:
        """``result`` as indented JSON (or ``text`` as it is) to ``--out``, atomically; returns the path."""
        from ems.io import atomic_write_bytes

        out = Path(args.out)
        out.parent.mkdir(parents=True, exist_ok=True)
        body = text if text is not None else json.dumps(result, indent=2) + "\n"
        atomic_write_bytes(out, body.encode())
        print(f"wrote {out}")
        return out

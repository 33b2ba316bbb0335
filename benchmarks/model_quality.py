"""Quality of a trained checkpoint on the test split: APE/AVE, controls, fidelity (the model card's numbers).

    python benchmarks/model_quality.py --checkpoint checkpoints_stub/ems-small --data-dir ../shared/data/bandai-namco

writes benchmarks/results/model_quality.json (and, with --card, the numbers into the model card).
"""
from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

import torch

from ems.data.bandai import BandaiNamco
from ems.data.sequences import SequenceBuilder
from ems.evaluate import control_checks, fidelity, sequence_errors
from ems.model.ems import EMS


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--checkpoint", required=True)
    ap.add_argument("--data-dir")
    ap.add_argument("--sequences", type=int, default=50)
    ap.add_argument("--seeds", type=int, default=20)
    ap.add_argument("--out", default=str(Path(__file__).parent / "results" / "model_quality.json"))
    args = ap.parse_args()
    torch.manual_seed(0)
    model = EMS.from_pretrained(args.checkpoint)
    ds = BandaiNamco(args.data_dir)
    prepared = ds.prepared(fps=model.transform.fps)
    prepared.transform = model.transform
    t = time.perf_counter()
    result = {"checkpoint": str(args.checkpoint), "seeds": args.seeds}
    result["test"] = sequence_errors(model, SequenceBuilder(ds, prepared, "test"), args.sequences)
    result["long"] = sequence_errors(model, SequenceBuilder(ds, prepared, "long"), max(5, args.sequences // 5))
    result["controls"] = control_checks(model, args.seeds)
    result["fidelity"] = fidelity(model, ds, prepared, args.seeds)  # as generated (feet planted, ems.contact)
    result["fidelity_raw"] = fidelity(model, ds, prepared, args.seeds, plant_feet=False)  # the decoder's own output
    result["seconds"] = round(time.perf_counter() - t, 1)
    Path(args.out).parent.mkdir(parents=True, exist_ok=True)
    Path(args.out).write_text(json.dumps(result, indent=2))
    print(json.dumps(result, indent=2))


if __name__ == "__main__":
    main()

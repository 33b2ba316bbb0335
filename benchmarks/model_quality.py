"""Quality of a trained checkpoint on the test split: APE/AVE, controls, fidelity (the model card's numbers).

    python benchmarks/model_quality.py --checkpoint checkpoints_stub/ems-small --data-dir ../shared/data/bandai-namco

writes benchmarks/results/model_quality.json and, beside it, fidelity.png (wrist and foot traces,
generated against real; with ``--out .../model_quality_NAME.json`` the picture is fidelity_NAME.png); ``--checkpoint-picture`` also puts the picture into the checkpoint folder
as fidelity.png, where the model card shows it (benchmarks/write_model_card.py). A quick smoke
run: ``--seeds 2 --sequences 2 --long-sequences 1 --out /tmp/q/model_quality.json``.
"""
from __future__ import annotations

import json
import shutil
import time
from pathlib import Path

import torch

from ems.data.bandai import BandaiNamco
from ems.data.sequences import SequenceBuilder
from ems.evaluate import (autoencoder_direction, autoencoder_fidelity, control_checks, fidelity, real_fidelity_clips,
                          sequence_errors)
from ems.motion import Motion
from ems.skeleton import joint
from ems.text.describe import describe
from ems.views.traces import TracePanel, plot_traces
from harness import Benchmark


def real_examples(dataset, prepared, content: str, count: int) -> list[Motion]:
    """``count`` real test clips of a label, the "normal" style first (the canonical text's style)."""
    normal = [n for n in dataset.names(split="test", content=content) if dataset.clips[n].style == "normal"]
    others = [n for n in dataset.names(split="test", content=content) if n not in normal]
    return [prepared.motion(n) for n in (normal + others)[:count]]


SECONDS = 5.0  # of every generated motion and real clip in the fidelity measures (the "5 s waves")
PICTURE_SEEDS, PICTURE_CLIPS = 3, 3  # generated and real motions in the picture


def fidelity_picture(model, dataset, prepared, path, name: str, seeds: int = PICTURE_SEEDS,
                     clips: int = PICTURE_CLIPS, seconds: float = SECONDS) -> Path:
    """The model card's picture: over ``seconds``, the waving left wrist's side-to-side position
    (body frame) for "a person waves with the left hand", and each foot's (toe's) height for
    "a person walks forward"; ``seeds`` generated motions (sampled z, as generated) against
    ``clips`` real test clips of the same labels."""
    frames = int(round(seconds * model.transform.fps))
    gen = lambda label: [model.generate([(describe(label), seconds)], seed=k) for k in range(seeds)]
    real = lambda label: [m.crop(0, frames) for m in real_examples(dataset, prepared, label, clips)]
    waves, real_waves = gen("wave-left-hand"), real("wave-left-hand")
    walks, real_walks = gen("walk"), real("walk")
    wrist, feet = joint("left_wrist"), {"left": joint("left_foot"), "right": joint("right_foot")}
    panels = [TracePanel('"waves with the left hand": left wrist, side to side', "body-frame x (m)",
                         [m.local_joints[:, wrist, 0] for m in waves], [m.local_joints[:, wrist, 0] for m in real_waves])]
    panels += [TracePanel(f'"walks forward": {side} foot (toe) height', "height (m)",
                          [m.joints[:, j, 1] for m in walks], [m.joints[:, j, 1] for m in real_walks])
               for side, j in feet.items()]
    return plot_traces(panels, path, model.transform.fps,
                       title=f"{name}: generated (seeds 0-{seeds - 1}, as generated) against real test clips")


def main() -> None:
    # torch's own thread count unless --threads (this benchmark never set one)
    bench = Benchmark(__doc__, "model_quality.json", checkpoint="required", data="bandai-namco", seeds=20,
                      threads=torch.get_num_threads())
    bench.add_argument("--sequences", type=int, default=50)
    bench.add_argument("--long-sequences", type=int, help="long sequences (default: max(5, sequences / 5))")
    bench.add_argument("--checkpoint-picture", action="store_true",
                       help="also write the picture into the checkpoint folder as fidelity.png (for the model card)")
    args = bench.parse()
    torch.manual_seed(0)
    model = bench.model(args)
    ds = BandaiNamco(args.data_dir)
    prepared = ds.prepared(fps=model.transform.fps)
    out = Path(args.out)
    out.parent.mkdir(parents=True, exist_ok=True)
    t = time.perf_counter()
    long = args.long_sequences or max(5, args.sequences // 5)
    result = {"checkpoint": str(args.checkpoint), "seeds": args.seeds}
    result["test"] = sequence_errors(model, SequenceBuilder(ds, prepared, "test"), args.sequences)
    result["long"] = sequence_errors(model, SequenceBuilder(ds, prepared, "long"), long)
    result["controls"] = control_checks(model, args.seeds)
    # as generated (feet planted, ems.contact) and the decoder's own output
    result["fidelity"] = fidelity(model, ds, prepared, args.seeds, seconds=SECONDS)
    result["fidelity_raw"] = fidelity(model, ds, prepared, args.seeds, plant_feet=False, seconds=SECONDS)
    result["fidelity_seconds"] = SECONDS
    result["fidelity_real_clips"] = {g: len(c) for g, c in real_fidelity_clips(ds, prepared, SECONDS).items()}
    result["autoencoder"] = autoencoder_fidelity(model, ds, prepared, SECONDS)  # M_enc -> M_dec at z = mu, raw
    result["autoencoder_direction"] = autoencoder_direction(model, ds, prepared, seconds=SECONDS)  # walks backward
    picture_path = out.with_name(out.stem.replace("model_quality", "fidelity", 1) + ".png")
    if picture_path == out.with_suffix(".png"):  # an --out not named model_quality*: keep the result's own name
        picture_path = out.with_name(out.stem + "_fidelity.png")
    picture = fidelity_picture(model, ds, prepared, picture_path, Path(args.checkpoint).name,
                               PICTURE_SEEDS, PICTURE_CLIPS)
    result["picture"] = {"path": str(picture), "seeds": PICTURE_SEEDS, "clips": PICTURE_CLIPS}
    if args.checkpoint_picture:
        shutil.copyfile(picture, Path(args.checkpoint) / "fidelity.png")
    result["seconds"] = round(time.perf_counter() - t, 1)
    bench.write(args, result)
    print(json.dumps(result, indent=2))


if __name__ == "__main__":
    main()

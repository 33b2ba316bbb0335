"""Write the action recogniser's model card (README.md) from its own metadata, never by hand.

    python benchmarks/write_recognizer_card.py --recognizer checkpoints_stub/recognizer \
        --command "ems train-recognizer --data-dir ../shared/data/bandai-namco --out checkpoints_stub/recognizer --steps 800"
"""
from __future__ import annotations

import argparse
import json
from pathlib import Path

from ems.io import atomic_write_bytes


def license_lines(sources) -> list[str]:
    """Which data the recogniser saw, and under which terms (as the model cards say it)."""
    from write_model_card import DATA

    known = [k for k in sources if k in DATA]
    if known == ["bandai-namco"]:
        return [f"License (the data's, {DATA['bandai-namco'][1]}): {DATA['bandai-namco'][2]}. The code is MIT."]
    return ["**License: CC BY-NC 4.0 and CC BY-SA 3.0** (the data's; used under both, so non-commercial use only). "
            "Trained on:", ""] + [f"* {DATA[k][0]} ({DATA[k][1]}): {DATA[k][2]}." for k in known] + ["", "The code is MIT."]


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--recognizer", required=True)
    ap.add_argument("--command", required=True, help="the command that trained it")
    ap.add_argument("--commit", default="", help="the commit whose code trained it")
    args = ap.parse_args()
    folder = Path(args.recognizer)
    m = json.loads((folder / "recognizer.json").read_text())
    lines = [
        "# EMS action recogniser — model card", "",
        "The classifier behind `ems evaluate`'s FID and action-recognition accuracy (issue 4; the paper's",
        "tables use a recogniser's features the same way): a one-layer bidirectional GRU (hidden "
        f"{m['hidden']}) over the model's", "136-number motion features at 12.5 fps, its states mean-pooled and passed "
        "through one linear layer (the 128 features", f"that define FID, diversity and multimodality), then a linear "
        f"layer over {len(m['labels'])} content labels (the logits of Acc top-1 / top-5).", "",
        *license_lines(m.get("sources") or ["bandai-namco"]), "",
        "## Files", "",
        "* `recognizer.safetensors`: weights (no pickles); `recognizer.json`: labels, feature normalisation and the",
        "  numbers below. Load with `ems.recognition.ActionRecognizer.load(folder)`.", "",
        "## Training", "",
        f"* Command: `{args.command}`" + (f" at commit `{args.commit}`" if args.commit else "") + ".",
        f"* {m['steps']} steps, seed {m['seed']}, on the {m['train_clips']} real clips of the train split"
        + (" (each data source drawn by its share, as in training)" if len(m.get("sources") or []) > 1 else "") + "; "
        f"{m.get('train_seconds', 0):.0f} s on 2 CPU cores.", "",
        "## Accuracy on real test clips", "",
        f"On the {m['test_clips']} real clips of the test split: top-1 **{m['test_top1']:.3f}**, "
        f"top-5 **{m['test_top5']:.3f}**.",
        "Generated motion is judged against this: issue 4's target is Acc top-1 of generated atomic actions",
        f"of at least 0.8 x {m['test_top1']:.3f} = {0.8 * m['test_top1']:.3f}.", "",
        "Labels: " + ", ".join(m["labels"]) + ".", "",
    ]
    atomic_write_bytes(folder / "README.md", "\n".join(lines).encode())
    print(f"wrote {folder / 'README.md'}")


if __name__ == "__main__":
    main()

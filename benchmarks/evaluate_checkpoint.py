"""Every measurement a shipped checkpoint's model card quotes, in one command, then the card itself.

    python benchmarks/evaluate_checkpoint.py --checkpoint checkpoints_stub/ems-base \
        --command "ems train --config base --data-dir ../shared/data/bandai-namco --out runs/base"

runs, one after the other (each on the checkpoint given, results named after its folder):

* ``model_quality.py --seeds 20 --checkpoint-picture``: APE / AVE, controls, fidelity as generated and
  raw, the autoencoder's reach, the wrist and foot picture (-> ``model_quality_NAME.json``);
* ``paraphrase_controls.py --seeds 10``: the controls on the held-out phrasings;
* ``capture_test.py --seeds 10``: a classifier telling generated from real windows, and per feature group;
  the same with ``--no-plant-feet`` (the raw output, ``capture_test_raw_NAME.json``) and with
  ``--reconstruct`` (the autoencoder's reconstruction of real windows, ``capture_test_reconstruction_NAME.json``);
* ``generation_speed.py``: latency and memory;
* ``ems evaluate --split test --sequences 30``: FID / Acc by the shipped recogniser;
* ``action_measures.py --seeds 10``: each HDM05 action by its physical measure against the real test actor;
* ``vocabulary_threshold.py``: the warning threshold's two sides, and held-out absent actions that pass silently;
* ``stories.py --seeds 10 --videos``: timelines across both datasets, their actions and joins, and their videos
  (this and ``action_measures.py`` only for a model trained on HDM05);

and ``write_model_card.py`` from their results. Everything lands in ``benchmarks/results/`` as
``KIND_NAME.json`` (``NAME`` = the checkpoint folder's name; the default ``ems-small``'s as ``KIND.json``);
``--skip-done`` reuses a result that is already there (for resuming after an interruption).
``--previous DIR`` (the model it replaces: its results copied there before they are overwritten)
puts the new figures beside the old in the card.
"""
from __future__ import annotations

import argparse
import subprocess
import sys
from pathlib import Path

HERE = Path(__file__).resolve().parent
#: the measurements only a model trained on HDM05 gets (its actions, the stories across both datasets)
HDM05_KINDS = ("action_measures", "stories")
DATA = HERE.parent.parent / "shared" / "data" / "bandai-namco"


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--checkpoint", required=True)
    ap.add_argument("--data-dir", default=str(DATA))
    ap.add_argument("--command", required=True, help="the training command, for the card")
    ap.add_argument("--commit", default="", help="the commit whose code trained the checkpoint")
    ap.add_argument("--note", action="append", default=[], help="a line under the card's Training")
    ap.add_argument("--skip-done", action="store_true", help="keep results already written")
    ap.add_argument("--previous", help="a folder of the previous model's results (write_model_card.py --previous), "
                    "shown beside the new ones in the card")
    ap.add_argument("--previous-label", help="what the previous model was (its name and commit)")
    args = ap.parse_args(argv)
    ck = Path(args.checkpoint)
    if not (ck / "model.safetensors").is_file():
        print(f"no checkpoint at {ck}: give a folder with model.safetensors and config.json", file=sys.stderr)
        return 2
    name, res = ck.name, HERE / "results"
    kinds = ("model_quality", "paraphrase_controls", "capture_test", "capture_test_raw", "capture_test_reconstruction",
             "generation_speed", "evaluate_test",
             "action_measures", "vocabulary_threshold", "stories")
    # the default model's results go by the kind alone, as the docs quote them (its evaluation kept its old name)
    out = {kind: res / (f"{kind}_{name}.json" if name != "ems-small" else
                        "evaluate_ems-small_test.json" if kind == "evaluate_test" else f"{kind}.json") for kind in kinds}
    py = [sys.executable]
    steps = [
        ("model_quality", py + [str(HERE / "model_quality.py"), "--checkpoint", str(ck), "--data-dir", args.data_dir,
                                "--seeds", "20", "--checkpoint-picture"]),
        ("paraphrase_controls", py + [str(HERE / "paraphrase_controls.py"), "--checkpoint", str(ck), "--seeds", "10"]),
        ("capture_test", py + [str(HERE / "capture_test.py"), "--checkpoint", str(ck), "--data-dir", args.data_dir,
                               "--seeds", "10"]),
        ("capture_test_raw", py + [str(HERE / "capture_test.py"), "--checkpoint", str(ck), "--data-dir", args.data_dir,
                                   "--seeds", "10", "--no-plant-feet"]),
        ("capture_test_reconstruction", py + [str(HERE / "capture_test.py"), "--checkpoint", str(ck), "--data-dir",
                                              args.data_dir, "--reconstruct"]),
        ("generation_speed", py + [str(HERE / "generation_speed.py"), "--checkpoint", str(ck)]),
        ("evaluate_test", py + ["-m", "ems.cli", "evaluate", "--checkpoint", str(ck), "--data-dir", args.data_dir,
                                "--split", "test", "--sequences", "30", "--json"]),
        ("action_measures", py + [str(HERE / "action_measures.py"), "--checkpoint", str(ck), "--seeds", "10"]),
        ("vocabulary_threshold", py + [str(HERE / "vocabulary_threshold.py"), "--checkpoint", str(ck)]),
        ("stories", py + [str(HERE / "stories.py"), "--checkpoint", str(ck), "--seeds", "10", "--videos"]),
    ]
    from ems.shipped import checkpoint_meta, trained_sources

    saw_hdm05 = "hdm05" in trained_sources(checkpoint_meta(ck))  # its actions and stories need a model that saw them
    if not saw_hdm05:
        steps = [(kind, cmd) for kind, cmd in steps if kind not in HDM05_KINDS]
    for kind, cmd in steps:
        if args.skip_done and out[kind].is_file():
            print(f"{kind}: kept {out[kind]}", flush=True)
            continue
        cmd = cmd + ([str(out[kind])] if kind == "evaluate_test" else ["--out", str(out[kind])])
        print("$", " ".join(cmd[1:]), flush=True)
        done = subprocess.run(cmd, stdout=subprocess.DEVNULL)
        if done.returncode:
            print(f"{kind} failed (exit {done.returncode}); the results before it are kept", file=sys.stderr)
            return done.returncode
    card = py + [str(HERE / "write_model_card.py"), "--checkpoint", str(ck), "--quality", str(out["model_quality"]),
                 "--speed", str(out["generation_speed"]), "--capture", str(out["capture_test"]),
                 "--capture-raw", str(out["capture_test_raw"]),
                 "--capture-reconstruction", str(out["capture_test_reconstruction"]), "--paraphrases", str(out["paraphrase_controls"]),
                 "--vocabulary", str(out["vocabulary_threshold"]), "--command", args.command]
    card += ["--actions", str(out["action_measures"])] if saw_hdm05 else []
    card += ["--commit", args.commit] if args.commit else []
    card += ["--evaluate", str(out["evaluate_test"])]
    card += ["--previous", args.previous] if args.previous else []
    card += ["--previous-label", args.previous_label] if args.previous_label else []
    for n in args.note:
        card += ["--note", n]
    return subprocess.run(card).returncode


if __name__ == "__main__":
    sys.exit(main())

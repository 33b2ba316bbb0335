"""``ems train``, ``train-prior``, ``train-recognizer`` and ``evaluate``."""
from __future__ import annotations

import json
import time
from pathlib import Path

from ..errors import EmsError
from ..limits import check_seed
from ..shipped import checkpoint_folder, default_recognizer
from .common import dataset, load_model


def cmd_train(args) -> int:
    from ..config import config_from_args

    if not args.resume:
        config_from_args(args)  # a bad --config or --set fails here, before torch is imported
    from ..train import run

    run(args)
    return 0


def cmd_train_prior(args) -> int:
    from ..config import preset

    cfg = preset(args.config)
    ds = dataset(args)
    from ..prior_training import train_prior

    prepared = ds.prepared(fps=cfg.fps, progress=True)
    names = ds.names(split="train")
    train_prior(cfg, prepared, prepared.fit_transform(names), names, Path(args.out))
    print(f"wrote {args.out}/prior.safetensors")
    return 0


def cmd_train_recognizer(args) -> int:
    if args.steps < 1:
        raise EmsError(f"--steps must be at least 1, got {args.steps}")
    check_seed(args.seed, "--seed")
    ds = dataset(args)
    from ..recognition import train_recognizer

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

    from ..io import atomic_write_bytes, check_output_path

    out = check_output_path(args.json, (".json",)) if args.json else None
    check_seed(args.seed, "--seed")
    if args.sequences < 2:
        raise EmsError(f"--sequences must be at least 2, got {args.sequences}")
    from ..data.sources import data_dirs
    from ..evaluate import evaluate_sequences
    from ..recognition import ActionRecognizer

    ckpt = checkpoint_folder(args.checkpoint)
    model = load_model(ckpt)
    recognizer = ActionRecognizer.load(args.recognizer or default_recognizer())
    ds = dataset(args)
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

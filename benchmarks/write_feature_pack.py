"""Write the shipped text-feature pack: the token features of the texts the shipped models were
trained on, so that typing one of them never loads the language model.

    python benchmarks/write_feature_pack.py --data-dir ../shared/data/bandai-namco

Which texts: the canonical description of every (content, style) label of the training data
(``ems.text.describe``), the short label phrases, and the README's and the demo's examples,
each in the four places an atomic action can take in a sequence ("The person X", "The person
firstly X", "then X", "finally, X", by ``ems.text.prompt_heads`` as generation forms them), every
phrasing of every label as the single action "The person X" (what ``MotionModel.vocabulary.nearest`` compares
with), plus the full descriptions of the demo's and README's examples (those with "while" rows
both with and without them joined in, :func:`ems.tracks.paragraph_with_tracks`). Writes
``checkpoints_stub/text-features/ENCODER.safetensors`` (float16; read by ``ems.text.encoder``).
"""
from __future__ import annotations

import argparse
import sys
from pathlib import Path

HERE = Path(__file__).resolve().parent
README_ACTIONS = ["a person walks forward", "the person waves with the left hand", "turns around", "walks back quickly"]
README_FULL = "a person walks forward, waves with the left hand, turns around and walks back quickly"


def known_atomic_texts(ds) -> list[str]:
    """Atomic action texts the shipped models know: every label's canonical text and phrase, and the examples."""
    from ems.demo.timeline import EXAMPLE_TRACKS, EXAMPLES, Row, check_rows
    from ems.text import atomic_text, bare_label, describe

    combos = sorted({(i.content, i.style) for i in (ds.info(n) for n in ds.names())})
    texts = {describe(c, s, subject="") for c, s in combos}
    texts |= {describe(c, "normal", subject="") for c, _ in combos}
    texts |= {bare_label(c).replace("-", " ") for c, _ in combos}
    for rows in EXAMPLES.values():
        texts |= {t for t, _ in check_rows([Row(*r) for r in rows])}
    texts |= {t[0] for tracks in EXAMPLE_TRACKS.values() for t in tracks}
    texts |= set(README_ACTIONS)
    return sorted({atomic_text(t) for t in texts})


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--data-dir", action="append", help="the shipped models' data folders (default: the Bandai-Namco "
                    "and HDM05 folders of ../shared/data)")
    ap.add_argument("--checkpoint", help="a checkpoint whose encoder the pack is for (default: the shipped one)")
    args = ap.parse_args(argv)
    from ems.data.sources import open_motion_data
    from ems.shipped import MODELS, OPT_IN, checkpoint_meta, shipped
    from ems.text.vocab import trained_actions
    from ems.demo.timeline import EXAMPLES, Row, check_rows, check_track_rows, example_tracks
    from ems.model.motion_model import MotionModel
    from ems.limits import check_text
    from ems.text import full_description, prompt_heads
    from ems.text.encoder import pack_path
    from ems.text.feature_cache import write_pack
    from ems.text.vocab import known_phrasings

    model = MotionModel.from_pretrained(args.checkpoint)
    encoder = model.text_features
    encoder.persistent, encoder._stores = False, []  # neither read from nor write to any store
    shared = HERE.parent.parent / "shared" / "data"
    atoms = known_atomic_texts(open_motion_data(args.data_dir or [shared / "bandai-namco", shared / "hdm05-subset"]))
    strings = set()
    for a in atoms:  # "The person X"; "The person firstly X", "then X", "finally, X"
        strings |= set(prompt_heads([a])) | set(prompt_heads([a, a, a]))
    actions = sorted(set().union(*(trained_actions(checkpoint_meta(shipped(m))) for m in MODELS + OPT_IN)))
    phrasings = {prompt_heads([t])[0] for _, t in known_phrasings(actions)}  # what `nearest` compares against
    from ems.tracks import paragraph_with_tracks

    fulls = {README_FULL}
    for name, rows in EXAMPLES.items():
        actions = check_rows([Row(*r) for r in rows])
        fulls.add(full_description([t for t, _ in actions]))
        tracks = check_track_rows(example_tracks(name), sum(s for _, s in actions))
        if tracks:
            fulls.add(full_description(paragraph_with_tracks(actions, tracks)))
    fulls = {check_text(t, "the description", 2000) for t in fulls}
    strings = sorted(strings | phrasings | fulls)
    features = dict(zip(strings, (x.half() for x in encoder.encode(strings))))  # exact: float16 values
    out = pack_path(encoder.name)
    out.parent.mkdir(parents=True, exist_ok=True)
    write_pack(out, features, encoder.fingerprint)
    size = out.stat().st_size / 1e6
    print(f"wrote {out}: {len(features)} texts ({len(atoms)} atomic texts in 4 places, {len(phrasings)} label "
          f"phrasings, {len(fulls)} full descriptions), {size:.1f} MB")
    return 0


if __name__ == "__main__":
    sys.exit(main())

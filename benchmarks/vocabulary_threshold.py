"""Where a text stops being something the model knows: the space and the threshold of the
vocabulary warning (``ems.text.vocab.FAR``), chosen by measurement.

    python benchmarks/vocabulary_threshold.py [--checkpoint DIR]

Positives: the held-out paraphrases of trained actions (``ems.text.heldout``: verbs, directions,
speed and body words training never uses), which the model performs. Negatives: actions absent
from the data (``ems.text.vocab.ABSENT``: sits down, climbs stairs, crawls, ...), which it does not.
Then, at the threshold in use (``FAR``), the share of a second, held-out set of absent actions
(``ABSENT_HELDOUT``, never used to choose it) that would pass without a warning (goal <= 5 %).
Each text's similarity is its best cosine similarity to every phrasing of every trained label, in
two text spaces of the model: the frozen language model's sentence embedding (mean token
feature) and T_enc's latent mean mu^t. Reported per space: the ROC AUC, the threshold with the
best balanced accuracy, and the shares of positives and negatives on each side of it.
Writes ``benchmarks/results/vocabulary_threshold.json``.
"""
from __future__ import annotations

import json
import sys

import numpy as np

from harness import Benchmark


def auc(pos: np.ndarray, neg: np.ndarray) -> float:
    """P(a positive scores above a negative), ties half."""
    return float(((pos[:, None] > neg[None]).mean() + 0.5 * (pos[:, None] == neg[None]).mean()))


def best_threshold(pos: np.ndarray, neg: np.ndarray) -> dict:
    cands = np.unique(np.concatenate([pos, neg]))
    mids = (cands[:-1] + cands[1:]) / 2 if len(cands) > 1 else cands
    bal = [((pos >= t).mean() + (neg < t).mean()) / 2 for t in mids]
    t = float(mids[int(np.argmax(bal))])
    return {"threshold": round(t, 3), "balanced_accuracy": round(float(max(bal)), 3),
            "positives_kept": round(float((pos >= t).mean()), 3), "negatives_flagged": round(float((neg < t).mean()), 3)}


def main(argv=None) -> int:
    import torch

    # torch's own thread count unless --threads (this benchmark never set one)
    bench = Benchmark(__doc__, "vocabulary_threshold.json", checkpoint=True, threads=torch.get_num_threads())
    args = bench.parse(argv)

    from ems.text import atomic_text
    from ems.text.heldout import HELDOUT, action_label
    from ems.text.vocab import ABSENT, ABSENT_HELDOUT, FAR, NEAR_MISSES, Match, is_far, model_phrasings

    model = bench.model(args)
    phrasings = model_phrasings(model.actions)  # only what this model was trained on
    form = lambda t: "The person " + atomic_text(t)

    def sentence(texts):
        return np.stack([f.mean(0).numpy() for f in model.text_features.encode([form(t) for t in texts])])

    def bare(texts):
        return np.stack([f.mean(0).numpy() for f in model.text_features.encode([atomic_text(t) for t in texts])])

    @torch.no_grad()
    def latent(texts):
        model.eval()
        mu, _ = model.encode_text([("", form(t), "") for t in texts])
        return mu.cpu().numpy()

    unit = lambda x: x / np.linalg.norm(x, axis=1, keepdims=True)
    # held-out phrasings of actions this model knows (an "action" record: of its own label)
    positives = sorted({h.text for h in HELDOUT if h.control != "action" or action_label(h.expected)[0] in model.actions})
    result = {"benchmark": "vocabulary_threshold", "checkpoint": str(args.checkpoint or "shipped default"),
              "actions": len(model.actions), "positives": len(positives), "negatives": len(ABSENT),
              "known_phrasings": len(phrasings), "spaces": {}}
    for name, embed in (("sentence", sentence), ("sentence, no prompt head", bare), ("latent", latent)):
        known = unit(embed([t for _, t in phrasings]))
        score = lambda texts: (unit(embed(texts)) @ known.T).max(1)
        pos, neg = score(positives), score(list(ABSENT))
        result["spaces"][name] = {"auc": round(auc(pos, neg), 3), **best_threshold(pos, neg),
                                  "positives": {"min": round(float(pos.min()), 3), "median": round(float(np.median(pos)), 3)},
                                  "negatives": {"median": round(float(np.median(neg)), 3), "max": round(float(neg.max()), 3)},
                                  "at": {f"{t:.2f}": {"positives_kept": round(float((pos >= t).mean()), 3),
                                                      "negatives_flagged": round(float((neg < t).mean()), 3)}
                                         for t in np.arange(0.5, 0.96, 0.05)},
                                  "lowest_positives": [[round(float(a), 3), b] for a, b in sorted(zip(pos, positives))[:5]],
                                  "highest_negatives": [[round(float(a), 3), b] for a, b in sorted(zip(neg, ABSENT))[-5:]]}
        if name == "sentence":  # the space ems warns in: its whole rule (FAR and opposite words) on every set
            def silent(texts):
                """Per text: (passes without a warning, similarity, closest phrasing) under ems's rule."""
                sims = unit(embed(texts)) @ known.T
                out = []
                for t, row in zip(texts, sims):
                    k = int(row.argmax())
                    match = [Match(phrasings[k][0], phrasings[k][1], float(row[k]))]
                    out.append((not is_far(match, FAR, text=t), float(row[k]), phrasings[k][1]))
                return out

            kept, flagged = silent(positives), silent(list(ABSENT))
            held, near = silent(list(ABSENT_HELDOUT)), silent(list(NEAR_MISSES))
            result["warning"] = {
                "threshold": FAR, "rule": "similarity >= threshold and no conflict with the closest phrasing (ems.text.vocab.conflict: an opposite way of moving, or a thing in hand where it holds none)",
                "positives_kept": round(float(np.mean([k for k, _, _ in kept])), 3),
                "positives_warned_for_a_conflict": [t for t, (k, s, _) in zip(positives, kept) if not k and s >= FAR],
                "absent_flagged": round(float(np.mean([not k for k, _, _ in flagged])), 3),
                "heldout_absent": len(ABSENT_HELDOUT),
                "heldout_absent_silent": round(float(np.mean([k for k, _, _ in held])), 3),
                "heldout_absent_silent_texts": [[round(s, 3), t, p] for t, (k, s, p) in zip(ABSENT_HELDOUT, held) if k],
                "near_misses": {t: {"silent": k, "similarity": round(s, 3), "closest": p}
                                for t, (k, s, p) in zip(NEAR_MISSES, near)}}
    bench.write(args, result)
    print(json.dumps(result, indent=2))
    return 0


if __name__ == "__main__":
    sys.exit(main())

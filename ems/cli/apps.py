"""``ems vocab`` (what a model knows) and ``ems demo`` (the browser demo)."""
from __future__ import annotations

from ..shipped import checkpoint_folder
from .common import load_model


def cmd_vocab(args) -> int:
    from ..limits import check_text
    from ..text.vocab import FAR, far_reason, is_far, vocabulary_lines

    texts = [check_text(t, f"text {k}") for k, t in enumerate(args.texts, 1)]
    if not texts:  # the checkpoint's config.json says what it knows: no model to load
        from ..shipped import checkpoint_meta
        from ..text.vocab import not_performed, trained_actions

        meta = checkpoint_meta(checkpoint_folder(args.checkpoint))
        print("\n".join(vocabulary_lines(trained_actions(meta), not_performed(meta))))
        return 0
    model = load_model(args.checkpoint)
    for text in texts:
        matches = model.vocabulary.nearest(text)
        reason = far_reason(text, matches)  # None for a text far by similarity alone
        verdict = ("known" if not is_far(matches) and not reason else f"FAR: it {reason}" if reason
                   else "FAR from every trained action")
        print(f"{text}: {verdict} (similarity {matches[0].similarity:.2f}" + (")" if reason else f"; below {FAR:.2f} is far)"))
        for m in matches:
            print(f"  {m.similarity:.2f}  {m.label:22s} e.g. '{m.example}'")
    return 0


def cmd_demo(args) -> int:
    from ..demo.app import serve

    serve(args)
    return 0

"""The baselines of tables 1, 2 and 4, trained by the same code on the same data (``cfg.method``).

They reuse EMS's encoders and decoder (same sizes, same text features, same loop, same
budget) and differ only in what is trained and how a timeline is generated:

* ``temos`` (TEMOS-like, Petrovich et al. 2022): the whole description -> one latent -> the
  whole sequence. Trained on whole training sequences with their full description (text and
  motion paths, L_rec and the KL terms of L_emb); a timeline is generated as its joined
  description over its total duration, cut into segments only for the evaluation.
* ``teach`` (TEACH-like, Athanasiou et al. 2022): each action from its own and the previous
  action's text plus the previous action's last P frames (read by T_enc as extra tokens),
  generated one action after the other, concatenated; no connection net.
* ``text-context`` (table 4, "text-context only"): N_avae with W_{i-1}, W_i, W_{i+1}, no
  N_cvae; consecutive atoms are joined by a moving average over the P frames on each side of
  each boundary.

None of them uses the paper's synthetic data, natural loss or contrastive loss: those belong
to EMS (and have their own rows in table 4). They share EMS's config otherwise, including how
T_enc learns (``loss.rec_text``, ``loss.match``).
"""
from __future__ import annotations

import numpy as np
import torch
from scipy.ndimage import uniform_filter1d

from .losses import embedding_loss, kl_between, kl_to_standard_normal, latent_match, path_l1
from .model.layers import lengths_to_valid
from .text import full_description, prompt_heads


# ----------------------------------------------------------------------------- training losses

def temos_losses(model, batch, cfg, sample):
    """TEMOS-like: text and motion paths on whole sequences with their full description."""
    dev = model.device
    l1 = path_l1(cfg.loss, model.transform, dev)
    fx, flen = (t.to(dev) for t in batch["full"])
    fvalid = lengths_to_valid(flen)
    rows = batch.get("full_rows", list(range(len(fx))))
    text, motion = model.encode_text(batch["full_contexts"]), model.encode_motion(fx, fvalid)
    out = model.decode(torch.cat([sample(text, 5, rows), sample(motion, 6, rows)]), torch.cat([flen, flen]))
    B = len(fx)
    zero = fx.new_zeros(())
    terms = {"rec_text": l1(out[:B], fx, fvalid), "rec_motion": l1(out[B:], fx, fvalid),
             "full": zero, "rec_synthetic": zero, "rec_connection": zero, "emb": embedding_loss(text, motion),
             "nat": zero, "con": zero, "match": latent_match(motion, text)}
    w = cfg.loss
    total = (w.rec * (w.rec_text * terms["rec_text"] + w.rec_motion * terms["rec_motion"]) + w.emb * terms["emb"]
             + w.match * terms["match"])
    return total, terms, None


def past_frames(batch, P: int):
    """The previous action's last P ground-truth frames of each atom (zeros and masked for a first action)."""
    (win, _), pads = batch["windows"], batch["window_pads"]
    n = batch["n_atoms"]
    past = torch.zeros(n, P, win.shape[-1])
    valid = torch.zeros(n, P, dtype=torch.bool)
    for k in range(n):
        p = min(P, int(pads[k, 0]))
        if p:
            past[k, P - p:] = win[k, int(pads[k, 0]) - p:int(pads[k, 0])]
            valid[k, P - p:] = True
    return past, valid


def teach_losses(model, batch, cfg, sample):
    """TEACH-like: text path conditioned on (W_{i-1}, W_i) and the previous action's last P frames."""
    dev = model.device
    l1 = path_l1(cfg.loss, model.transform, dev)
    rows = batch.get("rows", list(range(batch["n_atoms"])))
    x, lengths = (t.to(dev) for t in batch["atoms"])
    valid = lengths_to_valid(lengths)
    contexts = [(prev, cur, "") for prev, cur, _ in batch["contexts"]]
    past, past_valid = past_frames(batch, cfg.window)
    text = model.encode_text(contexts, past, past_valid)
    motion = model.encode_motion(x, valid)
    out = model.decode(torch.cat([sample(text, 0, rows), sample(motion, 1, rows)]), torch.cat([lengths, lengths]))
    B = len(x)
    zero = x.new_zeros(())
    terms = {"rec_text": l1(out[:B], x, valid), "rec_motion": l1(out[B:], x, valid),
             "full": zero, "rec_synthetic": zero, "rec_connection": zero,
             "emb": kl_to_standard_normal(*text) + kl_to_standard_normal(*motion) + kl_between(*text, *motion),
             "nat": zero, "con": zero, "match": latent_match(motion, text)}
    w = cfg.loss
    total = (w.rec * (w.rec_text * terms["rec_text"] + w.rec_motion * terms["rec_motion"]) + w.emb * terms["emb"]
             + w.match * terms["match"])
    return total, terms, None


# ----------------------------------------------------------------------------- generation

def _contexts(texts):
    prompts = prompt_heads(texts)
    return [(prompts[i - 1] if i else "", prompts[i], prompts[i + 1] if i + 1 < len(prompts) else "")
            for i in range(len(prompts))]


@torch.no_grad()
def generate_temos(model, texts, durations, seed, deterministic, latent):
    """One latent for the joined description, decoded over the whole duration (frames)."""
    mu, logvar = model.encode_text([("", full_description(texts), "")])
    total = int(sum(durations))
    out = model.decode(latent(model, mu, logvar, seed, deterministic), torch.tensor([total], device=model.device))
    return out[0].cpu().numpy()


@torch.no_grad()
def generate_teach(model, texts, durations, seed, deterministic, latent):
    """One action after the other, each reading the previous one's last P generated frames."""
    P = model.cfg.window
    contexts = [(prev, cur, "") for prev, cur, _ in _contexts(texts)]
    pieces = []
    for i, (ctx, D) in enumerate(zip(contexts, durations)):
        past = torch.zeros(1, P, model.decoder.out.out_features, device=model.device)
        past_valid = torch.zeros(1, P, dtype=torch.bool)
        if pieces:
            tail = pieces[-1][-P:]
            past[0, P - len(tail):], past_valid[0, P - len(tail):] = tail, True
        mu, logvar = model.encode_text([ctx], past, past_valid)
        out = model.decode(latent(model, mu, logvar, seed, deterministic, salt=i), torch.tensor([D], device=model.device))
        pieces.append(out[0])
    return torch.cat(pieces).cpu().numpy()


@torch.no_grad()
def generate_text_context(model, texts, durations, seed, deterministic, latent):
    """N_avae's atoms, concatenated, then averaged over the P frames on each side of each boundary."""
    mu, logvar = model.encode_text(_contexts(texts))
    out = model.decode(latent(model, mu, logvar, seed, deterministic), torch.tensor(durations, device=model.device))
    feats = np.concatenate([out[k, :d].cpu().numpy() for k, d in enumerate(durations)])
    P = max(1, model.cfg.window)
    smooth = uniform_filter1d(feats, size=2 * P + 1, axis=0, mode="nearest")
    for b in np.cumsum(durations)[:-1]:
        feats[max(0, b - P):b + P] = smooth[max(0, b - P):b + P]
    return feats


GENERATORS = {"temos": generate_temos, "teach": generate_teach, "text-context": generate_text_context}

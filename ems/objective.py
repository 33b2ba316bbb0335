"""The training objective (eq. 3-10) and the training phases, as data.

Every term a method may compute, by name (``TERMS``), and how they add up::

    L = l_rec L_rec + l_emb L_emb + l_nat L_nat + l_con L_con + l_match L_match       (eq. 3)
    L_rec = w_text rec_text + w_motion rec_motion + full + w_syn rec_synthetic + w_conn rec_connection   (eq. 4)

``l_match`` is not in the paper (0 there): KL(motion posterior, detached || text distribution),
:func:`ems.losses.latent_match`. Each reconstruction term is the recipe's l_1
(:func:`ems.losses.path_l1`, whose extra terms ``root``, ``velocity``, ``joints``, ``energy`` and
``trajectory`` are weights of :class:`ems.config.LossWeights` too). EMS and every baseline fill
the same terms (a method leaves out what it does not use: those stay 0) and are summed by the
same :meth:`Objective.total`.

Training runs in :class:`Phase` s (:func:`phases`): the motion-autoencoder warm-up
(``autoencoder_steps``), all of eq. 3 (named "ems"), and the closing text phase (``text_steps``)
in which T_enc alone learns by ``L_match``. Each phase names its steps, its peak learning rate,
the networks it updates and its objective.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

from .config import EMSConfig, LossWeights

#: L_rec's terms (eq. 4): text path, motion path, whole sequences with their full description,
#: synthetic twins (both paths, averaged), N_cvae's connection window
RECONSTRUCTION = ("rec_text", "rec_motion", "full", "rec_synthetic", "rec_connection")
#: every term of eq. 3 a method computes: L_rec's, L_emb (eq. 5), L_nat (eq. 6-8), L_con (eq. 9-10), L_match
TERMS = RECONSTRUCTION + ("emb", "nat", "con", "match")


@dataclass(frozen=True)
class Objective:
    """The weights of eq. 3 (``rec`` ... ``match``) and of L_rec's terms (``paths``)."""

    rec: float
    emb: float
    nat: float
    con: float
    match: float
    paths: tuple[tuple[str, float], ...]

    @classmethod
    def of(cls, w: LossWeights) -> "Objective":
        """Eq. 3 with a config's weights (the whole-sequence term counts once, as in the published code)."""
        return cls(w.rec, w.emb, w.nat, w.con, w.match,
                   (("rec_text", w.rec_text), ("rec_motion", w.rec_motion), ("full", 1.0),
                    ("rec_synthetic", w.rec_synthetic), ("rec_connection", w.rec_connection)))

    @classmethod
    def match_only(cls) -> "Objective":
        """L_match alone, unweighted: the closing text phase."""
        return cls(0.0, 0.0, 0.0, 0.0, 1.0, tuple((name, 0.0) for name in RECONSTRUCTION))

    def weights(self) -> dict[str, float]:
        """Each term's weight in the total (L_rec's terms times ``rec``)."""
        return {**{k: self.rec * w for k, w in self.paths}, "emb": self.emb, "nat": self.nat, "con": self.con,
                "match": self.match}

    def total(self, terms: dict):
        """The weighted sum of ``terms`` (a value for every name of ``TERMS``)."""
        missing = [k for k in TERMS if k not in terms]
        if missing:
            raise KeyError(f"the objective needs every term; missing {missing}")
        rec = sum(w * terms[k] for k, w in self.paths)
        return (self.rec * rec + self.emb * terms["emb"] + self.nat * terms["nat"] + self.con * terms["con"]
                + self.match * terms["match"])


#: the networks of Figure 2 (attributes of :class:`ems.model.motion_model.MotionModel`)
NETWORKS = ("text_encoder", "motion_encoder", "connection_encoder", "decoder", "contrast", "past")


@dataclass(frozen=True)
class Phase:
    """A span of training steps ``[start, end)``: its peak learning rate, the networks it updates
    (others keep their weights), which losses it computes (``losses``: ``"autoencoder"``,
    ``"method"`` for the method's own eq. 3, ``"text"``) and how they add up."""

    name: str
    start: int
    end: int
    lr: float
    trains: tuple[str, ...]
    losses: str
    objective: Objective

    @property
    def steps(self) -> int:
        return self.end - self.start


def phases(cfg: EMSConfig, text_phase: bool = True) -> list[Phase]:
    """The phases of training ``cfg`` (empty ones left out). ``text_phase=False`` (the TEACH-like
    baseline, whose T_enc also reads past frames) makes the last ``text_steps`` joint steps."""
    text = cfg.text_steps if text_phase else 0
    joint = Objective.of(cfg.loss)
    spans = [Phase("autoencoder", 0, cfg.autoencoder_steps, cfg.autoencoder_lr or cfg.lr,
                   ("motion_encoder", "connection_encoder", "decoder"), "autoencoder", joint),
             Phase("ems", cfg.autoencoder_steps, cfg.steps - text, cfg.lr, NETWORKS, "method", joint),
             Phase("text", cfg.steps - text, cfg.steps, cfg.text_lr or cfg.lr, ("text_encoder",), "text",
                   Objective.match_only())]
    return [p for p in spans if p.steps > 0]


def phase_at(schedule: list[Phase], step: int) -> Phase:
    """The phase that contains ``step``."""
    for p in schedule:
        if p.start <= step < p.end:
            return p
    raise ValueError(f"step {step} is outside training ({schedule[-1].end} steps)")


def learning_rate(cfg: EMSConfig, phase: Phase, step: int) -> float:
    """Linear warm-up (``warmup_steps``, at most a quarter of the phase), then cosine decay to
    10 % of the phase's peak; each phase gets its own such schedule."""
    step, span = step - phase.start, max(1, phase.steps)
    warm = min(cfg.warmup_steps, max(1, span // 4))
    if step < warm:
        return phase.lr * (step + 1) / warm
    t = (step - warm) / max(1, span - warm)
    return phase.lr * (0.1 + 0.9 * 0.5 * (1 + math.cos(math.pi * min(1.0, t))))

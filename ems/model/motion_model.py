"""The networks of Figure 2 in one module, and the paths through them.

:class:`MotionModel` holds N_avae (T_enc, M_enc, M_dec) and N_cvae (M_con sharing M_dec), as
many of them as its method builds (:mod:`ems.methods`: EMS itself or a baseline, ``cfg.method``):

* ``text_encoder`` (T_enc): frozen language-model token features of W_{i-1}, W_i, W_{i+1}
  (each tagged with a learned segment embedding, or joined into one string as the published
  code does: ``text_context``) -> distribution tokens (mu^t, sigma^t); optionally each text's
  mean token feature as its first token (``text_sentence_token``) and, in training, tokens left
  out at random (``text_token_dropout``): levers for words the training texts never had.
* ``motion_encoder`` (M_enc): an atomic action's features H^i -> (mu^m, sigma^m).
* ``connection_encoder`` (M_con): the window [last P frames of i-1 | i | first P of i+1]
  -> (mu^c, sigma^c); its own weights (paper) or M_enc's (published code).
* ``decoder`` (M_dec): ``M_dec(z, D)`` for every path (eq. 1-2, and 2P + D_i for N_cvae).
* ``contrast`` (N_mlp): the MLP of the contrastive loss (eq. 10).
* ``past``: the TEACH-like baseline's reading of the previous action's last frames.

The arrows of the figure are its paths, each returning its distribution, latent and decoded
features (:class:`ems.model.paths.PathOutput`): :meth:`MotionModel.text_to_motion`,
:meth:`MotionModel.motion_to_motion` and :meth:`MotionModel.connection`; training, generation
and editing all go through them. Checkpoints are a folder: ``model.safetensors`` +
``config.json`` (config, feature transform with its normalisation statistics, text encoder
name); loading never unpickles anything. What a model knows and the search for the trained
action nearest a text are its :attr:`MotionModel.vocabulary` (:class:`ems.text.vocab.Vocabulary`).
"""
from __future__ import annotations

import json
from pathlib import Path

import torch
from torch import nn

from ..config import EMSConfig
from ..errors import EmsError
from ..data.batch import pad
from ..features import FEATURE_SIZE, FeatureTransform
from ..methods import method_of
from ..objective import NETWORKS
from ..text.encoder import TextFeatures
from ..text.vocab import Vocabulary
from .critic import WindowCritic
from .layers import DistributionEncoder, MotionDecoder, frozen, lengths_to_valid
from .paths import Distribution, Draw, PathOutput

FORMAT_VERSION = 1


class MotionModel(nn.Module):
    """The networks of Figure 2 that ``cfg.method`` builds, their paths, generation and checkpoints."""

    def __init__(self, cfg: EMSConfig, transform: FeatureTransform, text_dim: int | None = None,
                 text_features=None):
        """``text_features``: the frozen language model's token features (default: ``cfg.text_encoder``
        through :class:`ems.text.encoder.TextFeatures`); anything with ``dim`` and ``encode(texts)``
        returning one (tokens, dim) tensor per text will do, e.g. a small stub in unit tests."""
        super().__init__()
        self.cfg, self.transform = cfg.validate(), transform
        self.method = method_of(cfg)
        self.networks = self.method.networks(cfg)
        #: the checkpoint's config.json as loaded (:meth:`from_pretrained`); empty for a new model
        self.meta: dict = {}
        self._vocabulary: Vocabulary | None = None
        self.text_features = text_features if text_features is not None else \
            TextFeatures(cfg.text_encoder, cfg.max_text_tokens)
        text_dim = text_dim or self.text_features.dim  # the frozen encoder's width (384 for MiniLM)
        arch = dict(width=cfg.width, layers=cfg.layers, heads=cfg.heads, ffn=cfg.ffn, dropout=cfg.dropout,
                    latent=cfg.latent)
        self.text_encoder = DistributionEncoder(text_dim, segments=3, **arch)
        self.motion_encoder = DistributionEncoder(FEATURE_SIZE, **arch)
        if "connection_encoder" in self.networks:
            self.connection_encoder = DistributionEncoder(FEATURE_SIZE, **arch) \
                if cfg.separate_connection_encoder else self.motion_encoder
        self.decoder = MotionDecoder(FEATURE_SIZE, **arch, memory_tokens=cfg.decoder_tokens,
                                    oscillators=cfg.decoder_oscillators, fps=cfg.fps, tuning=cfg.oscillator_tuning)
        if "contrast" in self.networks:
            self.contrast = nn.Sequential(nn.Linear(cfg.latent, cfg.latent), nn.GELU(),
                                          nn.Linear(cfg.latent, cfg.latent))
        if "past" in self.networks:
            self.past = nn.Linear(FEATURE_SIZE, cfg.width)
        #: the training-only critic of short windows (``loss.critic``; :mod:`ems.model.critic`), else None
        self.critic = WindowCritic() if cfg.loss.critic else None
        if self.critic is not None:
            self.networks = tuple(self.networks) + ("critic",)

    @property
    def has_own_connection_encoder(self) -> bool:
        """Does N_cvae have an M_con of its own (not M_enc's weights)?"""
        return "connection_encoder" in self.networks and self.cfg.separate_connection_encoder

    @property
    def device(self) -> torch.device:
        return next(self.parameters()).device

    # -- the encoders and the decoder ----------------------------------------------------------
    def text_inputs(self, contexts: list[tuple[str, str, str]]):
        """Token features, padding mask and segment ids for (W_{i-1}, W_i, W_{i+1}) triples."""
        mode = self.cfg.text_context
        if mode == "join":
            contexts = [("", ", ".join(t for t in c if t), "") for c in contexts]
        elif mode == "none":
            contexts = [("", c[1], "") for c in contexts]
        flat = [t for c in contexts for t in c if t]
        feats = dict(zip(flat, self.text_features.encode(flat)))
        rows, segs = [], []
        if self.cfg.text_sentence_token:  # MiniLM's sentence embedding is this mean; near for near meanings
            feats = {t: torch.cat([f.mean(0, keepdim=True), f]) for t, f in feats.items()}
        for c in contexts:
            parts = [(feats[t], k) for k, t in enumerate(c) if t]
            rows.append(torch.cat([f for f, _ in parts]))
            segs.append(torch.cat([torch.full((len(f),), k) for f, k in parts]))
        x, lengths = pad(rows)
        d = self.device
        return x.to(d), lengths_to_valid(lengths).to(d), pad(segs).values.to(d)

    def encode_text(self, contexts: list[tuple[str, str, str]], past: torch.Tensor | None = None,
                    past_valid: torch.Tensor | None = None):
        """T_enc: (mu^t, logvar^t) of each (W_{i-1}, W_i, W_{i+1}); the TEACH-like baseline also
        reads ``past`` (B, P, 136): the previous action's last frames (normalised features)."""
        x, valid, seg = self.text_inputs(contexts)
        p = self.cfg.text_token_dropout
        if self.training and p > 0:  # a text must be read from all its words, not one cue
            keep = valid & (torch.rand(valid.shape, device=valid.device) >= p)
            valid = torch.where(keep.any(1, keepdim=True), keep, valid)
        if past is None:
            return self.text_encoder(x, valid, seg)
        return self.text_encoder(x, valid, seg, extra=self.past(past.to(self.device)),
                                 extra_valid=past_valid.to(self.device))

    def encode_motion(self, x: torch.Tensor, valid: torch.Tensor):
        """M_enc: (mu^m, logvar^m) of normalised features (B, T, 136)."""
        return self.motion_encoder(x, valid)

    def encode_connection(self, x: torch.Tensor, valid: torch.Tensor):
        """M_con: (mu^c, logvar^c) of normalised connection windows (B, 2P + D, 136)."""
        return self.connection_encoder(x, valid)

    def decode(self, z: torch.Tensor, lengths: torch.Tensor) -> torch.Tensor:
        """M_dec(z, D): normalised features (B, max D, 136)."""
        return self.decoder(z, lengths)

    # -- the paths of Figure 2 (ems.model.paths) -------------------------------------------------
    def path(self, dist: Distribution, draw: Draw, lengths: torch.Tensor, decode: bool = True) -> PathOutput:
        """A latent drawn from an encoder's ``dist`` and (``decode``) decoded at ``lengths`` frames
        (else drawn where :meth:`decode_together` decodes it)."""
        out = PathOutput(dist, lengths, draw)
        if decode:
            self.decode_together(out)
        return out

    def text_to_motion(self, contexts: list[tuple[str, str, str]], lengths: torch.Tensor, draw: Draw, *,
                       past: torch.Tensor | None = None, past_valid: torch.Tensor | None = None,
                       decode: bool = True) -> PathOutput:
        """N_avae's text path: ``T = M_dec(z^t, D)``, z^t drawn from T_enc(W_{i-1}, W_i, W_{i+1})
        (and, for the TEACH-like baseline, the previous action's last frames ``past``)."""
        return self.path(self.encode_text(contexts, past, past_valid), draw, lengths, decode)

    def motion_to_motion(self, x: torch.Tensor, lengths: torch.Tensor, draw: Draw, *,
                         decode: bool = True) -> PathOutput:
        """N_avae's motion path: ``M = M_dec(z^m, D)``, z^m drawn from M_enc(H) of normalised
        features ``x`` (B, T, 136)."""
        return self.path(self.encode_motion(x, lengths_to_valid(lengths)), draw, lengths, decode)

    def connection(self, windows: torch.Tensor, lengths: torch.Tensor, draw: Draw, *,
                   decoded_lengths: torch.Tensor | None = None, decode: bool = True) -> PathOutput:
        """N_cvae: ``C = M_dec(z^c, P + D + P)``, z^c drawn from M_con of the windows
        ``[tail of i-1 | T^i | head of i+1]`` (B, P + D + P, 136), decoded at their own lengths
        or at ``decoded_lengths`` (training's ground-truth windows)."""
        dist = self.encode_connection(windows, lengths_to_valid(lengths))
        return self.path(dist, draw, lengths if decoded_lengths is None else decoded_lengths, decode)

    def decode_together(self, *paths: PathOutput, decoder_learns: bool = True) -> None:
        """M_dec once over the latents of several paths (one batch, as training decodes them),
        filling each path's ``decoded``; ``decoder_learns`` False: the decoder gets no gradient
        from them (``text_trains_decoder`` off)."""
        z = torch.cat([p.latent for p in paths]) if len(paths) > 1 else paths[0].latent  # drawn here, in order
        lengths = torch.cat([p.lengths for p in paths]) if len(paths) > 1 else paths[0].lengths
        if decoder_learns:
            out = self.decode(z, lengths)
        else:
            with frozen(self.decoder):
                out = self.decode(z, lengths)
        start = 0
        for p in paths:
            p.decoded = out[start:start + len(p.latent)]
            start += len(p.latent)

    # -- generation (ems.generate) --------------------------------------------------------------
    def generate(self, actions, seed: int | None = 0, deterministic: bool = False, plant_feet: bool = True,
                 tracks=(), constraints=()):
        """Factorized EMS: ``[(text, seconds), ...]`` -> one connected :class:`ems.Motion`
        (``plant_feet``: foot contact cleanup, :mod:`ems.contact`; ``tracks``: actions layered
        over body parts meanwhile, ``[(text, start, end, parts), ...]``, :mod:`ems.tracks`;
        ``constraints``: waypoints, paths, key poses, reach targets, a loop, :mod:`ems.constraints`)."""
        from ..generate import generate

        return generate(self, actions, seed=seed, deterministic=deterministic, plant_feet=plant_feet, tracks=tracks,
                        constraints=constraints)

    def generate_full(self, text: str, seconds: float, seed: int | None = 0, deterministic: bool = False,
                      plant_feet: bool = True, constraints=()):
        """"Ours (full)": the whole description decoded from one latent (``constraints`` as in
        :meth:`generate`)."""
        from ..generate import generate_full

        return generate_full(self, text, seconds, seed=seed, deterministic=deterministic, plant_feet=plant_feet,
                             constraints=constraints)

    def regenerate(self, motion, index: int, text: str | None = None, seconds: float | None = None,
                   seed: int | None = 0, deterministic: bool = False, plant_feet: bool = True):
        """Replace atomic action ``index`` of a factorized motion, leaving the rest as it was."""
        from ..generate import regenerate

        return regenerate(self, motion, index, text=text, seconds=seconds, seed=seed,
                          deterministic=deterministic, plant_feet=plant_feet)

    # -- what it knows (ems.text.vocab) ---------------------------------------------------------
    @property
    def vocabulary(self) -> Vocabulary:
        """The actions this model was trained on and the search for the nearest to a text."""
        if self._vocabulary is None or self._vocabulary.meta is not self.meta:
            self._vocabulary = Vocabulary(self.text_features, self.meta)
        return self._vocabulary

    @property
    def actions(self) -> tuple[str, ...]:
        """The content labels this model was trained on: as its checkpoint records them, else (a
        checkpoint from before they were recorded, or a new model) the Bandai-Namco labels."""
        return self.vocabulary.actions

    @property
    def sources(self) -> tuple[str, ...]:
        """The data sources this model was trained on (``bandai-namco``, ``hdm05``, a folder's name)."""
        from ..shipped import trained_sources

        return trained_sources(self.meta)

    # -- checkpoints ----------------------------------------------------------------------------
    def config_dict(self) -> dict:
        return {"format_version": FORMAT_VERSION, "model": "ems", "config": self.cfg.to_dict(),
                "transform": self.transform.to_dict(), "text_dim": self.text_encoder.proj.in_features}

    def save_pretrained(self, folder, extra: dict | None = None) -> Path:
        """Write ``model.safetensors`` and ``config.json`` into ``folder`` (atomically each)."""
        from safetensors.torch import save

        from ..io import atomic_write_bytes

        folder = Path(folder)
        folder.mkdir(parents=True, exist_ok=True)
        state = {k: v.detach().cpu().contiguous() for k, v in self.state_dict().items()}
        if not self.has_own_connection_encoder:
            state = {k: v for k, v in state.items() if not k.startswith("connection_encoder.")}
        atomic_write_bytes(folder / "model.safetensors", save(state))
        meta = self.config_dict() | (extra or {})
        atomic_write_bytes(folder / "config.json", json.dumps(meta, indent=2).encode())
        return folder

    @classmethod
    def from_pretrained(cls, folder=None, device: str | torch.device = "cpu") -> "MotionModel":
        """Load a checkpoint folder (safetensors + JSON only: nothing is unpickled); with no folder,
        the default model (``$EMS_CHECKPOINT`` or the best shipped one, ``ems.shipped``)."""
        from safetensors import SafetensorError
        from safetensors.torch import load_file

        from ..shipped import checkpoint_folder, checkpoint_meta

        folder = checkpoint_folder(folder)
        meta = checkpoint_meta(folder)
        cfg_file, weights = folder / "config.json", folder / "model.safetensors"
        try:
            model = cls(EMSConfig.from_dict(meta["config"]), FeatureTransform.from_dict(meta["transform"]),
                        text_dim=int(meta.get("text_dim", 384)))
        except KeyError as e:
            raise EmsError(f"{cfg_file} is not a valid ems config (it lacks {e}); the checkpoint's config.json was "
                           "edited or is not from ems") from None
        except (ValueError, TypeError, AttributeError) as e:
            raise EmsError(f"{cfg_file} is not a valid ems config ({e})") from None
        try:
            state = load_file(str(weights))
        except (SafetensorError, OSError) as e:
            raise EmsError(f"{weights} cannot be read ({e}); the checkpoint is corrupt") from None
        if "connection_encoder" in model.networks and not model.cfg.separate_connection_encoder:
            state |= {"connection_encoder." + k[len("motion_encoder."):]: v for k, v in state.items()
                      if k.startswith("motion_encoder.")}
        # checkpoints of baselines made before each method built only its own networks carry them all
        state = {k: v for k, v in state.items() if k.split(".")[0] not in (*NETWORKS, "critic")
                 or k.split(".")[0] in model.networks}
        try:
            missing, unexpected = model.load_state_dict(state, strict=False)
        except RuntimeError as e:  # tensors of another shape than the config's (e.g. an edited width)
            first = next((line.strip() for line in str(e).splitlines() if "size mismatch" in line), str(e)[:200])
            raise EmsError(f"{weights} does not match its config {cfg_file} ({first}); the config was edited or "
                           "belongs to other weights") from None
        if missing or unexpected:
            raise EmsError(f"{weights} does not match its config (missing {missing[:3]}, unexpected {unexpected[:3]})")
        model.meta = meta
        return model.to(device).eval()



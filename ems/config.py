"""Configuration: one plain dataclass, named presets (paper section 4.3 and CPU-sized ones).

>>> cfg = preset("small")                      # doctest: +SKIP
>>> cfg = preset("small", steps=200)           # any field can be overridden

``paper``: section 4.3 sizes (width 256, 6 layers, FFN 1024, dropout 0.1, AdamW 1e-4, batch 64).
The paper says 6 attention heads, which does not divide 256; we use 8 (head size 32).
``small``: what trains on 2 CPU cores in under an hour (the shipped ``ems-small``). Its recipe
differs from the paper's where the paper's did not work at this budget: no dropout; a
motion-autoencoder warm-up (``autoencoder_steps`` at ``autoencoder_lr``, crops at random starts,
``autoencoder_random_crop``) so that the decoder learns to step before any text path pulls it
to the average pose; text paths that do not update M_dec (``text_trains_decoder``); T_enc
learning by matching each sample's motion posterior (``loss.match``) instead of by
reconstruction (``loss.rec_text = 0``); the 4 root numbers weighted up in l_1 (``loss.root``);
l_1 also on frame differences, joint positions, phase-free joint speed and the root's ground
path (``loss.velocity``, ``loss.joints``, ``loss.energy``, ``loss.trajectory``), and on the
distribution and spectrum of each joint's motion (``loss.distribution``, ``loss.spectrum``); z-driven
oscillators in M_dec's queries (``decoder_oscillators``, tuned by z within ``oscillator_tuning``); a closing phase in which T_enc alone
learns (``text_steps``); and, at generation, ``connection_keeps_root`` and ``cleanup_skips_moving_toes``. ``docs/training.md``
explains each choice with the measurements behind it (``benchmarks/``).
``base``: ``small``'s recipe with twice the steps in each phase and twice the training sequences
and prior steps (the shipped ``ems-base``; ``--resume`` continues an interrupted run).
``tiny``: seconds; for tests and notebooks.
"""
from __future__ import annotations

import copy
import dataclasses
import json
from dataclasses import dataclass, field

from .errors import EmsError
from .limits import MAX_ACTION_SECONDS, MAX_SEED


#: the methods a config may name (their implementations: :data:`ems.methods.METHODS`, built from this list)
METHODS = ("ems", "temos", "teach", "text-context")
#: the model's frame rate; see benchmarks/frame_rate.py for the measurement behind it
MODEL_FPS = 12.5
#: how a video draws a motion: a stick figure, or a shaded body (:mod:`ems.views`)
VIEWS = ("stick", "mesh")


@dataclass
class LossWeights:
    """lambda of eq. 3 (section 4.3) and the reconstruction terms' weights (eq. 4)."""

    rec: float = 1.0
    emb: float = 1e-5
    nat: float = 1.0
    con: float = 1e-3
    rec_text: float = 2.0  # published code: text -> motion reconstruction counts double
    rec_motion: float = 1.0
    rec_synthetic: float = 1.0
    rec_connection: float = 1.0
    root: float = 1.0  # weight of the 4 root features in l_1 (1 = the paper's plain mean); see losses.feature_weights
    velocity: float = 0.0  # l_1 also on frame-to-frame feature differences (0 = the paper); see losses.motion_l1
    joints: float = 0.0  # l_1 also on body-frame joint positions and their differences (0 = the paper)
    energy: float = 0.0  # l_1 also on each joint's mean speed and acceleration, phase-free (0 = the paper)
    spread: float = 0.0  # l_1 also on how much each joint's speed and acceleration vary over the window (0 = the paper)
    distribution: float = 0.0  # l_1 of log sorted speeds and accelerations per joint over the window, phase-free (0 = the paper)
    spectrum: float = 0.0  # l_1 of each joint's amplitude spectrum over the window: the rate of a swing, phase-free (0 = the paper)
    critic: float = 0.0  # l_1 of a learnt short-window critic's features of output and target (0 = the paper); see model.critic
    trajectory: float = 0.0  # l_1 also on the root's integrated ground path, metres (0 = the paper); keeps direction
    match: float = 0.0  # KL(motion posterior, detached || text distribution) per sample (0 = the paper); see losses.latent_match


@dataclass
class EMSConfig:
    # -- model (section 3.2, 4.3)
    width: int = 256
    layers: int = 6
    heads: int = 8
    ffn: int = 1024
    dropout: float = 0.1
    latent: int = 256
    decoder_tokens: int = 1  # z as K memory tokens of M_dec (1 = TEMOS's single token); see layers.MotionDecoder
    decoder_oscillators: int = 0  # N z-scaled sine/cosine pairs of time (0.25-4 Hz) in M_dec's queries (0 = the paper)
    oscillator_tuning: float = 0.1  # how far z tunes each oscillator's frequency, in log (0.1: +-10 %); see layers.MotionDecoder
    text_encoder: str = "all-MiniLM-L6-v2"  # or any Hugging Face encoder, e.g. distilbert-base-uncased
    max_text_tokens: int = 128  # per text: atomic texts use ~15, full descriptions need the room
    text_context: str = "segments"  # "segments": W_{i-1}, W_i, W_{i+1} tagged; "join": one string; "none"
    text_sentence_token: bool = False  # each text also as its mean token feature (the encoder's sentence embedding)
    text_token_dropout: float = 0.0  # in training, each token left out of T_enc's input with this probability
    window: int = 3  # P: frames of each neighbour in the connection window (at 12.5 fps)
    separate_connection_encoder: bool = True  # paper: M_con of its own; published code: reuse M_enc
    text_trains_decoder: bool = True  # False: the text path's reconstruction does not update M_dec
    connection_trains_text: bool = True  # False: N_cvae's input T^i is detached (its loss does not reach T_enc)
    connection_keeps_root: bool = False  # generation: inside each action, C^i's ground speed scaled to T^i's
    # generation: the foot cleanup leaves alone a lower toe that is rising or falling (ems.metrics.planted_feet,
    # MAX_VERTICAL_SPEED); False: it pins it however it moves, the rule of checkpoints trained before it
    cleanup_skips_moving_toes: bool = False
    # what is trained (ems.methods): "ems"; "temos": whole description -> one latent -> whole
    # sequence; "teach": each action from its and the previous text plus the previous action's
    # last P frames, no connection net; "text-context": EMS without N_cvae, atoms joined by averaging
    method: str = "ems"
    synthetic: bool = True  # synthetic twins (mirror / speed) and L_con (section 3.3); False: table 4's "w/o synthetic"
    # -- data
    fps: float = MODEL_FPS
    max_action_seconds: float = MAX_ACTION_SECONDS  # training atoms are cut to the longest action a user may ask for
    min_action_seconds: float = 0.4  # the shortest atom left after a heel-strike start (else the whole atom)
    full_fraction: float = 0.1  # share of a batch that is a whole sequence with its full description
    max_full_seconds: float = 30.0
    train_sequences: int = 4000  # train sequences built (seeded) to draw atomic actions from
    mirror_or_speed: float = 0.5  # probability that a synthetic sample is a mirror (if a side is named)
    # always mirror the synthetic twin of an action the data has on one side only (ems.data.atoms.one_sided);
    # off: measured not to teach the other side (docs/training.md, candidate small-ft-hdm05-lie-down-last)
    mirror_one_sided: bool = False
    align_gait: bool = True  # start locomotion atoms at a left heel strike (docs/data.md)
    # several data folders: the share of drawn clips per source ("bandai-namco", "hdm05", or a capture
    # folder's name); a source not named gets a share by its number of actions (ems.data.sources)
    data_shares: dict = field(default_factory=dict)
    # within the training split, a label's clips drawn this many times as often as the rest of their
    # source (e.g. {"walk-back": 3}); labels the data does not have are ignored (ems.data.sequences)
    label_weights: dict = field(default_factory=dict)
    # -- motion cache (section 3.2)
    cache_threshold: float = 0.8  # Theta: cosine similarity to ground truth needed to enter the cache
    # -- optimisation (section 4.3)
    batch_size: int = 64
    lr: float = 1e-4
    weight_decay: float = 0.01
    steps: int = 200_000
    autoencoder_steps: int = 0  # the first N steps train only the motion autoencoder (M_enc, M_con, M_dec)
    autoencoder_crop_seconds: float = 6.0  # ... on the first seconds of each atom (cheaper steps)
    autoencoder_lr: float = 0.0  # its peak learning rate (0: lr)
    autoencoder_random_crop: bool = False  # ... cropped at a random start instead (see methods.base.crop_sequences)
    text_steps: int = 0  # the last N steps train only T_enc, by loss.match (see methods.base.text_match_terms)
    text_lr: float = 0.0  # their peak learning rate (0: lr)
    critic_lr: float = 2e-4  # the short-window critic's learning rate (loss.critic > 0; see ems.model.critic)
    warmup_steps: int = 500
    grad_clip: float = 1.0
    eval_every: int = 1000
    checkpoint_every: int = 1000
    seed: int = 0
    num_threads: int = 0  # torch threads on CPU; 0 = all cores
    loss: LossWeights = field(default_factory=LossWeights)
    # -- the natural-loss prior (eq. 6-8)
    prior_latent: int = 32
    prior_width: int = 256
    prior_steps: int = 3000
    name: str = "custom"

    def to_dict(self) -> dict:
        return dataclasses.asdict(self)

    def to_json(self) -> str:
        return json.dumps(self.to_dict(), indent=2)

    @classmethod
    def from_dict(cls, d: dict) -> "EMSConfig":
        d = dict(d)
        known = {f.name for f in dataclasses.fields(cls)}
        unknown = set(d) - known
        if unknown:
            raise EmsError(f"unknown config fields {sorted(unknown)}; known: {sorted(known)}")
        loss = LossWeights(**d.pop("loss", {}))
        return cls(loss=loss, **d)

    def validate(self) -> "EMSConfig":
        for f in dataclasses.fields(self):  # an edited config.json: each field of its default's type
            if f.name == "loss" or f.default is dataclasses.MISSING:
                continue
            v, kind = getattr(self, f.name), type(f.default)
            ok = isinstance(v, kind) and not (kind is not bool and isinstance(v, bool))
            if kind is float and isinstance(v, int) and not isinstance(v, bool):
                ok = True
            if kind is type(None):
                ok = True
            if not ok:
                article = "an" if kind.__name__[0] in "aeiou" else "a"
                raise EmsError(f"config field {f.name} must be {article} {kind.__name__}, got {v!r}")
        for name, high in (("width", 8192), ("ffn", 32768), ("latent", 8192), ("layers", 64), ("heads", 64),
                           ("prior_width", 8192), ("batch_size", 1 << 16), ("max_text_tokens", 4096)):
            v = getattr(self, name, 1)
            if not 1 <= v <= high:
                raise EmsError(f"config field {name} must be between 1 and {high}, got {v}")
        if self.width % self.heads:
            raise EmsError(f"width {self.width} must be divisible by heads {self.heads}")
        if self.text_context not in ("segments", "join", "none"):
            raise EmsError(f"text_context must be segments, join or none, got {self.text_context!r}")
        if self.window < 0:
            raise EmsError("window (P) must be >= 0")
        if self.method not in METHODS:
            raise EmsError(f"method must be one of {', '.join(METHODS)}, got {self.method!r}")
        if self.autoencoder_steps + self.text_steps > self.steps:
            raise EmsError(f"autoencoder_steps ({self.autoencoder_steps}) + text_steps ({self.text_steps}) "
                           f"exceed steps ({self.steps})")
        if not 0.0 <= self.oscillator_tuning <= 1.0:
            raise EmsError(f"oscillator_tuning must be in [0, 1], got {self.oscillator_tuning}")
        if self.decoder_tokens < 1 or self.decoder_oscillators < 0:
            raise EmsError(f"decoder_tokens must be >= 1 and decoder_oscillators >= 0, got "
                           f"{self.decoder_tokens} and {self.decoder_oscillators}")
        if not 0 <= self.seed <= MAX_SEED:
            raise EmsError(f"seed must be between 0 and {MAX_SEED}, got {self.seed}")
        if not 0.0 <= self.text_token_dropout < 1.0:
            raise EmsError(f"text_token_dropout must be in [0, 1), got {self.text_token_dropout}")
        if self.autoencoder_crop_seconds <= 0:
            raise EmsError(f"autoencoder_crop_seconds must be > 0, got {self.autoencoder_crop_seconds}")
        for name, keys in NAMED_NUMBERS.items():
            value = getattr(self, name)
            if not isinstance(value, dict) or not all(
                    isinstance(k, str) and isinstance(v, (int, float)) and not isinstance(v, bool) and v > 0
                    for k, v in value.items()):
                raise EmsError(f"{name} must map {keys} to numbers > 0, got {value!r}")
        negative = [k for k, v in dataclasses.asdict(self.loss).items() if v < 0]
        if negative:
            raise EmsError(f"loss weights must be >= 0: {', '.join(negative)}")
        if self.method == "teach" and self.window < 1:
            raise EmsError("the TEACH-like baseline needs window (P) >= 1: it is conditioned on the last P frames")
        return self


#: the config fields that map names to positive numbers (set one entry with --set FIELD.NAME=X)
NAMED_NUMBERS = {"data_shares": "source names", "label_weights": "labels"}

PRESETS = {
    "paper": dict(name="paper"),
    "small": dict(name="small", width=128, layers=3, heads=4, ffn=256, latent=128, batch_size=32, dropout=0.0,
                  lr=4e-4, steps=5300, autoencoder_steps=2500, autoencoder_lr=1e-3, text_steps=1500, text_lr=1e-3, warmup_steps=50, eval_every=100,
                  checkpoint_every=50, train_sequences=1500, prior_steps=1500, prior_width=128,
                  max_full_seconds=20.0, text_trains_decoder=False, connection_trains_text=False,
                  decoder_oscillators=16, autoencoder_random_crop=True, connection_keeps_root=True,
                  cleanup_skips_moving_toes=True,
                  data_shares={"hdm05": 0.3},
                  loss=dict(root=5.0, match=0.01, rec_text=0.0, velocity=1.0, joints=1.0, energy=2.0, trajectory=1.0)),
    "tiny": dict(name="tiny", width=32, layers=1, heads=2, ffn=64, latent=32, batch_size=8, lr=1e-3,
                 steps=7, autoencoder_steps=2, text_steps=1, warmup_steps=1, eval_every=3, checkpoint_every=3, train_sequences=40,
                 prior_steps=20, prior_width=32, prior_latent=8, max_full_seconds=12.0, dropout=0.0),
}
PRESETS["base"] = {**PRESETS["small"], "name": "base", "steps": 10600, "autoencoder_steps": 5000, "text_steps": 3000,
                   "train_sequences": 3000, "prior_steps": 3000}


def preset(name: str, **overrides) -> EMSConfig:
    """A named configuration with some fields overridden."""
    if name not in PRESETS:
        raise EmsError(f"unknown config '{name}': choose one of {', '.join(PRESETS)}")
    d = {**copy.deepcopy(PRESETS[name]), **overrides}  # a config never shares a preset's dicts
    loss = d.pop("loss", None)
    cfg = EMSConfig(**d)
    if loss:
        cfg.loss = loss if isinstance(loss, LossWeights) else LossWeights(**loss)
    return cfg.validate()


# ----------------------------------------------------------------------------- command line

def add_arguments(p) -> None:
    """The arguments of ``ems train`` (an ``argparse`` parser); :func:`config_from_args` reads them."""
    p.add_argument("--config", default="small", help="preset: paper, base, small or tiny (default small)")
    p.add_argument("--data-dir", action="append", help="the Bandai-Namco folder, an HDM05 folder, or a folder of any "
                   "humanoid BVH or ASF/AMC with a labels file (default: $EMS_DATA_DIR); give it again to train on "
                   "several, mixed by the config's data_shares")
    p.add_argument("--labels", help="labels file of a BVH folder (default: its labels.csv or labels.json)")
    p.add_argument("--joint-map", help="JSON map of SMPL joint -> file joint for a skeleton ems cannot read alone")
    p.add_argument("--cache-dir", help="where prepared clips are cached")
    p.add_argument("--out", help="run folder (default runs/CONFIG)")
    p.add_argument("--resume", metavar="RUN", help="continue the run in this folder from its last checkpoint")
    p.add_argument("--prior", help="a trained transition prior (ems train-prior); default: train one first")
    p.add_argument("--init", metavar="CHECKPOINT", help="fine-tune: start from this checkpoint's weights and feature "
                   "transform (same preset), e.g. to teach a trained model a second dataset")
    p.add_argument("--steps", type=int, help="override the preset's number of steps")
    p.add_argument("--seed", type=int, help="override the preset's seed")
    p.add_argument("--set", action="append", default=[], metavar="FIELD=VALUE",
                   help="override any config field, e.g. --set window=5 --set separate_connection_encoder=false")


def config_from_args(args) -> EMSConfig:
    """The preset of ``--config`` with ``--steps``, ``--seed`` and every ``--set FIELD=VALUE`` applied."""
    overrides = {}
    if args.steps is not None:
        overrides["steps"] = args.steps
    if args.seed is not None:
        overrides["seed"] = args.seed
    defaults = EMSConfig().to_dict()
    base = preset(args.config)
    loss = dict(base.loss.__dict__)
    maps = {f: dict(getattr(base, f)) for f in NAMED_NUMBERS}  # data_shares.SOURCE, label_weights.LABEL
    for item in args.set:
        key, sep, value = item.partition("=")
        if key.startswith("loss.") and sep and key[5:] in loss:  # a loss weight, e.g. loss.root=5
            loss[key[5:]] = float(value)
            continue
        field_name, dot, name = key.partition(".")
        if field_name in maps and dot and name and sep:  # e.g. data_shares.hdm05=0.3, label_weights.walk-back=3
            try:
                maps[field_name][name] = float(value)
            except ValueError:
                raise EmsError(f"--set {key}: '{value}' is not a number") from None
            overrides[field_name] = maps[field_name]
            continue
        if not sep or key not in defaults or key == "loss" or key in maps:
            raise EmsError(f"--set needs FIELD=VALUE with a config field (or loss.WEIGHT, data_shares.SOURCE, "
                           f"label_weights.LABEL), got '{item}'")
        kind = type(defaults[key])
        try:
            overrides[key] = value.lower() in ("1", "true", "yes") if kind is bool else kind(value)
        except ValueError:
            raise EmsError(f"--set {key}: '{value}' is not a {kind.__name__}") from None
    return preset(args.config, loss=loss, **overrides)

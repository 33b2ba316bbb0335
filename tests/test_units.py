"""Data-free unit tests of the model, the methods' losses, the objective, the batch and the cache:
random tensors, a small stub text encoder, no dataset, no language model, no checkpoint."""
from __future__ import annotations

import dataclasses
import zlib

import numpy as np
import pytest
import torch

from ems.config import preset
from ems.data.batch import Padded, TrainingBatch, pad, shard
from ems.features import FEATURE_SIZE, FeatureTransform
from ems.methods import METHODS, method_of
from ems.methods.base import autoencoder_terms, text_match_terms, training_noise
from ems.model.motion_model import MotionModel
from ems.model.prior import TransitionPrior
from ems.model.paths import GenerationNoise, GenerationStream, TrainingNoise, TrainingStream
from ems.motion_cache import MotionCache
from ems.objective import TERMS, Objective, learning_rate, phase_at, phases


class StubText:
    """Token features of a text: a few random vectors seeded by the text itself."""

    dim = 12

    def encode(self, texts):
        out = []
        for t in texts:
            g = torch.Generator().manual_seed(zlib.crc32(t.encode()))
            out.append(torch.randn(2 + len(t.split()) % 4, self.dim, generator=g))
        return out


def stub_transform() -> FeatureTransform:
    rng = np.random.default_rng(0)
    return FeatureTransform().fit(rng.normal(size=(200, FEATURE_SIZE)))


def stub_model(method: str = "ems", **overrides) -> MotionModel:
    torch.manual_seed(0)
    cfg = preset("tiny", method=method, **overrides)
    return MotionModel(cfg, stub_transform(), text_features=StubText())


def random_batch(n: int = 4, n_full: int = 2, P: int = 3, synthetic: bool = True, seed: int = 0) -> TrainingBatch:
    """Atoms of 8-11 frames with [P before | atom | P after] windows, twins, whole sequences."""
    g = torch.Generator().manual_seed(seed)
    atoms = [torch.randn(8 + k % 4, FEATURE_SIZE, generator=g) for k in range(n)]
    pads = [(0 if k % 2 == 0 else P, P if k < n - 1 else 0) for k in range(n)]
    windows = [torch.cat([torch.randn(a, FEATURE_SIZE, generator=g), x, torch.randn(b, FEATURE_SIZE, generator=g)])
               for x, (a, b) in zip(atoms, pads)]
    texts = [("", "The person firstly walks", "then waves"), ("The person firstly walks", "then waves", "finally, turns left")]
    contexts = [texts[k % 2] for k in range(n)]
    full = [torch.randn(15 + 3 * k, FEATURE_SIZE, generator=g) for k in range(n_full)]
    return TrainingBatch(
        seed=seed, global_rows=n + n_full, rows=list(range(n)), atoms=pad(atoms), contexts=contexts,
        windows=pad(windows), window_pads=torch.tensor(pads), keys=[(k // 2, k % 2) for k in range(n)],
        head_ok=[True] * n, prev_is_ground_truth=[False] * n, connection_lengths=torch.tensor([len(a) for a in atoms]),
        synthetic=pad([x.flip(0) for x in atoms]) if synthetic else None,
        synthetic_contexts=[(a, b + " quickly", c) for a, b, c in contexts] if synthetic else [],
        full_rows=list(range(n_full)), full=pad(full) if full else None,
        full_contexts=[("", "A person walks, then waves.", "")] * n_full)


# ----------------------------------------------------------------------------- the model

def test_each_method_builds_only_the_networks_it_uses():
    built = {}
    for name in METHODS:
        model = stub_model(name)
        built[name] = {k.split(".")[0] for k in model.state_dict()}
        assert built[name] == set(model.networks), name
    assert built["ems"] == {"text_encoder", "motion_encoder", "connection_encoder", "decoder", "contrast"}
    assert built["temos"] == {"text_encoder", "motion_encoder", "decoder"}
    assert built["teach"] == {"text_encoder", "motion_encoder", "decoder", "past"}
    assert built["text-context"] == {"text_encoder", "motion_encoder", "decoder", "contrast"}
    assert "contrast" not in stub_model("ems", synthetic=False).networks  # L_con needs the twins


def test_encoders_ignore_padding_and_other_rows():
    model = stub_model().eval()
    x = torch.randn(2, 12, FEATURE_SIZE)
    lengths = torch.tensor([7, 12])
    valid = torch.arange(12)[None] < lengths[:, None]
    mu, logvar = model.encode_motion(x, valid)
    assert mu.shape == logvar.shape == (2, model.cfg.latent)
    junk = x.clone()
    junk[0, 7:] = 1e3  # what lies beyond a sequence's length must not matter
    mu2, _ = model.encode_motion(junk, valid)
    alone, _ = model.encode_motion(x[:1, :7], valid[:1, :7])
    torch.testing.assert_close(mu2, mu)
    torch.testing.assert_close(alone, mu[:1], atol=1e-5, rtol=1e-5)


def test_the_text_encoder_reads_the_neighbours_and_its_inputs_are_padded_by_text_length():
    model = stub_model().eval()
    x, valid, seg = model.text_inputs([("", "walks", "waves"), ("walks", "waves", "")])
    lens = [len(t) for t in StubText().encode(["walks", "waves"])]
    assert valid.sum(1).tolist() == [lens[0] + lens[1], lens[0] + lens[1]]
    assert seg[0, :lens[0]].tolist() == [1] * lens[0] and seg[1, :lens[0]].tolist() == [0] * lens[0]
    mu_a, _ = model.encode_text([("", "walks", "waves")])
    mu_b, _ = model.encode_text([("", "walks", "turns left")])
    assert not torch.allclose(mu_a, mu_b)  # W_{i+1} is read


def test_the_decoder_makes_each_row_its_own_length():
    model = stub_model().eval()
    z = torch.randn(2, model.cfg.latent)
    both = model.decode(z, torch.tensor([5, 9]))
    assert both.shape == (2, 9, FEATURE_SIZE)
    torch.testing.assert_close(model.decode(z[:1], torch.tensor([5]))[0], both[0, :5], atol=1e-5, rtol=1e-5)


def test_save_and_load_round_trip_without_the_connection_encoder_when_shared(tmp_path):
    model = stub_model(separate_connection_encoder=False)
    assert model.connection_encoder is model.motion_encoder
    model.save_pretrained(tmp_path)
    from safetensors.torch import load_file

    assert not any(k.startswith("connection_encoder.") for k in load_file(str(tmp_path / "model.safetensors")))


# ----------------------------------------------------------------------------- the objective

def test_the_total_is_eq3_with_every_weight():
    w = preset("small").loss
    terms = {k: torch.tensor(float(i + 1)) for i, k in enumerate(TERMS)}
    rec = w.rec_text * 1 + w.rec_motion * 2 + 3 + w.rec_synthetic * 4 + w.rec_connection * 5
    expected = w.rec * rec + w.emb * 6 + w.nat * 7 + w.con * 8 + w.match * 9
    assert float(Objective.of(w).total(terms)) == pytest.approx(expected)
    assert float(Objective.match_only().total(terms)) == 9.0
    weights = Objective.of(w).weights()
    assert weights["full"] == w.rec and weights["rec_connection"] == w.rec * w.rec_connection
    with pytest.raises(KeyError, match="nat"):
        Objective.of(w).total({k: v for k, v in terms.items() if k != "nat"})


def test_phases_cover_training_with_their_own_schedules():
    cfg = preset("small")
    spans = phases(cfg)
    assert [(p.name, p.start, p.end) for p in spans] == [("autoencoder", 0, 2500), ("ems", 2500, 3800),
                                                         ("text", 3800, 5300)]
    assert [p.lr for p in spans] == [1e-3, 4e-4, 1e-3] and spans[2].trains == ("text_encoder",)
    first = phase_at(spans, 2500)
    assert learning_rate(cfg, first, 2500) == pytest.approx(4e-4 / cfg.warmup_steps)  # warm-up starts again
    assert learning_rate(cfg, first, 2500 + cfg.warmup_steps - 1) == pytest.approx(4e-4)  # the peak
    assert learning_rate(cfg, first, 3799) == pytest.approx(4e-5, rel=1e-3)  # cosine down to 10 %
    assert [p.name for p in method_of(preset("small", method="teach")).phases(cfg)] == ["autoencoder", "ems"]
    with pytest.raises(ValueError):
        phase_at(spans, 5300)


# ----------------------------------------------------------------------------- the methods' terms

def _trained(model, terms) -> set[str]:
    model.zero_grad(set_to_none=True)
    Objective.of(model.cfg.loss).total(terms).backward()
    return {name.split(".")[0] for name, p in model.named_parameters() if p.grad is not None and p.grad.abs().sum() > 0}


@pytest.mark.parametrize("name", list(METHODS))
def test_every_method_computes_every_term_and_trains_what_it_builds(name):
    model = stub_model(name).train()
    prior = TransitionPrior(FEATURE_SIZE, 4, 16).eval() if method_of(model.cfg).uses_prior(model.cfg) else None
    batch = random_batch(synthetic=model.cfg.synthetic and name not in ("temos", "teach"))
    if model.method.whole_sequences:
        batch = TrainingBatch.whole_sequences(0, batch.full, batch.full_contexts)
    terms = model.method.losses(model, batch, model.cfg, prior, model.method.training_state(model.cfg))
    value = {k: float(v.detach()) for k, v in terms.items()}
    assert set(value) == set(TERMS) and all(np.isfinite(v) for v in value.values())
    assert value["rec_motion"] > 0 and value["emb"] > 0
    assert (value["rec_connection"] > 0) == (name == "ems")
    assert (value["nat"] > 0) == (name == "ems")
    assert (value["con"] != 0) == (name in ("ems", "text-context"))
    assert _trained(model, terms) <= set(model.networks)


def test_the_warm_up_trains_the_motion_autoencoder_and_the_text_phase_t_enc_alone():
    model = stub_model().train()
    batch = random_batch()
    warm = autoencoder_terms(model, batch, model.cfg)
    assert _trained(model, warm) == {"motion_encoder", "connection_encoder", "decoder"}
    assert all(float(warm[k].detach()) == 0 for k in ("rec_text", "nat", "con", "match"))
    text = text_match_terms(model, batch)
    model.zero_grad(set_to_none=True)
    Objective.match_only().total(text).backward()
    moved = {n.split(".")[0] for n, p in model.named_parameters() if p.grad is not None and p.grad.abs().sum() > 0}
    assert moved == {"text_encoder"}


def test_a_ddp_share_draws_the_noise_of_its_rows_in_the_global_batch():
    batch = random_batch(n=4, n_full=2)
    dist = (torch.zeros(4, 8), torch.zeros(4, 8))
    whole = training_noise(batch).draw(TrainingStream.SYNTHETIC_MOTION, batch.rows)(dist)
    share = shard(batch, 1, 2)
    part = training_noise(share).draw(TrainingStream.SYNTHETIC_MOTION, share.rows)((torch.zeros(2, 8), torch.zeros(2, 8)))
    torch.testing.assert_close(part, whole[[1, 3]])


# ----------------------------------------------------------------------------- the paths of Figure 2

def test_each_path_returns_its_distribution_latent_and_decoded_features():
    model = stub_model().eval()
    lengths, mean = torch.tensor([6, 9]), (lambda dist: dist[0])  # z = mu
    texts = [("", "The person firstly walks", "then waves"), ("The person firstly walks", "then waves", "")]
    x = torch.randn(2, 9, FEATURE_SIZE)
    with torch.no_grad():
        T = model.text_to_motion(texts, lengths, mean)
        M = model.motion_to_motion(x, lengths, mean)
        C = model.connection(x, lengths, mean, decoded_lengths=torch.tensor([9, 4]))
        assert T.distribution[0].shape == (2, model.cfg.latent) and torch.equal(T.latent, T.distribution[0])
        assert T.decoded.shape == (2, 9, FEATURE_SIZE) and T.frames(0).shape == (6, FEATURE_SIZE)
        assert C.decoded.shape == (2, 9, FEATURE_SIZE) and C.frames(1).shape == (4, FEATURE_SIZE)
        torch.testing.assert_close(M.distribution[0], model.encode_motion(x, M.valid)[0])
        # decoded in one batch (as training does), each path gets its own rows back
        M2 = model.motion_to_motion(x, lengths, mean, decode=False)
        T2 = model.text_to_motion(texts, lengths, mean, decode=False)
        assert M2.decoded is None
        model.decode_together(M2, T2)
    torch.testing.assert_close(M2.decoded, M.decoded)
    torch.testing.assert_close(T2.decoded, T.decoded)


def _streams_drawn(monkeypatch) -> list:
    drawn, draw = [], TrainingNoise.draw
    monkeypatch.setattr(TrainingNoise, "draw", lambda self, stream, rows: drawn.append(stream) or draw(self, stream, rows))
    return drawn


def test_no_two_paths_of_a_training_step_draw_the_same_noise(monkeypatch):
    drawn = _streams_drawn(monkeypatch)
    model, batch = stub_model().train(), random_batch()
    model.method.losses(model, batch, model.cfg, None, model.method.training_state(model.cfg))
    assert sorted(drawn) == sorted(TrainingStream)[:7]  # 4 of N_avae, N_cvae's, the full text and motion
    for name in ("temos", "teach"):
        drawn.clear()
        model = stub_model(name).train()
        b = TrainingBatch.whole_sequences(0, batch.full, batch.full_contexts) if name == "temos" else batch
        model.method.losses(model, b, model.cfg)
        assert len(drawn) == len(set(drawn)) == 2
    drawn.clear()
    autoencoder_terms(stub_model().train(), batch, stub_model().cfg)
    assert len(drawn) == len(set(drawn)) >= 1


def test_generation_draws_each_path_from_its_own_seeded_stream():
    dist = (torch.zeros(3, 8), torch.zeros(3, 8))
    text = GenerationNoise(5).draw(GenerationStream.TEXT)(dist)
    torch.testing.assert_close(text, GenerationNoise(5).draw(GenerationStream.TEXT)(dist), rtol=0, atol=0)
    assert not torch.allclose(text, GenerationNoise(5).draw(GenerationStream.CONNECTION)(dist))
    assert not torch.allclose(text, GenerationNoise(6).draw(GenerationStream.TEXT)(dist))
    mu = torch.randn(3, 8)
    assert GenerationNoise(5, deterministic=True).draw(GenerationStream.TEXT)((mu, torch.zeros(3, 8))) is mu


def test_a_training_step_reads_its_neighbours_from_the_cache_and_offers_its_own_after_the_step():
    from ems.methods.factorized import connection_inputs

    model, batch = stub_model().train(), random_batch(P=3)
    method, P = model.method, model.cfg.window
    state = method.training_state(model.cfg)
    state.cache.threshold = -1.0  # every offer is taken
    method.losses(model, batch, model.cfg, None, state)
    assert state.cache.entries and all(e.is_ground_truth for e in state.cache.entries.values())  # read: ground truth
    offered = state.offered
    assert offered is not None and not offered.requires_grad
    method.after_step(state, batch, model.cfg)
    heads_and_tails = 2 * batch.n_atoms
    assert state.offered is None and state.cache.counts["replaced_ground_truth"] == heads_and_tails
    assert method.training_log(state)["cache_replaced_ground_truth"] == heads_and_tails
    # atom 1 follows atom 0 (keys (0, 0), (0, 1)): its window now starts with atom 0's generated tail
    D0 = int(batch.atoms.lengths[0])
    rows, _ = connection_inputs(batch, offered, state.cache, batch.connection_lengths)
    torch.testing.assert_close(rows[1, :P], offered[0, D0 - P:D0])
    rows_gt, _ = connection_inputs(batch, offered, None, batch.connection_lengths)
    torch.testing.assert_close(rows_gt[1, :P], batch.windows.values[1, :P])  # without a cache: the ground truth
    assert method.training_log(None) == {} and METHODS["temos"].training_state(model.cfg) is None


# ----------------------------------------------------------------------------- batches

def test_shard_cuts_every_declared_field_by_its_rows():
    batch = random_batch(n=5, n_full=3)
    a, b = shard(batch, 0, 2), shard(batch, 1, 2)
    assert a.rows == [0, 2, 4] and b.rows == [1, 3] and a.full_rows == [0, 2] and b.full_rows == [1]
    assert a.keys == [batch.keys[i] for i in (0, 2, 4)] and b.contexts == [batch.contexts[i] for i in (1, 3)]
    assert torch.equal(b.window_pads, batch.window_pads[[1, 3]])
    assert int(b.atoms.values.shape[1]) == int(b.atoms.lengths.max())  # cut to the share's own longest
    torch.testing.assert_close(b.atoms.values[1, :int(b.atoms.lengths[1])],
                               batch.atoms.values[3, :int(batch.atoms.lengths[3])])
    assert a.seed == b.seed == batch.seed and a.global_rows == batch.global_rows

    @dataclasses.dataclass
    class WithMore(TrainingBatch):  # a field added later is sharded because it is declared
        extra: list = dataclasses.field(default_factory=list, metadata={"rows": "atom"})

    more = WithMore(**{f.name: getattr(batch, f.name) for f in dataclasses.fields(batch)}, extra=list("abcde"))
    assert shard(more, 1, 2).extra == ["b", "d"]


def test_a_batch_has_no_silent_defaults():
    with pytest.raises(TypeError):
        TrainingBatch(seed=0, global_rows=1, rows=[0])  # every field must be given


def test_pad_keeps_each_sequence_and_zeros_the_rest():
    x, lengths = pad([torch.ones(2, 3), 2 * torch.ones(4, 3)])
    assert lengths.tolist() == [2, 4] and x.shape == (2, 4, 3)
    assert x[0, :2].eq(1).all() and x[0, 2:].eq(0).all() and x[1].eq(2).all()
    assert isinstance(Padded(x, lengths).take([1]), Padded)


# ----------------------------------------------------------------------------- the motion cache

def test_the_cache_offers_ground_truth_until_a_close_window_replaces_it():
    cache = MotionCache(0.8)
    gt = torch.randn(3, FEATURE_SIZE)
    assert torch.equal(cache.get(("s", 1), "tail", gt), gt)
    assert not cache.offer(("s", 1), "tail", -gt, gt)  # far from the ground truth: refused
    assert cache.offer(("s", 1), "tail", gt + 0.01, gt)
    torch.testing.assert_close(cache.get(("s", 1), "tail", gt), gt + 0.01)


# ----------------------------------------------------------------------------- inference
def test_the_cross_fade_by_hand_and_in_torch_as_in_numpy():
    from ems.features import ramp
    from ems.methods.factorized import assemble_windows, window_weights

    # two actions of 4 frames, P = 1: window 0 = [a0 a1 a2 a3 | n], window 1 = [p | b0 b1 b2 b3]
    c0, c1 = np.zeros((5, 2)), np.ones((5, 2))
    pads, durations = [(0, 1), (1, 0)], [4, 4]
    w0, w1 = window_weights(pads, durations)
    r = ramp(2)  # the cross-fade over the 2P frames around the boundary
    np.testing.assert_allclose(w0, [1, 1, 1, 1 - r[0], 1 - r[1]])
    np.testing.assert_allclose(w1, [r[0], r[1], 1, 1, 1])
    out = assemble_windows([c0, c1], pads, durations)
    assert out.shape == (8, 2)
    want = np.array([0, 0, 0, r[0] / (r[0] + 1 - r[0]), r[1] / (r[1] + 1 - r[1]), 1, 1, 1])
    np.testing.assert_allclose(out[:, 0], want)  # frames 3 and 4 blend; the rest is one window's own
    rng = np.random.default_rng(0)
    pieces = [rng.normal(size=(3 + d + 3, 6)) for d in (5, 7, 4)]
    pads = [(0, 3), (3, 3), (3, 0)]
    pieces = [p[3 - a:len(p) - 3 + b] for p, (a, b) in zip(pieces, pads)]
    ref = assemble_windows(pieces, pads, [5, 7, 4])
    got = assemble_windows([torch.tensor(p) for p in pieces], pads, [5, 7, 4])
    np.testing.assert_allclose(got.numpy(), ref, atol=1e-12)  # the latent search differentiates this same sum


def test_an_edit_changes_only_its_action_and_the_windows_around_it():
    model = stub_model()
    actions = [("walks forward", 2.0), ("waves", 2.0), ("turns left", 2.0)]
    motion = model.generate(actions, seed=0, plant_feet=False)
    edited = model.regenerate(motion, 1, text="bows", seed=1, plant_feet=False)
    a, b = motion.features(model.transform), edited.features(model.transform)
    fps, P = model.transform.fps, model.cfg.window
    start, end = int(round(2.0 * fps)), int(round(4.0 * fps))
    changed = np.flatnonzero(np.abs(a - b).max(1) > 0)
    assert len(changed) and changed.min() >= start - P and changed.max() < end + P
    np.testing.assert_array_equal(a[:start - P], b[:start - P])  # bit for bit outside
    np.testing.assert_array_equal(a[end + P:], b[end + P:])
    assert [s.text for s in edited.segments] == ["walks forward", "bows", "turns left"]


# ----------------------------------------------------------------------------- deriving a motion

def _motion_with_everything():
    from ems.motion import Motion, Segment, Track

    rng = np.random.default_rng(0)
    t = stub_transform()
    raw = t.denormalize(rng.normal(size=(20, FEATURE_SIZE)) * 0.1)
    m = Motion.from_features(raw, t, segments=[Segment("waves with the left hand", 0.0, 1.6)],
                             tracks=[Track("waves with the left hand", 0.2, 1.0, ("left_arm",))],
                             name="m", generation={"seed": 3})
    return m, t


def test_a_derived_motion_keeps_every_field_and_its_decoded_features_while_its_poses_are_the_same():
    m, t = _motion_with_everything()
    relabelled = m.with_segments([("bows", 0.0, 1.6)])
    assert (relabelled.tracks, relabelled.name, relabelled.generation, relabelled.fps) == \
        (m.tracks, m.name, m.generation, m.fps)
    assert relabelled.known_features is m.known_features  # the same poses: the features decoded, bit for bit
    cut = m.crop(2, 12)
    assert cut.generation == m.generation and cut.name == "m" and cut.known_features is None  # new poses
    assert [(tr.start, tr.end) for tr in cut.tracks] == [pytest.approx((0.2 - 2 / m.fps, 12 / m.fps - 2 / m.fps))]


def test_mirroring_and_retiming_keep_the_tracks():
    from ems.augment import change_speed, mirror

    m, _ = _motion_with_everything()
    mirrored = mirror(m)
    assert [(tr.text, tr.parts) for tr in mirrored.tracks] == [("waves with the right hand", ("right_arm",))]
    assert mirrored.segments[0].text == "waves with the right hand" and mirrored.name == "m"
    faster = change_speed(m, 2.0, relabel=False)
    assert [(tr.start, tr.end) for tr in faster.tracks] == [(0.1, 0.5)] and faster.segments[0].end == 0.8


def test_constraints_on_a_method_without_a_connection_net_are_met_by_the_correction_alone():
    from ems.constraints import Waypoint

    model = stub_model("text-context")  # no N_cvae: nothing for the latent search to optimise but its own
    motion = model.generate([("walks forward", 2.0), ("turns left", 2.0)], seed=0,
                            constraints=[Waypoint(4.0, 0.5, 1.0)])
    end = motion.root[-1, [0, 2]]
    assert np.abs(end - [0.5, 1.0]).max() < 0.05 and motion.generation["constraints"]["after"]

"""The short-window critic (``loss.critic``, ems/model/critic.py): data-free checks of its parts,
and one fine-tuning step on the real data that it learns by its own loss, not the model's."""
from __future__ import annotations

import json

import torch

from ems.config import preset
from ems.losses import feature_matching
from ems.model.critic import WindowCritic, critic_loss, motion_channels


def _walks(batch: int, T: int, tremble: float, seed: int) -> torch.Tensor:
    """Body-frame joints (B, T, 22, 3) in decimetres swinging smoothly at 1 Hz (12.5 fps), plus a
    frame-to-frame tremble of size ``tremble``."""
    g = torch.Generator().manual_seed(seed)
    t = torch.arange(T).float()[None, :, None, None]
    phase = torch.rand(batch, 1, 22, 3, generator=g) * 6.28
    return torch.sin(2 * torch.pi * t / 12.5 + phase) + tremble * torch.randn(batch, T, 22, 3, generator=g)


def test_motion_channels_are_velocities_and_accelerations_where_both_exist():
    j = torch.zeros(1, 5, 22, 3)
    j[0, :, 0, 0] = torch.tensor([0.0, 1.0, 3.0, 6.0, 10.0])  # velocities 1, 2, 3, 4; accelerations 1, 1, 1
    valid = torch.tensor([[True, True, True, True, False]])
    x, m = motion_channels(j, valid)
    assert x.shape == (1, 8 * 22, 3)
    # per joint: its velocity (x, y, z), its acceleration (x, y, z), the logs of their magnitudes
    assert x[0, 0].tolist() == [2.0, 3.0, 4.0] and x[0, 3].tolist() == [1.0, 1.0, 1.0]
    assert torch.allclose(x[0, 6], torch.log(torch.tensor([2.0, 3.0, 4.0]) + 1e-3))
    assert torch.allclose(x[0, 7], torch.log(torch.tensor([1.0, 1.0, 1.0]) + 1e-4))
    assert torch.allclose(x[0, 8 + 7], torch.log(torch.tensor(1e-8 + 1e-4)))  # joint 1 still: the floor
    assert m.tolist() == [[True, True, False]]  # the last pair needs the padded frame


def test_feature_matching_is_zero_for_the_target_itself_and_grows_with_a_tremble():
    torch.manual_seed(0)
    critic = WindowCritic()
    target, valid = _walks(4, 40, 0.0, 1), torch.ones(4, 40, dtype=torch.bool)
    assert float(feature_matching(critic, target, target, valid).detach()) == 0.0
    small = float(feature_matching(critic, target + 0.01 * torch.randn_like(target), target, valid))
    large = float(feature_matching(critic, target + 0.1 * torch.randn_like(target), target, valid))
    assert 0 < small < large


def test_the_critic_learns_to_tell_a_trembling_motion_from_a_smooth_one():
    """A few dozen steps of its own loss on pairs as the paths offer them: the logistic loss
    falls from log 4 (chance) and held-out smooth windows score above trembling ones."""
    torch.manual_seed(0)
    critic = WindowCritic()
    opt = torch.optim.AdamW(critic.parameters(), lr=2e-3)
    valid = torch.ones(8, 30, dtype=torch.bool)
    first = None
    for step in range(40):
        critic.offer(_walks(8, 30, 0.0, step), _walks(8, 30, 0.05, 1000 + step), valid)
        loss = critic_loss(critic, critic.take())
        first = float(loss) if first is None else first
        opt.zero_grad()
        loss.backward()
        opt.step()
    assert float(loss) < 0.5 * first and critic.offered == []
    with torch.no_grad():
        real, fake = critic(_walks(16, 30, 0.0, 5000), valid[:1].expand(16, -1)), \
            critic(_walks(16, 30, 0.05, 6000), valid[:1].expand(16, -1))
    assert float((real > fake.max()).float().mean()) > 0.9


def test_a_fine_tuning_step_with_the_critic_updates_it_by_its_own_loss(tiny_run, bandai_dir, cache_dir, tmp_path):
    """With ``loss.critic`` the model builds a critic, the decoder's l_1 carries the feature
    matching term, and the critic changes by its own update (its loss is logged) while a learning
    rate of 0 for the model leaves every other weight as it was."""
    from ems.model.motion_model import MotionModel
    from ems.train import train

    cfg = preset("tiny", lr=0.0, autoencoder_lr=0.0, text_lr=0.0, critic_lr=1e-2)
    cfg.loss.critic = 1.0
    torch.manual_seed(cfg.seed)
    model = train(cfg, bandai_dir, tmp_path / "ft", cache_dir=cache_dir, progress=False,
                  init=tiny_run / "checkpoint", stop_after=3)
    start = MotionModel.from_pretrained(tiny_run / "checkpoint")
    assert model.critic is not None and start.critic is None
    for name in ("decoder", "motion_encoder", "text_encoder"):
        assert all(torch.equal(a, b) for a, b in zip(getattr(model, name).parameters(),
                                                     getattr(start, name).parameters())), name
    torch.manual_seed(cfg.seed)
    fresh = MotionModel(cfg, start.transform)
    assert not all(torch.equal(a, b) for a, b in zip(model.critic.parameters(), fresh.critic.parameters()))
    log = [json.loads(line) for line in (tmp_path / "ft" / "train_log.jsonl").read_text().splitlines()]
    assert all(r["critic"] > 0 for r in log)
    assert MotionModel.from_pretrained(tmp_path / "ft" / "checkpoint").critic is not None  # saved with the model

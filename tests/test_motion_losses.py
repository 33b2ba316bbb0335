"""The motion levers that are not in the paper (velocity, joint, energy and trajectory terms of
l_1, random autoencoder crops, the decoder's oscillators and memory tokens, the connection that
keeps each action's root velocity), on small hand-made tensors."""
from __future__ import annotations

import math

import numpy as np
import pytest
import torch

from ems.config import EMSConfig, LossWeights, preset
from ems.errors import EmsError
from ems.features import FEATURE_SIZE, FeatureTransform
from ems.losses import (body_joints, energy_l1, feature_weights, joint_l1, masked_smooth_l1, motion_l1, path_l1,
                        root_path)
from ems.model.layers import MotionDecoder
from ems.rotations import matrix_to_6d
from ems.skeleton import DEFAULT_SKELETON, forward_kinematics
from ems.methods.base import crop_sequences


def _identity_transform() -> FeatureTransform:
    t = FeatureTransform()
    t.mean, t.std = np.zeros(FEATURE_SIZE), np.ones(FEATURE_SIZE)
    return t


def _rest_features(T: int, height: float = 0.9) -> torch.Tensor:
    f = torch.zeros(1, T, FEATURE_SIZE)
    f[..., 0] = height
    f[..., 4:] = torch.as_tensor(matrix_to_6d(np.eye(3)), dtype=torch.float32).repeat(22)
    return f


def test_velocity_term_sees_a_jitter_that_the_mean_error_hides():
    # target 0; prediction +-0.1 alternating: per-frame error 0.1, frame differences 0.2
    T = 6
    target = torch.zeros(1, T, 1)
    pred = torch.tensor([0.1 * (-1) ** t for t in range(T)]).view(1, T, 1)
    valid = torch.ones(1, T, dtype=torch.bool)
    plain = masked_smooth_l1(pred, target, valid)
    assert float(plain) == pytest.approx(0.5 * 0.1 ** 2)
    with_velocity = motion_l1(pred, target, valid, velocity=2.0)
    assert float(with_velocity) == pytest.approx(0.5 * 0.1 ** 2 + 2.0 * 0.5 * 0.2 ** 2)
    # a constant offset has no velocity error
    assert float(motion_l1(target + 0.1, target, valid, velocity=2.0)) == pytest.approx(float(plain))


def test_velocity_term_ignores_pairs_with_a_padded_frame():
    target, pred = torch.zeros(1, 4, 1), torch.zeros(1, 4, 1)
    pred[0, 3] = 5.0  # padded
    valid = torch.tensor([[True, True, True, False]])
    assert float(motion_l1(pred, target, valid, velocity=1.0)) == 0.0


def test_body_joints_are_forward_kinematics_at_the_root_height():
    stats = (torch.zeros(FEATURE_SIZE), torch.ones(FEATURE_SIZE))
    j = body_joints(_rest_features(3), stats)[0]
    rest = forward_kinematics(np.broadcast_to(np.eye(3), (22, 3, 3)), np.array([0.0, 0.9, 0.0]), DEFAULT_SKELETON)
    np.testing.assert_allclose(j[0].numpy(), rest, atol=1e-5)


def test_joint_term_is_in_decimetres():
    # lift the whole body by 5 cm: every joint's height is 0.5 dm off, smooth-L1 0.5 * 0.5^2 on one
    # of its 3 coordinates, no velocity error
    stats = (torch.zeros(FEATURE_SIZE), torch.ones(FEATURE_SIZE))
    target, valid = _rest_features(4), torch.ones(1, 4, dtype=torch.bool)
    pred = target.clone()
    pred[..., 0] += 0.05
    dm = lambda f: body_joints(f, stats) * 10
    assert float(joint_l1(dm(pred), dm(target), valid)) == pytest.approx(0.5 * 0.5 ** 2 / 3, rel=1e-4)
    assert float(joint_l1(dm(target), dm(target), valid)) == pytest.approx(0.0, abs=1e-7)


def test_energy_term_is_blind_to_phase_but_not_to_amplitude():
    # one joint swinging along x: 1, -1, 1, -1 ...: speed 2 per frame, acceleration 4
    T = 8
    swing = torch.tensor([(-1.0) ** t for t in range(T)]).view(1, T, 1, 1) * torch.tensor([1.0, 0, 0])
    valid = torch.ones(1, T, dtype=torch.bool)
    assert float(energy_l1(-swing, swing, valid)) == pytest.approx(0.0, abs=1e-6)  # half a cycle off
    still = torch.zeros_like(swing)
    assert float(energy_l1(still, swing, valid)) == pytest.approx(2.0 + 4.0)
    assert float(energy_l1(0.5 * swing, swing, valid)) == pytest.approx(1.0 + 2.0)


def test_path_l1_uses_the_config_weights():
    target, valid = _rest_features(4), torch.ones(1, 4, dtype=torch.bool)
    pred = target.clone()
    pred[..., 0] += 0.05
    plain = float(path_l1(LossWeights(root=1.0))(pred, target, valid))
    assert plain == pytest.approx(0.5 * 0.05 ** 2 / FEATURE_SIZE, rel=1e-4)
    both = float(path_l1(LossWeights(root=1.0, joints=2.0), _identity_transform())(pred, target, valid))
    assert both == pytest.approx(plain + 2.0 * 0.5 * 0.5 ** 2 / 3, rel=1e-4)
    # a still offset moves no joint faster: the energy term adds nothing
    still = float(path_l1(LossWeights(root=1.0, energy=3.0), _identity_transform())(pred, target, valid))
    assert still == pytest.approx(plain, rel=1e-4)
    with pytest.raises(EmsError, match="normalisation"):  # joint positions need the transform's statistics
        path_l1(LossWeights(joints=1.0))


def test_random_crops_stay_inside_each_sequence_and_are_seeded():
    x = torch.arange(20, dtype=torch.float32).view(1, 20, 1).repeat(3, 1, 4)
    lengths = torch.tensor([20, 12, 5])
    first, L = crop_sequences(x, lengths, 8)
    assert first.shape == (3, 8, 4) and L.tolist() == [8, 8, 5] and first[0, :, 0].tolist() == list(range(8))
    a, La = crop_sequences(x, lengths, 8, seed=3)
    b, _ = crop_sequences(x, lengths, 8, seed=3)
    assert torch.equal(a, b) and La.tolist() == [8, 8, 5]
    for k in range(3):
        frames = a[k, 1:int(La[k]), 0]
        assert torch.all(frames[1:] - frames[:-1] == 1)  # consecutive frames of the sequence
        assert float(frames[-1]) < int(lengths[k])  # never past its end
    starts = {int(crop_sequences(x, lengths, 8, seed=s)[0][0, 1, 0]) - 1 for s in range(200)}
    assert starts == set(range(20 - 8 + 1))  # every start from 0 to length - crop, with the step's seed


def test_random_crop_of_one_ddp_share_equals_the_same_rows_of_the_whole_batch():
    x = torch.randn(4, 30, 2)
    lengths = torch.tensor([30, 25, 20, 15])
    whole, _ = crop_sequences(x, lengths, 10, seed=7)
    share, _ = crop_sequences(x[[1, 3]], lengths[[1, 3]], 10, seed=7, global_rows=4, rows=[1, 3])
    assert torch.equal(share, whole[[1, 3]])


def test_decoder_oscillators_add_a_swing_set_by_z_to_the_queries():
    torch.manual_seed(0)
    dec = MotionDecoder(1, 8, 1, 2, 16, 0.0, 4, oscillators=4, fps=12.5).eval()
    hz = dec.omega * 12.5 / (2 * math.pi)
    assert float(hz[0]) == pytest.approx(0.25) and float(hz[-1]) == pytest.approx(4.0)
    z, lengths = torch.randn(2, 4), torch.tensor([10, 10])
    with torch.no_grad():
        with_swing = dec(z, lengths)
        torch.nn.init.zeros_(dec.oscillator_out.weight)
        torch.nn.init.zeros_(dec.oscillator_out.bias)
        silent = dec(z, lengths)
        dec.omega = None  # the same decoder without oscillators
        plain = dec(z, lengths)
    assert torch.equal(silent, plain)  # the oscillators enter only through their output layer
    assert not torch.allclose(with_swing, plain)


def test_oscillator_tuning_bounds_how_far_z_moves_each_frequency():
    """The tuning is exp(tuning * tanh(.)) of the base frequency: within +-10 % at 0.1, +-35 % at 0.3."""
    torch.manual_seed(0)
    seen = {}
    for tuning in (0.1, 0.3):
        dec = MotionDecoder(1, 8, 1, 2, 16, 0.0, 4, oscillators=4, fps=12.5, tuning=tuning).eval()
        with torch.no_grad():
            dec.oscillator_tune.weight.fill_(100.0)  # saturate tanh: the largest tune z can ask for
            dec.oscillator_tune.bias.zero_()
            z = torch.ones(1, 4)
            ratio = torch.exp(dec.tuning * torch.tanh(dec.oscillator_tune(z)))
        seen[tuning] = float(ratio.max())
    assert seen[0.1] == pytest.approx(math.exp(0.1)) and seen[0.3] == pytest.approx(math.exp(0.3))


def test_decoder_memory_tokens_keep_the_output_shape_and_padding():
    dec = MotionDecoder(3, 8, 1, 2, 16, 0.0, 4, memory_tokens=3)
    out = dec(torch.randn(2, 4), torch.tensor([5, 2]))
    assert out.shape == (2, 5, 3) and torch.all(out[1, 2:] == 0)


def test_a_checkpoint_saved_before_these_options_loads(tmp_path):
    from ems.model.motion_model import MotionModel

    cfg = preset("tiny")
    old = {k: v for k, v in cfg.to_dict().items() if k not in ("decoder_tokens", "decoder_oscillators",
                                                                 "autoencoder_random_crop")}
    old["loss"] = {k: v for k, v in old["loss"].items() if k not in ("velocity", "joints", "energy")}
    model = MotionModel(EMSConfig.from_dict(old), _identity_transform(), text_dim=8)
    model.save_pretrained(tmp_path)
    loaded = MotionModel.from_pretrained(tmp_path)
    assert loaded.cfg.decoder_oscillators == 0 and loaded.cfg.loss.energy == 0.0
    assert set(loaded.state_dict()) == set(model.state_dict())


@pytest.mark.parametrize("field, value", [("decoder_tokens", 0), ("decoder_oscillators", -1),
                                          ("autoencoder_crop_seconds", 0.0), ("oscillator_tuning", -0.1),
                                          ("oscillator_tuning", 1.5)])
def test_bad_lever_settings_are_refused(field, value):
    with pytest.raises(EmsError, match=field):
        preset("tiny", **{field: value})


def test_negative_loss_weights_are_refused():
    with pytest.raises(EmsError, match="energy"):
        preset("tiny", loss=dict(energy=-1.0))


def test_path_l1_reuses_a_targets_joints_without_changing_the_loss():
    torch.manual_seed(0)
    weights, t = LossWeights(root=5.0, velocity=1.0, joints=1.0, energy=2.0), _identity_transform()
    stats = (torch.zeros(FEATURE_SIZE), torch.ones(FEATURE_SIZE))
    target = _rest_features(6) + 0.05 * torch.randn(1, 6, FEATURE_SIZE)
    valid = torch.tensor([[True] * 5 + [False]])
    l1 = path_l1(weights, t)
    for k in range(3):  # several predictions against one ground truth, and a shorter one
        pred = target + 0.1 * torch.randn_like(target)
        pred = pred[:, :4] if k == 2 else pred
        fresh = motion_l1(pred, target, valid, feature_weights(5.0), 1.0, 1.0, 2.0, stats)
        assert float(l1(pred, target, valid)) == pytest.approx(float(fresh), rel=1e-6)


def test_root_path_integrates_heading_and_body_velocity_like_the_feature_transform():
    # 1 m/s forward in the body frame while turning at pi/2 rad/s, 10 fps: the numpy decoder
    # (FeatureTransform.motion_parts) and the torch path agree; a straight walk is hand-computed
    f = _rest_features(20)
    f[..., 2], f[..., 3] = 1.0, math.pi / 2
    t = _identity_transform()
    t.fps = 10.0
    stats = (torch.zeros(FEATURE_SIZE), torch.ones(FEATURE_SIZE))
    path = root_path(f, stats, 10.0)[0].numpy()
    _, root = t.motion_parts(f[0].numpy())
    np.testing.assert_allclose(path, root[:, [0, 2]], atol=1e-5)
    f[..., 3] = 0.0
    np.testing.assert_allclose(root_path(f, stats, 10.0)[0, :, 1].numpy(), 0.1 * np.arange(1, 21), atol=1e-6)


def test_trajectory_term_charges_a_walk_in_the_wrong_direction_its_displacement():
    # target walks +z at 1 m/s for 2 s (10 fps), prediction the same poses backward: the path
    # error after k frames is 0.2 k m in z (smooth-L1: 0.2k - 0.5 once >= 1, 0.5 x^2 below),
    # averaged over x and z and the 20 frames
    target = _rest_features(20)
    target[..., 2] = 1.0
    backward = target.clone()
    backward[..., 2] = -1.0
    valid = torch.ones(1, 20, dtype=torch.bool)
    w, t = LossWeights(root=1.0, trajectory=2.0), _identity_transform()
    t.fps = 10.0
    gap = 0.2 * np.arange(1, 21)
    expected = np.where(gap < 1, 0.5 * gap ** 2, gap - 0.5).mean() / 2
    feature_part = float(path_l1(LossWeights(root=1.0), t)(backward, target, valid))
    total = float(path_l1(w, t)(backward, target, valid))
    assert total - feature_part == pytest.approx(2.0 * expected, rel=1e-5)
    assert float(path_l1(w, t)(target, target, valid)) == 0.0
    with pytest.raises(EmsError, match="normalisation"):
        path_l1(LossWeights(trajectory=1.0))


def test_connection_keeps_the_actions_ground_speed_inside_the_action():
    # C^i: 2 window frames + 6 action frames + 2, walking 1 m/s sideways-forward; T^i at 1.5 m/s:
    # scale 1.5 at full weight, ramp weights 1/3 2/3 1 1 2/3 1/3 (P = 2), direction kept
    from ems.methods.factorized import keep_action_root

    mean, std = np.zeros(FEATURE_SIZE), np.ones(FEATURE_SIZE)
    c, t = torch.zeros(10, FEATURE_SIZE), torch.zeros(6, FEATURE_SIZE)
    c[:, 1], c[:, 2], c[:, 3] = 0.6, 0.8, 0.3
    t[:, 2] = 1.5
    out = keep_action_root(c, t, pp=2, P=2, mean=mean, std=std)
    weight = np.array([0, 0, 1 / 3, 2 / 3, 1, 1, 2 / 3, 1 / 3, 0, 0])
    speed = np.hypot(out[:, 1].numpy(), out[:, 2].numpy())
    np.testing.assert_allclose(speed, 1 + 0.5 * weight, atol=1e-6)
    np.testing.assert_allclose(out[:, 1] / out[:, 2], 0.75, atol=1e-6)  # C^i's direction
    assert torch.equal(out[:, [0, *range(3, FEATURE_SIZE)]], c[:, [0, *range(3, FEATURE_SIZE)]])  # turn, poses: C^i's
    t[:, 2] = 5.0  # at most twice as fast
    np.testing.assert_allclose(keep_action_root(c, t, 2, 2, mean, std)[4, 1:3].norm().item(), 2.0, atol=1e-6)


def test_generation_with_connection_keeps_root_changes_only_the_root(tmp_path):
    t = _identity_transform()
    t.fps = 12.5
    torch.manual_seed(0)
    from ems.model.motion_model import MotionModel

    model = MotionModel(preset("tiny"), t).eval()
    plain = model.generate([("walks forward", 2.0), ("runs", 2.0)], seed=0, plant_feet=False)
    model.cfg.connection_keeps_root = True
    kept = model.generate([("walks forward", 2.0), ("runs", 2.0)], seed=0, plant_feet=False)
    fp, fk = plain.features(t), kept.features(t)
    np.testing.assert_allclose(fp[:, 4:], fk[:, 4:], atol=1e-5)  # the same poses
    assert np.abs(fp[1:, 1:4] - fk[1:, 1:4]).max() > 1e-4  # another root velocity


def test_energy_spread_weighs_how_unevenly_a_joint_moves():
    """Ground-truth speeds 0, 2, 0, 2 (uneven) against 1, 1, 1, 1: the same mean speed, so the
    mean term sees only the accelerations (|2| each against 0: 2); the spread term sees the
    speed's standard deviation 1 against 0 and the acceleration's 0 against 0: 1."""
    import torch

    from ems.losses import energy_l1

    t = torch.zeros(1, 5, 1, 3)
    t[0, :, 0, 0] = torch.tensor([0.0, 0.0, 2.0, 2.0, 4.0])
    p = torch.zeros(1, 5, 1, 3)
    p[0, :, 0, 0] = torch.tensor([0.0, 1.0, 2.0, 3.0, 4.0])
    valid = torch.ones(1, 5, dtype=torch.bool)
    assert float(energy_l1(p, t, valid)) == pytest.approx(2.0)
    assert float(energy_l1(p, t, valid, spread=True)) == pytest.approx(1.0, abs=1e-3)
    assert float(energy_l1(t, t, valid, spread=True)) == pytest.approx(0.0, abs=1e-3)
    valid[0, 3:] = False  # frames past the valid ones do not count: 0, 2 against 1, 1 -> spreads 1 and 0
    assert float(energy_l1(p, t, valid, spread=True)) == pytest.approx(1.0, abs=1e-3)


def test_distribution_term_matches_sorted_log_speeds_and_sees_stillness():
    """One joint along x. Target speeds 0, 0, 2, 2 (still, then moving); prediction speeds
    2, 2, 0, 0 (the same motion in the other order): sorted, they are equal, so the speed part is
    0 and only the accelerations can differ (target 0, 2, 0; prediction 0, 2, 0: equal too).
    A prediction that trembles where the target holds still (speed 0.01 instead of 0) costs
    log((0.01 + floor) / floor) on those frames, however small the tremble is next to the
    motion's peaks: the capture test reads such floors."""
    from ems.losses import DISTRIBUTION_FLOORS, distribution_l1

    def line(xs):
        j = torch.zeros(1, len(xs), 1, 3)
        j[0, :, 0, 0] = torch.tensor(xs)
        return j

    valid = torch.ones(1, 5, dtype=torch.bool)
    target = line([0.0, 0.0, 0.0, 2.0, 4.0])  # speeds 0, 0, 2, 2; accelerations 0, 2, 0
    swapped = line([0.0, 2.0, 4.0, 4.0, 4.0])  # speeds 2, 2, 0, 0; accelerations 0, 2, 0
    assert float(distribution_l1(swapped, target, valid)) == pytest.approx(0.0, abs=1e-4)
    trembling = line([0.0, 0.01, 0.0, 2.0, 4.0])  # speeds 0.01, 0.01, 2, 2; accelerations 0.02, 2.01, 0
    fs, fa = DISTRIBUTION_FLOORS
    speed = 2 * math.log((0.01 + fs) / fs) / 4  # two of four sorted speeds differ
    # sorted accelerations 0, 0.02, 2.01 against 0, 0, 2
    acc = (math.log((0.02 + fa) / fa) + math.log((2.01 + fa) / (2 + fa))) / 3
    assert float(distribution_l1(trembling, target, valid)) == pytest.approx(speed + acc, rel=1e-3)
    # padded frames count on neither side: with the last two frames padded only 0, 0 against 0.01, 0.01 remain
    valid[0, 3:] = False
    assert float(distribution_l1(trembling, target, valid)) == pytest.approx(
        math.log((0.01 + fs) / fs) + math.log((0.02 + fa) / fa), rel=1e-3)


def test_spectrum_term_charges_a_swing_at_the_wrong_rate_but_not_at_the_wrong_phase():
    """A 2 Hz sinusoid of amplitude 1 over 50 frames at 12.5 fps (exactly 8 cycles, so its Hann-
    windowed spectrum is bins 7, 8, 9 at 1/4, 1/2, 1/4): shifted in phase it costs nothing; half
    as big it costs half of those bins' sum (0.5); at 1.5 Hz (6 cycles: bins 5, 6, 7) the two
    spectra share only bin 7, |1/4 - 1/4| = 0, and differ by 1/4 + 1/2 (2 Hz's bins 8, 9) plus
    1/4 + 1/2 (1.5 Hz's bins 5, 6): 1.5."""
    from ems.losses import amplitude_spectrum, spectrum_l1

    T = 50
    t = torch.arange(T).float()

    def swing(hz, phase=0.0, amplitude=1.0):
        j = torch.zeros(1, T, 1, 3)
        j[0, :, 0, 0] = amplitude * torch.sin(2 * math.pi * hz * t / 12.5 + phase)
        return j

    valid = torch.ones(1, T, dtype=torch.bool)
    spectrum = amplitude_spectrum(swing(2.0), valid)[0, :, 0]
    assert float(spectrum[8]) == pytest.approx(0.5, abs=0.01) and float(spectrum.argmax()) == 8
    assert float(spectrum_l1(swing(2.0, 1.3), swing(2.0), valid)) == pytest.approx(0.0, abs=1e-3)
    assert float(spectrum_l1(swing(2.0, amplitude=0.5), swing(2.0), valid)) == pytest.approx(0.5, abs=0.02)
    assert float(spectrum_l1(swing(1.5), swing(2.0), valid)) == pytest.approx(1.5, abs=0.05)
    # padded frames are not part of either spectrum
    short = valid.clone()
    short[0, 30:] = False
    assert float(spectrum_l1(swing(2.0) * short[..., None, None], swing(2.0), short)) == pytest.approx(0.0, abs=1e-5)

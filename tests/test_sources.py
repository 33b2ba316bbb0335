"""Several data sources as one: shares, weighted draws, and the real Bandai-Namco + HDM05 mix."""
from __future__ import annotations

import subprocess
import sys
from collections import Counter
from pathlib import Path

import numpy as np
import pytest

from ems.data.bandai import ClipIndex, ClipInfo
from ems.data.sources import MixedData, open_motion_data
from ems.errors import EmsError


class Fake(ClipIndex):
    """A source of ``n`` clips over ``actions`` content labels, all in the train split."""

    def __init__(self, source: str, n: int, actions: int, root: str):
        self.source, self.root, self.cache_dir = source, Path(root), None
        self.clips = {f"{source}-{k}": ClipInfo(f"{source}-{k}", source, f"action{k % actions}", "normal", Path("x"))
                      for k in range(n)}


def mix(shares=None):
    return MixedData([Fake("bandai-namco", 90, 24, "/a"), Fake("hdm05", 22, 11, "/b")], shares)


def test_unnamed_sources_share_by_their_number_of_actions():
    assert mix().shares == pytest.approx({"bandai-namco": 24 / 35, "hdm05": 11 / 35})


def test_named_shares_are_kept_and_the_rest_goes_to_the_others():
    assert mix({"hdm05": 0.3}).shares == pytest.approx({"bandai-namco": 0.7, "hdm05": 0.3})
    # shares naming every source that add up to less than 1 are scaled up to 1
    assert mix({"hdm05": 0.2, "bandai-namco": 0.6}).shares == pytest.approx({"bandai-namco": 0.75, "hdm05": 0.25})


def test_bad_shares_are_refused_with_what_to_do():
    with pytest.raises(EmsError, match="add up to at most 1"):
        mix({"hdm05": 1.2})
    with pytest.raises(EmsError, match="numbers > 0"):
        mix({"hdm05": -0.1})
    with pytest.raises(EmsError, match="numbers > 0"):
        mix({"hdm05": 0, "bandai-namco": 0})
    with pytest.raises(EmsError, match="not among the data sources"):
        mix({"my-folder": 0.2})


def test_a_preset_naming_a_known_source_outside_the_mix_is_ignored():
    m = MixedData([Fake("bandai-namco", 10, 2, "/a"), Fake("humanoid", 10, 2, "/c/mine")], {"hdm05": 0.3})
    assert m.shares == pytest.approx({"bandai-namco": 0.5, "mine": 0.5})


def test_clips_are_drawn_by_their_sources_share():
    m = mix({"hdm05": 0.3})
    w = m.sampling_weights(list(m.clips))
    owners = np.array([n.startswith("hdm05") for n in m.clips])
    assert w.sum() == pytest.approx(1.0)
    assert w[owners].sum() == pytest.approx(0.3) and np.ptp(w[owners]) == 0  # evenly within a source
    only = m.sampling_weights([n for n in m.clips if n.startswith("hdm05")])  # a pool of one source
    assert only.sum() == pytest.approx(1.0)


def test_the_same_clip_name_in_two_folders_is_refused():
    a, b = Fake("humanoid", 3, 1, "/x/one"), Fake("humanoid", 3, 1, "/y/two")
    with pytest.raises(EmsError, match="is in both one and two"):
        MixedData([a, b])
    with pytest.raises(EmsError, match="same source twice"):
        MixedData([Fake("hdm05", 3, 1, "/a"), Fake("hdm05", 3, 1, "/b")])


def test_one_folder_draws_as_before(dataset, prepared):
    """A single source has no weights: its sequences are the ones every earlier checkpoint saw."""
    from ems.data.sequences import SequenceBuilder

    builder = SequenceBuilder(dataset, prepared, "test")
    assert builder.weights is None
    # as the code before mixing built them (recorded at commit 37ec665)
    assert builder.spec(0).clips == ("dataset-2_run_normal_032", "dataset-2_raise-up-left-hand_feminine_050",
                                     "dataset-2_walk-turn-left_exhausted_013")
    assert SequenceBuilder(dataset, prepared, "train", min_actions=1).spec(3).clips == (
        "dataset-2_wave-right-hand_normal_008", "dataset-2_walk-turn-right_elderly_029",
        "dataset-2_wave-both-hands_elderly_001", "dataset-2_raise-up-left-hand_elderly_006",
        "dataset-2_run_exhausted_009", "dataset-2_walk-turn-right_normal_021")


@pytest.fixture(scope="module")
def real_mix(bandai_dir, hdm05_dir, cache_dir):
    return open_motion_data([bandai_dir, hdm05_dir], cache_dir=cache_dir, shares={"hdm05": 0.3})


def test_real_mix_keeps_each_sources_labels_and_splits(real_mix):
    assert [type(s).__name__ for s in real_mix.sources] == ["BandaiNamco", "HDM05"]
    assert len(real_mix.contents) == 35  # 24 Bandai-Namco labels with clips, 11 of HDM05
    test = real_mix.names(split="test")
    assert {real_mix.clips[n].actor for n in test if n.startswith("HDM_")} == {"mm"}
    assert real_mix.describe("HDM_mm_squat1Reps_037_120") and real_mix.min_seconds("HDM_mm_squat1Reps_037_120") < 1


def test_real_training_sequences_draw_hdm05_at_its_share(real_mix):
    from ems.data.sequences import SequenceBuilder

    builder = SequenceBuilder(real_mix, real_mix.prepared(), "train", min_actions=1)
    drawn = Counter(c.startswith("HDM_") for i in range(400) for c in builder.spec(i).clips)
    share = drawn[True] / sum(drawn.values())
    assert 0.25 < share < 0.35, share  # drawn clip by clip it would be 127 / 2,374 = 5 %
    jumps = [c for i in range(400) for c in builder.spec(i).clips if "hopBothLegs" in c]
    assert jumps  # the 0.5-1.3 s jumps are in the pool


def test_cli_reads_two_folders(bandai_dir, hdm05_dir):
    out = subprocess.run([sys.executable, "-m", "ems.cli", "data", "info", "--data-dir", str(bandai_dir),
                          "--data-dir", str(hdm05_dir)], capture_output=True, text=True)
    assert out.returncode == 0, out.stderr
    assert "in 2 data folders" in out.stdout and "hdm05 30%" in out.stdout  # the small preset's share
    assert "CC BY-NC 4.0" in out.stdout and "CC BY-SA 3.0" in out.stdout


def test_shares_come_from_the_config_and_the_command_line():
    from argparse import Namespace

    from ems.config import config_from_args, preset

    assert preset("small").data_shares == {"hdm05": 0.3} == preset("base").data_shares
    preset("small").data_shares["hdm05"] = 0.9  # a config never changes the preset it came from
    assert preset("small").data_shares == {"hdm05": 0.3}
    args = Namespace(config="small", steps=None, seed=None, set=["data_shares.hdm05=0.2", "data_shares.mine=0.1"])
    assert config_from_args(args).data_shares == {"hdm05": 0.2, "mine": 0.1}
    with pytest.raises(EmsError, match="is not a number"):
        config_from_args(Namespace(config="small", steps=None, seed=None, set=["data_shares.hdm05=lots"]))
    with pytest.raises(EmsError, match="numbers > 0"):
        preset("small", data_shares={"hdm05": -1})


def test_a_misspelt_share_for_one_folder_is_refused(bandai_dir, cache_dir):
    assert type(open_motion_data(bandai_dir, cache_dir=cache_dir, shares={"hdm05": 0.3})).__name__ == "BandaiNamco"
    with pytest.raises(EmsError, match="data_shares names hdm5"):
        open_motion_data(bandai_dir, cache_dir=cache_dir, shares={"hdm5": 0.3})


def test_label_weights_draw_a_label_more_often_within_its_source(real_mix):
    """config.label_weights: a label's clips weigh that many times their source's other clips."""
    from ems.data.sequences import SequenceBuilder

    prepared = real_mix.prepared()
    plain = SequenceBuilder(real_mix, prepared, "train", min_actions=1)
    boosted = SequenceBuilder(real_mix, prepared, "train", min_actions=1, label_weights={"squat": 2, "absent": 5})
    content = [real_mix.clips[n].content for n in boosted.pool]
    squat = next(i for i, c in enumerate(content) if c == "squat")
    other = next(i for i, c in enumerate(content) if c == "jump")
    assert boosted.weights[squat] / boosted.weights[other] == pytest.approx(2.0)
    assert plain.weights[squat] / plain.weights[other] == pytest.approx(1.0)

    def share(builder):
        drawn = Counter(real_mix.clips[c].content for i in range(400) for c in builder.spec(i).clips)
        return drawn["squat"] / sum(drawn.values())

    assert share(boosted) > 1.5 * share(plain)  # drawn without repeats, so a little under 2x


def test_label_weights_come_from_the_config_and_the_command_line():
    from argparse import Namespace

    from ems.config import config_from_args, preset

    args = Namespace(config="small", steps=None, seed=None, set=["label_weights.walk-back=3"])
    assert config_from_args(args).label_weights == {"walk-back": 3.0}
    with pytest.raises(EmsError, match="is not a number"):
        config_from_args(Namespace(config="small", steps=None, seed=None, set=["label_weights.walk-back=x"]))
    with pytest.raises(EmsError, match="label_weights must map labels to numbers > 0"):
        preset("small", label_weights={"walk-back": 0})


def test_a_label_on_one_side_only_always_gets_its_mirror_twin():
    """HDM05 kicks with the left leg only: the right-leg kick exists only as the mirror twin."""
    from ems.data.atoms import one_sided

    contents = {"kick-left-leg", "reach-up-right-hand", "wave-left-hand", "wave-right-hand", "walk-turn-left",
                "walk-turn-right", "squat", "walk-back"}
    assert one_sided(contents) == {"kick-left-leg", "reach-up-right-hand"}
    assert one_sided(contents | {"kick-right-leg"}) == {"reach-up-right-hand"}


def test_one_sided_atoms_are_mirrored_and_their_text_says_the_other_side(real_mix):
    import numpy as np

    from ems.config import preset
    from ems.data.atoms import AtomicSamples

    prepared = real_mix.prepared()
    cfg = preset("tiny", mirror_or_speed=0.0, mirror_one_sided=True)  # only the one-sided rule mirrors
    transform = prepared.fit_transform(real_mix.names(split="train"))
    samples = AtomicSamples(real_mix, prepared, cfg, transform, "train", count=20)
    assert not AtomicSamples(real_mix, prepared, preset("tiny"), transform, "train", count=2).one_sided  # off by default
    assert "kick-left-leg" in samples.one_sided and "wave-left-hand" not in samples.one_sided
    raw = prepared.clip_features(next(n for n in real_mix.names(split="train")
                                      if real_mix.clips[n].content == "kick-left-leg"))
    _, text = samples._synthetic(raw.astype(np.float64), "kicks forward with the left leg", np.random.default_rng(0),
                                 "kick-left-leg")
    assert text == "kicks forward with the right leg"
    _, text = samples._synthetic(raw.astype(np.float64), "waves with the left hand", np.random.default_rng(0),
                                 "wave-left-hand")
    assert "right" not in text  # a label with both sides in the data keeps mirror_or_speed (here: a speed twin)


def test_a_lie_down_closes_its_sequence(real_mix):
    """Nothing in the data gets up from the floor: a lie-down is never cross-faded into a standing start."""
    from ems.data.sequences import ENDS_DOWN, SequenceBuilder

    builder = SequenceBuilder(real_mix, real_mix.prepared(), "train", min_actions=1, label_weights={"lie-down": 10})
    specs = [builder.spec(i).clips for i in range(300)]
    downs = [(k, len(s)) for s in specs for k, c in enumerate(s) if real_mix.clips[c].content in ENDS_DOWN]
    assert len(downs) > 10  # drawn, and drawn often at this weight
    assert all(k == n - 1 for k, n in downs)  # always as the last clip
    assert any(n > 1 for _, n in downs)  # also at the end of longer sequences, not only alone

"""The text-side levers for words the training texts never had (``text_sentence_token``,
``text_token_dropout``), on a fresh tiny model: what T_enc reads, and when."""
from __future__ import annotations

import numpy as np
import pytest
import torch

from ems.config import preset
from ems.errors import EmsError
from ems.features import FEATURE_SIZE, FeatureTransform
from ems.model.motion_model import MotionModel

CONTEXT = [("a person stands", "a person walks forward quickly", "")]


def _model(**fields) -> MotionModel:
    t = FeatureTransform()
    t.mean, t.std = np.zeros(FEATURE_SIZE), np.ones(FEATURE_SIZE)
    torch.manual_seed(0)
    return MotionModel(preset("tiny", **fields), t).eval()


def test_sentence_token_is_each_texts_mean_token_feature_at_its_start():
    plain, with_sentence = _model(), _model(text_sentence_token=True)
    x, valid, seg = plain.text_inputs(CONTEXT)
    xs, valid_s, seg_s = with_sentence.text_inputs(CONTEXT)
    assert int(valid_s.sum()) == int(valid.sum()) + 2  # one more token for each of the two texts
    for k in (0, 1):
        words = x[0][seg[0] == k]
        mine = xs[0][seg_s[0] == k]
        torch.testing.assert_close(mine[0], words.mean(0))
        torch.testing.assert_close(mine[1:], words)


def test_token_dropout_acts_in_training_only_and_never_empties_a_text():
    model = _model(text_token_dropout=0.5)
    plain = _model()
    model.load_state_dict(plain.state_dict())
    with torch.no_grad():
        torch.testing.assert_close(model.encode_text(CONTEXT)[0], plain.encode_text(CONTEXT)[0])  # eval: all tokens
        model.train()
        outs = {tuple(model.encode_text(CONTEXT)[0][0, :4].tolist()) for _ in range(8)}
    assert len(outs) > 1  # a different subset of tokens each call
    model.cfg.text_token_dropout = 0.9999  # every token drawn out: the whole text is kept instead
    torch.manual_seed(1)
    with torch.no_grad():
        torch.testing.assert_close(model.encode_text(CONTEXT)[0], plain.encode_text(CONTEXT)[0])
    with pytest.raises(EmsError, match="text_token_dropout"):
        preset("tiny", text_token_dropout=1.0)

"""The instruction → token predictors on constructed data: they learn a mapping from condition to
tokens, the transformer keeps the tokens of one grasp together where the classifier cannot, and
sampling is seeded and checked."""

import pytest
import torch

from harness.errors import ConfigError
from harness.semgrasp.predictors import PredictorConfig, make_predictor
from harness.semgrasp.training import TrainingSettings, train_predictor

CONFIG = PredictorConfig(codebook_sizes=(8, 8, 8), condition_dim=6, text_dim=12, width=32, layers=2, heads=2,
                         dropout=0.0)


def train(name, text, condition, tokens, steps=300, seed=0):
    return train_predictor(name, text, condition, tokens, CONFIG, TrainingSettings(steps, batch=len(tokens), lr=3e-3,
                                                                                    seed=seed))[0]


@pytest.fixture(scope="module")
def mapping():
    """Four instructions × two objects, each pair with its own tokens."""
    g = torch.Generator().manual_seed(1)
    texts, conditions = torch.randn(4, 12, generator=g), torch.randn(2, 6, generator=g)
    text = texts.repeat_interleave(2, 0)
    condition = conditions.repeat(4, 1)
    tokens = torch.randint(0, 8, (8, 3), generator=g)
    return text, condition, tokens


@pytest.mark.parametrize("name", ["transformer", "classifier"])
def test_both_predictors_learn_the_tokens_of_each_instruction_and_object(mapping, name):
    text, condition, tokens = mapping
    model = train(name, text, condition, tokens)
    assert torch.equal(model.sample(text, condition, temperature=0.0), tokens)
    # top-1 sampling is the argmax too
    assert torch.equal(model.sample(text, condition, top_k=1, generator=torch.Generator().manual_seed(0)), tokens)


def test_the_transformer_keeps_one_grasps_tokens_together_the_classifier_mixes_them():
    """One instruction, two equally likely grasps: (1, 2, 3) and (4, 5, 6)."""
    text, condition = torch.ones(64, 12), torch.ones(64, 6)
    tokens = torch.tensor([[1, 2, 3], [4, 5, 6]]).repeat(32, 1)
    coherent = {}
    for name in ("transformer", "classifier"):
        model = train(name, text, condition, tokens)
        drawn = model.sample(text[:1].expand(400, -1), condition[:1].expand(400, -1),
                             generator=torch.Generator().manual_seed(0))
        whole = (drawn == torch.tensor([1, 2, 3])).all(1) | (drawn == torch.tensor([4, 5, 6])).all(1)
        coherent[name] = whole.float().mean().item()
        assert {1, 4} <= set(drawn[:, 0].tolist())  # both grasps are drawn
    # drawn independently, a token set is whole with probability 2 · 0.5³ = 0.25
    assert coherent["classifier"] < 0.5
    assert coherent["transformer"] > 0.9


def test_sampling_is_seeded(mapping):
    text, condition, tokens = mapping
    model = make_predictor("transformer", CONFIG).eval()
    a = model.sample(text, condition, generator=torch.Generator().manual_seed(3))
    b = model.sample(text, condition, generator=torch.Generator().manual_seed(3))
    assert torch.equal(a, b)


def test_bad_settings_are_config_errors(mapping):
    text, condition, _ = mapping
    with pytest.raises(ConfigError, match="unknown predictor"):
        make_predictor("gpt", CONFIG)
    with pytest.raises(ConfigError, match="multiple of heads"):
        PredictorConfig(width=30, heads=4)
    model = make_predictor("classifier", CONFIG)
    with pytest.raises(ConfigError, match="temperature"):
        model.sample(text, condition, temperature=-1.0)
    with pytest.raises(ConfigError, match="top_k"):
        model.sample(text, condition, top_k=0)
    with pytest.raises(ConfigError, match="as many"):
        train_predictor("classifier", text, condition[:3], torch.zeros(8, 3, dtype=torch.long), CONFIG)

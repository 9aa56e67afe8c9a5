"""Instruction → grasp tokens: the two predictors of issue 8 (torch).

Both read a condition — the instruction's sentence embedding (all-MiniLM-L6-v2, 384 values,
:func:`harness.semantics.alignment.embedding`) and the object's features and size (the
tokenizer's :class:`~harness.semgrasp.tokenizer.ObjectEncoder` output, ``object_features`` + 1
values) — and give a distribution over the tokenizer's ⟨o, m, r⟩.

* :class:`TokenClassifier` — SemGrasp's baseline: one MLP, one softmax head per token, the three
  tokens independent given the condition.
* :class:`TokenTransformer` — a small autoregressive transformer: the condition enters as two
  prefix positions (instruction, object), then ⟨o⟩, ⟨m⟩, ⟨r⟩ are predicted in turn, each seeing the
  condition and the tokens before it (a causal mask). Where an instruction allows several grasps
  (a "pinch" from either side), the tokens of one grasp belong together; the classifier draws
  each token on its own and can pair the ⟨o⟩ of one grasp with the ⟨m⟩ of another.

Both are trained by cross-entropy on the tokens (:meth:`loss`, the transformer by teacher
forcing) and sampled with a temperature and a top-k (:meth:`sample`), seeded through a
``torch.Generator``.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass

import torch
from torch import nn
from torch.nn import functional as F

from ..errors import ConfigError

#: all-MiniLM-L6-v2's embedding length
TEXT_DIM = 384
PREDICTORS = ("transformer", "classifier")


@dataclass(frozen=True)
class PredictorConfig:
    """The predictors' shape.

    codebook_sizes : codes of ⟨o⟩, ⟨m⟩, ⟨r⟩ (the tokenizer's; the first ``levels`` are predicted)
    levels : how many tokens (the tokenizer's levels)
    condition_dim : length of the object's features and size (the tokenizer's object_features + 1)
    text_dim : length of the instruction's embedding
    width : the transformer's model width and the classifier's hidden width
    layers, heads : the transformer's decoder layers and attention heads
    dropout : dropout in training
    """

    codebook_sizes: tuple[int, int, int] = (64, 256, 256)
    levels: int = 3
    condition_dim: int = 129
    text_dim: int = TEXT_DIM
    width: int = 128
    layers: int = 3
    heads: int = 4
    dropout: float = 0.1

    def __post_init__(self) -> None:
        if self.levels not in (1, 2, 3) or len(self.codebook_sizes) != 3 or min(self.codebook_sizes) < 2:
            raise ConfigError("a predictor needs levels 1, 2 or 3 and three codebook sizes ≥ 2")
        if min(self.condition_dim, self.text_dim, self.width, self.layers, self.heads) < 1:
            raise ConfigError("condition_dim, text_dim, width, layers and heads must be ≥ 1")
        if self.width % self.heads:
            raise ConfigError(f"width {self.width} is not a multiple of heads {self.heads}")
        if not 0 <= self.dropout < 1:
            raise ConfigError("dropout must lie in [0, 1)")

    def describe(self) -> dict:
        return asdict(self)

    @property
    def sizes(self) -> tuple[int, ...]:
        return tuple(self.codebook_sizes[: self.levels])


def _sample_from(logits: torch.Tensor, temperature: float, top_k: int | None, generator: torch.Generator | None
                 ) -> torch.Tensor:
    """(B,) one index per row of logits (B, K): the argmax at temperature 0, else a draw from the
    softmax at that temperature over the ``top_k`` largest."""
    if temperature == 0:
        return logits.argmax(-1)
    if top_k is not None and top_k < logits.shape[-1]:
        kth = torch.topk(logits, top_k, dim=-1).values[:, -1:]
        logits = logits.masked_fill(logits < kth, float("-inf"))
    return torch.multinomial(F.softmax(logits / temperature, dim=-1), 1, generator=generator)[:, 0]


def _check_sampling(temperature: float, top_k: int | None) -> None:
    if temperature < 0:
        raise ConfigError(f"temperature must be ≥ 0, not {temperature}")
    if top_k is not None and top_k < 1:
        raise ConfigError(f"top_k must be ≥ 1, not {top_k}")


class TokenClassifier(nn.Module):
    """SemGrasp's baseline: the tokens predicted independently from the condition."""

    name = "classifier"

    def __init__(self, config: PredictorConfig = PredictorConfig()):
        super().__init__()
        self.config = c = config
        self.body = nn.Sequential(nn.Linear(c.text_dim + c.condition_dim, c.width), nn.GELU(), nn.Dropout(c.dropout),
                                  nn.Linear(c.width, c.width), nn.GELU())
        self.heads = nn.ModuleList(nn.Linear(c.width, k) for k in c.sizes)

    def logits(self, text: torch.Tensor, condition: torch.Tensor) -> list[torch.Tensor]:
        """One (B, K_i) tensor of logits per token."""
        h = self.body(torch.cat([text, condition], dim=-1))
        return [head(h) for head in self.heads]

    def loss(self, text: torch.Tensor, condition: torch.Tensor, tokens: torch.Tensor) -> torch.Tensor:
        """Mean cross-entropy per token; tokens (B, levels)."""
        return sum(F.cross_entropy(l, tokens[:, i]) for i, l in enumerate(self.logits(text, condition))) / len(self.heads)

    @torch.no_grad()
    def sample(self, text: torch.Tensor, condition: torch.Tensor, temperature: float = 1.0, top_k: int | None = None,
               generator: torch.Generator | None = None) -> torch.Tensor:
        """(B, levels) tokens, each drawn on its own."""
        _check_sampling(temperature, top_k)
        return torch.stack([_sample_from(l, temperature, top_k, generator) for l in self.logits(text, condition)], -1)


class TokenTransformer(nn.Module):
    """The autoregressive predictor (module docstring)."""

    name = "transformer"

    def __init__(self, config: PredictorConfig = PredictorConfig()):
        super().__init__()
        self.config = c = config
        self.text_in = nn.Linear(c.text_dim, c.width)
        self.condition_in = nn.Linear(c.condition_dim, c.width)
        # one embedding table per token level: a code of ⟨o⟩ and one of ⟨m⟩ are unrelated
        self.embed = nn.ModuleList(nn.Embedding(k, c.width) for k in c.sizes)
        self.position = nn.Parameter(torch.zeros(2 + c.levels, c.width))
        layer = nn.TransformerEncoderLayer(c.width, c.heads, 4 * c.width, c.dropout, activation="gelu",
                                           batch_first=True, norm_first=True)
        self.blocks = nn.TransformerEncoder(layer, c.layers, enable_nested_tensor=False)
        self.norm = nn.LayerNorm(c.width)
        self.heads = nn.ModuleList(nn.Linear(c.width, k) for k in c.sizes)
        nn.init.normal_(self.position, std=0.02)

    def _hidden(self, text: torch.Tensor, condition: torch.Tensor, tokens: torch.Tensor) -> torch.Tensor:
        """(B, 2 + t, width) for the prefix and the first t tokens (B, t)."""
        parts = [self.text_in(text)[:, None], self.condition_in(condition)[:, None]]
        parts += [self.embed[i](tokens[:, i])[:, None] for i in range(tokens.shape[1])]
        x = torch.cat(parts, dim=1)
        n = x.shape[1]
        x = x + self.position[:n]
        mask = torch.triu(torch.full((n, n), float("-inf")), diagonal=1)
        return self.norm(self.blocks(x, mask=mask))

    def logits(self, text: torch.Tensor, condition: torch.Tensor, tokens: torch.Tensor) -> list[torch.Tensor]:
        """Teacher forcing: token i's (B, K_i) logits from the condition and the true tokens before it."""
        h = self._hidden(text, condition, tokens[:, : self.config.levels - 1])
        # the object's position predicts ⟨o⟩, token i's position predicts token i + 1
        return [head(h[:, 1 + i]) for i, head in enumerate(self.heads)]

    def loss(self, text: torch.Tensor, condition: torch.Tensor, tokens: torch.Tensor) -> torch.Tensor:
        """Mean cross-entropy per token; tokens (B, levels)."""
        return sum(F.cross_entropy(l, tokens[:, i])
                   for i, l in enumerate(self.logits(text, condition, tokens))) / self.config.levels

    @torch.no_grad()
    def sample(self, text: torch.Tensor, condition: torch.Tensor, temperature: float = 1.0, top_k: int | None = None,
               generator: torch.Generator | None = None) -> torch.Tensor:
        """(B, levels) tokens, each drawn given those before it."""
        _check_sampling(temperature, top_k)
        tokens = torch.zeros(len(text), 0, dtype=torch.long)
        for i, head in enumerate(self.heads):
            h = self._hidden(text, condition, tokens)
            tokens = torch.cat([tokens, _sample_from(head(h[:, 1 + i]), temperature, top_k, generator)[:, None]], 1)
        return tokens


def make_predictor(name: str, config: PredictorConfig = PredictorConfig()) -> TokenClassifier | TokenTransformer:
    classes = {c.name: c for c in (TokenTransformer, TokenClassifier)}
    if name not in classes:
        raise ConfigError(f"unknown predictor {name!r}; predictors: {', '.join(PREDICTORS)}")
    return classes[name](config)


__all__ = ["PREDICTORS", "PredictorConfig", "TokenClassifier", "TokenTransformer", "make_predictor"]

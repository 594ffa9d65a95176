"""A BERT sentence encoder with mean pooling, run in numpy: all-MiniLM-L6-v2 without torch.

Why it exists: importing torch and transformers and building the model costs a process about
4 s of CPU before its first embedding (1.6 s torch, 1.2 s transformers, 2.2 s the model;
docs/performance.md), more than a short episode takes, and every evaluation and worker pays
it. The same forward pass as ``transformers``' BertModel (Devlin et al. 2019: token, position
and segment embeddings, then post-norm encoder layers of multi-head self-attention and a GELU
feed-forward block) on the weights in the model folder's ``model.safetensors``, tokenized by
the folder's ``tokenizer.json`` through ``tokenizers`` (the library transformers' fast
tokenizer runs on), starts in about 0.2 s. It gives the torch encoder's embeddings to float32
rounding (tests/reasoning/test_numpy_bert.py).
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path

import numpy as np


@dataclass(frozen=True)
class BertLayer:
    """One encoder layer's weights: matrices (in, out), the stored (out, in) transposed
    once, and biases (out,)."""

    query: tuple[np.ndarray, np.ndarray]
    key: tuple[np.ndarray, np.ndarray]
    value: tuple[np.ndarray, np.ndarray]
    attention_out: tuple[np.ndarray, np.ndarray]
    attention_norm: tuple[np.ndarray, np.ndarray]
    intermediate: tuple[np.ndarray, np.ndarray]
    output: tuple[np.ndarray, np.ndarray]
    output_norm: tuple[np.ndarray, np.ndarray]


def is_numpy_bert(folder: str | Path) -> bool:
    """Whether the transformer in ``folder`` is one :class:`NumpyBertEncoder` runs: a BERT with
    absolute positions and exact GELU, weights in model.safetensors, a tokenizer.json."""
    folder = Path(folder)
    try:
        config = json.loads((folder / "config.json").read_text())
    except (OSError, ValueError):
        return False
    return (config.get("model_type") == "bert" and config.get("hidden_act") == "gelu"
            and config.get("position_embedding_type", "absolute") == "absolute"
            and (folder / "model.safetensors").is_file() and (folder / "tokenizer.json").is_file())


class NumpyBertEncoder:
    """Sentence embeddings of a BERT model folder (see :func:`is_numpy_bert`): the tokens'
    last hidden states (B, T, H) averaged over the attention mask, then unit length where the
    model ends in Normalize (``normalize``) or the caller asks. ``max_length``: inputs longer
    than this many tokens are cut (sentence-transformers' max_seq_length)."""

    def __init__(self, folder: str | Path, max_length: int, normalize: bool = True):
        from safetensors.numpy import load_file
        from tokenizers import Tokenizer

        folder = Path(folder)
        config = json.loads((folder / "config.json").read_text())
        self.heads = int(config["num_attention_heads"])
        self.eps = float(config.get("layer_norm_eps", 1e-12))
        self.hidden_size = int(config["hidden_size"])
        self.normalize = normalize
        self.max_length = min(int(max_length), int(config["max_position_embeddings"]))
        weights = load_file(str(folder / "model.safetensors"))
        prefix = "bert." if "bert.embeddings.word_embeddings.weight" in weights else ""

        def pair(name: str, kind: tuple[str, str] = ("weight", "bias")) -> tuple[np.ndarray, np.ndarray]:
            return tuple(np.ascontiguousarray(weights[f"{prefix}{name}.{k}"].T, dtype=np.float32) for k in kind)

        self.word, self.position, self.segment = (weights[f"{prefix}embeddings.{n}_embeddings.weight"].astype(np.float32)
                                                  for n in ("word", "position", "token_type"))
        self.embedding_norm = pair("embeddings.LayerNorm")
        self.layers = [BertLayer(*(pair(f"encoder.layer.{i}.{n}") for n in (
            "attention.self.query", "attention.self.key", "attention.self.value", "attention.output.dense",
            "attention.output.LayerNorm", "intermediate.dense", "output.dense", "output.LayerNorm")))
            for i in range(int(config["num_hidden_layers"]))]
        self.tokenizer = Tokenizer.from_file(str(folder / "tokenizer.json"))
        self.tokenizer.no_padding()
        self.tokenizer.enable_truncation(self.max_length)

    def encode(self, sentences: list[str], batch_size: int = 32, normalize_embeddings: bool = False) -> np.ndarray:
        """(len(sentences), H) float32 embeddings, in batches of ``batch_size`` taken longest
        first (as sentence-transformers batches: padding changes the last bits)."""
        order = np.argsort([-len(s) for s in sentences])  # as MeanPoolingEncoder and sentence-transformers sort
        out = np.zeros((len(sentences), self.hidden_size), dtype=np.float32)
        for start in range(0, len(sentences), batch_size):
            idx = order[start : start + batch_size]
            encodings = self.tokenizer.encode_batch([sentences[i] for i in idx])
            length = max(len(e.ids) for e in encodings)
            ids = np.zeros((len(idx), length), dtype=np.int64)
            mask = np.zeros((len(idx), length), dtype=np.float32)
            for row, e in enumerate(encodings):
                ids[row, : len(e.ids)] = e.ids
                mask[row, : len(e.ids)] = 1.0
            tokens = self.hidden_states(ids, mask)
            pooled = (tokens * mask[..., None]).sum(axis=1) / np.maximum(mask.sum(axis=1, keepdims=True), 1e-9)
            # Twice when both apply, as sentence-transformers does.
            if self.normalize:
                pooled = _unit(pooled)
            if normalize_embeddings:
                pooled = _unit(pooled)
            out[idx] = pooled
        return out

    def hidden_states(self, ids: np.ndarray, mask: np.ndarray) -> np.ndarray:
        """Last hidden states (B, T, H) of token ids (B, T) with attention mask (B, T), 1 for
        tokens and 0 for padding (every token in segment 0)."""
        batch, length = ids.shape
        x = self.word[ids] + self.position[:length][None] + self.segment[0]
        x = _layer_norm(x, *self.embedding_norm, self.eps)
        # Padding keys get the most negative float32 added, as transformers' extended mask does.
        bias = ((1.0 - mask) * np.finfo(np.float32).min)[:, None, None, :]
        head = self.hidden_size // self.heads
        for layer in self.layers:
            q, k, v = (_linear(x, *w).reshape(batch, length, self.heads, head).transpose(0, 2, 1, 3)
                       for w in (layer.query, layer.key, layer.value))
            scores = q @ k.transpose(0, 1, 3, 2) / np.float32(np.sqrt(head)) + bias
            scores = np.exp(scores - scores.max(axis=-1, keepdims=True))
            scores /= scores.sum(axis=-1, keepdims=True)
            context = (scores @ v).transpose(0, 2, 1, 3).reshape(batch, length, self.hidden_size)
            x = _layer_norm(_linear(context, *layer.attention_out) + x, *layer.attention_norm, self.eps)
            inner = _gelu(_linear(x, *layer.intermediate))
            x = _layer_norm(_linear(inner, *layer.output) + x, *layer.output_norm, self.eps)
        return x


def _linear(x: np.ndarray, weight: np.ndarray, bias: np.ndarray) -> np.ndarray:
    """x (..., in) @ weight (in, out) + bias, as one 2-D product (BLAS; a stacked matmul is
    not one)."""
    return (x.reshape(-1, x.shape[-1]) @ weight + bias).reshape(*x.shape[:-1], weight.shape[1])


def _layer_norm(x: np.ndarray, weight: np.ndarray, bias: np.ndarray, eps: float) -> np.ndarray:
    mean = x.mean(axis=-1, keepdims=True)
    centred = x - mean
    var = (centred * centred).mean(axis=-1, keepdims=True)
    return centred / np.sqrt(var + np.float32(eps)) * weight + bias


def _gelu(x: np.ndarray) -> np.ndarray:
    """GELU with the exact Gauss error function (BERT's "gelu")."""
    from scipy.special import erf

    return (x * np.float32(0.5) * (np.float32(1.0) + erf(x / np.float32(np.sqrt(2.0))))).astype(np.float32)


def _unit(x: np.ndarray) -> np.ndarray:
    """Rows scaled to unit length (torch.nn.functional.normalize's eps 1e-12)."""
    return x / np.maximum(np.linalg.norm(x, axis=1, keepdims=True), np.float32(1e-12))

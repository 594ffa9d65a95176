"""Configuration of the language reasoning: which scorer backend, how to reach a chat
endpoint, where answers are cached, and what tokens cost."""

from __future__ import annotations

import math
import re
import urllib.parse
from dataclasses import dataclass

# The offline scorer (sentence embeddings, no network), the default.
OFFLINE_BACKEND = "minilm"
OPENAI_PREFIX = "openai:"
# A llama.cpp server with a local GGUF model, started for the run ("local" or "local:PATH").
LOCAL_BACKEND = "local"
# Scorers that are no language model: semantics off (every neighbor neutral), the privileged
# oracle (true goal distances, for analysis only) and the co-occurrence prior fitted on houses.
NONE_BACKEND, ORACLE_BACKEND, PRIOR_BACKEND = "none", "oracle", "prior"
# How answers are constrained to the JSON asked for (LLMConfig.response_format).
RESPONSE_FORMATS = ("auto", "json_object", "json_schema", "none")
LOCAL_BACKENDS = (OFFLINE_BACKEND, NONE_BACKEND, ORACLE_BACKEND, PRIOR_BACKEND)


def is_local_model(backend: str) -> bool:
    """Whether ``backend`` is ``local`` or ``local:PATH`` (a llama.cpp server for the run)."""
    return backend == LOCAL_BACKEND or backend.startswith(LOCAL_BACKEND + ":")


def is_custom(backend: str) -> bool:
    """Whether ``backend`` names a scorer from outside the project: ``MODULE:ATTR`` or a name an
    installed package registers in the ``voronav.scorers`` entry points (voronav.registry)."""
    from voronav.registry import SCORER_GROUP, is_import_path, registered

    if backend in LOCAL_BACKENDS or backend.startswith(OPENAI_PREFIX) or is_local_model(backend):
        return False
    return is_import_path(backend) or backend in registered(SCORER_GROUP)


def scorer_kind(backend: str) -> str:
    """What a backend's scores rest on: "zero-shot" (a language model's commonsense: minilm,
    openai:, local), "trained" (statistics of a house split: prior), "privileged" (the true goals:
    oracle), "none" (semantics off) or "custom" (a scorer from outside the project, whose
    nature voronav cannot tell)."""
    kind = {NONE_BACKEND: "none", ORACLE_BACKEND: "privileged", PRIOR_BACKEND: "trained"}.get(backend)
    return kind or ("custom" if is_custom(backend) else "zero-shot")


@dataclass(frozen=True)
class LLMConfig:
    """Settings of the semantic scorer's language model.

    ``backend``: ``"minilm"`` (the offline embedding scorer), ``"openai:MODEL"`` (any model of
    an OpenAI-compatible chat endpoint: OpenAI, vLLM, Ollama, llama.cpp server), ``"none"``
    (every neighbor neutral: the agent with its semantics off), ``"local"`` / ``"local:PATH"``
    (a llama.cpp server with a local GGUF model, started for the run), a name registered in the
    ``voronav.scorers`` entry points or ``"MODULE:ATTR"`` (a factory settings -> SemanticScorer
    from outside the project: :mod:`voronav.registry`), ``"prior"`` (a co-occurrence
    prior fitted on houses, ``prior_path``; trained, not zero-shot) or ``"oracle"`` (true goal
    distances; privileged, for analysis only). ``prior_path``: the prior's JSON file
    (``voronav prior fit``); None is the one fitted on the dev houses shipped in the package.
    ``base_url``: the endpoint, e.g. ``http://localhost:8000/v1``; None is api.openai.com.
    The API key is read from the environment variable ``api_key_env`` only, never from a
    file; a server at ``base_url`` may need none. ``cache_path``: SQLite file of cached
    answers (``~`` expanded), None for no cache. Prices are US dollars per 1,000 tokens,
    for cost estimates only (defaults: gpt-3.5-turbo-0125, the paper's model family); a
    ``local`` model costs nothing.

    ``response_format``: how answers are held to the JSON each prompt asks for.
    ``"json_object"`` sends the answer's JSON schema as ``{"type": "json_object", "schema":
    ...}``, the form llama-cpp-python's server turns into a grammar (0.3.x accepts no other);
    ``"json_schema"`` sends OpenAI's structured-output form ``{"type": "json_schema",
    "json_schema": {"name": ..., "schema": ..., "strict": true}}`` (OpenAI, vLLM, llama.cpp's
    own C++ server); ``"none"`` sends no constraint (the prompt alone asks for JSON);
    ``"auto"``: json_object for ``local`` backends, none for the others. The schema is part
    of the cached request, so constrained and free answers are cached apart.

    A ``local`` backend's server (:mod:`voronav.reasoning.local_server`): ``local_context``
    tokens of context, ``local_threads`` CPU threads (0: llama-cpp-python's default, half the
    cores), ``local_chat_format`` the server's chat format (``auto``: ``gemma`` for ``local``,
    the chat template inside the file for ``local:PATH``; else a llama-cpp-python format name
    such as ``chatml``), and ``local_startup_timeout_s`` seconds to wait for it to load the
    model.

    Failing requests (see the README's "When the language model fails"): rate limits, server
    errors, timeouts and refused connections are retried up to ``max_retries`` times with
    exponential backoff, but never once ``give_up_after_s`` seconds have passed since the
    request's first try; a request still failing then stops the run. ``connect_timeout_s``
    is kept short so an unreachable host is noticed in seconds, not after ``timeout_s``.
    """

    backend: str = OFFLINE_BACKEND
    prior_path: str | None = None
    oracle_noise: float = 0.0  # the oracle's scores go to the neighbors in random order this often (analysis)
    # The offline scorer's method (EmbeddingScorerConfig.method): "objects", "similarity" or
    # "rooms" (voronav-plus on the hard dev episodes: docs/results.md).
    minilm_method: str = "similarity"
    base_url: str | None = None
    api_key_env: str = "OPENAI_API_KEY"
    cache_path: str | None = "~/.cache/voronav/llm_responses.sqlite"
    timeout_s: float = 60.0  # per HTTP request, for the whole answer
    connect_timeout_s: float = 5.0  # per HTTP request, to open the connection
    max_retries: int = 4  # further tries after a rate limit, 5xx, timeout or connection error
    backoff_s: float = 1.0  # wait before the first retry; doubles each retry (with jitter)
    backoff_max_s: float = 30.0  # longest wait between two tries
    give_up_after_s: float = 45.0  # no retry starts later than this after a request's first try
    temperature: float = 0.0
    max_tokens: int = 512  # per answer
    price_prompt_per_1k: float = 0.0005
    price_completion_per_1k: float = 0.0015
    response_format: str = "auto"
    local_context: int = 8192
    local_threads: int = 0
    local_chat_format: str = "auto"
    local_startup_timeout_s: float = 180.0

    def __post_init__(self) -> None:
        openai_model = self.backend.startswith(OPENAI_PREFIX) and self.backend[len(OPENAI_PREFIX):].strip()
        local_path = not self.backend.startswith(LOCAL_BACKEND + ":") or self.backend[len(LOCAL_BACKEND) + 1:].strip()
        if not (self.backend in LOCAL_BACKENDS or openai_model or (is_local_model(self.backend) and local_path)
                or is_custom(self.backend)):
            raise ValueError(
                f"LLMConfig.backend: expected one of {', '.join(LOCAL_BACKENDS)}, 'openai:MODEL' "
                f"(e.g. 'openai:gpt-4o-mini'), 'local[:MODEL.gguf]', a scorer registered in the voronav.scorers "
                f"entry points or MODULE:ATTR of a factory settings -> SemanticScorer, got {self.backend!r}"
            )
        if self.minilm_method not in ("objects", "rooms", "similarity"):
            raise ValueError(f"LLMConfig.minilm_method: expected 'objects', 'rooms' or 'similarity', got {self.minilm_method!r}")
        if self.response_format not in RESPONSE_FORMATS:
            raise ValueError(f"LLMConfig.response_format: expected one of {', '.join(RESPONSE_FORMATS)}, "
                             f"got {self.response_format!r}")
        if self.local_context < 512:
            raise ValueError(f"LLMConfig.local_context: expected a number of tokens >= 512, got {self.local_context!r}")
        if not re.fullmatch(r"[A-Za-z0-9_.\-]+", self.local_chat_format):
            raise ValueError(f"LLMConfig.local_chat_format: expected 'auto' or a llama-cpp-python chat format name "
                             f"(e.g. gemma, chatml), got {self.local_chat_format!r}")
        if self.local_threads < 0:
            raise ValueError(f"LLMConfig.local_threads: expected an integer >= 0 (0: the server's default), "
                             f"got {self.local_threads!r}")
        if not 0 <= self.oracle_noise <= 1:
            raise ValueError(f"LLMConfig.oracle_noise: expected a probability in [0, 1], got {self.oracle_noise!r}")
        positive = {"timeout_s": self.timeout_s, "connect_timeout_s": self.connect_timeout_s,
                    "backoff_max_s": self.backoff_max_s, "give_up_after_s": self.give_up_after_s,
                    "local_startup_timeout_s": self.local_startup_timeout_s}
        for name, value in positive.items():
            if not (value > 0 and math.isfinite(value)):
                raise ValueError(f"LLMConfig.{name}: expected a positive number of seconds, got {value!r}")
        non_negative = {"backoff_s": self.backoff_s, "temperature": self.temperature,
                        "price_prompt_per_1k": self.price_prompt_per_1k,
                        "price_completion_per_1k": self.price_completion_per_1k}
        for name, value in non_negative.items():
            if not (value >= 0 and math.isfinite(value)):
                raise ValueError(f"LLMConfig.{name}: expected a finite value >= 0, got {value!r}")
        if self.max_retries < 0:
            raise ValueError(f"LLMConfig.max_retries: expected an integer >= 0, got {self.max_retries!r}")
        if self.max_tokens < 1:
            raise ValueError(f"LLMConfig.max_tokens: expected a positive integer, got {self.max_tokens!r}")
        # Settings are written out beside results (RESULTS.jsonl.runs.json), so neither field may
        # carry a secret: the messages do not repeat the value either.
        if not re.fullmatch(r"[A-Za-z_][A-Za-z0-9_]*", self.api_key_env):
            raise ValueError("LLMConfig.api_key_env: expected the name of an environment variable (letters, digits "
                             "and _, not starting with a digit); got something else, not shown in case it is a key")
        if self.base_url is not None:
            url = urllib.parse.urlsplit(self.base_url)
            if url.username is not None or url.password is not None:
                raise ValueError("LLMConfig.base_url: expected no user name or password in the URL (the key comes "
                                 "from the environment variable api_key_env); the URL is not shown")

    @property
    def model(self) -> str | None:
        """The chat model name of an ``openai:`` backend, else None."""
        if self.backend.startswith(OPENAI_PREFIX):
            return self.backend[len(OPENAI_PREFIX):].strip()
        return None

    @property
    def wire_response_format(self) -> str:
        """``response_format`` with ``auto`` resolved: json_object, json_schema or none."""
        if self.response_format == "auto":
            return "json_object" if is_local_model(self.backend) else "none"
        return self.response_format

    def cost_usd(self, prompt_tokens: int, completion_tokens: int) -> float:
        """Estimated price of that many tokens (network tokens only; cached answers are free;
        a local model's are free too)."""
        if is_local_model(self.backend):
            return 0.0
        return (prompt_tokens * self.price_prompt_per_1k + completion_tokens * self.price_completion_per_1k) / 1000.0

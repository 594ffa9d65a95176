"""Chat clients: one small protocol, and its implementation for any OpenAI-compatible
endpoint (OpenAI, vLLM, Ollama, llama.cpp server) through the official ``openai`` SDK.

The SDK's own retries are off; this module retries rate limits (429), server errors (5xx),
timeouts and connection errors with exponential backoff and jitter, and gives up at once
on other client errors (400, 401, 404, ...), which a retry cannot fix. Every failure comes
out as :class:`LLMError`, whose text this module writes itself with the API key removed, and
which is raised outside the SDK's exception handler so it carries no chained SDK exception
(whose request object holds the authorisation header).
"""

from __future__ import annotations

import logging
import os
import random
import re
import time
from dataclasses import dataclass
from typing import Callable, Protocol
from urllib.parse import urlsplit, urlunsplit

import openai

from voronav.errors import InputError
from voronav.reasoning.cache import CachedResponse, ResponseCache, cache_key
from voronav.reasoning.config import LLMConfig, OFFLINE_BACKEND

log = logging.getLogger(__name__)

# Sent to servers that need no key (a local vLLM/Ollama); the SDK refuses an empty one.
NO_KEY_PLACEHOLDER = "not-needed"
_REDACTED = "[REDACTED]"
# Key-like strings a server may echo back in an error body, even one not ours.
_KEY_PATTERN = re.compile(r"(sk-[A-Za-z0-9_\-*]{6,}|Bearer\s+\S+)")
_MAX_DETAIL_CHARS = 300
# Failures a later try may not meet again.
TRANSIENT_KINDS = frozenset({"rate_limit", "server", "timeout", "connection"})


@dataclass(frozen=True)
class ChatResponse:
    """One answer: its ``text``, the tokens it cost (as the server counted them, 0 where the
    server reports none), whether it came from the cache, and the answering ``model``."""

    text: str
    prompt_tokens: int
    completion_tokens: int
    cached: bool
    model: str

    @property
    def total_tokens(self) -> int:
        return self.prompt_tokens + self.completion_tokens


class ChatClient(Protocol):
    def complete(self, messages: list[dict], *, max_tokens: int | None = None) -> ChatResponse:
        """Answer a chat (``[{"role": "system"|"user"|"assistant", "content": str}, ...]``)."""


class LLMError(RuntimeError):
    """A chat request failed. ``kind``: ``"rate_limit"``, ``"server"``, ``"timeout"``,
    ``"connection"``, ``"client"`` (a 4xx other than 429: bad key, unknown model, bad
    request; not retried) or ``"response"`` (an answer without a message); ``status``:
    the HTTP status where there was one; ``attempts``: tries made."""

    def __init__(self, message: str, *, kind: str, status: int | None = None, attempts: int = 1):
        super().__init__(message)
        self.kind = kind
        self.status = status
        self.attempts = attempts

    @property
    def retryable(self) -> bool:
        return self.kind in TRANSIENT_KINDS


def redact(text: str, secret: str | None) -> str:
    """``text`` with ``secret`` and anything that looks like an API key replaced."""
    if secret:
        text = text.replace(secret, _REDACTED)
    return _KEY_PATTERN.sub(_REDACTED, text)


def _safe_url(url: str | None) -> str:
    """The endpoint for messages, without user:password or query string."""
    if not url:
        return "the default OpenAI endpoint"
    parts = urlsplit(url)
    host = parts.hostname or ""
    if parts.port:
        host = f"{host}:{parts.port}"
    return urlunsplit((parts.scheme, host, parts.path, "", ""))


def _classify(exc: Exception) -> tuple[str, int | None, float | None]:
    """(kind, HTTP status, server's Retry-After in seconds) of an SDK exception."""
    if isinstance(exc, openai.APITimeoutError):  # a subclass of APIConnectionError: test it first
        return "timeout", None, None
    if isinstance(exc, openai.APIConnectionError):
        return "connection", None, None
    if isinstance(exc, openai.APIStatusError):
        status = exc.status_code
        retry_after = None
        try:
            retry_after = float(exc.response.headers.get("retry-after", ""))
        except (TypeError, ValueError):
            pass
        if status == 429:
            return "rate_limit", status, retry_after
        if status >= 500:
            return "server", status, retry_after
        return "client", status, None
    return "response", None, None


def _detail(exc: Exception) -> str:
    """A short description of an SDK exception: its class and the server's message."""
    message = getattr(exc, "message", None) or str(exc)
    message = " ".join(str(message).split())[:_MAX_DETAIL_CHARS]
    return f"{type(exc).__name__}: {message}"


class OpenAIChatClient:
    """Chat client for ``model`` at an OpenAI-compatible ``base_url`` (None: OpenAI's API).

    The key comes from the environment variable ``api_key_env`` only; when it is unset and
    ``base_url`` is given (a local server), a placeholder key is sent. ``timeout_s`` bounds
    each HTTP request; ``max_retries`` further tries follow transient failures, waiting
    ``backoff_s * 2**i`` seconds (at most ``backoff_max_s``, at least the server's
    Retry-After, times a jitter factor in [0.5, 1]). ``seed`` and ``sleep`` make the waits
    reproducible and testable. ``cache`` answers repeated requests without the network.

    ``network_requests`` counts HTTP tries made by this client, ``cache_hits`` answers
    replayed from the cache.
    """

    def __init__(
        self,
        model: str,
        base_url: str | None = None,
        *,
        timeout_s: float = 60.0,
        max_retries: int = 4,
        temperature: float = 0.0,
        max_tokens: int = 512,
        cache: ResponseCache | None = None,
        api_key_env: str = "OPENAI_API_KEY",
        backoff_s: float = 1.0,
        backoff_max_s: float = 30.0,
        seed: int = 0,
        sleep: Callable[[float], None] = time.sleep,
    ):
        if not model:
            raise InputError("OpenAIChatClient: expected a model name, got ''")
        key = os.environ.get(api_key_env, "").strip()
        if not key:
            if base_url is None:
                raise InputError(
                    f"no API key: set the environment variable {api_key_env} "
                    "(or give a base_url for a local server that needs none)"
                )
            key = NO_KEY_PLACEHOLDER
        self.model = model
        self.base_url = base_url
        self.timeout_s = timeout_s
        self.max_retries = max_retries
        self.temperature = temperature
        self.max_tokens = max_tokens
        self.cache = cache
        self.backoff_s = backoff_s
        self.backoff_max_s = backoff_max_s
        self.network_requests = 0
        self.cache_hits = 0
        self._rng = random.Random(seed)
        self._sleep = sleep
        self._secret = key  # kept only to scrub it from error text
        self._sdk = openai.OpenAI(api_key=key, base_url=base_url, timeout=timeout_s, max_retries=0)

    def __repr__(self) -> str:
        return f"OpenAIChatClient(model={self.model!r}, base_url={_safe_url(self.base_url)!r})"

    def complete(self, messages: list[dict], *, max_tokens: int | None = None) -> ChatResponse:
        """Answer ``messages``; from the cache when this exact request was answered before.
        Raises :class:`LLMError` when every try failed or the error is not transient."""
        messages = [{"role": str(m["role"]), "content": str(m["content"])} for m in messages]
        params = {"temperature": self.temperature, "max_tokens": max_tokens or self.max_tokens}
        key = cache_key(self.model, messages, params)
        if self.cache is not None:
            hit = self.cache.get(key)
            if hit is not None:
                self.cache_hits += 1
                return ChatResponse(hit.text, hit.prompt_tokens, hit.completion_tokens, cached=True, model=hit.model)
        response = self._request_with_retries(messages, params)
        if self.cache is not None:
            self.cache.put(key, CachedResponse(response.model, response.text,
                                               response.prompt_tokens, response.completion_tokens))
        return response

    def _request_with_retries(self, messages: list[dict], params: dict) -> ChatResponse:
        attempt = 0
        while True:
            attempt += 1
            self.network_requests += 1
            failure = None
            try:
                completion = self._sdk.chat.completions.create(model=self.model, messages=messages, **params)
            except openai.OpenAIError as exc:
                # Only plain values leave this block: the exception (and its request with the
                # authorisation header) must not become the context of what we raise.
                failure = (*_classify(exc), redact(_detail(exc), self._secret))
            if failure is None:
                return self._to_response(completion, attempt)
            kind, status, retry_after, detail = failure
            if kind not in TRANSIENT_KINDS or attempt > self.max_retries:
                raise self._error(kind, status, attempt, detail)
            delay = min(self.backoff_max_s, max(self.backoff_s * 2 ** (attempt - 1), retry_after or 0.0))
            delay *= 0.5 + 0.5 * self._rng.random()  # jitter: workers hit by one 429 spread out
            log.warning("chat request to %s failed (%s%s); retry %d of %d in %.2f s", _safe_url(self.base_url),
                        kind, f" {status}" if status else "", attempt, self.max_retries, delay)
            self._sleep(delay)

    def _to_response(self, completion, attempts: int) -> ChatResponse:
        choices = getattr(completion, "choices", None) or []
        message = getattr(choices[0], "message", None) if choices else None
        if message is None:
            raise self._error("response", None, attempts, "the answer holds no message")
        usage = getattr(completion, "usage", None)
        return ChatResponse(
            text=message.content or "",
            prompt_tokens=int(getattr(usage, "prompt_tokens", 0) or 0),
            completion_tokens=int(getattr(usage, "completion_tokens", 0) or 0),
            cached=False,
            model=getattr(completion, "model", None) or self.model,
        )

    def _error(self, kind: str, status: int | None, attempts: int, detail: str) -> LLMError:
        where = _safe_url(self.base_url)
        message = redact(
            f"chat request for model {self.model!r} at {where} failed after {attempts} attempt(s): "
            f"{kind}{f' (HTTP {status})' if status else ''}: {detail}",
            self._secret,
        )
        return LLMError(message, kind=kind, status=status, attempts=attempts)


def make_client(config: LLMConfig, *, sleep: Callable[[float], None] = time.sleep, seed: int = 0) -> OpenAIChatClient:
    """The chat client of an ``openai:MODEL`` backend, with its response cache when
    ``config.cache_path`` is set."""
    if config.model is None:
        raise InputError(
            f"LLM backend {config.backend!r} is not a chat model"
            + (" (it is the offline embedding scorer)" if config.backend == OFFLINE_BACKEND else "")
            + "; expected 'openai:MODEL'"
        )
    cache = ResponseCache(config.cache_path) if config.cache_path else None
    return OpenAIChatClient(
        config.model, config.base_url, timeout_s=config.timeout_s, max_retries=config.max_retries,
        temperature=config.temperature, max_tokens=config.max_tokens, cache=cache,
        api_key_env=config.api_key_env, backoff_s=config.backoff_s, backoff_max_s=config.backoff_max_s,
        seed=seed, sleep=sleep,
    )

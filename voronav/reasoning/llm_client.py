"""Chat clients: one small protocol, and its implementation for any OpenAI-compatible
endpoint (OpenAI, vLLM, Ollama, llama.cpp server) through the official ``openai`` SDK.

The SDK's own retries are off; this module retries rate limits (429), server errors (5xx),
timeouts and connection errors with exponential backoff and jitter, for a bounded number of
tries and time, and gives up at once on other client errors (400, 401, 404, ...), which a
retry cannot fix. Every failure comes out as :class:`LLMError`, whose text this module writes
itself with the API key removed, and which is raised outside the SDK's exception handler so
it carries no chained SDK exception (whose request object holds the authorisation header).

A failure that every later request would meet too (unreachable endpoint, rejected key or
model, retries used up) is an :class:`LLMEndpointError`, a :class:`voronav.errors.FatalError`:
the evaluation stops on it rather than record fallback scores as model answers. Only a
failure of one request's content (400, 413, 422, an answer without a message) is a plain
LLMError, which the scorer may answer with a fallback.

The ``openai`` package (the ``llm`` extra) is imported when a client is built, so a missing
package is one clear InputError, not an ImportError from deep inside the agent factory.

A ``local`` backend (:mod:`voronav.reasoning.local_server`) is the same client at the
loopback server started for the run; its cached answers are keyed by the model file, not by
the server's (random) port, so a rerun replays them; it is sent no API key and ignores proxy
variables, so its requests never leave 127.0.0.1.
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

from voronav.errors import FatalError, InputError
from voronav.reasoning.cache import CachedResponse, ResponseCache, cache_key
from voronav.reasoning.config import LLMConfig, OFFLINE_BACKEND, is_local_model

log = logging.getLogger(__name__)

# Sent to servers that need no key (a local vLLM/Ollama); the SDK refuses an empty one.
NO_KEY_PLACEHOLDER = "not-needed"
_REDACTED = "[REDACTED]"
# Key-like strings a server may echo back in an error body, even one not ours.
_KEY_PATTERN = re.compile(r"(sk-[A-Za-z0-9_\-*]{6,}|Bearer\s+\S+)")
_MAX_DETAIL_CHARS = 300
# Failures a later try may not meet again.
TRANSIENT_KINDS = frozenset({"rate_limit", "server", "timeout", "connection"})
# Client errors about what one request asked for (too long, a bad field): other requests
# may pass, so the scorer falls back for this one. Every other 4xx (bad key, no access,
# unknown model, payment required) refuses every request alike.
REQUEST_STATUSES = frozenset({400, 413, 422})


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


WIRE_FORMATS = ("json_object", "json_schema", "none")
# A JSON schema the answer must follow, with a name for it (e.g. "probabilities").
AnswerSchema = tuple[str, dict]


class ChatClient(Protocol):
    def complete(self, messages: list[dict], *, max_tokens: int | None = None,
                 cacheable: Callable[[str], bool] | None = None, schema: AnswerSchema | None = None) -> ChatResponse:
        """Answer a chat (``[{"role": "system"|"user"|"assistant", "content": str}, ...]``);
        ``schema``: the answer's JSON schema, which a client may ask its server to enforce."""


def wire_response_format(mode: str, schema: AnswerSchema | None) -> dict | None:
    """The request's ``response_format`` for ``mode`` (LLMConfig.wire_response_format:
    json_object, json_schema or none) and ``schema``; None when nothing is constrained."""
    if schema is None or mode == "none":
        return None
    name, body = schema
    if mode == "json_object":  # llama-cpp-python's server: the schema becomes a grammar
        return {"type": "json_object", "schema": body}
    if mode == "json_schema":  # OpenAI's structured outputs (also vLLM, llama.cpp's C++ server)
        return {"type": "json_schema", "json_schema": {"name": name, "schema": body, "strict": True}}
    raise ValueError(f"response_format: expected one of {', '.join(WIRE_FORMATS)}, got {mode!r}")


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


class LLMEndpointError(LLMError, FatalError):
    """The endpoint answers no request: unreachable (refused, timed out), the key or model
    rejected (401, 403, 404, ...), or still rate-limited or failing (429, 5xx) after every
    retry. Fatal: the run stops, since falling back would record the remaining episodes as
    LLM results that are not."""


def redact(text: str, secret: str | None) -> str:
    """``text`` with ``secret`` and anything that looks like an API key replaced."""
    if secret:
        text = text.replace(secret, _REDACTED)
    return _KEY_PATTERN.sub(_REDACTED, text)


def _without_credentials(url: str, *, query: bool) -> str:
    """``url`` without user:password (and without its query string unless ``query``)."""
    parts = urlsplit(url)
    host = parts.hostname or ""
    if parts.port:
        host = f"{host}:{parts.port}"
    return urlunsplit((parts.scheme, host, parts.path, parts.query if query else "", ""))


def _import_openai():
    try:
        import openai
    except ImportError:
        raise InputError(
            "the openai:MODEL scorer needs the optional dependency openai, which is not installed: "
            "pip install 'voronav[llm]'"
        ) from None
    return openai


def _classify(exc: Exception) -> tuple[str, int | None, float | None]:
    """(kind, HTTP status, server's Retry-After in seconds) of an SDK exception."""
    import openai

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
    """A short description of an SDK exception: the server's own error message where it sent
    one, else the innermost cause (e.g. "Connection refused"), else the SDK's message."""
    body = getattr(exc, "body", None)
    message = body.get("message") if isinstance(body, dict) else None
    if not message:
        cause = exc
        for _ in range(8):  # a chain is short (SDK -> httpx -> socket); a cycle must not hang us
            if (cause.__cause__ or cause.__context__) is None:
                break
            cause = cause.__cause__ or cause.__context__
        message = re.sub(r"^\[Errno -?\d+\]\s*", "", str(cause)) if cause is not exc else ""
    message = message or getattr(exc, "message", None) or str(exc) or type(exc).__name__
    return " ".join(str(message).split())[:_MAX_DETAIL_CHARS]


# What each kind of failure means, for the one line that ends a run.
_CAUSES = {
    "connection": "cannot connect",
    "timeout": "timed out",
    "rate_limit": "rate limited",
    "server": "server error",
    "client": "request refused",
    "response": "unusable answer",
}
_STATUS_CAUSES = {401: "the API key was rejected", 403: "access denied", 404: "no such model or route"}


class OpenAIChatClient:
    """Chat client for ``model`` at an OpenAI-compatible ``base_url`` (None: OpenAI's API).

    The key comes from the environment variable ``api_key_env`` only; when it is unset and
    ``base_url`` is given (a local server), a placeholder key is sent. ``timeout_s`` bounds
    each HTTP request, ``connect_timeout_s`` its connection; ``max_retries`` further tries
    follow transient failures, waiting ``backoff_s * 2**i`` seconds (at most
    ``backoff_max_s``, at least the server's Retry-After, times a jitter factor in [0.5, 1]),
    and no retry starts once ``give_up_after_s`` seconds have passed since the first try.
    ``seed``, ``sleep`` and ``clock`` make the waits reproducible and testable. ``cache``
    answers repeated requests without the network. ``response_format``: how a request's
    answer schema is sent (:func:`wire_response_format`). ``cache_endpoint``: what cached
    answers are keyed by in place of the endpoint's URL (a local model file's identity).
    ``loopback``: the server runs on this machine for this run (a ``local`` backend): no API
    key is sent (not even one that ``api_key_env`` holds) and proxy variables do not apply.

    ``network_requests`` counts HTTP tries made by this client, ``cache_hits`` answers
    replayed from the cache.
    """

    def __init__(
        self,
        model: str,
        base_url: str | None = None,
        *,
        timeout_s: float = 60.0,
        connect_timeout_s: float = 5.0,
        max_retries: int = 4,
        temperature: float = 0.0,
        max_tokens: int = 512,
        cache: ResponseCache | None = None,
        api_key_env: str = "OPENAI_API_KEY",
        backoff_s: float = 1.0,
        backoff_max_s: float = 30.0,
        give_up_after_s: float = 45.0,
        seed: int = 0,
        sleep: Callable[[float], None] = time.sleep,
        clock: Callable[[], float] = time.monotonic,
        response_format: str = "none",
        cache_endpoint: str | None = None,
        loopback: bool = False,
    ):
        if not model:
            raise InputError("OpenAIChatClient: expected a model name, got ''")
        openai = _import_openai()
        key = "" if loopback else os.environ.get(api_key_env, "").strip()
        if not key:
            if base_url is None:
                raise InputError(
                    f"no API key: set the environment variable {api_key_env} "
                    "(or give a base_url for a local server that needs none)"
                )
            key = NO_KEY_PLACEHOLDER
        self.model = model
        self.base_url = base_url
        self.api_key_env = api_key_env
        self.timeout_s = timeout_s
        self.connect_timeout_s = connect_timeout_s
        self.max_retries = max_retries
        self.temperature = temperature
        self.max_tokens = max_tokens
        self.cache = cache
        self.backoff_s = backoff_s
        self.backoff_max_s = backoff_max_s
        self.give_up_after_s = give_up_after_s
        if response_format not in WIRE_FORMATS:  # here, not at the first request mid-run
            raise ValueError(f"OpenAIChatClient.response_format: expected one of {', '.join(WIRE_FORMATS)}, "
                             f"got {response_format!r}")
        self.response_format = response_format
        self.network_requests = 0
        self.cache_hits = 0
        self._rng = random.Random(seed)
        self._sleep = sleep
        self._clock = clock
        self._secret = key  # kept only to scrub it from error text
        self._openai_error = openai.OpenAIError
        self._sdk = openai.OpenAI(api_key=key, base_url=base_url, max_retries=0,
                                  timeout=openai.Timeout(timeout_s, connect=connect_timeout_s),
                                  http_client=openai.DefaultHttpxClient(trust_env=False) if loopback else None)
        # Cached answers belong to the endpoint that gave them (the SDK's resolved URL, which
        # also honours OPENAI_BASE_URL), without credentials: two servers that both serve a
        # model called "llama3" do not share answers, and a dead endpoint is not hidden by
        # another's. A local model's answers are the model file's, whatever port serves it.
        self.endpoint = cache_endpoint or _without_credentials(str(self._sdk.base_url), query=True)
        self._where = _without_credentials(str(self._sdk.base_url), query=False)  # for messages

    def __repr__(self) -> str:
        return f"OpenAIChatClient(model={self.model!r}, base_url={self._where!r})"

    def complete(self, messages: list[dict], *, max_tokens: int | None = None,
                 cacheable: Callable[[str], bool] | None = None, schema: AnswerSchema | None = None) -> ChatResponse:
        """Answer ``messages``; from the cache when this exact request was answered before.
        ``cacheable``: whether an answer text may be stored and replayed (e.g. "it parses");
        an answer it rejects is returned but not stored, so a rerun asks again. ``schema``:
        the answer's JSON schema, sent as this client's ``response_format`` (and so part of
        the cache key) unless that is none. Raises
        :class:`LLMError` (:class:`LLMEndpointError` when no later request can succeed
        either) when every try failed or the error is not transient."""
        messages = [{"role": str(m["role"]), "content": str(m["content"])} for m in messages]
        params = {"temperature": self.temperature, "max_tokens": max_tokens or self.max_tokens}
        constraint = wire_response_format(self.response_format, schema)
        if constraint is not None:  # only then: unconstrained requests keep their cache keys
            params["response_format"] = constraint
        key = cache_key(self.endpoint, self.model, messages, params)
        hit = self.cache.get(key) if self.cache is not None else None
        if hit is not None and (cacheable is None or cacheable(hit.text)):
            self.cache_hits += 1
            return ChatResponse(hit.text, hit.prompt_tokens, hit.completion_tokens, cached=True, model=hit.model)
        response = self._request_with_retries(messages, params)
        if self.cache is not None and (cacheable is None or cacheable(response.text)):
            self.cache.put(key, CachedResponse(response.model, response.text, response.prompt_tokens,
                                               response.completion_tokens), replace=hit is not None)
        return response

    def _request_with_retries(self, messages: list[dict], params: dict) -> ChatResponse:
        attempt = 0
        started = self._clock()
        while True:
            attempt += 1
            self.network_requests += 1
            failure = None
            try:
                completion = self._sdk.chat.completions.create(model=self.model, messages=messages, **params)
            except self._openai_error as exc:
                # Only plain values leave this block: the exception (and its request with the
                # authorisation header) must not become the context of what we raise.
                failure = (*_classify(exc), redact(_detail(exc), self._secret))
            if failure is None:
                return self._to_response(completion, attempt)
            kind, status, retry_after, detail = failure
            delay = min(self.backoff_max_s, max(self.backoff_s * 2 ** (attempt - 1), retry_after or 0.0))
            delay *= 0.5 + 0.5 * self._rng.random()  # jitter: workers hit by one 429 spread out
            elapsed = self._clock() - started
            if kind not in TRANSIENT_KINDS or attempt > self.max_retries or elapsed + delay > self.give_up_after_s:
                raise self._error(kind, status, attempt, detail, elapsed)
            log.warning("chat request to %s failed (%s%s); retry %d of %d in %.2f s", self._where,
                        kind, f" {status}" if status else "", attempt, self.max_retries, delay)
            self._sleep(delay)

    def _to_response(self, completion, attempts: int) -> ChatResponse:
        choices = getattr(completion, "choices", None) or []
        message = getattr(choices[0], "message", None) if choices else None
        if message is None:
            raise self._error("response", None, attempts, "the answer holds no message", 0.0)
        usage = getattr(completion, "usage", None)
        return ChatResponse(
            text=message.content or "",
            prompt_tokens=int(getattr(usage, "prompt_tokens", 0) or 0),
            completion_tokens=int(getattr(usage, "completion_tokens", 0) or 0),
            cached=False,
            model=getattr(completion, "model", None) or self.model,
        )

    def _error(self, kind: str, status: int | None, attempts: int, detail: str, elapsed_s: float) -> LLMError:
        """The error of a failed request; an LLMEndpointError unless only this request's
        content was refused. Its message is one line: endpoint, model, cause, tries."""
        fatal = kind in TRANSIENT_KINDS or (kind == "client" and status not in REQUEST_STATUSES)
        notes = [f"HTTP {status}"] if status else []
        if status == 401:
            notes.append(f"no key sent: set ${self.api_key_env}" if self._secret == NO_KEY_PLACEHOLDER
                         else f"key from ${self.api_key_env}")
        if kind == "timeout":
            notes.append(f"limits: connect {self.connect_timeout_s:g} s, answer {self.timeout_s:g} s")
        cause = (_STATUS_CAUSES.get(status) or _CAUSES[kind]) + (f" ({'; '.join(notes)})" if notes else "")
        message = redact(
            f"LLM endpoint {self._where}, model {self.model!r}: {cause}: {detail} "
            f"[{attempts} attempt{'s' if attempts != 1 else ''} in {elapsed_s:.1f} s]",
            self._secret,
        )
        return (LLMEndpointError if fatal else LLMError)(message, kind=kind, status=status, attempts=attempts)


def make_client(config: LLMConfig, *, sleep: Callable[[float], None] = time.sleep, seed: int = 0) -> OpenAIChatClient:
    """The chat client of an ``openai:MODEL`` or ``local[:PATH]`` backend, with its response
    cache when ``config.cache_path`` is set. A local backend needs ``config.base_url``, the
    server started for it (:func:`voronav.reasoning.local_server.serve_for_run`, or
    ``voronav llm serve``); the model name sent is the model file's name, which is the name
    that server reports."""
    local = is_local_model(config.backend)
    if config.model is None and not local:
        raise InputError(
            f"LLM backend {config.backend!r} is not a chat model"
            + (" (it is the offline embedding scorer)" if config.backend == OFFLINE_BACKEND else "")
            + "; expected 'openai:MODEL' or 'local[:MODEL.gguf]'"
        )
    model, cache_endpoint = config.model, None
    if local:
        from voronav.reasoning.local_server import resolve_model

        if config.base_url is None:
            raise InputError(f"LLM backend {config.backend!r}: reasoning.base_url is not set; voronav eval starts the "
                             "server itself, elsewhere start one with `voronav llm serve` and pass its URL")
        local_model = resolve_model(config.backend)
        model, cache_endpoint = local_model.name, local_model.cache_id
    cache = ResponseCache(config.cache_path) if config.cache_path else None
    return OpenAIChatClient(
        model, config.base_url, timeout_s=config.timeout_s, connect_timeout_s=config.connect_timeout_s,
        max_retries=config.max_retries, temperature=config.temperature, max_tokens=config.max_tokens, cache=cache,
        api_key_env=config.api_key_env, backoff_s=config.backoff_s, backoff_max_s=config.backoff_max_s,
        give_up_after_s=config.give_up_after_s, seed=seed, sleep=sleep,
        response_format=config.wire_response_format, cache_endpoint=cache_endpoint, loopback=local,
    )

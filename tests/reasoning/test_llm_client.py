"""OpenAIChatClient against a local OpenAI-compatible server; the response cache; the config."""

from __future__ import annotations

import json
import logging
import multiprocessing
import socket
import sys
import threading
import traceback

import openai
import pytest

from tests.reasoning.conftest import Reply
from voronav.config import ConfigError, from_dict
from voronav.errors import FatalError, InputError
from voronav.reasoning.cache import CachedResponse, ResponseCache, cache_key
from voronav.reasoning.config import LLMConfig
from voronav.reasoning.llm_client import LLMEndpointError, LLMError, OpenAIChatClient, make_client, redact

KEY = "sk-test-CANARY0123456789abcdefXYZ"
MESSAGES = [{"role": "system", "content": "be brief"}, {"role": "user", "content": "hello"}]


@pytest.fixture
def api_key(monkeypatch):
    monkeypatch.setenv("OPENAI_API_KEY", KEY)
    return KEY


def closed_port_url() -> str:
    with socket.socket() as s:  # a port nobody listens on
        s.bind(("127.0.0.1", 0))
        return f"http://127.0.0.1:{s.getsockname()[1]}/v1"


def client_for(server, *, cache=None, max_retries=3, timeout_s=5.0, sleeps=None, **kw) -> OpenAIChatClient:
    sleeps = [] if sleeps is None else sleeps
    return OpenAIChatClient("test-model", server.url, timeout_s=timeout_s, max_retries=max_retries, cache=cache,
                            sleep=sleeps.append, **kw)


def test_normal_answer(chat_server, api_key):
    chat_server.reply(Reply(text="hi there", prompt_tokens=5, completion_tokens=2))
    response = client_for(chat_server).complete(MESSAGES, max_tokens=33)
    assert response.text == "hi there"
    assert (response.prompt_tokens, response.completion_tokens, response.cached) == (5, 2, False)
    assert response.model == "test-model"
    headers, body = chat_server.requests[0]
    assert headers["authorization"] == f"Bearer {KEY}"  # the key from the environment is used
    assert body["messages"] == MESSAGES
    assert body["temperature"] == 0 and body["max_tokens"] == 33 and body["model"] == "test-model"


def test_rate_limit_then_success_is_retried_with_backoff(chat_server, api_key):
    chat_server.reply(Reply(status=429, error_message="slow down"), Reply(status=503), "fine")
    sleeps = []
    client = client_for(chat_server, sleeps=sleeps, backoff_s=0.5)
    assert client.complete(MESSAGES).text == "fine"
    assert len(chat_server.requests) == 3
    assert client.network_requests == 3
    # Exponential waits with jitter in [0.5, 1] of 0.5 s, 1 s.
    assert len(sleeps) == 2
    assert 0.25 <= sleeps[0] <= 0.5 and 0.5 <= sleeps[1] <= 1.0


def test_backoff_is_reproducible_and_honours_retry_after(chat_server, api_key):
    delays = []
    for _ in range(2):
        sleeps = []
        chat_server.reply(Reply(status=429, headers={"Retry-After": "3"}), "ok")
        client_for(chat_server, sleeps=sleeps, backoff_s=0.01, seed=7).complete(MESSAGES)
        delays.append(sleeps)
    assert delays[0] == delays[1]  # same seed, same waits
    assert 1.5 <= delays[0][0] <= 3.0  # at least the server's Retry-After, times the jitter


def test_client_errors_are_not_retried(chat_server, api_key):
    chat_server.reply(Reply(status=400, error_message="bad request: unknown field"))
    with pytest.raises(LLMError) as info:
        client_for(chat_server).complete(MESSAGES)
    assert info.value.kind == "client" and info.value.status == 400 and info.value.attempts == 1
    assert not info.value.retryable and not isinstance(info.value, FatalError)  # only this request is refused
    assert len(chat_server.requests) == 1
    assert "unknown field" in str(info.value)


def test_retries_run_out(chat_server, api_key):
    chat_server.reply(Reply(status=500, error_message="boom"))
    with pytest.raises(LLMError) as info:
        client_for(chat_server, max_retries=2).complete(MESSAGES)
    assert info.value.kind == "server" and info.value.attempts == 3 and info.value.retryable
    assert isinstance(info.value, LLMEndpointError)  # still failing after every retry: the run stops
    assert len(chat_server.requests) == 3


@pytest.mark.parametrize("status, fatal", [(401, True), (402, True), (403, True), (404, True), (400, False),
                                           (413, False), (422, False)])
def test_which_client_errors_stop_the_run(chat_server, api_key, status, fatal):
    chat_server.reply(Reply(status=status, error_message="nope"))
    with pytest.raises(LLMError) as info:
        client_for(chat_server).complete(MESSAGES)
    assert isinstance(info.value, LLMEndpointError) == isinstance(info.value, FatalError) == fatal
    assert len(chat_server.requests) == 1


def test_rejected_key_names_endpoint_cause_and_variable(chat_server, api_key):
    chat_server.reply(Reply(status=401, error_message=f"Incorrect API key provided: {KEY}"))
    with pytest.raises(LLMEndpointError) as info:
        client_for(chat_server).complete(MESSAGES)
    text = str(info.value)
    assert chat_server.url in text and "API key was rejected" in text and "$OPENAI_API_KEY" in text
    assert "\n" not in text and KEY not in text


def test_retries_stop_after_give_up_after_s(chat_server, api_key):
    """The waits of a failing request are bounded in time as well as in number."""
    now = [0.0]

    def sleep(s):
        now[0] += s

    chat_server.reply(Reply(status=503))
    client = OpenAIChatClient("m", chat_server.url, max_retries=10, backoff_s=1.0, backoff_max_s=30.0,
                              give_up_after_s=5.0, sleep=sleep, clock=lambda: now[0])
    with pytest.raises(LLMEndpointError) as info:
        client.complete(MESSAGES)
    assert now[0] <= 5.0 and 2 <= info.value.attempts < 11


def test_timeout_raises_after_retries(chat_server, api_key):
    chat_server.reply(Reply(text="too late", delay_s=5.0))
    with pytest.raises(LLMError) as info:
        client_for(chat_server, timeout_s=0.2, max_retries=1).complete(MESSAGES)
    assert info.value.kind == "timeout" and info.value.attempts == 2
    assert len(chat_server.requests) == 2


def test_connection_refused():
    url = closed_port_url()
    client = OpenAIChatClient("m", url, max_retries=1, sleep=lambda s: None)
    with pytest.raises(LLMEndpointError) as info:
        client.complete(MESSAGES)
    assert info.value.kind == "connection" and info.value.attempts == 2
    assert url in str(info.value) and "Connection refused" in str(info.value)


def test_missing_openai_package_is_an_input_error(monkeypatch):
    monkeypatch.setitem(sys.modules, "openai", None)  # import openai now raises ImportError
    with pytest.raises(InputError, match=r"pip install 'voronav\[llm\]'"):
        OpenAIChatClient("m", "http://127.0.0.1:1/v1")


def test_local_server_needs_no_key_but_openai_does(chat_server, monkeypatch):
    monkeypatch.delenv("OPENAI_API_KEY", raising=False)
    chat_server.reply("ok")
    assert client_for(chat_server).complete(MESSAGES).text == "ok"
    assert chat_server.requests[0][0]["authorization"] == "Bearer not-needed"
    with pytest.raises(InputError, match="OPENAI_API_KEY"):
        OpenAIChatClient("gpt-4o-mini")
    monkeypatch.setenv("MY_KEY", "abc")
    assert OpenAIChatClient("gpt-4o-mini", api_key_env="MY_KEY").model == "gpt-4o-mini"


def test_cache_answers_repeated_request_without_http(chat_server, api_key, tmp_path):
    path = tmp_path / "cache.sqlite"
    chat_server.reply(Reply(text="cached answer", prompt_tokens=9, completion_tokens=4))
    client = client_for(chat_server, cache=ResponseCache(path))
    first = client.complete(MESSAGES)
    second = client.complete(MESSAGES)
    assert len(chat_server.requests) == 1
    assert not first.cached and second.cached
    assert (second.text, second.prompt_tokens, second.completion_tokens) == ("cached answer", 9, 4)
    assert client.cache_hits == 1 and client.cache.hits == 1 and client.cache.misses == 1
    # A rerun (new client, same file) costs nothing; a different request does go out.
    rerun = client_for(chat_server, cache=ResponseCache(path))
    assert rerun.complete(MESSAGES).text == "cached answer"
    assert len(chat_server.requests) == 1
    chat_server.reply("other")
    assert rerun.complete(MESSAGES, max_tokens=5).text == "other"
    assert len(chat_server.requests) == 2


def test_cache_does_not_hide_a_dead_endpoint(chat_server, api_key, tmp_path):
    """An answer another endpoint gave for the same model is not replayed."""
    cache = ResponseCache(tmp_path / "c.sqlite")
    chat_server.reply("from the live server")
    assert client_for(chat_server, cache=cache).complete(MESSAGES).text == "from the live server"
    dead = OpenAIChatClient("test-model", closed_port_url(), max_retries=0, cache=cache)
    with pytest.raises(LLMEndpointError, match="Connection refused"):
        dead.complete(MESSAGES)
    assert dead.cache_hits == 0 and dead.network_requests == 1


def test_only_cacheable_answers_are_stored_or_replayed(chat_server, api_key, tmp_path):
    cache = ResponseCache(tmp_path / "c.sqlite")
    client = client_for(chat_server, cache=cache)
    chat_server.reply("garbage", "garbage again", "good")
    assert client.complete(MESSAGES, cacheable=lambda text: text == "good").text == "garbage"
    assert len(cache) == 0
    client.complete(MESSAGES)  # "garbage again", stored: no test given
    assert len(cache) == 1
    # A stored answer the caller cannot use is asked again, and the usable answer replaces it.
    assert client.complete(MESSAGES, cacheable=lambda text: text == "good").text == "good"
    assert client.complete(MESSAGES).text == "good" and len(cache) == 1
    assert len(chat_server.requests) == 3


def test_failures_are_not_cached(chat_server, api_key, tmp_path):
    cache = ResponseCache(tmp_path / "c.sqlite")
    chat_server.reply(Reply(status=500), "recovered")
    client = client_for(chat_server, cache=cache, max_retries=0)
    with pytest.raises(LLMError):
        client.complete(MESSAGES)
    assert len(cache) == 0
    assert client.complete(MESSAGES).text == "recovered"
    assert len(cache) == 1


def _leaks(text: str) -> bool:
    return KEY in text or KEY[8:20] in text


def test_api_key_never_leaks(chat_server, api_key, tmp_path, caplog):
    """The key echoed back by the server (as OpenAI's 401 does) and every failure kind:
    it is in no exception text, chain, traceback, log record, result or cache byte."""
    caplog.set_level(logging.DEBUG)
    cache_path = tmp_path / "cache.sqlite"
    client = client_for(chat_server, cache=ResponseCache(cache_path), max_retries=1, timeout_s=0.2)
    chat_server.reply("plain answer")
    result = client.complete(MESSAGES)
    failures = [
        [Reply(status=401, error_message=f"Incorrect API key provided: {KEY}.")],
        [Reply(status=429, error_message=f"rate limited for {KEY}")],
        [Reply(status=500, error_message=f"internal error, key={KEY}")],
        [Reply(text="late", delay_s=5.0)],
    ]
    errors = []
    for i, script in enumerate(failures):
        chat_server.reply(*script)
        with pytest.raises(LLMError) as info:
            client.complete([{"role": "user", "content": f"question {i}"}])
        errors.append(info.value)
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    with pytest.raises(LLMError) as info:
        OpenAIChatClient("m", f"http://user:{KEY}@127.0.0.1:{port}/v1", max_retries=0).complete(MESSAGES)
    errors.append(info.value)
    assert [e.kind for e in errors] == ["client", "rate_limit", "server", "timeout", "connection"]
    for exc in errors:
        assert not _leaks(str(exc)) and not _leaks(repr(exc))
        assert not _leaks("".join(traceback.format_exception(exc)))
        assert exc.__cause__ is None and exc.__context__ is None
    assert "[REDACTED]" in str(errors[0])  # the server's message is kept, the key cut out
    assert not _leaks(json.dumps(result.__dict__)) and not _leaks(repr(client))
    for record in caplog.records:
        assert not _leaks(record.getMessage())
    assert not _leaks(caplog.text)
    for f in tmp_path.iterdir():
        assert KEY.encode() not in f.read_bytes()
    assert len(ResponseCache(cache_path)) == 1  # the good answer was cached, to check its bytes


def test_redact():
    assert redact(f"x {KEY} y", KEY) == "x [REDACTED] y"
    assert "sk-other1234567" not in redact("key sk-other1234567 here", None)
    assert "abc" not in redact("Authorization: Bearer abc", None)


# --- the cache ---------------------------------------------------------------------------

def test_cache_key_depends_on_endpoint_model_messages_and_params():
    url = "http://a:8000/v1/"
    base = cache_key(url, "m", MESSAGES, {"temperature": 0, "max_tokens": 10})
    assert base == cache_key(url, "m", [dict(m) for m in MESSAGES], {"max_tokens": 10, "temperature": 0})
    assert base != cache_key("http://b:8000/v1/", "m", MESSAGES, {"temperature": 0, "max_tokens": 10})
    assert base != cache_key(url, "m2", MESSAGES, {"temperature": 0, "max_tokens": 10})
    assert base != cache_key(url, "m", MESSAGES[:1], {"temperature": 0, "max_tokens": 10})
    assert base != cache_key(url, "m", MESSAGES, {"temperature": 0, "max_tokens": 11})
    assert base != cache_key(url, "m", MESSAGES, {"temperature": 0.5, "max_tokens": 10})


def test_endpoint_of_the_cache_key_carries_no_credentials(api_key):
    client = OpenAIChatClient("m", f"http://user:{KEY}@host:8000/v1?api-version=2", max_retries=0)
    assert client.endpoint.startswith("http://host:8000/v1") and "api-version=2" in client.endpoint
    assert KEY not in client.endpoint


def test_cache_persists_and_first_answer_wins(tmp_path):
    path = tmp_path / "sub" / "c.sqlite"
    cache = ResponseCache(path)
    assert cache.get("k") is None
    cache.put("k", CachedResponse("m", "first", 3, 4))
    cache.put("k", CachedResponse("m", "second", 1, 1))
    again = ResponseCache(path)
    assert again.get("k") == CachedResponse("m", "first", 3, 4)
    assert (cache.hits, cache.misses, again.hits) == (0, 1, 1)


def _writer(path: str, worker: int) -> None:
    cache = ResponseCache(path)
    for i in range(40):
        cache.put(f"{worker}-{i}", CachedResponse("m", f"text {worker} {i}", i, 1))
        assert cache.get(f"{worker}-{i}") is not None


def test_cache_parallel_threads_and_processes(tmp_path):
    path = str(tmp_path / "c.sqlite")
    threads = [threading.Thread(target=_writer, args=(path, w)) for w in range(4)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    ctx = multiprocessing.get_context("fork")
    procs = [ctx.Process(target=_writer, args=(path, w)) for w in (10, 11)]
    for p in procs:
        p.start()
    for p in procs:
        p.join(30)
    assert [p.exitcode for p in procs] == [0, 0]
    assert len(ResponseCache(path)) == 6 * 40


def test_cache_opened_by_many_threads_at_once(tmp_path):
    """Workers opening a new cache file at the same moment all get it, in WAL mode (switching
    the mode needs the file to itself, and SQLite does not wait for that by itself)."""
    import sqlite3

    for trial in range(100):
        path = tmp_path / f"c{trial}.sqlite"
        start, errors = threading.Barrier(6), []

        def open_it():
            start.wait()
            try:
                ResponseCache(path)
            except OSError as exc:
                errors.append(str(exc))

        threads = [threading.Thread(target=open_it) for _ in range(6)]
        for t in threads:
            t.start()
        for t in threads:
            t.join()
        assert not errors
        with sqlite3.connect(path) as conn:
            assert conn.execute("PRAGMA journal_mode").fetchone()[0] == "wal"


def test_cache_bad_path(tmp_path):
    blocker = tmp_path / "file"
    blocker.write_text("not a folder")
    with pytest.raises(OSError, match="LLM response cache"):
        ResponseCache(blocker / "c.sqlite")


# --- config and factory -------------------------------------------------------------------

def test_config_validation_and_factory(chat_server, api_key, tmp_path):
    with pytest.raises(ValueError, match="backend"):
        LLMConfig(backend="gpt-4")
    with pytest.raises(ValueError, match="timeout_s"):
        LLMConfig(timeout_s=0)
    with pytest.raises(ConfigError):
        from_dict(LLMConfig, {"timeout": 3})
    # Settings are written beside the results (RESULTS.jsonl.runs.json): no field may hold a secret,
    # and the errors do not repeat one.
    for bad in ({"api_key_env": "sk-live-123"}, {"base_url": "http://user:sk-live-123@localhost:8000/v1"}):
        with pytest.raises(ValueError, match="api_key_env|base_url") as err:
            LLMConfig(**bad)
        assert "sk-live-123" not in str(err.value)
    cfg = from_dict(LLMConfig, {"backend": "openai:test-model", "base_url": chat_server.url,
                                "cache_path": str(tmp_path / "c.sqlite"), "max_retries": 0})
    assert cfg.model == "test-model" and LLMConfig().model is None
    assert cfg.cost_usd(1000, 1000) == pytest.approx(0.002)
    client = make_client(cfg)
    assert client.cache is not None and client.max_retries == 0 and client.temperature == 0.0
    chat_server.reply("via factory")
    assert client.complete(MESSAGES).text == "via factory"
    with pytest.raises(InputError, match="embedding"):
        make_client(LLMConfig())
    assert make_client(LLMConfig(backend="openai:x", base_url=chat_server.url, cache_path=None)).cache is None


def test_sdk_exception_classes_are_the_ones_we_classify():
    # The retry rules lean on this hierarchy; fail loudly if an SDK release changes it.
    assert issubclass(openai.APITimeoutError, openai.APIConnectionError)
    assert issubclass(openai.RateLimitError, openai.APIStatusError)
    assert issubclass(openai.InternalServerError, openai.APIStatusError)

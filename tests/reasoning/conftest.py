"""A scripted OpenAI-compatible chat server on 127.0.0.1 for the reasoning tests."""

from __future__ import annotations

import json
import threading
from collections import deque
from dataclasses import dataclass, field
from http.server import BaseHTTPRequestHandler, ThreadingHTTPServer

import pytest


@dataclass
class Reply:
    """One scripted HTTP reply: a chat answer ``text`` (status 200) or an error ``status``
    with ``error_message``; ``delay_s`` before replying; extra ``headers``."""

    text: str = ""
    status: int = 200
    error_message: str = "error"
    delay_s: float = 0.0
    headers: dict = field(default_factory=dict)
    prompt_tokens: int = 11
    completion_tokens: int = 7


def chat_body(text: str, model: str, prompt_tokens: int, completion_tokens: int) -> dict:
    return {
        "id": "chatcmpl-test", "object": "chat.completion", "created": 0, "model": model,
        "choices": [{"index": 0, "message": {"role": "assistant", "content": text}, "finish_reason": "stop"}],
        "usage": {"prompt_tokens": prompt_tokens, "completion_tokens": completion_tokens,
                  "total_tokens": prompt_tokens + completion_tokens},
    }


class FakeChatServer:
    """Serves POST /v1/chat/completions from a script of :class:`Reply` (the last one repeats
    when the script runs out), or from ``respond(body) -> Reply`` when that is set.
    ``requests``: (headers dict, JSON body) of every request."""

    def __init__(self, respond=None):
        self.respond = respond
        self.script: deque[Reply] = deque()
        self.last = Reply(text='{"probabilities": {}}')
        self.requests: list[tuple[dict, dict]] = []
        self.stop = threading.Event()
        self._lock = threading.Lock()
        server = self

        class Handler(BaseHTTPRequestHandler):
            def log_message(self, *args):  # keep the test output quiet
                pass

            def do_POST(self):
                length = int(self.headers.get("Content-Length", 0))
                body = json.loads(self.rfile.read(length) or b"{}")
                with server._lock:
                    server.requests.append(({k.lower(): v for k, v in self.headers.items()}, body))
                    if server.respond is not None:
                        reply = server.respond(body)
                    else:
                        reply = server.script.popleft() if server.script else server.last
                        server.last = reply
                if reply.delay_s and server.stop.wait(reply.delay_s):
                    return
                if not self.path.endswith("/chat/completions"):
                    reply = Reply(status=404, error_message=f"no route {self.path}")
                if reply.status == 200:
                    payload = chat_body(reply.text, body.get("model", "?"), reply.prompt_tokens, reply.completion_tokens)
                else:
                    payload = {"error": {"message": reply.error_message, "type": "test", "code": None}}
                data = json.dumps(payload).encode()
                try:
                    self.send_response(reply.status)
                    self.send_header("Content-Type", "application/json")
                    self.send_header("Content-Length", str(len(data)))
                    for k, v in reply.headers.items():
                        self.send_header(k, v)
                    self.end_headers()
                    self.wfile.write(data)
                except (BrokenPipeError, ConnectionResetError):  # the client gave up (timeout test)
                    pass

        self.httpd = ThreadingHTTPServer(("127.0.0.1", 0), Handler)
        self.httpd.daemon_threads = True
        self.httpd.block_on_close = False
        self.thread = threading.Thread(target=self.httpd.serve_forever, kwargs={"poll_interval": 0.02}, daemon=True)
        self.thread.start()

    @property
    def url(self) -> str:
        return f"http://127.0.0.1:{self.httpd.server_address[1]}/v1"

    def reply(self, *replies: Reply | str) -> None:
        """Queue replies (a str is a 200 answer with that text)."""
        for r in replies:
            self.script.append(Reply(text=r) if isinstance(r, str) else r)

    def close(self) -> None:
        self.stop.set()
        self.httpd.shutdown()
        self.httpd.server_close()


@pytest.fixture
def chat_server():
    server = FakeChatServer()
    yield server
    server.close()

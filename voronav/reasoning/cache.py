"""Persistent cache of chat answers, so a rerun of an evaluation costs nothing and gives the
same answers.

One SQLite file, keyed by the SHA-256 of (endpoint, model, messages, sampling parameters):
an answer is replayed only to the endpoint that gave it, so two servers that serve a model of
the same name do not share answers and a cache cannot hide a dead endpoint behind another's
answers. Callers store only answers they could use (see ``OpenAIChatClient.complete``). A
row holds the answer text and its token counts, nothing else: no API key, no headers, no URL
(the endpoint is inside the hash only). The default file is
``~/.cache/voronav/llm_responses.sqlite``; deleting it clears the cache. Each
operation opens its own short-lived connection, so one cache object may be shared by
threads and survives a fork; WAL mode and a busy timeout let parallel workers read and
write the same file.
"""

from __future__ import annotations

import hashlib
import json
import os
import sqlite3
import time
from dataclasses import dataclass
from pathlib import Path

_SCHEMA = """
CREATE TABLE IF NOT EXISTS responses (
    key TEXT PRIMARY KEY,
    model TEXT NOT NULL,
    text TEXT NOT NULL,
    prompt_tokens INTEGER NOT NULL,
    completion_tokens INTEGER NOT NULL,
    created REAL NOT NULL
)
"""


@dataclass(frozen=True)
class CachedResponse:
    """One stored answer: its text, the model that gave it, and the tokens it cost then."""

    model: str
    text: str
    prompt_tokens: int
    completion_tokens: int


def cache_key(endpoint: str, model: str, messages: list[dict], params: dict) -> str:
    """Hex SHA-256 of the request: the endpoint (base URL without credentials), the model
    name, the messages (role, content) and every other request parameter, all of which can
    change the answer (temperature, max_tokens, ...)."""
    payload = json.dumps({"endpoint": endpoint, "model": model, "messages": messages, "params": params},
                         sort_keys=True, ensure_ascii=False, separators=(",", ":"))
    return hashlib.sha256(payload.encode("utf-8")).hexdigest()


class ResponseCache:
    """SQLite response cache at ``path`` (parent folders are created).

    ``hits`` / ``misses`` count this object's lookups. ``timeout_s``: how long a writer
    waits for another process's lock before failing.
    """

    def __init__(self, path: str | os.PathLike, timeout_s: float = 30.0):
        self.path = Path(path).expanduser()
        self.timeout_s = timeout_s
        self.hits = 0
        self.misses = 0
        try:
            self.path.parent.mkdir(parents=True, exist_ok=True)
            conn = self._connect()
            try:
                self._use_wal(conn)
                with conn:
                    conn.execute(_SCHEMA)
            finally:
                conn.close()
        except (OSError, sqlite3.Error) as exc:
            raise OSError(f"{self.path}: cannot open the LLM response cache ({exc})") from None

    def _use_wal(self, conn: sqlite3.Connection) -> None:
        """Put the file in WAL mode (readers never block the writer; the mode stays with the
        file). Switching needs the file to itself and SQLite does not wait for that (no busy
        timeout), so workers opening a new file at once retry for up to ``timeout_s``."""
        deadline = time.monotonic() + self.timeout_s
        while True:
            try:
                if conn.execute("PRAGMA journal_mode").fetchone()[0].lower() != "wal":
                    conn.execute("PRAGMA journal_mode=WAL")
                return
            except sqlite3.OperationalError as exc:
                if "locked" not in str(exc) or time.monotonic() > deadline:
                    raise
                time.sleep(0.01)

    def _connect(self) -> sqlite3.Connection:
        conn = sqlite3.connect(self.path, timeout=self.timeout_s)
        conn.execute("PRAGMA synchronous=NORMAL")  # WAL + NORMAL is durable enough for a cache
        return conn

    def get(self, key: str) -> CachedResponse | None:
        """The stored answer for ``key``, or None (counted as a hit or a miss)."""
        conn = self._connect()
        try:
            row = conn.execute(
                "SELECT model, text, prompt_tokens, completion_tokens FROM responses WHERE key = ?", (key,)
            ).fetchone()
        finally:
            conn.close()
        if row is None:
            self.misses += 1
            return None
        self.hits += 1
        return CachedResponse(model=row[0], text=row[1], prompt_tokens=int(row[2]), completion_tokens=int(row[3]))

    def put(self, key: str, response: CachedResponse, *, replace: bool = False) -> None:
        """Store ``response`` under ``key``. The first answer stored wins, so parallel workers
        that asked the same question all replay the same answer later; ``replace``: overwrite
        the stored answer (one its reader could not use)."""
        conn = self._connect()
        try:
            with conn:
                conn.execute(
                    f"INSERT OR {'REPLACE' if replace else 'IGNORE'} INTO responses "
                    "(key, model, text, prompt_tokens, completion_tokens, created) "
                    "VALUES (?, ?, ?, ?, ?, ?)",
                    (key, response.model, response.text, int(response.prompt_tokens),
                     int(response.completion_tokens), time.time()),
                )
        finally:
            conn.close()

    def __len__(self) -> int:
        conn = self._connect()
        try:
            return int(conn.execute("SELECT COUNT(*) FROM responses").fetchone()[0])
        finally:
            conn.close()

"""Run identity: the seeds and digests that make a result reproducible and keep runs apart.

An episode's agent seed comes from the run seed and the episode's ids only
(:func:`episode_seed`), so a result does not depend on the worker count, the backend or the
order. A run id (:func:`run_id`) covers the agent, every setting that can change results,
the seed, the benchmark and the episode set; ``voronav report`` never mixes runs.
"""

from __future__ import annotations

import hashlib
import json
from collections.abc import Sequence
from typing import TYPE_CHECKING

from voronav.config import to_dict
from voronav.sim.episodes import Episode

if TYPE_CHECKING:
    from voronav.settings import Settings


def _digest(text: str) -> bytes:
    return hashlib.sha256(text.encode()).digest()


def episode_seed(seed: int, scene_id: str, episode_id: str) -> int:
    """Agent seed of one episode in [0, 2**32): from the run seed and the episode's ids only,
    so it does not depend on worker count or order."""
    return int.from_bytes(_digest(f"{int(seed)}\0{scene_id}\0{episode_id}")[:4], "little")


def episode_digest(episode: Episode) -> str:
    """12 hex digits identifying an episode's content (ids, start, heading, category, distances)."""
    return _digest(json.dumps(episode.to_dict(), sort_keys=True)).hex()[:12]


def episode_set_digest(episodes: Sequence[Episode]) -> str:
    """12 hex digits identifying a set of episodes (their scenes, ids and contents; order and
    repeats do not matter). Take it over the whole set, before ``--limit``, so a run that
    grows from ``--limit 5`` to all episodes stays one run."""
    keys = sorted({f"{ep.scene_id}\0{ep.episode_id}\0{episode_digest(ep)}" for ep in episodes})
    return _digest("\n".join(keys)).hex()[:12]


def run_identity(agent: str, settings: Settings, seed: int, benchmark: str = "", episode_set: str = "") -> dict:
    """What a run id covers, as a JSON-ready dict: ``agent``, ``seed``, ``settings`` (every
    setting that can change results, nested as :func:`voronav.config.to_dict` gives them) and,
    where given, ``benchmark`` (``large-v1``) and ``episodes`` (the :func:`episode_set_digest`,
    which covers the houses through the episodes' scenes, starts and distances). Output-only
    settings (frame recording for videos, the LLM cache's location, how long a run waits) are
    left out, so adding ``--save-video`` or moving the cache still resumes the same run. So is
    a ``local`` model's server address (a free port picked per run: the model file is in the
    backend) and how long its start is waited for; the local server's settings count only for
    a local backend, and ``reasoning.response_format`` only where it constrains answers, so
    the ids of runs from before those settings existed stay the same."""
    from voronav.reasoning.config import is_local_model

    fields = to_dict(settings)
    fields["agent"]["navigator"].pop("record_frames", None)
    fields["reasoning"].pop("cache_path", None)
    reasoning = fields["reasoning"]
    reasoning.pop("local_startup_timeout_s", None)
    if is_local_model(settings.reasoning.backend):
        reasoning.pop("base_url", None)
    else:  # settings of a local model's server change nothing else: runs of other backends keep their ids
        for name in ("local_context", "local_threads", "local_chat_format"):
            reasoning.pop(name, None)
        if settings.reasoning.wire_response_format == "none":  # unconstrained, as before the setting existed
            reasoning.pop("response_format", None)
    fields["eval"].pop("stall_timeout_s", None)  # how long a run waits changes no result
    if not fields["extensions"]:  # no outside agent's settings: runs from before the section keep their ids
        fields.pop("extensions")
    payload = {"agent": agent, "seed": int(seed), "settings": fields}
    if benchmark:  # only then, so runs outside any benchmark keep their ids
        payload["benchmark"] = benchmark
    if episode_set:  # likewise: callers that name no episode set keep their ids
        payload["episodes"] = episode_set
    return payload


def identity_digest(identity: dict) -> str:
    """12 hex digits of a :func:`run_identity`: the run id."""
    return _digest(json.dumps(identity, sort_keys=True, default=str)).hex()[:12]


def run_id(agent: str, settings: Settings, seed: int, benchmark: str = "", episode_set: str = "") -> str:
    """12 hex digits identifying a run: the digest of its :func:`run_identity` (agent name,
    every setting that can change results, the seed, the benchmark id and the episode set)."""
    return identity_digest(run_identity(agent, settings, seed, benchmark, episode_set))

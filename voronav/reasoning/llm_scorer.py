"""The semantic reward L from a chat model (paper 3.3, figures 4-5, appendix B.4).

Per decision: (1) one request turns the objects along each neighbor's exploratory paths
into a short scene description per neighbor (the path description); (2) a captioner
describes the look-around view facing each neighbor (the farsight description); (3) one
request gives, per neighbor, the probability that the target lies that way. Answers that
cannot be read are asked for once more; what still cannot be read falls back (raw object
lists for descriptions, 0.5 for probabilities), and the log says so. A decision with any
such fallback counts in ``ScoreResult.llm_fallbacks`` (and so in the episode's record). Each
request carries its answer's JSON schema, which the client may have its server enforce
(LLMConfig.response_format); the parser reads constrained and free answers alike. An
endpoint that answers nothing (:class:`LLMEndpointError`) is raised, never fallen back on:
that would silently turn every decision into a tie.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING, Callable

import numpy as np

from voronav.errors import FatalError
from voronav.planning.scoring import NeighborContext, ScoreResult
from voronav.reasoning import prompts
from voronav.reasoning.llm_client import AnswerSchema, ChatClient, ChatResponse, LLMError
from voronav.reasoning.parsing import ParseResult, parse_descriptions, parse_probabilities

if TYPE_CHECKING:
    from voronav.perception.captioner import Captioner


@dataclass
class _Tally:
    """What one decision's requests cost."""

    calls: int = 0
    network_calls: int = 0
    cache_hits: int = 0
    prompt_tokens: int = 0
    completion_tokens: int = 0
    cached_tokens: int = 0  # tokens of answers replayed from the cache (not paid again)

    def add(self, response: ChatResponse) -> None:
        self.calls += 1
        if response.cached:
            self.cache_hits += 1
            self.cached_tokens += response.total_tokens
        else:
            self.network_calls += 1
            self.prompt_tokens += response.prompt_tokens
            self.completion_tokens += response.completion_tokens


class LLMScorer:
    """SemanticScorer backed by a chat model.

    ``captioner``: any object with ``caption(observation: dict) -> str`` (e.g. BLIP), used
    for the farsight views; ``use_path`` / ``use_farsight`` switch the two descriptions
    (the Voro-farsight / Voro-path ablations). ``fallback_score``: L of an area whose
    probability could not be obtained. ``max_tokens``: per answer (None: the client's).

    ``ScoreResult.llm_calls`` counts every chat request, answered by the network or the
    cache; ``llm_tokens`` counts only tokens of network answers (what was paid for). The
    log splits both (``network_calls``, ``cache_hits``, ``prompt_tokens``,
    ``completion_tokens``, ``cached_tokens``) and holds every prompt and answer: ``path``
    and ``decision`` (prompt, answers, repairs, errors, values read), ``farsight`` (captions),
    ``scores``; ``filled`` lists areas given ``fallback_score``, ``fallback`` is True when
    all were, ``repairs`` what had to be fixed in the answers. ``ScoreResult.llm_fallbacks``
    is 1 when the decision used a fallback anywhere (an area given ``fallback_score`` after
    a decision request, or raw object lists for a path description), else 0; a decision
    that sends no request (nothing known about any area) is no fallback.
    """

    def __init__(self, client: ChatClient, captioner: Captioner | None = None, *, use_path: bool = True,
                 use_farsight: bool = True, fallback_score: float = 0.5, max_tokens: int | None = None):
        if not 0.0 <= fallback_score <= 1.0:
            raise ValueError(f"LLMScorer.fallback_score: expected a value in [0, 1], got {fallback_score!r}")
        self.client = client
        self.captioner = captioner
        self.use_path = use_path
        self.use_farsight = use_farsight
        self.fallback_score = fallback_score
        self.max_tokens = max_tokens

    def score(self, target: str, neighbors: list[NeighborContext]) -> ScoreResult:
        """L, one value in [0, 1] per neighbor in the order given."""
        n = len(neighbors)
        if n == 0:
            return ScoreResult(np.zeros(0))
        ids = prompts.area_ids(n)
        tally = _Tally()
        log: dict = {"target": target, "areas": {a: int(nb.node_id) for a, nb in zip(ids, neighbors)}}
        path_texts = self._path_texts(ids, neighbors, tally, log) if self.use_path else None
        farsight_texts = self._farsight_texts(ids, neighbors, log) \
            if self.use_farsight and self.captioner is not None else None
        known = [t for t in (path_texts or []) if t != prompts.NO_OBJECTS_TEXT] + \
                [t for t in (farsight_texts or []) if t != prompts.NO_VIEW_TEXT]
        probabilities: dict = {}
        if not known:
            log["skipped"] = "nothing is known about any area; no decision request"
        else:
            messages = prompts.decision_messages(target, ids, path_texts, farsight_texts)
            probabilities = self._ask("decision", messages, ids, parse_probabilities, prompts.probabilities_format(ids),
                                      ("probabilities", prompts.probabilities_schema(ids)), tally, log)
        filled = [a for a in ids if a not in probabilities]
        scores = np.array([probabilities.get(a, self.fallback_score) for a in ids], dtype=float)
        fell_back = bool(known and filled) or bool(log.get("path", {}).get("raw_object_lists"))
        log.update(
            scores={a: float(s) for a, s in zip(ids, scores)},
            fallback=len(filled) == n,
            fell_back=fell_back,
            filled=filled,
            repairs=[f"{name}: {r}" for name in ("path", "decision") for r in log.get(name, {}).get("repairs", [])],
            network_calls=tally.network_calls, cache_hits=tally.cache_hits,
            prompt_tokens=tally.prompt_tokens, completion_tokens=tally.completion_tokens,
            cached_tokens=tally.cached_tokens,
        )
        return ScoreResult(scores, llm_calls=tally.calls, llm_tokens=tally.prompt_tokens + tally.completion_tokens,
                           log=log, prompt_tokens=tally.prompt_tokens, completion_tokens=tally.completion_tokens,
                           llm_fallbacks=int(fell_back))

    def _path_texts(self, ids: list[str], neighbors: list[NeighborContext], tally: _Tally, log: dict) -> list[str]:
        """Path description per area; areas with no mapped objects get NO_OBJECTS_TEXT and
        are left out of the request (none is sent when no area has objects)."""
        texts = {a: prompts.NO_OBJECTS_TEXT for a in ids}
        seen = [(a, nb) for a, nb in zip(ids, neighbors) if any(nb.paths_objects)]
        if seen:
            seen_ids = [a for a, _ in seen]
            messages = prompts.path_description_messages(seen_ids, [nb for _, nb in seen])
            descriptions = self._ask("path", messages, seen_ids, parse_descriptions, prompts.descriptions_format(seen_ids),
                                     ("descriptions", prompts.descriptions_schema(seen_ids)), tally, log)
            raw = [a for a in seen_ids if a not in descriptions]
            for a, nb in seen:
                # Without a summary the model still gets the object list itself.
                texts[a] = descriptions.get(a) or "; ".join(prompts.objects_text(nb).splitlines())
            if raw:
                log["path"]["raw_object_lists"] = raw
        return [texts[a] for a in ids]

    def _farsight_texts(self, ids: list[str], neighbors: list[NeighborContext], log: dict) -> list[str]:
        texts = [self.captioner.caption(nb.farsight).strip() or prompts.NO_VIEW_TEXT
                 if nb.farsight is not None else prompts.NO_VIEW_TEXT for nb in neighbors]
        log["farsight"] = dict(zip(ids, texts))
        return texts

    def _ask(self, name: str, messages: list[dict], ids: list[str], parse: Callable[[str, list[str]], ParseResult],
             answer_format: str, schema: AnswerSchema, tally: _Tally, log: dict) -> dict:
        """Send ``messages`` (with the answer's ``schema``), read the answer with ``parse``; on
        a problem ask once more.
        Returns the values read (possibly for only some areas); records the exchange in
        ``log[name]``. Only answers that parse completely are cached. A request refused for
        its content leaves the values empty; an endpoint failure is raised."""
        entry: dict = {"prompt": messages[-1]["content"], "answers": [], "cached": [], "repairs": [], "errors": []}
        log[name] = entry
        values: dict = {}

        def complete(text: str) -> bool:
            return parse(text, ids).ok

        try:
            for attempt in range(2):
                response = self.client.complete(messages, max_tokens=self.max_tokens, cacheable=complete, schema=schema)
                tally.add(response)
                parsed = parse(response.text, ids)
                entry["answers"].append(response.text)
                entry["cached"].append(response.cached)
                entry["repairs"] += parsed.repairs
                entry["errors"] += parsed.errors
                values.update(parsed.values)  # the corrected answer overrides the first
                if parsed.ok or attempt == 1:
                    break
                messages = prompts.correction_messages(messages, response.text, parsed.errors, answer_format)
                entry["correction"] = messages[-1]["content"]
        except LLMError as exc:
            if isinstance(exc, FatalError):
                raise
            entry["error"] = str(exc)
        entry["values"] = values
        return values

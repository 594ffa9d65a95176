"""LLMScorer end to end against the local chat server, and the prompt builders."""

from __future__ import annotations

import json

import numpy as np
import pytest

from tests.reasoning.conftest import Reply
from voronav.planning.scoring import NeighborContext, PathObjectInfo
from voronav.reasoning import prompts
from voronav.reasoning.cache import ResponseCache
from voronav.errors import FatalError
from voronav.reasoning.llm_client import LLMEndpointError, OpenAIChatClient
from voronav.reasoning.llm_scorer import LLMScorer

KEY = "sk-test-SCORERKEY-0123456789"


class FakeCaptioner:
    """Captions an observation by the word stored in it."""

    def __init__(self):
        self.calls = 0

    def caption(self, observation: dict) -> str:
        self.calls += 1
        return f"a photo of {observation['what']}"


def neighbor(node_id: int, *categories: str, farsight: str | None = None) -> NeighborContext:
    objects = tuple(PathObjectInfo(c, 1.0 + i, 2.0 - i, i) for i, c in enumerate(categories))
    return NeighborContext(node_id, float(node_id), 0.5, (objects,) if objects else (),
                           farsight=None if farsight is None else {"what": farsight}, farsight_yaw=0.0)


NEIGHBORS = [neighbor(7, "sink", "fridge", farsight="a kitchen"), neighbor(3, "bed", farsight="a bedroom"),
             neighbor(12, "sofa", "tv", farsight="a living room")]
PATHS = json.dumps({"descriptions": {"A": "KITCHEN-DESC", "B": "BEDROOM-DESC", "C": "LOUNGE-DESC"}})


@pytest.fixture
def client(chat_server, monkeypatch):
    monkeypatch.setenv("OPENAI_API_KEY", KEY)
    return OpenAIChatClient("test-model", chat_server.url, timeout_s=5.0, max_retries=0, sleep=lambda s: None)


def user_text(request) -> str:
    return request[1]["messages"][-1]["content"]


def test_end_to_end_scores_in_neighbor_order(chat_server, client):
    chat_server.reply(Reply(text=PATHS, prompt_tokens=100, completion_tokens=20),
                      Reply(text='{"probabilities": {"C": 0.4, "A": 0.1, "B": 0.9}}',
                            prompt_tokens=80, completion_tokens=10))
    captioner = FakeCaptioner()
    result = LLMScorer(client, captioner).score("bed", NEIGHBORS)
    np.testing.assert_allclose(result.scores, [0.1, 0.9, 0.4])
    assert result.llm_calls == 2 and result.llm_tokens == 210
    assert len(chat_server.requests) == 2 and captioner.calls == 3
    # Request 1 holds every neighbor's objects; request 2 the descriptions and captions.
    first, second = user_text(chat_server.requests[0]), user_text(chat_server.requests[1])
    assert "Area A" in first and "sink at (1.0, 2.0)" in first and "fridge at (2.0, 1.0)" in first
    assert "Area C" in first and "tv at" in first
    for text in ("KITCHEN-DESC", "BEDROOM-DESC", "LOUNGE-DESC", "a photo of a bedroom", "looking for a bed"):
        assert text in second
    assert chat_server.requests[1][1]["messages"][0]["content"] == prompts.SYSTEM_PROMPT
    log = result.log
    assert log["areas"] == {"A": 7, "B": 3, "C": 12}
    assert log["path"]["prompt"] == first and log["decision"]["answers"][0].startswith('{"probabilities"')
    assert log["farsight"]["C"] == "a photo of a living room"
    assert log["fallback"] is False and log["filled"] == []
    assert (log["network_calls"], log["cache_hits"], log["prompt_tokens"]) == (2, 0, 180)
    json.dumps(log)  # a person (or a results file) can read it
    assert KEY not in json.dumps(log)


def test_missing_area_is_asked_again_then_filled(chat_server, client):
    partial = '{"probabilities": {"A": 0.8, "B": 0.3}}'
    chat_server.reply(PATHS, partial, partial)
    result = LLMScorer(client).score("bed", NEIGHBORS)
    np.testing.assert_allclose(result.scores, [0.8, 0.3, 0.5])
    assert len(chat_server.requests) == 3 and result.llm_calls == 3
    retry = chat_server.requests[2][1]["messages"]
    assert retry[-2] == {"role": "assistant", "content": partial}
    assert "missing area(s) C" in retry[-1]["content"]
    assert result.log["filled"] == ["C"] and result.log["fallback"] is False
    assert result.log["decision"]["errors"] and result.log["decision"]["correction"]


def test_missing_area_supplied_by_the_second_answer(chat_server, client):
    chat_server.reply(PATHS, '{"probabilities": {"A": 0.8, "B": 0.3}}', '{"probabilities": {"A": 0.7, "B": 0.3, "C": 0.2}}')
    result = LLMScorer(client).score("bed", NEIGHBORS)
    np.testing.assert_allclose(result.scores, [0.7, 0.3, 0.2])
    assert result.log["filled"] == []


def test_malformed_but_repairable_answer_needs_no_second_request(chat_server, client):
    chat_server.reply(PATHS, "Sure! ```json\n{'probabilities': {'Area A': '10%', 'Area B': '90%', 'Area C': 0.4,},}\n```")
    result = LLMScorer(client).score("bed", NEIGHBORS)
    np.testing.assert_allclose(result.scores, [0.1, 0.9, 0.4])
    assert len(chat_server.requests) == 2
    assert result.log["decision"]["repairs"] and result.log["decision"]["answers"][0].startswith("Sure!")
    assert any(r.startswith("decision: ") and "%" in r for r in result.log["repairs"])


def test_unreadable_answers_fall_back_to_equal_scores(chat_server, client):
    chat_server.reply("no idea", "I really cannot say", "still no JSON")
    result = LLMScorer(client).score("bed", NEIGHBORS)
    np.testing.assert_allclose(result.scores, [0.5, 0.5, 0.5])
    assert result.log["fallback"] is True and result.log["filled"] == ["A", "B", "C"]
    # Unreadable path descriptions: the decision still gets the raw object lists.
    assert result.log["path"]["raw_object_lists"] == ["A", "B", "C"]
    decision_prompt = result.log["decision"]["prompt"]
    assert "Along its routes: Path 1: sink at (1.0, 2.0), fridge at (2.0, 1.0)" in decision_prompt
    assert len(chat_server.requests) == 4  # path + retry, decision + retry


def test_ablations_and_empty_knowledge(chat_server, client):
    chat_server.reply('{"probabilities": {"A": 0.2, "B": 0.6, "C": 0.1}}')
    captioner = FakeCaptioner()
    farsight_only = LLMScorer(client, captioner, use_path=False).score("tv", NEIGHBORS)
    np.testing.assert_allclose(farsight_only.scores, [0.2, 0.6, 0.1])
    assert len(chat_server.requests) == 1  # no path request
    prompt = user_text(chat_server.requests[0])
    assert "a photo of a kitchen" in prompt and "Along its routes" not in prompt
    path_only = LLMScorer(client, captioner, use_farsight=False)
    chat_server.reply(PATHS, '{"probabilities": {"A": 0.2, "B": 0.6, "C": 0.1}}')
    path_only.score("tv", NEIGHBORS)
    assert "Seen in that direction" not in user_text(chat_server.requests[-1]) and captioner.calls == 3
    # Nothing known about any area: no request at all.
    blank = [neighbor(1), neighbor(2)]
    result = LLMScorer(client).score("tv", blank)
    np.testing.assert_allclose(result.scores, [0.5, 0.5])
    assert result.llm_calls == 0 and "skipped" in result.log and len(chat_server.requests) == 3
    assert LLMScorer(client).score("tv", []).scores.shape == (0,)


def test_areas_without_objects_stay_out_of_the_path_request(chat_server, client):
    chat_server.reply('{"descriptions": {"B": "BEDROOM-DESC"}}', '{"probabilities": {"A": 0.1, "B": 0.9}}')
    result = LLMScorer(client).score("bed", [neighbor(1), neighbor(2, "bed")])
    first = user_text(chat_server.requests[0])
    assert "Area B" in first and "Area A" not in first
    second = user_text(chat_server.requests[1])
    assert prompts.NO_OBJECTS_TEXT in second and "BEDROOM-DESC" in second
    np.testing.assert_allclose(result.scores, [0.1, 0.9])


def test_cached_rerun_costs_no_tokens(chat_server, monkeypatch, tmp_path):
    monkeypatch.setenv("OPENAI_API_KEY", KEY)
    cache = ResponseCache(tmp_path / "c.sqlite")
    client = OpenAIChatClient("test-model", chat_server.url, max_retries=0, cache=cache)
    chat_server.reply(PATHS, '{"probabilities": {"A": 0.1, "B": 0.9, "C": 0.4}}')
    first = LLMScorer(client).score("bed", NEIGHBORS)
    again = LLMScorer(client).score("bed", NEIGHBORS)
    assert len(chat_server.requests) == 2
    np.testing.assert_array_equal(first.scores, again.scores)
    assert (again.llm_calls, again.llm_tokens) == (2, 0)
    assert (again.log["cache_hits"], again.log["network_calls"]) == (2, 0) and again.log["cached_tokens"] > 0
    assert again.log["decision"]["cached"] == [True]


def test_a_refused_request_falls_back_and_is_counted(chat_server, client):
    chat_server.reply(PATHS, Reply(status=400, error_message="context length exceeded"))
    result = LLMScorer(client).score("bed", NEIGHBORS)
    np.testing.assert_allclose(result.scores, [0.5, 0.5, 0.5])
    assert "context length" in result.log["decision"]["error"] and result.log["fallback"] is True
    assert result.llm_fallbacks == 1 and result.log["fell_back"] is True


def test_a_model_answer_is_no_fallback_and_nothing_known_is_none_either(chat_server, client):
    chat_server.reply(PATHS, '{"probabilities": {"A": 0.1, "B": 0.9, "C": 0.4}}')
    assert LLMScorer(client).score("bed", NEIGHBORS).llm_fallbacks == 0
    assert LLMScorer(client).score("bed", [neighbor(1), neighbor(2)]).llm_fallbacks == 0  # no request sent


def test_garbage_falls_back_is_counted_and_is_not_cached(chat_server, monkeypatch, tmp_path):
    monkeypatch.setenv("OPENAI_API_KEY", KEY)
    cache = ResponseCache(tmp_path / "c.sqlite")
    client = OpenAIChatClient("test-model", chat_server.url, max_retries=0, cache=cache)
    chat_server.reply("{{{ not json")
    result = LLMScorer(client).score("bed", NEIGHBORS)
    assert result.llm_fallbacks == 1 and result.log["path"]["raw_object_lists"] == ["A", "B", "C"]
    assert len(cache) == 0  # a rerun asks again instead of replaying the garbage
    chat_server.reply(PATHS, '{"probabilities": {"A": 0.1, "B": 0.9, "C": 0.4}}')
    fixed = LLMScorer(client).score("bed", NEIGHBORS)
    assert fixed.llm_fallbacks == 0 and len(cache) == 2


@pytest.mark.parametrize("reply", [Reply(status=401, error_message="bad key"), Reply(status=404),
                                   Reply(status=503, error_message="overloaded")])
def test_an_endpoint_failure_is_raised_never_fallen_back_on(chat_server, client, reply):
    chat_server.reply(reply)
    with pytest.raises(LLMEndpointError) as info:
        LLMScorer(client).score("bed", NEIGHBORS)
    assert isinstance(info.value, FatalError) and chat_server.url in str(info.value)


def test_prompt_builders():
    assert prompts.area_ids(3) == ["A", "B", "C"]
    assert prompts.area_ids(28)[25:] == ["Z", "AA", "AB"]
    assert prompts.probabilities_format(["A", "B"]) == '{"probabilities": {"A": <probability>, "B": <probability>}}'
    assert json.loads(prompts.descriptions_format(["A"])) == {"descriptions": {"A": "..."}}
    messages = prompts.decision_messages("plant", ["A"], ["a hall"], None)
    assert messages[0]["role"] == "system" and "plant" in messages[1]["content"]
    assert '{"probabilities": {"A": <probability>}}' in messages[1]["content"]
    path = prompts.path_description_messages(["A"], [NEIGHBORS[0]])[1]["content"]
    assert '{"descriptions": {"A": "..."}}' in path and "Area A (at (7.0, 0.5))" in path
    with pytest.raises(ValueError):
        LLMScorer(None, fallback_score=2.0)

"""Reading model answers: generated corruptions of valid answers, garbage, and the schema rules."""

from __future__ import annotations

import math
import string

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from voronav.reasoning.parsing import area_of, json_values, parse_descriptions, parse_probabilities
from voronav.reasoning.prompts import area_ids


class Raw(str):
    """A token written into the rendered answer as is (a number, 70%, ...)."""


def render(value, quote: str, trailing: bool, indent: bool) -> str:
    """JSON-like text of ``value`` with the given quote character and trailing commas."""
    sep = ",\n  " if indent else ", "
    tail = "," if trailing else ""
    if isinstance(value, Raw):
        return str(value)
    if isinstance(value, str):
        return f"{quote}{value}{quote}"
    if isinstance(value, dict):
        items = [f"{render(k, quote, trailing, indent)}: {render(v, quote, trailing, indent)}" for k, v in value.items()]
        return "{" + sep.join(items) + tail + "}"
    if isinstance(value, list):
        return "[" + sep.join(render(v, quote, trailing, indent) for v in value) + tail + "]"
    raise TypeError(value)


PROSE = st.text(alphabet=string.ascii_lowercase + " .,!?\n", max_size=60)
KEY_STYLES = {
    "id": lambda a: a,
    "lower": lambda a: a.lower(),
    "area": lambda a: f"Area {a}",
    "area_lower": lambda a: f"area {a.lower()}",
    "snake": lambda a: f"area_{a}",
}


@st.composite
def corrupted_answers(draw):
    """(answer text, area ids, expected probabilities, whether the JSON syntax is broken)."""
    n = draw(st.integers(1, 6))
    ids = area_ids(n)
    key = KEY_STYLES[draw(st.sampled_from(sorted(KEY_STYLES)))]
    # Bare numbers above 1 read as percentages only when they clearly are: summing to 100.
    bare_percent = draw(st.booleans())
    if bare_percent:
        cuts = sorted(draw(st.lists(st.integers(0, 1000), min_size=n - 1, max_size=n - 1)))
        expected = {a: (hi - lo) / 1000 for a, lo, hi in zip(ids, [0, *cuts], [*cuts, 1000])}
    else:
        expected = {a: draw(st.integers(0, 1000)) / 1000 for a in ids}
    values = {}
    for a, p in expected.items():
        if bare_percent:
            values[key(a)] = Raw(f"{p * 100:g}")
            continue
        style = draw(st.sampled_from(["number", "string", "percent", "percent_string"]))
        values[key(a)] = {"number": Raw(f"{p:g}"), "string": f"{p:g}", "percent": Raw(f"{p * 100:g}%"),
                          "percent_string": f"{p * 100:g}%"}[style]
    shape = draw(st.sampled_from(["wrapped", "flat", "with_reasoning", "records"]))
    if shape == "wrapped":
        obj = {"probabilities": values}
    elif shape == "flat":
        obj = values
    elif shape == "with_reasoning":
        obj = {"reasoning": draw(PROSE).replace("\n", " "), "probabilities": values}
    else:
        obj = [{"area": k, "probability": v} for k, v in values.items()]
    quote, trailing = draw(st.sampled_from(['"', "'"])), draw(st.booleans())
    text = render(obj, quote, trailing, draw(st.booleans()))
    fence = draw(st.sampled_from(["", "```json\n", "```\n"]))
    if fence:
        text = f"{fence}{text}\n```"
    text = draw(PROSE) + ("\n" if draw(st.booleans()) else " ") + text + " " + draw(PROSE)
    return text, ids, expected, quote == "'" or trailing


@settings(max_examples=300, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(corrupted_answers())
def test_corrupted_answers_parse_to_the_intended_values(case):
    text, ids, expected, broken = case
    result = parse_probabilities(text, ids)
    assert result.ok, (text, result)
    assert result.repaired or not broken
    assert list(result.values) == ids
    for a in ids:
        assert result.values[a] == pytest.approx(expected[a], abs=1e-9), (text, result)


GARBAGE_ALPHABET = "{}[]:,\"'0123456789.%-eEAaBbrepx \n\t`#/*\\"


def _check_never_raises(text: str, n: int) -> None:
    ids = area_ids(n)
    result = parse_probabilities(text, ids)
    assert all(0.0 <= v <= 1.0 and math.isfinite(v) for v in result.values.values())
    assert set(result.values) <= set(ids)
    if result.ok:
        assert set(result.values) == set(ids)
    else:
        assert result.errors
    described = parse_descriptions(text, ids)
    assert set(described.values) <= set(ids) and all(isinstance(v, str) and v for v in described.values.values())
    assert described.ok or described.errors


@settings(max_examples=300, deadline=None)
@given(st.text(max_size=200), st.integers(1, 4))
def test_random_text_never_raises(text, n):
    _check_never_raises(text, n)


@settings(max_examples=300, deadline=None)
@given(st.text(alphabet=GARBAGE_ALPHABET, max_size=200), st.integers(1, 4))
def test_json_like_garbage_never_raises(text, n):
    _check_never_raises(text, n)


def test_deep_nesting_and_huge_input_do_not_raise():
    for text in ("{" * 5000, "[" * 5000, '{"A":' * 3000, "{'a" * 2000):
        assert not parse_probabilities(text, ["A"]).ok


@pytest.mark.parametrize("text, expected, repaired", [
    ('{"probabilities": {"A": 0.7, "B": 0.2}}', {"A": 0.7, "B": 0.2}, False),
    ('Here you go:\n```json\n{"probabilities": {"A": 0.7, "B": 0.2}}\n```', {"A": 0.7, "B": 0.2}, False),
    ("{'probabilities': {'A': 0.7, 'B': 0.2,},}", {"A": 0.7, "B": 0.2}, True),
    ('{"probabilities": {"Area A": "70%", "area b": "20 %"}}', {"A": 0.7, "B": 0.2}, True),
    ('{"probabilities": {"A": 70, "B": 20}}', {"A": 0.7, "B": 0.2}, True),  # sum 90, near 100: percentages
    ('{"probabilities": {"A": 60, "B": "40%"}}', {"A": 0.6, "B": 0.4}, True),
    ('{"probabilities": {"A": -0.3, "B": "0.2"}}', {"A": 0.0, "B": 0.2}, True),
    ('{"probabilities": {"A": 1, "B": 0}}', {"A": 1.0, "B": 0.0}, False),
    ('{probabilities: {A: 0.7, B: 0.2}}', {"A": 0.7, "B": 0.2}, True),  # unquoted keys
    ('{"probabilities": {"A": 0.7 // kitchen\n, "B": 0.2 /* hall */}}', {"A": 0.7, "B": 0.2}, True),
    ('{"probabilities": {\u201cA\u201d: 0.7, \u201cB\u201d: 0.2}}', {"A": 0.7, "B": 0.2}, True),
    ('{"A": {"probability": 0.7, "reason": "a kitchen"}, "B": {"probability": 0.2}}', {"A": 0.7, "B": 0.2}, False),
    ('{"probabilities": {"A": 0.7, "B": 0.2', {"A": 0.7, "B": 0.2}, True),  # cut off by the token limit
    ("Area A: 0.7\nArea B: 20%", {"A": 0.7, "B": 0.2}, True),  # no JSON at all
    # The example echoed from the prompt first, the real answer last: the last wins.
    ('Format {"probabilities": {"A": 0.5, "B": 0.5}}. Answer: {"probabilities": {"A": 0.9, "B": 0.1}}',
     {"A": 0.9, "B": 0.1}, False),
])
def test_known_answers(text, expected, repaired):
    result = parse_probabilities(text, ["A", "B"])
    assert result.ok, result
    assert result.values == pytest.approx(expected)
    assert result.repaired == repaired, result.repairs


@pytest.mark.parametrize("text, read, rejected", [
    ('{"A": 0.8, "B": 5}', {"A": 0.8}, ["B"]),  # mixed scales: B is no probability; A is not scaled down
    ('{"A": 70, "B": 40, "C": 20}', {}, ["A", "B", "C"]),  # sum 130: not clearly percentages
    ('{"A": 170, "B": 0.2}', {"B": 0.2}, ["A"]),
    ('{"A": "150%", "B": "20%"}', {"B": 0.2}, ["A"]),
])
def test_values_above_one_that_are_not_clearly_percentages_are_errors(text, read, rejected):
    result = parse_probabilities(text, ["A", "B", "C"][: len(read) + len(rejected)])
    assert not result.ok and result.values == pytest.approx(read)
    for a in rejected:
        assert any(f"area {a}:" in e and "not a probability" in e for e in result.errors), result.errors


@settings(max_examples=300, deadline=None)
@given(st.lists(st.one_of(st.floats(-5, 150, allow_nan=False), st.integers(0, 100)), min_size=1, max_size=6),
       st.booleans())
def test_parsing_keeps_the_ranking(numbers, as_percent_strings):
    """Whatever the scale, the values read keep the order of the values written: one area
    never overtakes another (ties only where negatives clip to 0)."""
    ids = area_ids(len(numbers))
    written = {a: f"{v!r}%" if as_percent_strings else v for a, v in zip(ids, numbers)}
    text = "{" + ", ".join(f'"{a}": ' + (f'"{w}"' if isinstance(w, str) else repr(w)) for a, w in written.items()) + "}"
    result = parse_probabilities(text, ids)
    read = [(float(v), result.values[a]) for a, v in zip(ids, numbers) if a in result.values]
    for x, px in read:
        for y, py in read:
            if x < y:
                assert px <= py and (px < py or px == 0.0), (text, result.values)
    if result.ok and not as_percent_strings and all(0 <= v <= 1 for v in numbers):
        assert [result.values[a] for a in ids] == pytest.approx([float(v) for v in numbers])  # no rescaling


def test_missing_extra_and_unusable_areas():
    result = parse_probabilities('{"probabilities": {"A": 0.7, "D": 0.4, "C": "high"}}', ["A", "B", "C"])
    assert not result.ok
    assert result.values == {"A": 0.7}
    assert any("missing" in e and "B" in e and "C" in e for e in result.errors)
    assert any("area C" in e for e in result.errors)
    assert any("extra" in r for r in result.repairs)


def test_no_json_and_code_are_failures_never_evaluated():
    for text in ("", "I cannot answer that.", "__import__('os').system('exit 1')", "{A}", "[1, 2, 3]"):
        result = parse_probabilities(text, ["A"])
        assert not result.ok and result.errors and result.values == {}


def test_area_keys():
    ids = ["A", "B", "AA"]
    assert [area_of(k, ids) for k in ("A", "a", "Area A", "area_b", "(B)", "AREA-AA", "Area C", "x")] == \
        ["A", "A", "A", "B", "B", "AA", None, None]


def test_descriptions():
    text = "```json\n{'descriptions': {'Area A': 'a kitchen with a sink', 'B': {'description': 'a hallway'},}}\n```"
    result = parse_descriptions(text, ["A", "B", "C"])
    assert result.values == {"A": "a kitchen with a sink", "B": "a hallway"}
    assert result.repaired and not result.ok and "missing area(s) C" in result.errors


def test_json_values_finds_every_object():
    found = json_values('a {"x": 1} b [2, 3] c {bad: 4,}')
    assert [v for v, _ in found] == [{"x": 1}, [2, 3], {"bad": 4}]
    assert found[0][1] == [] and found[2][1]

"""Reading the language model's answers: find the JSON object in the text, check it against
what was asked (one value per area id), repair what can be repaired, report the rest.

Models wrap JSON in code fences and prose, use single quotes, trailing commas, comments,
unquoted keys, percentages ("70%"), numbers as strings, keys like "Area A" or "a", or stop
mid-object when they run out of tokens. Strict JSON is tried first; otherwise a small
tolerant parser written here reads the text. Nothing is ever evaluated as code. Parsing
never raises: a :class:`ParseResult` says what was read, what was repaired, and what is
missing or wrong.
"""

from __future__ import annotations

import json
import math
import re
from dataclasses import dataclass, field
from typing import Callable, Sequence

_MAX_DEPTH = 16  # deeper nesting than any answer we ask for; bounds the recursion on garbage
# Plain numbers are percentages when they sum to 100 within this: models round each value.
_PERCENT_SUM_TOLERANCE = 10.0
_OVERSHOOT = 1e-6  # a probability printed as 1.0000001 is 1, not an error
_NUMBER = re.compile(r"[-+]?(?:\d+(?:\.\d*)?|\.\d+)(?:[eE][-+]?\d+)?")
_LEADING_NUMBER = re.compile(r"\s*([-+]?(?:\d+(?:\.\d*)?|\.\d+)(?:[eE][-+]?\d+)?)\s*(%|percent)?", re.IGNORECASE)
_QUOTES = {'"': '"', "'": "'", "\u201c": "\u201d", "\u2018": "\u2019"}
_ESCAPES = {"n": "\n", "t": "\t", "r": "\r", "b": "\b", "f": "\f", "/": "/", "\\": "\\", '"': '"', "'": "'"}
_LITERALS = {"true": True, "false": False, "null": None, "none": None}
_AREA_WORDS = re.compile(r"^(?:area|region|direction|node|neighbou?r|option|zone|room)\s*")
_ID_FIELDS = ("area", "id", "name", "region", "label", "key")
_PROSE_PAIR = re.compile(
    r"(?:\barea\s*([A-Z]{1,2})|\b(?-i:([A-Z]{1,2})))\b\W{0,3}\s*[:=\u2013\u2014-]\s*"
    r"([-+]?(?:\d+(?:\.\d*)?|\.\d+)\s*%?)", re.IGNORECASE
)


@dataclass(frozen=True)
class ParseResult:
    """``values``: area id -> the value read (a probability in [0, 1], or a description);
    areas that could not be read are absent. ``repaired``: the answer needed fixing to be
    read (``repairs`` says how). ``errors``: what is missing or unusable; empty when every
    area has a value."""

    values: dict
    repaired: bool = False
    errors: list[str] = field(default_factory=list)
    repairs: list[str] = field(default_factory=list)

    @property
    def ok(self) -> bool:
        return not self.errors


class _Percent(float):
    """A number written with a % sign in the answer (the number as written, e.g. 70.0)."""


class _Unreadable(Exception):
    """The tolerant parser cannot read a value at this position."""


class _TolerantParser:
    """Recursive-descent reader of JSON-like text (JSON5-ish). ``repairs`` collects what it
    had to tolerate; at the end of the text it closes open strings, objects and arrays (an
    answer cut off by the token limit)."""

    def __init__(self, text: str, start: int):
        self.s = text
        self.i = start
        self.repairs: set[str] = set()

    def _skip(self) -> None:
        s, n = self.s, len(self.s)
        while self.i < n:
            c = s[self.i]
            if c.isspace():
                self.i += 1
            elif s.startswith("//", self.i) or c == "#":
                end = s.find("\n", self.i)
                self.i = n if end < 0 else end + 1
                self.repairs.add("removed comments")
            elif s.startswith("/*", self.i):
                end = s.find("*/", self.i + 2)
                self.i = n if end < 0 else end + 2
                self.repairs.add("removed comments")
            else:
                return

    def _eof(self) -> bool:
        return self.i >= len(self.s)

    def value(self, depth: int = 0):
        if depth > _MAX_DEPTH:
            raise _Unreadable("nested too deep")
        self._skip()
        if self._eof():
            raise _Unreadable("end of text where a value was expected")
        c = self.s[self.i]
        if c == "{":
            return self._object(depth)
        if c == "[":
            return self._array(depth)
        if c in _QUOTES:
            return self._string()
        match = _NUMBER.match(self.s, self.i)
        if match:
            self.i = match.end()
            number = float(match.group())
            self._skip()
            if not self._eof() and self.s[self.i] == "%":
                self.i += 1
                return _Percent(number)
            return number
        word = self._bare(stop=",}]\n")
        if word.lower() in _LITERALS:
            if word not in ("true", "false", "null"):
                self.repairs.add("read Python literals")
            return _LITERALS[word.lower()]
        self.repairs.add("read unquoted strings")
        return word

    def _bare(self, stop: str) -> str:
        """An unquoted word or phrase, up to a character of ``stop``."""
        start = self.i
        while not self._eof() and self.s[self.i] not in stop:
            self.i += 1
        word = self.s[start:self.i].strip()
        if not word:
            raise _Unreadable(f"unexpected {self.s[start:start + 1]!r}")
        return word

    def _string(self) -> str:
        opener = self.s[self.i]
        closer = _QUOTES[opener]
        if opener != '"':
            self.repairs.add("read single or typographic quotes")
        self.i += 1
        out = []
        while True:
            if self._eof():
                self.repairs.add("closed a cut-off answer")
                return "".join(out)
            c = self.s[self.i]
            if c == closer:
                self.i += 1
                return "".join(out)
            if c == "\\" and self.i + 1 < len(self.s):
                nxt = self.s[self.i + 1]
                hex4 = self.s[self.i + 2:self.i + 6]
                if nxt == "u" and re.fullmatch(r"[0-9a-fA-F]{4}", hex4):
                    out.append(chr(int(hex4, 16)))
                    self.i += 6
                    continue
                out.append(_ESCAPES.get(nxt, "\\" + nxt))
                self.i += 2
                continue
            out.append(c)
            self.i += 1

    def _key(self) -> str:
        if self.s[self.i] in _QUOTES:
            return self._string()
        self.repairs.add("read unquoted keys")
        return self._bare(stop=":=,}\n")

    def _object(self, depth: int) -> dict:
        out: dict = {}

        def member() -> None:
            key = self._key()
            self._skip()
            if self._eof():
                self.repairs.add("closed a cut-off answer")
                return
            if self.s[self.i] not in ":=":
                raise _Unreadable(f"expected ':' after key {key!r}")
            if self.s[self.i] == "=":
                self.repairs.add("read '=' as ':'")
            self.i += 1
            out[key] = self.value(depth + 1)

        self._members("}", member)
        return out

    def _array(self, depth: int) -> list:
        out: list = []
        self._members("]", lambda: out.append(self.value(depth + 1)))
        return out

    def _members(self, closer: str, member: Callable[[], None]) -> None:
        """Read comma-separated members up to ``closer``, tolerating missing, doubled and
        trailing commas and a missing closer at the end of the text."""
        self.i += 1
        last = "open"  # what came last: "open", "member" or "comma"
        while True:
            self._skip()
            if self._eof():
                self.repairs.add("closed a cut-off answer")
                return
            c = self.s[self.i]
            if c == closer:
                if last == "comma":
                    self.repairs.add("removed trailing commas")
                self.i += 1
                return
            if c == ",":
                if last != "member":
                    self.repairs.add("removed extra commas")
                self.i += 1
                last = "comma"
                continue
            if last == "member":
                self.repairs.add("added missing commas")
            member()
            last = "member"


def json_values(text: str) -> list[tuple[object, list[str]]]:
    """Every JSON object or array found in ``text``, in order, each with the repairs its
    reading needed (empty for strict JSON). Fenced or not, with prose around it or not."""
    found = []
    decoder = json.JSONDecoder()
    i = 0
    while True:
        starts = [j for j in (text.find("{", i), text.find("[", i)) if j >= 0]
        if not starts:
            return found
        j = min(starts)
        try:
            value, end = decoder.raw_decode(text, j)
            found.append((value, []))
            i = end
            continue
        except (json.JSONDecodeError, RecursionError):
            pass
        parser = _TolerantParser(text, j)
        try:
            value = parser.value()
        except (_Unreadable, RecursionError):
            i = j + 1
            continue
        found.append((value, sorted(parser.repairs) or ["read non-strict JSON"]))
        i = max(parser.i, j + 1)


def area_of(key: object, area_ids: Sequence[str]) -> str | None:
    """The area id a key names (``"A"``, ``"a"``, ``"Area A"``, ``"area_a"``, ``"(A)"``), or None."""
    by_fold = {a.casefold(): a for a in area_ids}
    k = str(key).strip().casefold()
    if k in by_fold:
        return by_fold[k]
    k = re.sub(r"[\s_\-:.()\[\]#\"'*]+", " ", k).strip()
    k = _AREA_WORDS.sub("", k).strip()
    return by_fold.get(k)


def _probability(raw: object) -> tuple[float, bool] | None:
    """(number, written as a percentage) of one raw answer value, or None."""
    if isinstance(raw, bool) or raw is None:
        return None
    if isinstance(raw, _Percent):
        return float(raw), True
    if isinstance(raw, (int, float)):
        return float(raw), False
    if isinstance(raw, str):
        match = _LEADING_NUMBER.match(raw)
        if match is None:
            return None
        return float(match.group(1)), match.group(2) is not None
    if isinstance(raw, dict):
        for k, v in raw.items():
            if any(w in str(k).lower() for w in ("prob", "score", "likel", "value", "confidence")):
                return _probability(v)
        numbers = [v for v in raw.values() if _probability(v) is not None]
        return _probability(numbers[0]) if len(numbers) == 1 else None
    return None


def _description(raw: object) -> str | None:
    if isinstance(raw, str):
        return raw.strip() or None
    if isinstance(raw, dict):
        texts = [v for k, v in raw.items() if isinstance(v, str) and v.strip()]
        preferred = [v for k, v in raw.items() if "desc" in str(k).lower() and isinstance(v, str) and v.strip()]
        return (preferred or texts or [None])[0]
    if isinstance(raw, list) and raw and all(isinstance(v, str) for v in raw):
        return " ".join(v.strip() for v in raw).strip() or None
    return None


def _mappings(value: object, area_ids: Sequence[str], depth: int = 0):
    """Every candidate area mapping inside ``value``: (path of keys, {raw key: raw value}).
    A list of records like ``[{"area": "A", "probability": 0.7}]`` counts as a mapping."""
    if depth > _MAX_DEPTH:
        return
    if isinstance(value, dict):
        yield "", value
        for k, v in value.items():
            for path, mapping in _mappings(v, area_ids, depth + 1):
                yield f"{k}/{path}", mapping
    elif isinstance(value, list):
        records = {}
        for item in value:
            if isinstance(item, dict):
                ids = [item[f] for f in item if str(f).lower() in _ID_FIELDS and area_of(item[f], area_ids)]
                if ids:
                    records[str(ids[0])] = {k: v for k, v in item.items() if str(k).lower() not in _ID_FIELDS}
        if records:
            yield "", records
        for item in value:
            yield from _mappings(item, area_ids, depth + 1)


def _best_mapping(text: str, area_ids: Sequence[str], read: Callable[[object], object | None], word: str):
    """The mapping in ``text`` with the most areas ``read`` can use: a later one wins a tie
    (a final answer after some reasoning), then one under a key containing ``word``."""
    best, best_rank, best_repairs = None, None, []
    for position, (value, repairs) in enumerate(json_values(text)):
        for path, mapping in _mappings(value, area_ids):
            usable = {area_of(k, area_ids) for k, v in mapping.items() if read(v) is not None} - {None}
            rank = (len(usable), position, word in path.lower())
            if usable and (best_rank is None or rank > best_rank):
                best, best_rank, best_repairs = mapping, rank, repairs
    return best, list(best_repairs)


def _read_areas(mapping: dict, area_ids: Sequence[str], read: Callable[[object], object | None],
                repairs: list[str]) -> tuple[dict, list[str]]:
    """{area id: read value} from a raw mapping, noting renamed, extra and unusable keys."""
    values, errors, extra, renamed = {}, [], [], []
    for k, v in mapping.items():
        area = area_of(k, area_ids)
        if area is None:
            extra.append(str(k))
            continue
        got = read(v)
        if got is None:
            errors.append(f"area {area}: unusable value {v!r}")
            continue
        if area in values:
            repairs.append(f"kept the first of two values for area {area}")
            continue
        if str(k) != area:
            renamed.append(str(k))
        values[area] = got
    if renamed:
        repairs.append(f"read keys {renamed} as area ids")
    if extra:
        repairs.append(f"ignored extra keys {extra}")
    return values, errors


def _missing(values: dict, area_ids: Sequence[str]) -> list[str]:
    missing = [a for a in area_ids if a not in values]
    return [f"missing area(s) {', '.join(missing)}"] if missing else []


def parse_probabilities(text: str, area_ids: Sequence[str]) -> ParseResult:
    """One probability in [0, 1] per area id from an answer like
    ``{"probabilities": {"A": 0.7, "B": 0.2}}`` (or the bare mapping, or records).

    Numbers written with % are divided by 100. Plain numbers above 1 are read as percentages
    only when the answer is clearly in percent: every plain value in [0, 100] and all values
    as written summing to 100 (within ``_PERCENT_SUM_TOLERANCE``); one scale for all, so the
    ranking is kept. Otherwise a plain value above 1 is no probability (an error, so the
    caller can ask again) rather than clipped, which would tie it with every other; values
    below 0 are clipped to 0. Without any JSON, ``"Area A: 0.7"`` pairs in prose are read.
    Never raises."""
    area_ids = list(area_ids)
    if not isinstance(text, str):
        return ParseResult({}, errors=[f"expected the answer text, got {type(text).__name__}"])
    mapping, repairs = _best_mapping(text, area_ids, _probability, "prob")
    if mapping is None:
        mapping = {}
        for m in _PROSE_PAIR.finditer(text):
            mapping.setdefault(m.group(1) or m.group(2), m.group(3))
        mapping = {k: v for k, v in mapping.items() if area_of(k, area_ids)}
        if not mapping:
            return ParseResult({}, errors=["no JSON object with a probability per area found"])
        repairs.append("read 'area: value' pairs from prose")
    raw, errors = _read_areas(mapping, area_ids, _probability, repairs)
    written = {}
    for area, (number, percent) in raw.items():
        if math.isfinite(number):
            written[area] = (number, percent)
        else:
            errors.append(f"area {area}: not a finite number ({number})")
    if any(percent for _, percent in written.values()):
        repairs.append("read values written with % as percentages")
    plain = [number for number, percent in written.values() if not percent]
    as_percent = (any(v > 1.0 for v in plain) and all(0.0 <= v <= 100.0 for v in plain)
                  and abs(sum(number for number, _ in written.values()) - 100.0) <= _PERCENT_SUM_TOLERANCE)
    if as_percent:
        repairs.append("read values above 1 as percentages (they sum to 100)")
    probabilities = {}
    for area in area_ids:
        if area not in written:
            continue
        number, percent = written[area]
        v = number / 100.0 if percent or as_percent else number
        if v > 1.0 + _OVERSHOOT:
            errors.append(f"area {area}: {number:g} is not a probability in [0, 1]")
            continue
        probabilities[area] = min(1.0, max(0.0, v))
        if probabilities[area] != v:
            repairs.append(f"clipped area {area} from {v:g} to {probabilities[area]:g}")
    errors += _missing(probabilities, area_ids)
    repairs = list(dict.fromkeys(repairs))
    return ParseResult(probabilities, repaired=bool(repairs), errors=errors, repairs=repairs)


def parse_descriptions(text: str, area_ids: Sequence[str]) -> ParseResult:
    """One non-empty description per area id from an answer like
    ``{"descriptions": {"A": "a kitchen", "B": "a hallway"}}``. Never raises."""
    area_ids = list(area_ids)
    if not isinstance(text, str):
        return ParseResult({}, errors=[f"expected the answer text, got {type(text).__name__}"])
    mapping, repairs = _best_mapping(text, area_ids, _description, "desc")
    if mapping is None:
        return ParseResult({}, errors=["no JSON object with a description per area found"])
    raw, errors = _read_areas(mapping, area_ids, _description, repairs)
    descriptions = {a: raw[a] for a in area_ids if a in raw}
    errors += _missing(descriptions, area_ids)
    repairs = list(dict.fromkeys(repairs))
    return ParseResult(descriptions, repaired=bool(repairs), errors=errors, repairs=repairs)

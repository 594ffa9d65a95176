"""Prompt templates and the text the agent's observations turn into (paper 3.3, appendix B.4).

Every template is plain text with named ``{fields}``, kept in this one module so a user can
read and change them.
"""

from __future__ import annotations

import json

from voronav.planning.scoring import NeighborContext


def objects_text(neighbor: NeighborContext, origin_xz: tuple[float, float] | None = None) -> str:
    """The paper's Template(...) input for one neighbor: per exploratory path through it, the
    objects met along the path with their locations (metres, relative to ``origin_xz`` when
    given, e.g. the agent), e.g. ``"Path 1: sink at (1.2, -0.4), towel at (2.0, 0.3)"``.
    Paths without objects read ``"no objects seen"``."""
    ox, oz = origin_xz or (0.0, 0.0)
    lines = [neighbor.note[0].upper() + neighbor.note[1:] + "."] if neighbor.note else []
    for i, objects in enumerate(neighbor.paths_objects, start=1):
        items = ", ".join(f"{o.category} at ({o.x - ox:.1f}, {o.z - oz:.1f})" for o in objects)
        lines.append(f"Path {i}: {items or 'no objects seen'}")
    return "\n".join(lines) if lines else "No explored path leads through this area."


# --- Templates --------------------------------------------------------------------------
# Fields in {braces} are filled by the functions below; everything else is sent as written.
# ``{answer_format}`` is an example answer built from the real area ids, so the JSON braces
# never need escaping here.

SYSTEM_PROMPT = """\
You help a household robot find objects in a home it has never seen before. You reason \
from common sense about how homes are arranged: which rooms exist, what furniture they \
hold, and which objects are usually found together. You always answer with exactly the \
JSON object you are asked for, with no other text."""

# Request 1 (paper 3.3, path description): one request for all areas of one decision.
PATH_DESCRIPTION_PROMPT = """\
The robot is exploring a house. From where it stands it can head toward {n_areas} \
areas. For each area you get the objects the robot has mapped along the routes that pass \
through it toward unexplored parts of the house. Objects are listed in the order a route \
meets them; positions are map coordinates in metres.

{areas}

For each area, summarise in one or two sentences what kind of place its routes lead \
into: which room or rooms, what furniture, what the scene looks like. Use only the \
objects listed; do not guess objects that are not there.

Answer with only a JSON object that maps each area id to its description, in this form:
{answer_format}"""

PATH_AREA_BLOCK = """\
Area {area} (at {position}):
{objects}"""

# Request 2 (paper 3.3, planning with the LLM): the decision.
DECISION_PROMPT = """\
The robot is looking for a {target}. It can head toward one of {n_areas} areas. \
Here is what it knows about each of them:

{areas}

For each area, estimate the probability (a number from 0 to 1) that the robot will \
find a {target} by going that way. Think about which rooms usually contain a {target} \
and which of these scenes look like those rooms. Judge every area on its own; the \
numbers do not need to add up to 1.

Answer with only a JSON object of this form, with one probability per area:
{answer_format}"""

DECISION_AREA_HEADER = "Area {area}:"
DECISION_PATH_LINE = "  Along its routes: {text}"
DECISION_FARSIGHT_LINE = "  Seen in that direction: {text}"

# When an answer cannot be read, the robot asks once more.
CORRECTION_PROMPT = """\
Your answer could not be used ({problems}). Reply again with only the JSON object, \
with an entry for every area, in this form:
{answer_format}"""

# Texts for areas the robot knows nothing about (given to the model in place of a description).
NO_OBJECTS_TEXT = "nothing mapped yet"
NO_VIEW_TEXT = "no picture taken"


# --- Builders -------------------------------------------------------------------------------

def area_ids(n: int) -> list[str]:
    """Short ids the prompts give to ``n`` areas: ``A``..``Z``, then ``AA``, ``AB``, ..."""
    letters = "ABCDEFGHIJKLMNOPQRSTUVWXYZ"
    ids = []
    for i in range(n):
        ids.append(letters[i] if i < 26 else letters[i // 26 - 1] + letters[i % 26])
    return ids


def descriptions_format(ids: list[str]) -> str:
    """The path-description answer form, e.g. ``{"descriptions": {"A": "...", "B": "..."}}``."""
    return json.dumps({"descriptions": {a: "..." for a in ids}})


def probabilities_format(ids: list[str]) -> str:
    """The decision answer form, e.g. ``{"probabilities": {"A": <probability>, "B": <probability>}}``
    (a placeholder rather than an example number, which models tend to copy)."""
    entries = ", ".join(f"{json.dumps(a)}: <probability>" for a in ids)
    return f'{{"probabilities": {{{entries}}}}}'


# The probabilities a constrained answer may give: tenths. llama.cpp's schema grammar knows no
# minimum/maximum, and a free number is often out of [0, 1] from a small model (Gemma 3 270M
# writes 2.0); an enum keeps every answer in range, on OpenAI's structured outputs too.
PROBABILITY_STEPS = tuple(round(i / 10, 1) for i in range(11))


def descriptions_schema(ids: list[str]) -> dict:
    """JSON schema of the path-description answer (:func:`descriptions_format`): every area id
    a non-empty string, no other key; for servers that constrain answers to a schema. No
    maxLength: llama.cpp's grammar nests one rule per character and fails past 256 (the
    request's max_tokens bounds the answer instead)."""
    return _answer_schema("descriptions", {a: {"type": "string", "minLength": 1} for a in ids})


def probabilities_schema(ids: list[str]) -> dict:
    """JSON schema of the decision answer (:func:`probabilities_format`): every area id one
    of :data:`PROBABILITY_STEPS`, no other key."""
    return _answer_schema("probabilities", {a: {"type": "number", "enum": list(PROBABILITY_STEPS)} for a in ids})


def _answer_schema(field: str, areas: dict) -> dict:
    inner = {"type": "object", "properties": areas, "required": list(areas), "additionalProperties": False}
    return {"type": "object", "properties": {field: inner}, "required": [field], "additionalProperties": False}


def path_description_messages(ids: list[str], neighbors: list[NeighborContext]) -> list[dict]:
    """Chat messages of request 1 for the areas ``ids`` (one per neighbor, same order)."""
    blocks = [
        PATH_AREA_BLOCK.format(area=a, position=f"({n.x:.1f}, {n.z:.1f})",
                               objects=_indent(objects_text(n)))
        for a, n in zip(ids, neighbors, strict=True)
    ]
    user = PATH_DESCRIPTION_PROMPT.format(n_areas=len(ids), areas="\n\n".join(blocks),
                                          answer_format=descriptions_format(ids))
    return [{"role": "system", "content": SYSTEM_PROMPT}, {"role": "user", "content": user}]


def decision_messages(target: str, ids: list[str], path_texts: list[str] | None,
                      farsight_texts: list[str] | None) -> list[dict]:
    """Chat messages of request 2: per area its path description and/or farsight caption
    (a list is None when that source is switched off, e.g. the Voro-path ablation)."""
    blocks = []
    for i, a in enumerate(ids):
        lines = [DECISION_AREA_HEADER.format(area=a)]
        if path_texts is not None:
            lines.append(DECISION_PATH_LINE.format(text=path_texts[i]))
        if farsight_texts is not None:
            lines.append(DECISION_FARSIGHT_LINE.format(text=farsight_texts[i]))
        blocks.append("\n".join(lines))
    user = DECISION_PROMPT.format(target=target, n_areas=len(ids), areas="\n\n".join(blocks),
                                  answer_format=probabilities_format(ids))
    return [{"role": "system", "content": SYSTEM_PROMPT}, {"role": "user", "content": user}]


def correction_messages(messages: list[dict], bad_answer: str, problems: list[str], answer_format: str) -> list[dict]:
    """``messages`` followed by the unusable answer and a request to answer again."""
    correction = CORRECTION_PROMPT.format(problems="; ".join(problems), answer_format=answer_format)
    return [*messages, {"role": "assistant", "content": bad_answer}, {"role": "user", "content": correction}]


def _indent(text: str, prefix: str = "  ") -> str:
    return "\n".join(prefix + line for line in text.splitlines())

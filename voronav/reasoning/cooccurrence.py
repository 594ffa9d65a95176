"""A co-occurrence prior of goals and objects, fitted on a split of houses (``voronav prior fit``).

For every object of a map category (``SCENE_CATEGORIES``) in the houses, and every goal
category, the prior counts whether a goal object lies within ``near_m`` of it (centre to
centre, on the floor plane) or in the same room. ``probability[goal][category]`` is that
frequency with add-one smoothing: how likely the goal is close by when such an object is
seen. It is *trained*, not zero-shot: it knows the statistics of the houses it was fitted
on, which a language model's commonsense only approximates. Fitting it on the dev houses
and then evaluating there measures it on its own training data; docs/results.md says so.
"""

from __future__ import annotations

import json
import math
from collections.abc import Iterable
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from skimage.measure import points_in_poly

from voronav.errors import InputError
from voronav.mapping.config import SCENE_CATEGORIES
from voronav.sim.categories import GOAL_CATEGORIES
from voronav.sim.house import House

FORMAT = "voronav-cooccurrence-prior/1"
# The prior fitted on the 109 dev ProcTHOR houses (../shared/datasets/procthor/dev.jsonl.gz), in the package.
PACKAGED_PRIOR = Path(__file__).with_name("data") / "prior_dev.json"


class PriorFileError(InputError):
    """A prior file is unreadable or not a co-occurrence prior."""


@dataclass(frozen=True)
class CooccurrencePrior:
    """``probability[goal][category]``: P(goal within ``near_m`` or in the same room | an object
    of ``category``), in [0, 1]; ``base[goal]``: the same over all objects (what an unknown
    neighbor gets). ``houses``: houses fitted on; ``source``: what they were."""

    probability: dict[str, dict[str, float]]
    base: dict[str, float]
    near_m: float
    houses: int
    source: str = ""

    def to_json(self) -> dict:
        return {"format": FORMAT, "near_m": self.near_m, "houses": self.houses, "source": self.source,
                "base": self.base, "probability": self.probability}

    def save(self, path: str | Path) -> Path:
        path = Path(path)
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(json.dumps(self.to_json(), indent=1, sort_keys=True) + "\n")
        return path


def _category_of_type() -> dict[str, str]:
    return {t: c for c, types in SCENE_CATEGORIES.items() for t in types}


def _room_index(house: House, xz: np.ndarray) -> np.ndarray:
    """(n,) index of the room whose floor polygon holds each point (n, 2), -1 for none."""
    out = np.full(len(xz), -1)
    for i, room in enumerate(house.rooms):
        inside = points_in_poly(xz, np.asarray(room.polygon, dtype=float)) & (out < 0)
        out[inside] = i
    return out


def fit_prior(houses: Iterable[House], near_m: float = 3.0, source: str = "") -> CooccurrencePrior:
    """Fit the prior (module doc) on ``houses``; InputError when they hold no mapped object."""
    if not (near_m > 0 and math.isfinite(near_m)):
        raise InputError(f"prior fit: near_m must be a positive number of metres, got {near_m!r}")
    category_of = _category_of_type()
    goal_of = {t: g for g, types in GOAL_CATEGORIES.items() for t in types}
    hits = {g: dict.fromkeys(SCENE_CATEGORIES, 0) for g in GOAL_CATEGORIES}
    totals = dict.fromkeys(SCENE_CATEGORIES, 0)
    count = 0
    for house in houses:
        count += 1
        objects = [o for o in house.objects if o.object_type in category_of]
        if not objects:
            continue
        xz = np.array([(o.center[0], o.center[2]) for o in objects], dtype=float)
        rooms = _room_index(house, xz)
        apart = np.hypot(xz[:, None, 0] - xz[None, :, 0], xz[:, None, 1] - xz[None, :, 1])
        close = (apart <= near_m) | ((rooms[:, None] == rooms[None, :]) & (rooms[:, None] >= 0))
        for goal in GOAL_CATEGORIES:
            is_goal = np.array([goal_of.get(o.object_type) == goal for o in objects])
            # an object is not its own company: a lone chair does not make chairs likely near chairs
            near_goal = (close & is_goal[None, :] & ~np.eye(len(objects), dtype=bool)).any(axis=1)
            for o, hit in zip(objects, near_goal):
                hits[goal][category_of[o.object_type]] += int(hit)
        for o in objects:
            totals[category_of[o.object_type]] += 1
    if count == 0:
        raise InputError("prior fit: no houses given")
    n = sum(totals.values())
    if n == 0:
        raise InputError(f"prior fit: the {count} houses hold no object of a map category "
                         f"({', '.join(SCENE_CATEGORIES)})")
    probability = {g: {c: round((hits[g][c] + 1) / (totals[c] + 2), 6) for c in SCENE_CATEGORIES} for g in GOAL_CATEGORIES}
    base = {g: round((sum(hits[g].values()) + 1) / (n + 2), 6) for g in GOAL_CATEGORIES}
    return CooccurrencePrior(probability, base, float(near_m), count, source)


def load_prior(path: str | Path | None = None) -> CooccurrencePrior:
    """A prior from its JSON file (None: the packaged dev prior); PriorFileError names the
    file and the field that is wrong."""
    path = Path(path) if path is not None else PACKAGED_PRIOR
    try:
        data = json.loads(path.read_text())
    except OSError as err:
        raise PriorFileError(f"prior file {str(path)!r}: cannot be read ({err.strerror or err})") from None
    except ValueError as err:
        raise PriorFileError(f"prior file {str(path)!r}: not JSON ({err})") from None
    if not isinstance(data, dict) or data.get("format") != FORMAT:
        raise PriorFileError(f"prior file {str(path)!r}: field 'format' must be {FORMAT!r} "
                             "(write one with `voronav prior fit HOUSES --out PRIOR.json`)")

    def probabilities(value, field: str, keys) -> dict[str, float]:
        if not isinstance(value, dict):
            raise PriorFileError(f"prior file {str(path)!r}: field {field!r} must be an object")
        out = {}
        for key in keys:
            p = value.get(key)
            if isinstance(p, bool) or not isinstance(p, (int, float)) or not 0 <= p <= 1:
                raise PriorFileError(f"prior file {str(path)!r}: field '{field}.{key}' must be a probability in "
                                     f"[0, 1], got {p!r}")
            out[key] = float(p)
        return out

    table = data.get("probability")
    if not isinstance(table, dict):
        raise PriorFileError(f"prior file {str(path)!r}: field 'probability' must be an object")
    near_m = data.get("near_m")
    if isinstance(near_m, bool) or not isinstance(near_m, (int, float)) or not near_m > 0:
        raise PriorFileError(f"prior file {str(path)!r}: field 'near_m' must be a positive number, got {near_m!r}")
    return CooccurrencePrior(
        {g: probabilities(table.get(g), f"probability.{g}", SCENE_CATEGORIES) for g in GOAL_CATEGORIES},
        probabilities(data.get("base"), "base", GOAL_CATEGORIES), float(near_m), int(data.get("houses", 0)),
        str(data.get("source", "")))

"""How often semantic scorers agree with the privileged oracle, all on the same decisions.

voronav-plus runs with the neutral scorer (``--llm none``: its route depends on no scorer) on
the first hard episode of each house; at every decision with at least two neighbors that the
oracle tells apart, the neighbor contexts (objects along the paths, the farsight view) are
kept with the oracle's scores (voronav.reasoning.oracle_scorer: 1 = the
neighbor nearest the goal, 0 = the farthest). Then every scorer of ``--llm`` scores the same
decisions. Printed per scorer: the share of decisions where its best neighbor is the oracle's
(ties count fractionally), the oracle's mean score of its pick against the mean over all
neighbors (what a scorer that knew nothing would get), and the same over the decisions
voronav-plus's override would call decisive, and over those where the scorer's evidence shows
the target itself toward some neighbors but not all (``sighted``: what voronav-plus's
``follow_sighting`` acts on), how often the oracle's neighbor is among those. A control row scores by geometry alone, the number
of objects along each neighbor's paths, with no language at all: a scorer's lead over chance
that the control shares is not semantics (on the dev houses the control agrees with the oracle
about as often as any scorer). ``--save``/``--load`` keep the recorded decisions
(a pickle) so more scorers can be compared later. ``--encoder wordllama`` runs the minilm
methods on WordLlama's bundled embeddings instead of MiniLM's (a second offline text model
that ships inside its PyPI wheel, ``pip install wordllama``; a check, not a backend). Usage:

    python benchmarks/scorer_agreement.py [--houses SPLIT] [--start 0] [--limit 70]
        [--llm minilm,prior,...] [--minilm-methods objects,similarity,rooms] [--encoder minilm|wordllama]
        [--save F | --load F] [--json]
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import pickle
import sys

import numpy as np
from tqdm import tqdm

from voronav.mapping.config import SCENE_CATEGORIES
from voronav.perception.captioner import SemanticCaptioner
from voronav.planning.agents import make_agent, make_scorer
from voronav.planning.plus import PlusConfig, semantic_is_decisive, sighted_choices
from voronav.planning.scoring import ScoreResult
from voronav.reasoning.embedding_scorer import EmbeddingScorer, EmbeddingScorerConfig
from voronav.reasoning.oracle_scorer import OracleScorer
from voronav.settings import load_settings
from voronav.sim.env import ObjectNavEnv, label_vocabulary
from voronav.sim.episodes import sample_house_episodes
from voronav.sim.goals import GoalDistanceCache, GoalOracle
from voronav.sim.sources import load_houses

FRAMES = ["env.camera.width=160", "env.camera.height=120", "agent.map.downscale=1", "episodes.min_geodesic_m=4.0"]


@dataclasses.dataclass
class Decision:
    """One recorded decision: the goal, the neighbors' contexts, the oracle's scores (n,)."""

    episode: str
    target: str
    neighbors: list
    oracle: np.ndarray


class _Recorder:
    """Wraps the agent's scorer: passes its scores on and records the decision beside the oracle's."""

    def __init__(self, scorer, oracle: OracleScorer):
        self.scorer, self.oracle, self.decisions, self.episode = scorer, oracle, [], ""

    def score(self, target, neighbors):
        result = self.scorer.score(target, neighbors)
        oracle = np.asarray(self.oracle.score(target, neighbors).scores, dtype=float)
        if len(neighbors) >= 2 and np.ptp(oracle) > 1e-6:
            # the views' RGB is not read by the offline scorers: keep the pickle small
            slim = [dataclasses.replace(n, farsight=None if n.farsight is None else
                                        {k: v for k, v in n.farsight.items() if k != "rgb"}) for n in neighbors]
            self.decisions.append(Decision(self.episode, target, slim, oracle))
        return result


class ObjectCountControl:
    """The control: L = the number of distinct objects along the neighbor's paths (no semantics)."""

    def score(self, target, neighbors):
        return ScoreResult(np.array([len({o.category for p in n.paths_objects for o in p}) for n in neighbors], float))


def record(houses: str, start: int, limit: int, overrides: list[str], quiet: bool) -> list[Decision]:
    settings = load_settings(None, FRAMES + ['reasoning.backend="none"'] + overrides)
    agent = make_agent("voronav-plus", settings)
    oracle = OracleScorer()
    recorder = _Recorder(agent.selector.scorer, oracle)
    agent.selector.scorer = recorder
    cache = GoalDistanceCache(settings.episodes)
    for house in tqdm(load_houses(houses, settings.generator)[start:start + limit], desc="episodes", disable=quiet):
        env = ObjectNavEnv(house, settings.env, goal_cache=cache)
        for ep in sample_house_episodes(house, 1, 0, cache)[0]:
            recorder.episode = ep.episode_id
            agent.reset(ep.object_category, 0)
            obs, _ = env.reset(options={"episode": ep})
            oracle.set_oracle(GoalOracle(cache.goals(house, ep.object_category)))
            done = False
            while not done:
                obs, _, terminated, truncated, _ = env.step(agent.act(obs))
                done = terminated or truncated
    return recorder.decisions


class WordLlamaEncoder:
    """WordLlama's default model (256-d token embeddings from an LLM, mean-pooled), read from the
    files inside its wheel (its own loader looks for the tokenizer in a folder the wheel lacks,
    then downloads it), with the encode() the EmbeddingScorer calls."""

    def __init__(self):
        from pathlib import Path

        try:
            import wordllama
        except ImportError as e:
            raise SystemExit("scorer_agreement: --encoder wordllama needs `pip install wordllama`") from e
        self.model = wordllama.WordLlama.load(cache_dir=Path(wordllama.__file__).parent, disable_download=True)

    def encode(self, sentences, batch_size=32, normalize_embeddings=True):
        return np.asarray(self.model.embed(list(sentences), norm=normalize_embeddings), dtype=np.float32)


def agreement(decisions: list[Decision], scorer, plus: PlusConfig) -> dict:
    """Agreement of ``scorer`` with the oracle over ``decisions``."""
    agree, pick, mean, decisive, sighted = [], [], [], [], []
    for d in decisions:
        result = scorer.score(d.target, d.neighbors)
        s = np.asarray(result.scores, dtype=float)
        seen = sighted_choices(result.sighted, np.ones(len(d.neighbors), bool))
        if seen is not None:  # the target itself shows toward some neighbors, not all
            sighted.append((float(np.mean(d.oracle[seen] == d.oracle.max())), float(d.oracle[seen].mean()),
                            float(d.oracle.mean())))
        best = np.flatnonzero(s == s.max())
        agree.append(float(np.mean(d.oracle[best] == d.oracle.max())))
        pick.append(float(d.oracle[best].mean()))
        mean.append(float(d.oracle.mean()))
        decisive.append(semantic_is_decisive(s, plus.semantic_min_ratio, plus.semantic_min_spread))
    out = {"decisions": len(decisions), "agree": float(np.mean(agree)), "oracle_score_of_pick": float(np.mean(pick)),
           "oracle_score_mean": float(np.mean(mean)), "decisive": int(sum(decisive))}
    if sighted:
        out["sighted"] = len(sighted)
        out["sighted_agree"], out["sighted_oracle_score_of_pick"], out["sighted_oracle_score_mean"] = \
            (float(v) for v in np.mean(sighted, axis=0))
    if any(decisive):
        out["decisive_agree"] = float(np.mean([a for a, k in zip(agree, decisive) if k]))
        out["decisive_oracle_score_of_pick"] = float(np.mean([p for p, k in zip(pick, decisive) if k]))
    return out


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--houses", default="../shared/datasets/procthor/dev.jsonl.gz")
    p.add_argument("--start", type=int, default=0, help="first house")
    p.add_argument("--limit", type=int, default=70, help="houses (one hard episode each)")
    p.add_argument("--llm", default="minilm,prior", help="comma-separated scorer backends")
    p.add_argument("--minilm-methods", default="objects,similarity,rooms", help="the minilm methods to compare")
    p.add_argument("--encoder", default="minilm", choices=("minilm", "wordllama"),
                   help="the text model of the minilm methods")
    p.add_argument("--set", action="append", default=[], metavar="NAME=VALUE")
    p.add_argument("--save", help="write the recorded decisions to this pickle")
    p.add_argument("--load", help="score the decisions of this pickle instead of recording")
    p.add_argument("--json", action="store_true")
    args = p.parse_args(argv)
    if args.load:
        with open(args.load, "rb") as f:
            decisions = [Decision(**d) for d in pickle.load(f)]
    else:
        decisions = record(args.houses, args.start, args.limit, args.set, args.json)
        if args.save:
            with open(args.save, "wb") as f:
                pickle.dump([vars(d) for d in decisions], f)  # plain dicts: loadable without this module
    settings = load_settings(None, FRAMES + args.set)
    names, categories = label_vocabulary().names, tuple(SCENE_CATEGORIES)
    encoder = WordLlamaEncoder() if args.encoder == "wordllama" else None
    rows = [{"llm": "control: objects on the way, no language",
             **agreement(decisions, ObjectCountControl(), settings.agent.plus)}]
    for backend in args.llm.split(","):
        methods = args.minilm_methods.split(",") if backend == "minilm" else [""]
        for method in methods:
            reasoning = dataclasses.replace(settings.reasoning, backend=backend, **({"minilm_method": method} if method else {}))
            if backend == "minilm" and encoder is not None:  # the same scorer as make_scorer's, on another text model
                scorer = EmbeddingScorer(model=encoder, captioner=SemanticCaptioner(names),
                                         config=EmbeddingScorerConfig(method=method))
                method += ", wordllama"
            else:
                scorer = make_scorer(reasoning, names, categories)
            rows.append({"llm": backend + (f" ({method})" if method else ""),
                         **agreement(decisions, scorer, settings.agent.plus)})
    if args.json:
        print(json.dumps(rows))
    else:
        for row in rows:
            print(" ".join(f"{k}={v:.3f}" if isinstance(v, float) else f"{k}={v}" for k, v in row.items()))
    return 0


if __name__ == "__main__":
    sys.exit(main())

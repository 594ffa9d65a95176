"""voronav: zero-shot object navigation with Reduced Voronoi Graphs.

From Python (docs/agents.md has the whole story)::

    import gymnasium, voronav
    env = gymnasium.make("voronav/ObjectNav-v1", houses="generated:2:0")   # or voronav.make_env(...)
    summary = voronav.evaluate("my_pkg.agent:make_agent", benchmark="small", out="results/mine.jsonl")
    records = voronav.load_results("results/mine.jsonl")

The names below are imported on first use, so ``import voronav`` (and every ``voronav``
command) stays quick; importing registers the Gymnasium environment ``voronav/ObjectNav-v1``.
"""

import importlib
import os

# The pipeline multiplies many small matrices per frame (rays by a 3x3 rotation); OpenBLAS
# threads make those slower, not faster, and fight with parallel evaluation workers.
# Users who import numpy first, or set the variable themselves, keep their choice.
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

__version__ = "0.1.0"

ENV_ID = "voronav/ObjectNav-v1"

# Public name -> the module that defines it.
_PUBLIC = {
    "make_env": "voronav.api",
    "evaluate": "voronav.api",
    "evaluate_task": "voronav.api",
    "load_task": "voronav.api",
    "load_results": "voronav.api",
    "Task": "voronav.api",
    "Settings": "voronav.settings",
    "load_settings": "voronav.settings",
    "Agent": "voronav.planning.agent_api",
    "AgentStats": "voronav.planning.agent_api",
    "SemanticScorer": "voronav.planning.scoring",
    "NeighborContext": "voronav.planning.scoring",
    "PathObjectInfo": "voronav.planning.scoring",
    "ScoreResult": "voronav.planning.scoring",
    "make_agent": "voronav.planning.agents",
    "make_scorer": "voronav.planning.agents",
    "EvalSummary": "voronav.eval.runner",
    "ObjectNavEnv": "voronav.sim.env",
    "ObjectNavTaskEnv": "voronav.sim.task_env",
    "Episode": "voronav.sim.episodes",
    "House": "voronav.sim.house",
    "InputError": "voronav.errors",
    "FatalError": "voronav.errors",
}
__all__ = ["ENV_ID", "__version__", *_PUBLIC]


def __getattr__(name: str):
    if name in _PUBLIC:
        value = getattr(importlib.import_module(_PUBLIC[name]), name)
        globals()[name] = value  # imported once
        return value
    raise AttributeError(f"module 'voronav' has no attribute {name!r}")


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(_PUBLIC))


def _register_env() -> None:
    """Register ``voronav/ObjectNav-v1`` with Gymnasium (its keywords: those of make_env)."""
    from gymnasium.envs.registration import register, registry

    if ENV_ID not in registry:
        register(id=ENV_ID, entry_point="voronav.api:make_env", disable_env_checker=False)


_register_env()

"""The agents end to end in small hand-built houses."""

import math

import numpy as np
import pytest

from tests.sim.test_navgrid import box, one_room_house
from voronav.planning.agents import AGENT_NAMES, make_agent
from voronav.settings import load_settings
from voronav.sim.env import ObjectNavEnv
from voronav.sim.episodes import Episode, yaw_to_quaternion
from voronav.sim.goals import GoalDistanceCache

SMALL = ["env.camera.width=160", "env.camera.height=120", "agent.map.downscale=2", "env.max_steps=120"]


def run(house, start_xz, yaw, category, agent_name, overrides=()):
    settings = load_settings(None, SMALL + list(overrides))
    cache = GoalDistanceCache(settings.episodes)
    env = ObjectNavEnv(house, settings.env, goal_cache=cache)
    episode = Episode("e", house.id, (start_xz[0], 0.0, start_xz[1]), yaw_to_quaternion(yaw), category, 0.0, 0.0, "")
    agent = make_agent(agent_name, settings)
    obs, info = env.reset(options={"episode": episode})
    agent.reset(category, seed=0)
    done = False
    while not done:
        obs, _, terminated, truncated, info = env.step(agent.act(obs))
        done = terminated or truncated
    return info, agent


@pytest.mark.parametrize("agent_name", ["random", "frontier", "voronoi"])
def test_agent_facing_its_target_succeeds_in_a_few_steps(agent_name):
    house = one_room_house(6.0, 5.0, objects=[box("bed", "Bed", 3.0, 4.0, 2.0, 1.6, sy=0.6)])
    info, agent = run(house, (3.0, 1.0), 0.0, "bed", agent_name)  # yaw 0 faces +z, the bed
    assert info["success"], info
    assert info["steps"] <= 15
    assert agent.stats().target_detected
    # It stops within the configured stop distance of the bed's box, not farther.
    end = agent.memory.last_pose
    gap = math.hypot(max(abs(end.x - 3.0) - 1.0, 0.0), max(abs(end.z - 4.0) - 0.8, 0.0))
    assert gap <= load_settings(None, SMALL).agent.navigator.stop_distance_m + 0.05


def test_agent_boxed_in_by_furniture_ends_without_crash_or_endless_loop():
    # A ring of dressers leaves the agent a 0.9 m pen with no way out; the bed is outside.
    x, z = 3.0, 2.5
    ring = [box(f"d{i}", "Dresser", x + 0.75 * math.sin(a), z + 0.75 * math.cos(a), 0.6, 0.6, sy=1.0,
                yaw_deg=math.degrees(a)) for i, a in enumerate(np.linspace(0, 2 * math.pi, 8, endpoint=False))]
    house = one_room_house(6.0, 5.0, objects=ring + [box("bed", "Bed", 5.0, 4.3, 1.4, 1.0, sy=0.6)])
    for name in ("frontier", "voronoi"):
        info, agent = run(house, (x, z), 0.0, "bed", name)
        assert not info["success"]
        # it either gave up (Stop) or used its budget, and never left the pen
        assert info["stopped"] or info["steps"] == 120
        end = agent.memory.last_pose
        assert math.hypot(end.x - x, end.z - z) < 0.6


def test_every_agent_name_is_built_and_unknown_names_are_refused():
    settings = load_settings(None, SMALL)
    for name in AGENT_NAMES:
        agent = make_agent(name, settings)
        assert agent.name == name
    with pytest.raises(ValueError, match="unknown agent"):
        make_agent("teleport", settings)


def test_load_models_loads_the_sentence_model_of_a_scorer_once_and_agents_without_one_nothing(monkeypatch):
    """What a forked worker inherits: ``load_models`` loads the scorer's model now, and the
    first score then uses it instead of loading one."""
    import voronav.reasoning.embedding_scorer as es

    loaded = []

    class Encoder:
        def encode(self, sentences, batch_size=32, normalize_embeddings=False):
            return np.ones((len(sentences), 4), np.float32) / 2.0

    monkeypatch.setattr(es, "load_sentence_model", lambda path, device="cpu": loaded.append(path) or Encoder())
    settings = load_settings(None, SMALL)
    agent = make_agent("voronav", settings)
    assert loaded == []  # lazily loaded: building the agent loads nothing
    agent.load_models()
    assert len(loaded) == 1 and isinstance(agent.selector.scorer.encoder, Encoder)
    assert len(loaded) == 1  # reading the loaded encoder loads nothing more
    make_agent("voronoi", settings).load_models()  # no scorer: nothing to load
    assert len(loaded) == 1

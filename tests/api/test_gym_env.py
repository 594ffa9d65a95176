"""voronav/ObjectNav-v1: registered on import, Gymnasium's own checker passes it with no
arguments (the embedded default benchmark) and with given houses, and its episode choice is
seeded, ordered or named."""

from __future__ import annotations

import copy
import pickle

import gymnasium
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import voronav
from voronav.api import override_list
from voronav.sim.env import ObjectNavEnv
from voronav.sim.sources import load_houses

SMALL = {"env.camera.width": 64, "env.camera.height": 48}


@pytest.fixture(scope="module")
def env():
    env = gymnasium.make(voronav.ENV_ID, houses="generated:2:0", overrides=SMALL)
    yield env
    env.close()


def test_registered_on_import_and_passes_the_env_checker(env):
    assert voronav.ENV_ID in gymnasium.registry
    check_env(env.unwrapped)
    obs, info = env.reset(seed=3)
    assert obs["rgb"].shape == (48, 64, 3) and obs in env.observation_space
    assert {"episode_id", "scene_id", "object_category", "distance_to_goal", "episode_index"} <= set(info)


def test_no_arguments_is_the_default_benchmark():
    env = gymnasium.make(voronav.ENV_ID, render_mode="rgb_array")
    try:
        task_env = env.unwrapped
        assert len(task_env.episodes) == 32 and len(task_env.houses) == 16  # large: 16 homes, 2 episodes each
        assert all(ep.geodesic_distance >= 4.0 for ep in task_env.episodes)  # the tier's hard episodes
        check_env(task_env)
        env.reset(seed=0)
        assert env.render().shape == (480, 640, 3)
    finally:
        env.close()


def test_seeded_episodes_repeat_and_unseeded_ones_vary(env):
    first = [env.reset(seed=7)[1]["episode_id"]] + [env.reset()[1]["episode_id"] for _ in range(5)]
    again = [env.reset(seed=7)[1]["episode_id"]] + [env.reset()[1]["episode_id"] for _ in range(5)]
    assert first == again and len(set(first)) > 1


def test_in_order_and_named_episodes():
    env = voronav.make_env(houses="generated:2:0", overrides=SMALL, shuffle=False)
    ids = [ep.episode_id for ep in env.episodes]
    assert [env.reset()[1]["episode_id"] for _ in range(len(ids) + 1)] == ids + ids[:1]
    assert env.reset(seed=1)[1]["episode_id"] == ids[0]  # a seed restarts the order
    assert env.reset(options={"episode": 2})[1]["episode_id"] == ids[2]
    assert env.reset(options={"episode": ids[1]})[1]["episode_id"] == ids[1]
    assert env.reset(options={"episode": env.episodes[3]})[1]["episode_index"] == 3
    with pytest.raises(ValueError, match="outside 0..3"):
        env.reset(options={"episode": 9})
    with pytest.raises(ValueError, match="no episode with id 'nope'"):
        env.reset(options={"episode": "nope"})
    obs, *_ , info = env.step(1)
    assert info["steps"] == 1 and isinstance(obs, dict)
    env.close()


def test_settings_reach_the_env():
    env = voronav.make_env(houses="generated:1:0", per_house=1, overrides=["env.max_steps=3", *override_list(SMALL)])
    env.reset(seed=0)
    truncated = [env.step(2)[3] for _ in range(3)]
    assert truncated == [False, False, True]
    with pytest.raises(TypeError, match="list of 'NAME=VALUE'"):
        voronav.make_env(houses="generated:1:0", overrides="env.max_steps=3")
    with pytest.raises(Exception, match="unknown field 'nope'"):
        voronav.make_env(houses="generated:1:0", overrides={"env.nope": 1})


def test_an_observation_copies_and_pickles_as_a_plain_dict():
    house = load_houses("generated:1:0")[0]
    env = voronav.make_env(houses="generated:1:0", per_house=1, overrides=SMALL)
    single = ObjectNavEnv(house, env.config)
    obs, _ = single.reset(options={"episode": env.episodes[0]})
    for twin in (copy.deepcopy(obs), pickle.loads(pickle.dumps(obs))):
        assert type(twin) is dict and twin.keys() == obs.keys()
        assert all(np.array_equal(twin[k], obs[k]) for k in obs)

"""isac_twin.parallel_env against the properties PettingZoo's own checks
(pettingzoo/test/parallel_test.py: parallel_api_test, seed_test.py: parallel_seed_test) ask of
a ParallelEnv, written here because PettingZoo is not in Debian 12; where PettingZoo imports,
its checks run as well."""

import numpy as np
import pytest

import isac_twin
from conftest import PAPER

SHORT = {"episode.max_steps": 12, "targets.count": 30}


def make(seed=0, **kwargs):
    return isac_twin.parallel_env(config=PAPER, seed=seed, overrides=SHORT, **kwargs)


def same(a, b):
    """Deep equality of observations, dicts and numbers (arrays by value, dtype and shape)."""
    if isinstance(a, dict):
        return isinstance(b, dict) and a.keys() == b.keys() and all(same(a[k], b[k]) for k in a)
    if isinstance(a, np.ndarray):
        return isinstance(b, np.ndarray) and a.dtype == b.dtype and np.array_equal(a, b)
    return type(a) is type(b) and a == b


def test_the_parallel_api():
    env = make()
    assert env.possible_agents == [f"uav_{i}" for i in range(5)]
    assert env.unwrapped is env
    assert env.metadata["name"] == "isac_twin_v0" and "render_modes" in env.metadata
    env.max_cycles = 1000  # the API check sets it
    env.reset(seed=0, options={"options": 1})
    for _ in range(2):
        obs, infos = env.reset()
        assert isinstance(obs, dict) and isinstance(infos, dict)
        assert set(env.agents) <= set(obs) and set(env.agents) <= set(infos)
        live = set(env.agents)
        finished = set()
        for cycle in range(1000):
            actions = {agent: env.action_space(agent).sample() for agent in env.agents}
            obs, rewards, terminations, truncations, infos = env.step(actions)
            for d in (obs, rewards, terminations, truncations, infos):
                assert isinstance(d, dict) and set(d) == live
            assert set(env.agents) <= set(env.possible_agents)
            assert not (set(env.agents) & finished), "an agent cannot come back"
            for agent in env.agents:
                assert env.observation_space(agent) is env.observation_space(agent)
                assert env.action_space(agent) is env.action_space(agent)
                assert env.observation_space(agent).contains(obs[agent])
            assert len(set(rewards.values())) == 1  # the team reward for every agent
            finished |= {a for a in live if terminations[a] or truncations[a]}
            live -= finished
            assert set(env.agents) == live
            if not live:
                break
        assert cycle == 11 and finished == set(env.possible_agents)
        assert all(truncations.values()) and not any(terminations.values())
    with pytest.raises(RuntimeError, match="reset"):
        env.step({})
    env.close()


def test_spaces_have_the_attributes_training_code_uses():
    env = make()
    a = env.action_space("uav_0")
    o = env.observation_space("uav_0")
    assert a["move"].n == 8 and a["power"].n == env.vector_env.num_powers
    assert a["message"].shape == (env.vector_env.message_size,) and a["message"].dtype == np.float32
    assert o["observation"].shape == (env.vector_env.obs_size,)
    assert o["messages"].shape == (env.vector_env.num_message_slots, env.vector_env.adapted_size)
    sample = a.sample()
    assert a.contains(sample) and sample in a
    assert not a["move"].contains(8) and not a["message"].contains(np.full(3, 0.5, np.float32))
    assert a["move"].sample(mask=np.array([0, 0, 1, 0, 0, 0, 0, 0], np.int8)) == 2
    a.seed(5)
    first = a.sample()
    a.seed(5)
    assert same(a.sample(), first)


def test_seeded_runs_are_identical_and_another_seed_differs():
    """What parallel_seed_test checks: two environments reset with seed 42 and action spaces
    seeded 42 + i give the same actions, observations, rewards and infos at every step."""

    def run(seed):
        env = make()
        obs, infos = env.reset(seed=seed)
        for i, agent in enumerate(env.agents):
            env.action_space(agent).seed(42 + i)
            env.observation_space(agent).seed(42 + i)
        trace = [(obs, infos)]
        while env.agents:
            actions = {agent: env.action_space(agent).sample() for agent in env.agents}
            trace.append((actions, *env.step(actions)))
        return trace

    one, two = run(42), run(42)
    assert len(one) == 13
    assert all(same(x, y) for a, b in zip(one, two) for x, y in zip(a, b))
    other = run(43)
    assert not same(one[0][0], other[0][0])


def test_reset_seeds_are_the_episode_seeds_of_vector_env_and_isac_eval():
    env = make()
    vec = isac_twin.VectorEnv(config=PAPER, num_envs=3, seed=9, overrides=SHORT)
    vobs, vmsgs = vec.reset()
    obs, _ = env.reset(seed=9)  # episode 0 of run seed 9
    assert np.array_equal(obs["uav_2"]["observation"], vobs[0, 2])
    obs, _ = env.reset()  # the run's next episode
    assert np.array_equal(obs["uav_0"]["observation"], vobs[1, 0])
    assert np.array_equal(obs["uav_0"]["messages"], vmsgs[1, 0])


def test_state_render_and_errors():
    env = make(render_mode="rgb_array")
    env.reset(seed=1)
    state = env.state()
    assert state.dtype == np.float32 and state.shape == (5 * 3 + 30 * 3 + 30,)
    image = env.render()
    assert image.shape == (256, 256, 3) and image.dtype == np.uint8 and (image != 255).any()
    assert make().render() is None
    with pytest.raises(ValueError, match="not a live agent"):
        env.step({"uav_9": {"move": 0, "power": 0}})
    with pytest.raises(ValueError, match="move 9 is out of range"):
        env.step({"uav_0": {"move": 9, "power": 0}})
    with pytest.raises(ValueError, match="render_mode"):
        make(render_mode="human")


def test_pettingzoo_checks_where_pettingzoo_imports():
    pz = pytest.importorskip("pettingzoo.test")
    pz.parallel_api_test(make(), num_cycles=100)
    pz.parallel_seed_test(make, num_cycles=20)

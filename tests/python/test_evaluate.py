"""isac_twin.evaluate equals `isac eval --json` key for key and to the bit, for the scripted
baselines and the shipped checkpoint; the controllers act on VectorEnv observations."""

import json

import numpy as np
import pytest

import isac_twin
from conftest import PAPER, PAPER_PT, run_isac


def isac_eval(policy, episodes, seed, config=PAPER):
    out = run_isac("eval", "--config", config, "--policy", policy, "--episodes", str(episodes), "--seed", str(seed),
                   "--json")
    return json.loads(out.stdout)


@pytest.mark.parametrize("name,episodes,seed", [("random", 3, 4), ("greedy", 18, 2), ("lawnmower", 2, 7)])
def test_scripted_evaluation_equals_isac_eval(name, episodes, seed):
    ours = isac_twin.evaluate(isac_twin.scripted(name), config=PAPER, episodes=episodes, seed=seed)
    theirs = isac_eval(name, episodes, seed)
    assert ours == theirs  # the same keys and the same doubles (JSON round trip of both)
    assert ours["policy"] == name and ours["episodes"] == episodes and len(ours["per_episode"]) == episodes


@pytest.mark.parametrize("name,scenario", [("lanes", "corridors"), ("cluster_hunter", "clusters")])
def test_structured_scripted_evaluation_equals_isac_eval(name, scenario):
    config = PAPER.replace("paper.json", scenario + ".json")
    ours = isac_twin.evaluate(isac_twin.scripted(name), config=config, episodes=3, seed=5)
    assert ours == isac_eval(name, 3, 5, config=config)
    assert ours["policy"] == name


def test_lanes_refuses_a_scenario_without_corridors():
    env = isac_twin.VectorEnv(config=PAPER, num_envs=1, seed=0)
    obs, msgs = env.reset()
    with pytest.raises(ValueError, match="targets.corridor_lanes_m"):
        isac_twin.scripted("lanes").act(obs, msgs, env)


def test_checkpoint_evaluation_equals_isac_eval():
    policy = isac_twin.Policy(PAPER_PT)
    # 18 episodes: a full wave of 16 environments and a partial one, as `isac eval` batches them.
    ours = isac_twin.evaluate(policy, config=PAPER, episodes=18, seed=5)
    theirs = isac_eval(PAPER_PT, 18, 5)
    assert ours == theirs
    assert ours["checkpoint"] == PAPER_PT and ours["policy"] == "marl"
    # A second evaluation with the same object starts from fresh LSTM states.
    assert isac_twin.evaluate(policy, config=PAPER, episodes=18, seed=5) == theirs


def test_evaluate_with_overrides_equals_isac_eval_of_that_config(tmp_path):
    document = json.load(open(PAPER))
    document["uav"]["count"] = 3
    document["episode"]["max_steps"] = 20
    path = tmp_path / "three.json"
    path.write_text(json.dumps(document))
    ours = isac_twin.evaluate("greedy", config=PAPER, episodes=2, seed=3,
                              overrides={"uav.count": 3, "episode.max_steps": 20})
    assert ours == isac_eval("greedy", 2, 3, str(path))


def test_policy_acts_on_vector_env_observations_with_its_own_state():
    import isac_twin.policy

    assert isac_twin.Policy is isac_twin.policy.Policy
    env = isac_twin.VectorEnv(config=PAPER, num_envs=4, seed=1)
    policy = isac_twin.policy.Policy(PAPER_PT, actions="argmax")
    obs, msgs = env.reset()
    move, power, message = policy.act(obs, msgs, env)
    assert move.shape == (4, 5) and power.shape == (4, 5) and message.shape == (4, 5, env.message_size)
    assert move.min() >= 0 and move.max() < 8 and power.min() >= 0 and power.max() < env.num_powers
    assert message.dtype == np.float32
    # The LSTM state carries over: the same inputs a step later need not give the same output,
    # but a fresh policy on the same inputs gives the first answer again.
    fresh = isac_twin.Policy(PAPER_PT, actions="argmax")
    again = fresh.act(obs, msgs, env)
    assert np.array_equal(again[0], move) and np.array_equal(again[2], message)
    with pytest.raises(ValueError, match="obs has shape"):
        policy.act(obs[:2], msgs, env)
    with pytest.raises(ValueError):
        isac_twin.Policy(PAPER_PT, comm="loud")
    with pytest.raises(FileNotFoundError):
        isac_twin.Policy("models/none.pt")


def test_a_checkpoint_that_does_not_fit_the_scenario_is_refused():
    env = isac_twin.VectorEnv(config=PAPER, num_envs=1, overrides={"comm.message_size": 8})
    obs, msgs = env.reset()
    with pytest.raises(ValueError, match="message_size"):
        isac_twin.Policy(PAPER_PT).act(obs, msgs, env)


def test_config_errors_stay_isac_twin_config_errors_once_the_policy_extension_is_loaded():
    import isac_twin.policy  # noqa: F401  (its extension shares _core's translation)

    with pytest.raises(isac_twin.ConfigError, match="uav.count"):
        isac_twin.VectorEnv(config=PAPER, num_envs=1, overrides={"uav.count": 0})


def test_scripted_controller_checks_its_name_and_inputs():
    with pytest.raises(ValueError, match="random, greedy, lawnmower"):
        isac_twin.scripted("spiral")
    env = isac_twin.VectorEnv(config=PAPER, num_envs=2, seed=0)
    obs, msgs = env.reset()
    move, power, message = isac_twin.scripted("lawnmower").act(obs, msgs, env)
    assert move.shape == (2, 5) and not message.any()

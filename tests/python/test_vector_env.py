"""isac_twin.VectorEnv: shapes, zero-copy views and copies, overrides and their errors (the
messages of `isac`), action checks, episode seeds and auto-reset, and threads (bit for bit the
results of one thread)."""

import json

import numpy as np
import pytest

import isac_twin
from conftest import PAPER, run_isac


def random_actions(env, rng):
    e, m = env.num_envs, env.num_uavs
    return (
        rng.integers(0, 8, (e, m)),
        rng.integers(0, env.num_powers, (e, m)),
        rng.uniform(-1, 1, (e, m, env.message_size)).astype(np.float32),
    )


def small(num_envs=4, **kwargs):
    overrides = {"episode.max_steps": 6, "targets.count": 20}
    overrides.update(kwargs.pop("overrides", {}))
    return isac_twin.VectorEnv(config=PAPER, num_envs=num_envs, seed=3, overrides=overrides, **kwargs)


def test_shapes_and_dtypes_follow_the_scenario():
    env = isac_twin.VectorEnv(config=PAPER, num_envs=5, seed=0, overrides={"uav.count": 8})
    obs, msgs = env.reset()
    s = env.message_size
    assert env.num_uavs == 8
    assert obs.shape == (5, 8, env.obs_size) and obs.dtype == np.float32
    assert msgs.shape == (5, 8, env.num_message_slots, s + 2) and msgs.dtype == np.float32
    assert env.num_message_slots == 7
    obs, msgs, reward, done, info = env.step(*random_actions(env, np.random.default_rng(1)))
    assert reward.shape == (5,) and reward.dtype == np.float64
    assert done.shape == (5,) and done.dtype == np.bool_
    for key in ("reward", "reward_db_sum", "instant_coverage", "episode_coverage", "transmitted", "decoded",
                "detected", "lost", "sensed_links", "new_targets", "episode", "step"):
        assert info[key].shape == (5,), key
    assert np.array_equal(info["reward"], reward)
    assert np.all(info["step"] == 1)
    assert np.all(info["decoded"] + info["detected"] + info["lost"] == info["transmitted"])


def test_arrays_are_views_until_the_next_call_and_copies_with_copy_true():
    env = small()
    rng = np.random.default_rng(2)
    obs, msgs = env.reset()
    kept = obs.copy()
    assert not obs.flags.writeable and not obs.flags.owndata
    obs2, msgs2, reward, _, _ = env.step(*random_actions(env, rng))
    assert np.shares_memory(obs, obs2) and np.shares_memory(msgs, msgs2)
    assert not np.array_equal(obs, kept)  # the first view now shows the new step
    copied, _, reward_copy, _, _ = env.step(*random_actions(env, rng), copy=True)
    assert copied.flags.writeable and not np.shares_memory(copied, obs)
    before = copied.copy()
    reward_before = reward_copy.copy()
    env.step(*random_actions(env, rng))
    assert np.array_equal(copied, before) and np.array_equal(reward_copy, reward_before)
    assert np.array_equal(obs, env.observations()[0])
    del env  # the views keep the environment's buffers alive
    assert np.isfinite(obs).all()


def test_every_config_key_is_accepted_in_overrides():
    document = json.load(open(PAPER))
    env = small()
    for section, fields in document.items():
        if not isinstance(fields, dict) or section in ("policy", "train"):
            continue
        for field, value in fields.items():
            isac_twin.VectorEnv(config=PAPER, num_envs=1, seed=0, overrides={f"{section}.{field}": value})
    overridden = isac_twin.VectorEnv(
        config=PAPER, num_envs=1, overrides={"uav.count": 3, "comm.max_received_messages": 1, "train.epochs": 2}
    )
    assert overridden.num_uavs == 3 and overridden.num_message_slots == 1
    assert env.num_targets == 20
    as_dict = isac_twin.VectorEnv(config=document, num_envs=1, overrides={"targets.models[0].share": 0.5})
    assert as_dict.config_origin == "config"


@pytest.mark.parametrize(
    "key,value",
    [("uav.count", 0), ("uav.cuont", 3), ("episode.max_steps", "ten"), ("nope.x", 1), ("train.learning_rate", -1)],
)
def test_a_bad_override_raises_the_message_of_isac(tmp_path, key, value):
    with pytest.raises(ValueError) as raised:
        isac_twin.VectorEnv(config=PAPER, num_envs=1, overrides={key: value})
    # The same document as a file: `isac eval` must refuse it with the same message.
    document = json.load(open(PAPER))
    section, field = key.split(".")
    document.setdefault(section, {})[field] = value
    path = tmp_path / "bad.json"
    path.write_text(json.dumps(document))
    out = run_isac("eval", "--config", str(path), "--policy", "random", "--episodes", "1", check=False)
    assert out.returncode != 0
    ours = str(raised.value).split(": ", 1)[1]
    assert ours in out.stderr, (ours, out.stderr)
    assert str(raised.value).startswith(PAPER + ": ")


def test_bad_actions_raise_naming_env_uav_and_range_and_change_nothing():
    env = small(num_envs=3)
    obs, _ = env.reset(copy=True)
    e, m = env.num_envs, env.num_uavs
    move = np.zeros((e, m), int)
    power = np.zeros((e, m), int)
    move[2, 1] = 9
    with pytest.raises(ValueError, match=r"env 2 uav 1: move 9 is out of range \[0, 8\]"):
        env.step(move, power)
    move[2, 1] = 0
    power[1, 3] = env.num_powers
    with pytest.raises(ValueError, match=rf"env 1 uav 3: power index {env.num_powers} is out of range \[-1, "):
        env.step(move, power)
    with pytest.raises(ValueError, match=r"move has shape \(3, 4\): expected \(3, 5\)"):
        env.step(np.zeros((3, 4), int), power)
    with pytest.raises(ValueError, match="move has dtype float64"):
        env.step(np.zeros((e, m)), power)
    with pytest.raises(ValueError, match=r"message has shape"):
        env.step(move, np.zeros((e, m), int), np.zeros((e, m, 3), np.float32))
    with pytest.raises(ValueError, match="beyond 32-bit"):
        env.step(np.full((e, m), 2**40), np.zeros((e, m), int))
    assert np.array_equal(env.observations()[0], obs)  # nothing was stepped
    assert np.all(env.step(move, np.zeros((e, m), int))[4]["step"] == 1)
    with pytest.raises(ValueError, match="num_envs"):
        isac_twin.VectorEnv(config=PAPER, num_envs=0)
    with pytest.raises(ValueError, match="num_threads"):
        isac_twin.VectorEnv(config=PAPER, num_envs=1, num_threads=0)


def test_episodes_use_the_seeds_of_isac_eval_and_reset_themselves():
    env = small(num_envs=3)
    steps = 6
    rng = np.random.default_rng(5)
    obs, _ = env.reset()
    assert list(env.episodes) == [0, 1, 2]
    # Environment e starts episode e: the same as one environment reset at first_episode e.
    one = small(num_envs=1)
    for e in range(3):
        assert np.array_equal(one.reset(first_episode=e)[0][0], obs[e])
    for t in range(steps):
        obs, msgs, reward, done, info = env.step(*random_actions(env, rng))
        assert bool(done.all()) == (t == steps - 1)
        assert list(info["episode"]) == [0, 1, 2]
    # Done: the returned observations are already those of episodes 3, 4, 5.
    assert list(env.episodes) == [3, 4, 5]
    for e in range(3):
        assert np.array_equal(one.reset(first_episode=3 + e)[0][0], obs[e])
    assert isac_twin.episode_world_seed(3, 4) != isac_twin.episode_world_seed(3, 5)
    # Without auto-reset the episode stays done.
    still = small(num_envs=1, autoreset=False)
    still.reset()
    for _ in range(steps):
        _, _, _, done, _ = still.step(np.zeros((1, 5), int), np.zeros((1, 5), int))
    assert done[0] and list(still.episodes) == [0]


def test_the_same_seed_gives_the_same_run_and_another_seed_another():
    def run(seed):
        env = isac_twin.VectorEnv(config=PAPER, num_envs=4, seed=seed, overrides={"episode.max_steps": 5})
        rng = np.random.default_rng(0)
        env.reset()
        rewards = [env.step(*random_actions(env, rng), copy=True)[2] for _ in range(7)]
        return np.stack(rewards)

    assert np.array_equal(run(11), run(11))
    assert not np.array_equal(run(11), run(12))


def test_threads_step_bit_for_bit_like_one_thread():
    def run(threads):
        env = isac_twin.VectorEnv(config=PAPER, num_envs=7, seed=9, num_threads=threads,
                                  overrides={"episode.max_steps": 4})
        rng = np.random.default_rng(4)
        env.reset()
        out = []
        for _ in range(9):  # across two auto-resets
            obs, msgs, reward, done, info = env.step(*random_actions(env, rng), copy=True)
            out.append((obs, msgs, reward, done, info["episode_coverage"], info["episode"]))
        return out

    one = run(1)
    for threads in (2, 3, 8):
        many = run(threads)
        for a, b in zip(one, many):
            for x, y in zip(a, b):
                assert np.array_equal(x, y)
    env = isac_twin.VectorEnv(config=PAPER, num_envs=2, num_threads=3)
    assert env.num_threads == 3
    with pytest.raises(ValueError, match=r"num_envs = 1048577 with num_threads = 2: expected at most 1048576"):
        isac_twin.VectorEnv(config=PAPER, num_envs=2**20 + 1, num_threads=2)


def test_two_python_threads_step_two_environments_at_once():
    """Two Python threads stepping two environments at once (step runs without the GIL, so their
    steps overlap) give each environment the results it has alone: no shared state between
    VectorEnvs, no deadlock."""
    import threading

    envs = [isac_twin.VectorEnv(config=PAPER, num_envs=8, seed=s) for s in (1, 2)]
    results = {}

    def work(i):
        rng = np.random.default_rng(i)
        envs[i].reset()
        results[i] = [envs[i].step(*random_actions(envs[i], rng), copy=True)[2] for _ in range(20)]

    threads = [threading.Thread(target=work, args=(i,)) for i in (0, 1)]
    for t in threads:
        t.start()
    for t in threads:
        t.join(timeout=120)
    for i, seed in ((0, 1), (1, 2)):
        alone = isac_twin.VectorEnv(config=PAPER, num_envs=8, seed=seed)
        rng = np.random.default_rng(i)
        alone.reset()
        expected = [alone.step(*random_actions(alone, rng), copy=True)[2] for _ in range(20)]
        assert all(np.array_equal(a, b) for a, b in zip(results[i], expected))


def test_a_second_thread_stepping_the_same_environment_is_refused_not_crashed():
    import threading

    env = isac_twin.VectorEnv(config=PAPER, num_envs=256, seed=1)
    e, m = env.num_envs, env.num_uavs
    zeros = np.zeros((e, m), np.int32)
    errors, stop = [], threading.Event()

    def hammer():
        while not stop.is_set():
            try:
                env.step(zeros, zeros)
            except RuntimeError as error:
                errors.append(str(error))

    threads = [threading.Thread(target=hammer) for _ in range(2)]
    for t in threads:
        t.start()
    for _ in range(200):
        if errors:
            break
        try:
            env.step(zeros, zeros)
        except RuntimeError as error:
            errors.append(str(error))
    stop.set()
    for t in threads:
        t.join(timeout=120)
    assert errors and "another thread is stepping" in errors[0]
    env.step(zeros, zeros)  # still usable

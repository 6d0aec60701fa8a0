"""The scripted baselines acting on a VectorEnv, and evaluate() as `isac eval` computes it.

A controller (Scripted here, isac_twin.policy.Policy for checkpoints) has
act(obs, msgs, env) -> (move, power, message): obs and msgs as VectorEnv returns them, env the
VectorEnv they came from (its episode indices, seed and scenario). Each environment's
controllers are reset when its episode index changes, with the agent seeds of `isac eval`
(agent_seed(seed, episode, uav)), so a controller on a VectorEnv plays the episodes
`isac eval` plays.
"""

import json
import weakref

import numpy as np

from . import _core


def scripted_policy_names():
    """The scripted swarms' names (the C++ registry): random, greedy, lawnmower, lanes, cluster_hunter."""
    return list(_core.scripted_policy_names())


class Scripted:
    """A scripted swarm (one of scripted_policy_names()) for every UAV of a VectorEnv."""

    def __init__(self, name):
        if name not in _core.scripted_policy_names():
            raise ValueError(f"scripted policy {name!r}: expected one of {', '.join(_core.scripted_policy_names())}")
        self.name = name
        self._swarm = None
        self._env_ref = None

    def reset(self):
        """Every environment starts afresh at the next act() (also done on episode changes)."""
        if self._swarm is not None:
            self._swarm.forget()

    def act(self, obs, msgs, env):
        """(move, power, message) for every UAV: (E, M) int32, (E, M) int32, (E, M, s) float32 zeros."""
        del msgs  # the baselines decide from their own observation only
        if self._env_ref is None or self._env_ref() is not env:
            self._swarm = _core.ScriptedSwarm(self.name, env)
            self._env_ref = weakref.ref(env)
        move, power = self._swarm.act(obs, env)
        message = np.zeros((env.num_envs, env.num_uavs, env.message_size), dtype=np.float32)
        return move, power, message

    def summary_fields(self):
        """Keys `isac eval --json` adds for this policy (none for a baseline)."""
        return self.name, {}


def scripted(name):
    """The scripted swarm `name` (one of scripted_policy_names()) as a controller."""
    return Scripted(name)


def evaluate(policy, config=None, episodes=5, seed=1, overrides=None):
    """Plays `episodes` episodes of `policy` (a controller, or a baseline's name) and returns the
    summary dict of `isac eval --json` for the same config, episodes and seed: the same keys and,
    for the baselines and the shipped checkpoints, the same values to the bit. Like `isac eval`,
    it runs min(16, episodes) environments at a time, episode e with world seed
    episode_world_seed(seed, e)."""
    if isinstance(policy, str):
        policy = scripted(policy)
    if not isinstance(episodes, int) or episodes < 1:
        raise ValueError(f"episodes = {episodes!r}: expected an integer >= 1")
    width = min(16, episodes)
    env = _core.VectorEnv(config=config, num_envs=width, seed=seed, overrides=overrides)
    recorder = _core.EpisodeRecorder(episodes, env.discount)
    if hasattr(policy, "reset"):
        policy.reset()
    obs, msgs = env.reset()
    while not recorder.complete:
        move, power, message = policy.act(obs, msgs, env)
        obs, msgs, _, _, _ = env.step(move, power, message)
        recorder.record(env)
    name, extra = policy.summary_fields()
    summary = json.loads(recorder.summary(name))
    summary.update(extra)
    return summary

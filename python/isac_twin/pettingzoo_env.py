"""parallel_env(): one environment of the world model with PettingZoo's Parallel API.

    env = isac_twin.parallel_env(config="config/paper.json", seed=0)
    observations, infos = env.reset(seed=0)
    while env.agents:
        actions = {agent: env.action_space(agent).sample() for agent in env.agents}
        observations, rewards, terminations, truncations, infos = env.step(actions)

Agents are "uav_0" ... "uav_{M-1}". An observation is {"observation": (obs_size,) float32,
"messages": (slots, s + 2) float32}; an action is {"move": Discrete(8), "power": Discrete(P),
"message": Box(-1, 1, (s,))}. Every agent gets the team reward of the configured mode. Episodes
end by the time limit (episode.max_steps): every agent is truncated, none terminated, and
`agents` empties. reset(seed=s) starts episode 0 of run seed s (world seed
episode_world_seed(s, 0), as `isac eval --seed s`); reset() without a seed starts the run's next
episode. The base class is pettingzoo.ParallelEnv where PettingZoo imports, else the small class
below with the same attributes; the spaces come from isac_twin.spaces.
"""

import numpy as np

from . import _core
from .spaces import Box, Dict, Discrete

try:  # pragma: no cover - taken only where PettingZoo is installed
    from pettingzoo import ParallelEnv as _Base

    USING_PETTINGZOO = True
except ImportError:
    USING_PETTINGZOO = False

    class _Base:
        """PettingZoo's ParallelEnv attributes, for where PettingZoo is not installed."""

        metadata = {}
        possible_agents = []
        agents = []

        @property
        def num_agents(self):
            return len(self.agents)

        @property
        def max_num_agents(self):
            return len(self.possible_agents)

        @property
        def unwrapped(self):
            return self

        def __str__(self):
            return self.metadata.get("name", type(self).__name__)


class ParallelEnv(_Base):
    """The world model's UAV swarm as a PettingZoo parallel environment (one episode at a time)."""

    metadata = {"name": "isac_twin_v0", "render_modes": ["rgb_array"], "render_fps": 1, "is_parallelizable": True}

    def __init__(self, config=None, seed=0, overrides=None, render_mode=None):
        if render_mode not in (None, "rgb_array"):
            raise ValueError(f"render_mode {render_mode!r}: expected None or 'rgb_array'")
        self.render_mode = render_mode
        self._env = _core.VectorEnv(config=config, num_envs=1, seed=seed, overrides=overrides, autoreset=False)
        self._seed = int(seed)
        self._episode = -1
        m = self._env.num_uavs
        self.possible_agents = [f"uav_{i}" for i in range(m)]
        self.agents = []
        self.max_cycles = self._env.max_steps
        s, slots, a = self._env.message_size, self._env.num_message_slots, self._env.adapted_size
        self.observation_spaces = {
            agent: Dict(
                {
                    "observation": Box(-np.inf, np.inf, (self._env.obs_size,), np.float32),
                    "messages": Box(-np.inf, np.inf, (slots, a), np.float32),
                }
            )
            for agent in self.possible_agents
        }
        self.action_spaces = {
            agent: Dict(
                {
                    "move": Discrete(_core.kNumMoves),
                    "power": Discrete(self._env.num_powers),
                    "message": Box(-1.0, 1.0, (s,), np.float32),
                }
            )
            for agent in self.possible_agents
        }

    def observation_space(self, agent):
        """The same Dict space object on every call."""
        return self.observation_spaces[agent]

    def action_space(self, agent):
        """The same Dict space object on every call."""
        return self.action_spaces[agent]

    @property
    def vector_env(self):
        """The one-environment VectorEnv underneath."""
        return self._env

    def _observations(self, obs, msgs):
        return {
            agent: {"observation": obs[0, i].copy(), "messages": msgs[0, i].copy()}
            for i, agent in enumerate(self.possible_agents)
        }

    def reset(self, seed=None, options=None):
        """Starts an episode; returns (observations, infos), dicts keyed by agent."""
        del options
        if seed is not None:
            self._seed, self._episode = int(seed), 0
        else:
            self._episode += 1
        obs, msgs = self._env.reset(seed=self._seed, first_episode=self._episode)
        self.agents = self.possible_agents[:]
        infos = {agent: {"episode": self._episode} for agent in self.agents}
        return self._observations(obs, msgs), infos

    def step(self, actions):
        """Steps every agent; returns (observations, rewards, terminations, truncations, infos)."""
        if not self.agents:
            raise RuntimeError("step() after the episode ended: call reset()")
        m, s = self._env.num_uavs, self._env.message_size
        move = np.full((1, m), _core.kHoverMove, dtype=np.int32)
        power = np.full((1, m), _core.kSilentPower, dtype=np.int32)
        message = np.zeros((1, m, s), dtype=np.float32)
        for agent, action in actions.items():
            if agent not in self.agents:
                raise ValueError(f"step: {agent!r} is not a live agent (agents: {', '.join(self.agents)})")
            i = self.possible_agents.index(agent)
            move[0, i], power[0, i] = int(action["move"]), int(action["power"])
            if "message" in action:
                msg = np.asarray(action["message"], dtype=np.float32)
                if msg.shape != (s,):
                    raise ValueError(f"step: {agent} message has shape {msg.shape}: expected ({s},)")
                message[0, i] = msg
        obs, msgs, reward, done, info = self._env.step(move, power, message)
        team = float(reward[0])
        ended = bool(done[0])
        step_info = {key: value[0].item() for key, value in info.items()}
        observations = self._observations(obs, msgs)
        rewards = {agent: team for agent in self.agents}
        terminations = {agent: False for agent in self.agents}
        truncations = {agent: ended for agent in self.agents}
        infos = {agent: dict(step_info) for agent in self.agents}
        if ended:
            self.agents = []
        return observations, rewards, terminations, truncations, infos

    def state(self):
        """The global state: UAV positions, target positions (area-normalised) and coverage."""
        p = self._env.positions()
        w, h = self._env.area_m
        scale = np.array([w, h, max(w, h)], dtype=np.float64)
        parts = [(p["uavs"][0] / scale).ravel(), (p["targets"][0] / scale).ravel(), p["covered"][0].astype(np.float64)]
        return np.concatenate(parts).astype(np.float32)

    def render(self):
        """An RGB array (H, W, 3) of the map with render_mode="rgb_array", else None: base
        stations black, targets red (green once covered), UAVs blue."""
        if self.render_mode != "rgb_array":
            return None
        size = 256
        image = np.full((size, size, 3), 255, dtype=np.uint8)
        p = self._env.positions()
        w, h = self._env.area_m

        def dot(x, y, colour, r):
            cx = int(np.clip(x / w * (size - 1), 0, size - 1))
            cy = int(np.clip((1 - y / h) * (size - 1), 0, size - 1))
            image[max(cy - r, 0) : cy + r + 1, max(cx - r, 0) : cx + r + 1] = colour

        for x, y, _ in p["base_stations"]:
            dot(x, y, (0, 0, 0), 4)
        for (x, y, _), covered in zip(p["targets"][0], p["covered"][0]):
            dot(x, y, (0, 160, 0) if covered else (200, 0, 0), 1)
        for x, y, _ in p["uavs"][0]:
            dot(x, y, (0, 0, 220), 3)
        return image

    def close(self):
        """Nothing to release beyond the environment's memory."""


def parallel_env(config=None, seed=0, overrides=None, render_mode=None):
    """One environment of `config` (a path or a dict, with dotted-key overrides) as a PettingZoo
    ParallelEnv."""
    return ParallelEnv(config=config, seed=seed, overrides=overrides, render_mode=render_mode)

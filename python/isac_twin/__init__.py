"""isac_twin: the UAV-swarm ISAC world model, its baselines and its twin, from Python.

    import isac_twin
    env = isac_twin.VectorEnv(config="config/paper.json", num_envs=64, seed=0, overrides={"uav.count": 8})
    obs, msgs = env.reset()
    obs, msgs, reward, done, info = env.step(move, power, message)

VectorEnv, scripted() and evaluate() come from the Torch-free extension isac_twin._core.
isac_twin.Policy (isac_twin.policy.Policy) runs a shipped checkpoint on the C++ network: its
extension links LibTorch and is imported only when first used. See docs/python.md.
"""

from ._core import ConfigError, VectorEnv, agent_seed, episode_world_seed
from .controllers import Scripted, evaluate, scripted, scripted_policy_names
from .pettingzoo_env import ParallelEnv, parallel_env

__all__ = [
    "ConfigError",
    "VectorEnv",
    "agent_seed",
    "episode_world_seed",
    "Scripted",
    "scripted",
    "scripted_policy_names",
    "evaluate",
    "ParallelEnv",
    "parallel_env",
    "Policy",
    "client",
    "policy",
]


def __getattr__(name):
    # Loaded on first use only: isac_twin.Policy imports the LibTorch extension, and the
    # client is plain urllib.
    if name == "Policy":
        from .policy import Policy

        return Policy
    if name in ("policy", "client"):
        import importlib

        return importlib.import_module("." + name, __name__)
    raise AttributeError(f"module 'isac_twin' has no attribute {name!r}")

"""The shipped learned policies on the C++ network (agents/policy, LibTorch).

    policy = isac_twin.policy.Policy("models/paper.pt")      # also isac_twin.Policy
    move, power, message = policy.act(obs, msgs, env)

Importing this module loads the _policy extension and with it LibTorch; `import isac_twin` and
VectorEnv never do. No Python Torch is needed. The policy keeps an LSTM state and a sampling
generator per environment and UAV, reset (agent_seed(seed, episode, uav)) whenever the
environment's episode index changes, as `isac eval` resets them.
"""

import os
import weakref

from . import _policy

_COMM = ("channel", "none", "perfect")
_POWER = ("learned", "max")
_ACTIONS = ("sampled", "argmax")


class Policy:
    """A checkpoint written by `isac train`, acting for every UAV of a VectorEnv."""

    def __init__(self, checkpoint, comm="channel", power="learned", actions="sampled"):
        for value, allowed, what in ((comm, _COMM, "comm"), (power, _POWER, "power"), (actions, _ACTIONS, "actions")):
            if value not in allowed:
                raise ValueError(f"{what} {value!r}: expected {', '.join(allowed[:-1])} or {allowed[-1]}")
        self.checkpoint = os.fspath(checkpoint)
        if not os.path.isfile(self.checkpoint):
            raise FileNotFoundError(f"{self.checkpoint}: no such checkpoint file")
        self.comm, self.power, self.actions = comm, power, actions
        self._network = _policy.Network(self.checkpoint)
        self._actor = None
        self._env_ref = None

    @property
    def num_parameters(self):
        """Scalar parameters of the network."""
        return self._network.num_parameters

    def reset(self):
        """Every environment starts afresh (zero LSTM state) at the next act()."""
        if self._actor is not None:
            self._actor.forget()

    def act(self, obs, msgs, env):
        """(move, power, message) for every UAV: (E, M) int32, (E, M) int32, (E, M, s) float32."""
        if self._env_ref is None or self._env_ref() is not env:
            self._actor = _policy.Actor(
                self._network, env.config_document, env.num_envs, self.comm, self.power, self.actions
            )
            self._env_ref = weakref.ref(env)
        return self._actor.act(obs, msgs, env.episodes, env.seed)

    def summary_fields(self):
        """The name and the keys `isac eval --json` gives a checkpoint's summary."""
        return "marl", {"checkpoint": self.checkpoint, "comm": self.comm, "power": self.power, "actions": self.actions}

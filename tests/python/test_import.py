"""`import isac_twin` and VectorEnv never load LibTorch; isac_twin.policy does (the same check on
both sides, so it can fail). Each case runs in a fresh interpreter and reads /proc/self/maps."""

import subprocess
import sys

from conftest import PAPER, PAPER_PT

CHECK = """
import sys
{code}
maps = open('/proc/self/maps').read()
print('TORCH' if ('libtorch' in maps or 'libc10' in maps) else 'NO-TORCH')
"""


def loaded(code):
    out = subprocess.run([sys.executable, "-c", CHECK.format(code=code)], capture_output=True, text=True, check=True)
    return out.stdout.strip().splitlines()[-1]


def test_import_and_vector_env_load_no_libtorch():
    code = f"""
import numpy as np
import isac_twin
env = isac_twin.VectorEnv(config={PAPER!r}, num_envs=2, seed=0)
obs, msgs = env.reset()
env.step(np.zeros((2, env.num_uavs), int), np.zeros((2, env.num_uavs), int))
lawn = isac_twin.scripted('lawnmower')
lawn.act(obs, msgs, env)
isac_twin.parallel_env(config={PAPER!r}).reset(seed=1)
import isac_twin.client
"""
    assert loaded(code) == "NO-TORCH"


def test_policy_extension_loads_libtorch_when_used():
    assert loaded(f"import isac_twin\np = isac_twin.Policy({PAPER_PT!r})") == "TORCH"


def test_package_is_importable_with_its_public_names():
    import isac_twin

    for name in ("VectorEnv", "parallel_env", "scripted", "evaluate", "episode_world_seed", "client", "Policy"):
        assert hasattr(isac_twin, name), name
    assert isac_twin.scripted_policy_names() == ["random", "greedy", "lawnmower", "lanes", "cluster_hunter"]

#!/usr/bin/python3
"""Python VectorEnv against `isac bench sim`, in the same run (docs/python.md).

At 64 environments, M = 5, q = 100 (config/paper.json), one thread, it times
VectorEnv.step with random actions drawn by NumPy each step (moves and power indices as int32,
messages uniform in [-1, 1) drawn in place into one float32 buffer) and `isac bench sim --envs 64 --uavs 5 --targets 100` (random actions drawn
in C++), alternating the two `--rounds` times, and prints both medians and their ratio; the
target is a ratio of at least 0.8. `--threads N` adds VectorEnv at N threads and its speed-up
over one thread (target: 2 threads at least 1.8 x). `--json` prints one object. Run from the
checkout with PYTHONPATH=build/python.
"""

import argparse
import json
import os
import statistics
import subprocess
import sys
import time

import numpy as np

import isac_twin


def python_rate(config, envs, uavs, targets, steps, threads, seed=1):
    env = isac_twin.VectorEnv(config=config, num_envs=envs, seed=seed, num_threads=threads,
                              overrides={"uav.count": uavs, "targets.count": targets})
    rng = np.random.default_rng(seed)
    e, m, s, p = env.num_envs, env.num_uavs, env.message_size, env.num_powers
    message = np.empty((e, m, s), dtype=np.float32)
    env.reset()
    start = time.perf_counter()
    for _ in range(steps):
        move = rng.integers(0, 8, (e, m), dtype=np.int32)
        power = rng.integers(0, p, (e, m), dtype=np.int32)
        rng.random(out=message, dtype=np.float32)  # uniform in [-1, 1), drawn in place
        np.multiply(message, 2, out=message)
        np.subtract(message, 1, out=message)
        env.step(move, power, message)
    seconds = time.perf_counter() - start
    return envs * steps / seconds


def isac_rate(isac, config, envs, uavs, targets, steps):
    out = subprocess.run([isac, "bench", "sim", "--config", config, "--envs", str(envs), "--uavs", str(uavs),
                          "--targets", str(targets), "--steps", str(steps), "--json"],
                         capture_output=True, text=True, check=True)
    return json.loads(out.stdout)["env_steps_per_s"]


def main():
    here = os.path.dirname(os.path.abspath(__file__))
    root = os.path.dirname(here)
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--config", default=os.path.join(root, "config", "paper.json"))
    parser.add_argument("--isac", default=os.path.join(root, "build", "tools", "isac", "isac"))
    parser.add_argument("--envs", type=int, default=64)
    parser.add_argument("--uavs", type=int, default=5)
    parser.add_argument("--targets", type=int, default=100)
    parser.add_argument("--steps", type=int, default=400)
    parser.add_argument("--rounds", type=int, default=5)
    parser.add_argument("--threads", type=int, default=0, help="also time VectorEnv at this many threads")
    parser.add_argument("--json", action="store_true")
    args = parser.parse_args()
    py, cc, mt = [], [], []
    for _ in range(args.rounds):
        cc.append(isac_rate(args.isac, args.config, args.envs, args.uavs, args.targets, args.steps))
        py.append(python_rate(args.config, args.envs, args.uavs, args.targets, args.steps, 1))
        if args.threads > 1:
            mt.append(python_rate(args.config, args.envs, args.uavs, args.targets, args.steps, args.threads))
    out = {
        "envs": args.envs, "uavs": args.uavs, "targets": args.targets, "steps": args.steps, "rounds": args.rounds,
        "isac_bench_sim_env_steps_per_s": statistics.median(cc),
        "python_env_steps_per_s": statistics.median(py),
        "ratio": statistics.median(py) / statistics.median(cc),
        "isac_runs": cc, "python_runs": py, "cpus": os.cpu_count(),
    }
    if mt:
        out.update({"threads": args.threads, "python_threads_env_steps_per_s": statistics.median(mt),
                    "thread_speedup": statistics.median(mt) / statistics.median(py), "python_threads_runs": mt})
    if args.json:
        print(json.dumps(out))
        return 0
    print(f"M={args.uavs} q={args.targets}, {args.envs} envs x {args.steps} steps, median of {args.rounds} rounds")
    print(f"  isac bench sim (C++, 1 thread):      {out['isac_bench_sim_env_steps_per_s']:12.0f} env-steps/s")
    print(f"  VectorEnv.step (Python, 1 thread):   {out['python_env_steps_per_s']:12.0f} env-steps/s")
    print(f"  ratio Python / C++:                  {out['ratio']:12.3f}  (target >= 0.8)")
    if mt:
        print(f"  VectorEnv.step ({args.threads} threads):          {out['python_threads_env_steps_per_s']:12.0f} "
              f"env-steps/s, {out['thread_speedup']:.2f} x one thread (target >= 1.8 at 2)")
    return 0


if __name__ == "__main__":
    sys.exit(main())

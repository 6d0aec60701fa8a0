#!/usr/bin/python3
"""Python VectorEnv against `isac bench sim`, in the same run (docs/python.md).

At 64 environments, M = 5, q = 100 (config/paper.json), one thread, it times
VectorEnv.step with random actions drawn by NumPy each step (moves and power indices as int32,
messages uniform in [-1, 1) drawn in place into one float32 buffer) and `isac bench sim --envs 64 --uavs 5 --targets 100` (random actions drawn
in C++), alternating the two `--rounds` times, and prints both medians, their ratio and the median of
each round's ratio (the two runs of a round see about the same load on a shared machine); the
target is a ratio of at least 0.8. It also gives both per CPU second of the stepping thread
(`isac bench sim`'s `cpu_seconds`, Python's time.thread_time()), which a loaded machine does not
skew: wall-clock rates there depend on each process's share of the cores. `--threads N` adds VectorEnv at N threads and its speed-up
over one thread (target: 2 threads at least 1.8 x), with the actions drawn each step and, to
time the stepping alone, drawn before the timed loop, and what the cores themselves give in the
same rounds: two `isac bench sim` processes of half the environments at once over one alone (on
a virtual machine whose neighbours load the host this ceiling moves between runs). `--json` prints one object. Run from the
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


def python_rate(config, envs, uavs, targets, steps, threads, seed=1, predrawn=False):
    """VectorEnv.step rate with random actions: drawn each step by NumPy, or (`predrawn`) drawn
    before the timed loop as 16 sets used in turn, which times the stepping alone."""
    env = isac_twin.VectorEnv(config=config, num_envs=envs, seed=seed, num_threads=threads,
                              overrides={"uav.count": uavs, "targets.count": targets})
    rng = np.random.default_rng(seed)
    e, m, s, p = env.num_envs, env.num_uavs, env.message_size, env.num_powers
    message = np.empty((e, m, s), dtype=np.float32)
    sets = [(rng.integers(0, 8, (e, m), dtype=np.int32), rng.integers(0, p, (e, m), dtype=np.int32),
             rng.random((e, m, s), dtype=np.float32) * 2 - 1) for _ in range(16)] if predrawn else []
    env.reset()
    cpu_start = time.thread_time() if threads == 1 else time.process_time()
    start = time.perf_counter()
    for i in range(steps):
        if predrawn:
            env.step(*sets[i % 16])
            continue
        move = rng.integers(0, 8, (e, m), dtype=np.int32)
        power = rng.integers(0, p, (e, m), dtype=np.int32)
        rng.random(out=message, dtype=np.float32)  # uniform in [-1, 1), drawn in place
        np.multiply(message, 2, out=message)
        np.subtract(message, 1, out=message)
        env.step(move, power, message)
    seconds = time.perf_counter() - start
    # One thread: the calling thread's CPU; more: the whole process's (every stepping thread).
    cpu_seconds = (time.thread_time() if threads == 1 else time.process_time()) - cpu_start
    return envs * steps / seconds, envs * steps / cpu_seconds


def isac_rate(isac, config, envs, uavs, targets, steps):
    out = subprocess.run([isac, "bench", "sim", "--config", config, "--envs", str(envs), "--uavs", str(uavs),
                          "--targets", str(targets), "--steps", str(steps), "--json"],
                         capture_output=True, text=True, check=True)
    result = json.loads(out.stdout)
    return result["env_steps_per_s"], result["env_steps_per_cpu_s"]


def isac_pair_rate(isac, config, envs, uavs, targets, steps):
    """Two `isac bench sim` processes of `envs` environments each, started together: the sum of
    their rates. Against one such process alone it is what the two cores give two independent
    streams of the same work, the ceiling for any thread pool on this machine at this moment."""
    argv = [isac, "bench", "sim", "--config", config, "--envs", str(envs), "--uavs", str(uavs), "--targets",
            str(targets), "--steps", str(steps), "--json"]
    procs = [subprocess.Popen(argv, stdout=subprocess.PIPE, text=True) for _ in range(2)]
    rates = [json.loads(p.communicate()[0])["env_steps_per_s"] for p in procs]
    return sum(rates)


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
    py, cc, mt, py_cpu, cc_cpu, one_alone, mt_alone, half, pair = [], [], [], [], [], [], [], [], []
    for _ in range(args.rounds):
        wall, cpu = isac_rate(args.isac, args.config, args.envs, args.uavs, args.targets, args.steps)
        cc.append(wall)
        cc_cpu.append(cpu)
        wall, cpu = python_rate(args.config, args.envs, args.uavs, args.targets, args.steps, 1)
        py.append(wall)
        py_cpu.append(cpu)
        if args.threads > 1:
            mt.append(python_rate(args.config, args.envs, args.uavs, args.targets, args.steps, args.threads))
            one_alone.append(python_rate(args.config, args.envs, args.uavs, args.targets, args.steps, 1, predrawn=True)[0])
            mt_alone.append(python_rate(args.config, args.envs, args.uavs, args.targets, args.steps, args.threads,
                                        predrawn=True)[0])
            # The cores' own scaling now: one process of half the environments, then two at once.
            half.append(isac_rate(args.isac, args.config, args.envs // 2, args.uavs, args.targets, 2 * args.steps)[0])
            pair.append(isac_pair_rate(args.isac, args.config, args.envs // 2, args.uavs, args.targets, 2 * args.steps))
    out = {
        "envs": args.envs, "uavs": args.uavs, "targets": args.targets, "steps": args.steps, "rounds": args.rounds,
        "isac_bench_sim_env_steps_per_s": statistics.median(cc),
        "python_env_steps_per_s": statistics.median(py),
        "ratio": statistics.median(py) / statistics.median(cc),
        # Each round's Python rate over the C++ rate measured just before it (the same load).
        "ratio_of_rounds_median": statistics.median(p / c for p, c in zip(py, cc)),
        # The same per CPU second of the stepping thread (steadier on a loaded machine).
        "isac_bench_sim_env_steps_per_cpu_s": statistics.median(cc_cpu),
        "python_env_steps_per_cpu_s": statistics.median(py_cpu),
        "cpu_ratio": statistics.median(py_cpu) / statistics.median(cc_cpu),
        "isac_runs": cc, "python_runs": py, "isac_cpu_runs": cc_cpu, "python_cpu_runs": py_cpu,
        "cpus": os.cpu_count(), "load_average": os.getloadavg(),
    }
    if mt:
        wall = [w for w, _ in mt]
        # CPU of all threads per env-step against one thread's: what the threads add in
        # handing work over (with free cores the speed-up is about threads / this).
        overhead = statistics.median(py_cpu) / statistics.median([c for _, c in mt])
        out.update({"threads": args.threads, "python_threads_env_steps_per_s": statistics.median(wall),
                    "thread_speedup": statistics.median(wall) / statistics.median(py), "python_threads_runs": wall,
                    "threads_cpu_per_env_step_over_one_thread": overhead,
                    # The same with the actions drawn before the timed loop: the stepping alone,
                    # without NumPy's drawing (serial, in the calling thread) in the loop.
                    "step_alone_env_steps_per_s": statistics.median(one_alone),
                    "step_alone_threads_env_steps_per_s": statistics.median(mt_alone),
                    "step_alone_thread_speedup": statistics.median(mt_alone) / statistics.median(one_alone),
                    # Two `isac bench sim` processes of envs / 2 each at once over one alone: the
                    # machine's own 2-core scaling in this run (the ceiling of the speed-up above).
                    "two_processes_speedup": statistics.median(p / h for p, h in zip(pair, half)),
                    "two_processes_runs": [p / h for p, h in zip(pair, half)]})
    if args.json:
        print(json.dumps(out))
        return 0
    print(f"M={args.uavs} q={args.targets}, {args.envs} envs x {args.steps} steps, median of {args.rounds} rounds")
    print(f"  isac bench sim (C++, 1 thread):      {out['isac_bench_sim_env_steps_per_s']:12.0f} env-steps/s")
    print(f"  VectorEnv.step (Python, 1 thread):   {out['python_env_steps_per_s']:12.0f} env-steps/s")
    print(f"  ratio Python / C++:                  {out['ratio']:12.3f}  (target >= 0.8; "
          f"median of the rounds' ratios {out['ratio_of_rounds_median']:.3f})")
    print(f"  per CPU second of the stepping thread: C++ {out['isac_bench_sim_env_steps_per_cpu_s']:.0f}, "
          f"Python {out['python_env_steps_per_cpu_s']:.0f}, ratio {out['cpu_ratio']:.3f}")
    if mt:
        print(f"  VectorEnv.step ({args.threads} threads):          {out['python_threads_env_steps_per_s']:12.0f} "
              f"env-steps/s, {out['thread_speedup']:.2f} x one thread (target >= 1.8 at 2); CPU per env-step "
              f"{out['threads_cpu_per_env_step_over_one_thread']:.2f} x one thread's")
        print(f"  the stepping alone (actions drawn before): 1 thread {out['step_alone_env_steps_per_s']:.0f}, "
              f"{args.threads} threads {out['step_alone_threads_env_steps_per_s']:.0f} env-steps/s, "
              f"{out['step_alone_thread_speedup']:.2f} x")
        print(f"  the cores themselves: two isac bench sim processes of {args.envs // 2} envs at once give "
              f"{out['two_processes_speedup']:.2f} x one alone (the ceiling of the speed-ups above)")
    return 0


if __name__ == "__main__":
    sys.exit(main())

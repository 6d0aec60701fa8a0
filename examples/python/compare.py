#!/usr/bin/python3
"""Plays the shipped policy (models/paper.pt, on the C++ network) and the lawnmower side by side
on the same episodes (the same world seeds) and prints the comparison table; the values equal
`isac eval --json` for each policy.

    PYTHONPATH=build/python /usr/bin/python3 examples/python/compare.py --episodes 20 --seed 1
"""

import argparse
import os
import sys

import numpy as np

import isac_twin

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))


def side_by_side(controllers, config, episodes, seed, overrides):
    """Steps one VectorEnv per controller in lockstep; returns per-episode coverage rows."""
    width = min(16, episodes)
    envs = [isac_twin.VectorEnv(config=config, num_envs=width, seed=seed, overrides=overrides) for _ in controllers]
    states = [env.reset() for env in envs]
    coverage = np.zeros((len(controllers), episodes))
    finished = 0
    while finished < episodes:
        for i, (controller, env) in enumerate(zip(controllers, envs)):
            obs, msgs = states[i]
            move, power, message = controller.act(obs, msgs, env)
            obs, msgs, _, done, info = env.step(move, power, message)
            states[i] = (obs, msgs)
            for e in np.flatnonzero(done):
                if info["episode"][e] < episodes:
                    coverage[i, info["episode"][e]] = info["episode_coverage"][e]
        if done.all():
            finished += width
    return coverage


def main():
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--config", default=os.path.join(ROOT, "config", "paper.json"))
    p.add_argument("--checkpoint", default=os.path.join(ROOT, "models", "paper.pt"))
    p.add_argument("--episodes", type=int, default=20)
    p.add_argument("--seed", type=int, default=1)
    p.add_argument("--smoke", action="store_true", help="two short episodes (the CI test)")
    args = p.parse_args()
    overrides = {}
    if args.smoke:
        args.episodes, overrides = 2, {"episode.max_steps": 10}
    learned = isac_twin.Policy(args.checkpoint)
    lawnmower = isac_twin.scripted("lawnmower")
    coverage = side_by_side([learned, lawnmower], args.config, args.episodes, args.seed, overrides)
    print(f"{'episode':>7}  {'paper.pt':>9}  {'lawnmower':>9}")
    for e in range(args.episodes):
        print(f"{e:7d}  {100 * coverage[0, e]:8.1f}%  {100 * coverage[1, e]:8.1f}%")
    rows = [("paper.pt (MARL)", learned), ("lawnmower", lawnmower), ("greedy", isac_twin.scripted("greedy")),
            ("random", isac_twin.scripted("random"))]
    print()
    print(f"{args.episodes} episodes, seed {args.seed}")
    print(f"{'policy':<16} {'coverage %':>14} {'instant %':>14} {'disc. reward':>18} {'efficiency %':>14}")
    for name, controller in rows:
        s = isac_twin.evaluate(controller, config=args.config, episodes=args.episodes, seed=args.seed,
                               overrides=overrides)
        print(f"{name:<16} {100 * s['coverage_mean']:7.1f} ± {100 * s['coverage_std']:4.1f} "
              f"{100 * s['instant_coverage_mean']:7.1f} ± {100 * s['instant_coverage_std']:4.1f} "
              f"{s['discounted_reward_mean']:10.2f} ± {s['discounted_reward_std']:5.2f} "
              f"{100 * s['efficiency_mean']:7.1f} ± {100 * s['efficiency_std']:4.1f}")
        if controller is learned:
            assert np.array_equal([r["coverage"] for r in s["per_episode"]], coverage[0]), "side by side != evaluate"
        if controller is lawnmower:
            assert np.array_equal([r["coverage"] for r in s["per_episode"]], coverage[1]), "side by side != evaluate"
    return 0


if __name__ == "__main__":
    sys.exit(main())

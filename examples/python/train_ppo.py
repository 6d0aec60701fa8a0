#!/usr/bin/python3
"""Independent PPO on isac_twin.VectorEnv, in PyTorch (Debian's python3-torch).

Every UAV runs the same small actor-critic (parameter sharing), deciding its move and power from
its own observation, its index (one-hot) and the episode's clock (step / max_steps: what is left
to gain shrinks as the episode goes on, so the critic needs it); the critic sees the same input.
Rewards are the team reward of the scenario's reward mode (default here: new_targets, the
coverage gain, given with --reward). Every update collects one episode of --envs environments,
forms GAE advantages and runs clipped-PPO epochs over minibatches. After each update the curve
gets the episodes' mean coverage; the random walk (isac_twin.evaluate("random")) is the line to
beat. Writes CSV and, with gnuplot, an SVG plot into --out.

    PYTHONPATH=build/python /usr/bin/python3 examples/python/train_ppo.py --minutes 10
    PYTHONPATH=build/python /usr/bin/python3 examples/python/train_ppo.py --smoke
"""

import argparse
import csv
import os
import shutil
import subprocess
import sys
import time

import numpy as np
import torch
from torch import nn

import isac_twin

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))


class ActorCritic(nn.Module):
    """Shared by every UAV: move logits (8), power logits (P) and a value."""

    def __init__(self, inputs, powers, hidden=128):
        super().__init__()
        self.body = nn.Sequential(nn.Linear(inputs, hidden), nn.Tanh(), nn.Linear(hidden, hidden), nn.Tanh())
        self.move = nn.Linear(hidden, 8)
        self.power = nn.Linear(hidden, powers)
        self.value = nn.Sequential(nn.Linear(inputs, hidden), nn.Tanh(), nn.Linear(hidden, 1))

    def forward(self, x):
        h = self.body(x)
        return self.move(h), self.power(h), self.value(x).squeeze(-1)


def features(obs, num_uavs, clock):
    """Observation, the UAV's one-hot index and the clock, as a float tensor (E, M, obs + M + 1)."""
    e = obs.shape[0]
    ids = np.broadcast_to(np.eye(num_uavs, dtype=np.float32), (e, num_uavs, num_uavs))
    time = np.full((e, num_uavs, 1), clock, dtype=np.float32)
    return torch.from_numpy(np.concatenate([obs, ids, time], axis=-1))


def collect(env, net, obs):
    """One episode of every environment; returns the rollout tensors and the mean coverage."""
    m, steps = env.num_uavs, env.max_steps
    xs, moves, powers, logps, values, rewards = [], [], [], [], [], []
    coverage = None
    with torch.no_grad():
        for t in range(steps):
            x = features(obs, m, t / steps)
            move_logits, power_logits, value = net(x)
            move_d = torch.distributions.Categorical(logits=move_logits)
            power_d = torch.distributions.Categorical(logits=power_logits)
            move, power = move_d.sample(), power_d.sample()
            logps.append(move_d.log_prob(move) + power_d.log_prob(power))
            obs, _, reward, done, info = env.step(move.numpy().astype(np.int32), power.numpy().astype(np.int32))
            xs.append(x)
            moves.append(move)
            powers.append(power)
            values.append(value)
            rewards.append(torch.from_numpy(np.repeat(reward[:, None], m, axis=1).astype(np.float32)))
            if done.all():
                coverage = float(info["episode_coverage"].mean())
            obs = obs.copy()
    return obs, [torch.stack(t) for t in (xs, moves, powers, logps, values, rewards)], coverage


def advantages(values, rewards, gamma, lam):
    """GAE over one whole episode (the last step ends it: no bootstrap)."""
    steps = rewards.shape[0]
    adv = torch.zeros_like(rewards)
    last = torch.zeros_like(rewards[0])
    for t in reversed(range(steps)):
        next_value = values[t + 1] if t + 1 < steps else torch.zeros_like(values[t])
        delta = rewards[t] + gamma * next_value - values[t]
        last = delta + gamma * lam * last
        adv[t] = last
    return adv, adv + values


def update(net, optimizer, rollout, args):
    xs, moves, powers, old_logp, values, rewards = rollout
    scale = rewards.abs().mean().clamp(min=1e-6)
    adv, returns = advantages(values, rewards / scale, args.gamma, args.lam)
    flat = [t.reshape(-1, *t.shape[3:]) for t in (xs, moves, powers, old_logp, adv, returns)]
    xs, moves, powers, old_logp, adv, returns = flat
    adv = (adv - adv.mean()) / (adv.std() + 1e-8)
    n = xs.shape[0]
    for _ in range(args.epochs):
        order = torch.randperm(n)
        for start in range(0, n, args.minibatch):
            i = order[start : start + args.minibatch]
            move_logits, power_logits, value = net(xs[i])
            move_d = torch.distributions.Categorical(logits=move_logits)
            power_d = torch.distributions.Categorical(logits=power_logits)
            logp = move_d.log_prob(moves[i]) + power_d.log_prob(powers[i])
            ratio = torch.exp(logp - old_logp[i])
            clipped = torch.clamp(ratio, 1 - args.clip, 1 + args.clip)
            policy_loss = -torch.min(ratio * adv[i], clipped * adv[i]).mean()
            value_loss = (value - returns[i]).pow(2).mean()
            entropy = (move_d.entropy() + power_d.entropy()).mean()
            loss = policy_loss + 0.5 * value_loss - args.entropy * entropy
            optimizer.zero_grad()
            loss.backward()
            nn.utils.clip_grad_norm_(net.parameters(), 0.5)
            optimizer.step()


class Controller:
    """The trained network as an isac_twin controller (sampled actions), for isac_twin.evaluate."""

    def __init__(self, net):
        self.net, self.t = net, 0

    def reset(self):
        self.t = 0

    def act(self, obs, msgs, env):
        del msgs
        with torch.no_grad():
            move_logits, power_logits, _ = self.net(features(obs, env.num_uavs, self.t / env.max_steps))
        self.t = (self.t + 1) % env.max_steps
        move = torch.distributions.Categorical(logits=move_logits).sample().numpy().astype(np.int32)
        power = torch.distributions.Categorical(logits=power_logits).sample().numpy().astype(np.int32)
        return move, power, None

    def summary_fields(self):
        return "ppo", {}


def plot(csv_path, svg_path, random_walk):
    if shutil.which("gnuplot") is None:
        return False
    script = f"""
set terminal svg size 720,420
set output '{svg_path}'
set datafile separator ','
set xlabel 'minutes of training'
set ylabel 'episode coverage'
set key bottom right
set grid
plot '{csv_path}' using ($2/60):3 skip 1 with linespoints title 'independent PPO', \\
     {random_walk} with lines dashtype 2 title 'random walk (isac_twin.evaluate)'
"""
    subprocess.run(["gnuplot"], input=script, text=True, check=True)
    return True


def main():
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--config", default=os.path.join(ROOT, "config", "paper.json"))
    p.add_argument("--reward", default="new_targets", help="reward.mode to train on")
    p.add_argument("--envs", type=int, default=16)
    p.add_argument("--minutes", type=float, default=10.0)
    p.add_argument("--updates", type=int, default=1000000)
    p.add_argument("--epochs", type=int, default=4)
    p.add_argument("--minibatch", type=int, default=1024)
    p.add_argument("--lr", type=float, default=1e-3)
    p.add_argument("--gamma", type=float, default=0.95)
    p.add_argument("--lam", type=float, default=0.95)
    p.add_argument("--clip", type=float, default=0.2)
    p.add_argument("--entropy", type=float, default=0.01)
    p.add_argument("--seed", type=int, default=1)
    p.add_argument("--threads", type=int, default=1, help="VectorEnv stepping threads")
    p.add_argument("--out", default=os.path.join(ROOT, "runs", "python_ppo"))
    p.add_argument("--smoke", action="store_true", help="two short updates (the CI test)")
    args = p.parse_args()
    overrides = {"reward.mode": args.reward}
    if args.smoke:
        args.envs, args.updates, args.epochs = 4, 2, 1
        overrides["episode.max_steps"] = 10
    torch.manual_seed(args.seed)
    torch.set_num_threads(1)
    env = isac_twin.VectorEnv(config=args.config, num_envs=args.envs, seed=args.seed, overrides=overrides,
                              num_threads=args.threads)
    random_walk = isac_twin.evaluate("random", config=args.config, episodes=8 if args.smoke else 32, seed=99,
                                     overrides=overrides)["coverage_mean"]
    net = ActorCritic(env.obs_size + env.num_uavs + 1, env.num_powers)
    optimizer = torch.optim.Adam(net.parameters(), lr=args.lr)
    os.makedirs(args.out, exist_ok=True)
    csv_path = os.path.join(args.out, "curve.csv")
    obs = env.reset()[0].copy()
    start = time.monotonic()
    print(f"random walk coverage {random_walk:.3f}; {args.envs} envs x {env.max_steps} steps per update")
    with open(csv_path, "w", newline="") as f:
        out = csv.writer(f)
        out.writerow(["update", "seconds", "coverage", "random_walk"])
        for u in range(args.updates):
            obs, rollout, coverage = collect(env, net, obs)
            update(net, optimizer, rollout, args)
            seconds = time.monotonic() - start
            out.writerow([u, f"{seconds:.1f}", f"{coverage:.4f}", f"{random_walk:.4f}"])
            f.flush()
            print(f"update {u:4d}  {seconds:7.1f} s  coverage {coverage:.3f}  (random walk {random_walk:.3f})")
            if seconds > 60 * args.minutes:
                break
    torch.save(net.state_dict(), os.path.join(args.out, "ppo.pt"))
    final = isac_twin.evaluate(Controller(net), config=args.config, episodes=8 if args.smoke else 32, seed=99,
                               overrides=overrides)
    print(f"final policy on the random walk's episodes: coverage {final['coverage_mean']:.3f} "
          f"± {final['coverage_std']:.3f} (random walk {random_walk:.3f})")
    if plot(csv_path, os.path.join(args.out, "curve.svg"), random_walk):
        print(f"plot: {os.path.join(args.out, 'curve.svg')}")
    return 0


if __name__ == "__main__":
    sys.exit(main())

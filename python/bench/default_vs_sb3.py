"""The default agent's env steps/s on a POPGym env, against the env's own pace and sb3-contrib's RecurrentPPO.

    python python/bench/default_vs_sb3.py [--env RepeatFirstEasy] [--steps N] [--repeats R] [--csv PATH]

Not part of CI: it needs popgym, torch, stable-baselines3 and sb3-contrib in a venv of their own (see
README-memory.md). Three figures on one POPGym Easy env, as ``popgym`` gives it, in one run, one thread each:

1. ``random``: the env stepped with ``env.action_space.sample()``, the limit of any learner's steps/s;
2. ``ooi-default``: ``ooi.Learner(None, obs_space, act_space, seed=S)``, the default agent (one-step
   ``primitive`` option under recurrent PPO), trained by ``learn(env, episodes=...)`` in chunks of 100
   episodes until N env steps have been taken;
3. ``sb3-recurrent-ppo``: ``sb3_contrib.RecurrentPPO("MlpLstmPolicy", env, seed=S)`` with its defaults,
   ``learn(total_timesteps=N)``.

Timing: the learning calls only (construction excluded); each repeat is a fresh learner from the same seed,
the two learners alternate (ooi, sb3, ooi, sb3, ...) and each figure is the best of ``--repeats``. Steps are
counted by a wrapper on the env, on both sides. The level is the mean return of the last 10% of the episodes
each side finished (at these budgets a measure of work done, not of what either learns).
"""

from __future__ import annotations

import os

# One thread for torch (and any BLAS under numpy), set before they load.
for _v in ("OMP_NUM_THREADS", "MKL_NUM_THREADS", "OPENBLAS_NUM_THREADS"):
    os.environ.setdefault(_v, "1")

import argparse  # noqa: E402
import csv  # noqa: E402
import sys  # noqa: E402
import time  # noqa: E402

import gymnasium as gym  # noqa: E402


class Count(gym.Wrapper):
    """Counts env steps and each finished episode's return."""

    def __init__(self, env: gym.Env):
        super().__init__(env)
        self.steps = 0
        self.returns: list[float] = []
        self._ret = 0.0

    def reset(self, **kw):
        self._ret = 0.0
        return self.env.reset(**kw)

    def step(self, a):
        obs, r, term, trunc, info = self.env.step(a)
        self.steps += 1
        self._ret += float(r)
        if term or trunc:
            self.returns.append(self._ret)
        return obs, r, term, trunc, info


def make(name: str):
    import popgym.envs as pe

    cls = next((c for c, spec in pe.ALL_EASY.items() if spec["id"] == f"popgym-{name}-v0"), None)
    if cls is None:
        names = sorted(spec["id"][len("popgym-"):-len("-v0")] for spec in pe.ALL_EASY.values())
        raise SystemExit(f"--env {name!r}: not a POPGym Easy env; one of: {', '.join(names)}")
    return cls


def level(returns: list[float]) -> float:
    tail = returns[-max(1, len(returns) // 10):]
    return sum(tail) / len(tail) if tail else float("nan")


def random_rate(cls, steps: int) -> tuple[float, float]:
    env = Count(cls())
    env.action_space.seed(0)
    k, start = 0, time.perf_counter()
    while env.steps < steps:
        env.reset(seed=k)
        k += 1
        done = False
        while not done:
            _, _, term, trunc, _ = env.step(env.action_space.sample())
            done = term or trunc
    return env.steps / (time.perf_counter() - start), level(env.returns)


def ooi_rate(cls, steps: int, seed: int) -> tuple[float, float]:
    import ooi

    env = Count(cls())
    learner = ooi.Learner(None, env.observation_space, env.action_space, seed=seed)
    start = time.perf_counter()
    while env.steps < steps:
        learner.learn(env, episodes=100, progress=False)
    return env.steps / (time.perf_counter() - start), level(env.returns)


def sb3_rate(cls, steps: int, seed: int) -> tuple[float, float]:
    import torch
    from sb3_contrib import RecurrentPPO

    torch.set_num_threads(1)
    env = Count(cls())
    model = RecurrentPPO("MlpLstmPolicy", env, seed=seed, device="cpu", verbose=0)
    start = time.perf_counter()
    model.learn(total_timesteps=steps)
    return env.steps / (time.perf_counter() - start), level(env.returns)


def main() -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--env", default="RepeatFirstEasy", help="a POPGym Easy env with discrete actions")
    p.add_argument("--steps", type=int, default=8192, help="env steps each learner takes (sb3: total_timesteps)")
    p.add_argument("--repeats", type=int, default=1)
    p.add_argument("--seed", type=int, default=1)
    p.add_argument("--csv", help="also write the rows here")
    args = p.parse_args()
    if args.steps < 1 or args.repeats < 1:
        p.error("--steps and --repeats must be at least 1")
    cls = make(args.env)
    best: dict[str, tuple[float, float]] = {}
    best["random"] = random_rate(cls, args.steps)
    for _ in range(args.repeats):
        for name, fn in (("ooi-default", ooi_rate), ("sb3-recurrent-ppo", sb3_rate)):
            rate, lvl = fn(cls, args.steps, args.seed)
            if name not in best or rate > best[name][0]:
                best[name] = (rate, lvl)
    rows = [{"env": args.env, "learner": k, "steps": args.steps, "steps_per_s": round(v[0], 1),
             "of_random": round(v[0] / best["random"][0], 4), "level": round(v[1], 4)} for k, v in best.items()]
    for r in rows:
        print("  ".join(f"{k}={v}" for k, v in r.items()))
    print(f"ooi-default / sb3-recurrent-ppo: {best['ooi-default'][0] / best['sb3-recurrent-ppo'][0]:.1f}x")
    if args.csv:
        with open(args.csv, "w", newline="") as f:
            w = csv.DictWriter(f, list(rows[0]))
            w.writeheader()
            w.writerows(rows)
    return 0


if __name__ == "__main__":
    sys.exit(main())

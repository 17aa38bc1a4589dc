"""The figures of the Python package, measured in one run.

    python python/bench/bench.py [--quick] [--ooi PATH-TO-ooi-BINARY]

1. Vector env: env-steps/s of ``make_vec(..., "vector_entry_point")`` (N Rust
   TreeMazes per call; fresh arrays, and with ``copy=False``) against
   ``SyncVectorEnv`` over ``gym.make("ooi/TreeMaze-v0")``, and against a
   pure-Python TreeMaze (below), both in ``SyncVectorEnv`` and stepped by a
   bare Python loop (no wrappers, no batching: the fastest Python). Every loop
   drops each step's results, as training does; each figure is the best of 5.
2. Learning on a built-in env from Python (``Learner.learn``) against ``ooi run``
   on the same agent (treemaze ooi-14, one thread).
3. Per-step overhead of the learner's crossing into a Python env: the pure-Python
   TreeMaze stepped from Rust exactly as the learner steps it, against a Python
   loop that only steps it, in the same run.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time

import gymnasium as gym
import numpy as np
from gymnasium import spaces

import ooi
from ooi import _core


class PyTreeMaze(gym.Env):
    """TreeMaze (corridor 5, height 3) in pure Python, as src/envs/treemaze.rs defines it."""

    def __init__(self, corridor: int = 5, height: int = 3, max_steps: int = 1000):
        self.corridor, self.height, self.max_steps = corridor, height, max_steps
        self.observation_space = spaces.Discrete((height + 1) * corridor * 2)
        self.action_space = spaces.Discrete(3)

    def _obs(self) -> int:
        h = self.height
        bit = (self.goal >> (h - 1 - self.t)) & 1 if self.t < h else 0
        distance = self.corridor - 1 - self.position
        return (self.depth * self.corridor + distance) * 2 + bit

    def reset(self, *, seed=None, options=None):
        super().reset(seed=seed)
        self.depth = self.position = self.node = self.t = 0
        self.goal = int(self.np_random.integers(0, 1 << self.height))
        return self._obs(), {}

    def step(self, action):
        last = self.corridor - 1
        if action == 2 and self.position < last:
            self.position += 1
        elif action in (0, 1) and self.position == last and self.depth < self.height:
            self.depth += 1
            self.position = 0
            self.node = self.node * 2 + (action == 1)
        self.t += 1
        at_leaf = self.depth == self.height and self.position == last
        reward = (10.0 if self.node == self.goal else 0.0) if at_leaf else -0.1
        truncated = not at_leaf and self.t >= self.max_steps
        return self._obs(), reward, at_leaf, truncated, {}


def timed(f, repeats: int = 1) -> float:
    """The best of ``repeats`` timings of ``f()`` (the machine may be shared)."""
    best = float("inf")
    for _ in range(repeats):
        t = time.perf_counter()
        f()
        best = min(best, time.perf_counter() - t)
    return best


def vector(n_envs: int, steps: int, repeats: int = 5) -> dict:
    """Env-steps/s of each way of stepping ``n_envs`` TreeMazes, each the best of ``repeats``."""
    rng = np.random.default_rng(0)
    actions = rng.integers(0, 3, size=(steps, n_envs))

    # Each loop drops a step's results before the next, as a training loop
    # does (keeping them all would time the allocator and the GC instead).
    def stepping(env, rows):
        def f():
            step = env.step
            for a in rows:
                step(a)
        return f

    rows = list(actions)  # one int64 array of n_envs actions per step
    vec = gym.make_vec("ooi/TreeMaze-v0", num_envs=n_envs, vectorization_mode="vector_entry_point")
    vec.reset(seed=0)
    t_vec = timed(stepping(vec, rows), repeats)

    own = gym.make_vec("ooi/TreeMaze-v0", num_envs=n_envs, vectorization_mode="vector_entry_point", copy=False)
    own.reset(seed=0)
    t_own = timed(stepping(own, rows), repeats)

    sync = gym.vector.SyncVectorEnv([lambda: gym.make("ooi/TreeMaze-v0") for _ in range(n_envs)])
    sync.reset(seed=0)
    sync_steps = max(steps // 20, 10)
    t_sync = timed(stepping(sync, rows[:sync_steps]), repeats) * steps / sync_steps

    envs = [PyTreeMaze() for _ in range(n_envs)]
    for i, e in enumerate(envs):
        e.reset(seed=i)
    py_steps = max(steps // 5, 10)

    def loop():
        for a in actions[:py_steps].tolist():
            for e, ai in zip(envs, a):
                _, _, term, trunc, _ = e.step(ai)
                if term or trunc:
                    e.reset()

    t_py = timed(loop, repeats) * steps / py_steps

    py_sync = gym.vector.SyncVectorEnv([lambda: PyTreeMaze() for _ in range(n_envs)])
    py_sync.reset(seed=0)
    t_py_sync = timed(stepping(py_sync, rows[:sync_steps]), repeats) * steps / sync_steps
    total = steps * n_envs
    return {
        "n_envs": n_envs,
        "ooi_vector_ns_per_env_step": t_vec / total * 1e9,
        "pure_python_loop_ns_per_env_step": t_py / total * 1e9,
        "ooi_vector_steps_per_s": total / t_vec,
        "sync_vector_steps_per_s": total / t_sync,
        "pure_python_loop_steps_per_s": total / t_py,
        "pure_python_sync_vector_steps_per_s": total / t_py_sync,
        "ratio_vs_sync_vector_env": t_sync / t_vec,
        "ratio_vs_pure_python_sync_vector_env": t_py_sync / t_vec,
        "ratio_vs_pure_python_loop": t_py / t_vec,
        # copy=False: the core's own buffers, overwritten by every step (not Gymnasium's default).
        "ooi_vector_copy_false_steps_per_s": total / t_own,
        "ratio_copy_false_vs_pure_python_loop": t_py / t_own,
    }


def learning(episodes: int, ooi_bin: str | None) -> dict:
    env = gym.make("ooi/TreeMaze-v0")
    learner = ooi.Learner(ooi.OptionSet.builtin("treemaze-14"), env.observation_space, env.action_space, seed=1)
    t = timed(lambda: learner.learn(env, episodes=episodes, progress=False))
    out = {"episodes": episodes, "python_learn_episodes_per_s": episodes / t}
    with tempfile.TemporaryDirectory() as d:
        if ooi_bin:
            cmd = [ooi_bin, "run", "treemaze", "--runs", "1", "--episodes", str(episodes), "--agents", "ooi-14",
                   "--jobs", "1", "--out", os.path.join(d, "cli")]
            t_cli = timed(lambda: subprocess.run(cmd, check=True, capture_output=True))
            s = json.load(open(os.path.join(d, "cli", "summary.json")))
            out["ooi_run_wall_episodes_per_s"] = episodes / t_cli
            out["ooi_run_training_episodes_per_s"] = s["agents"][0]["episodes_per_second"]
            out["ratio_python_vs_ooi_run_training"] = out["python_learn_episodes_per_s"] / s["agents"][0]["episodes_per_second"]
        s = ooi.run("treemaze", runs=1, episodes=episodes, agents=["ooi-14"], jobs=1, out=os.path.join(d, "py"),
                    progress=False)
        out["ooi_run_from_python_training_episodes_per_s"] = s["agents"][0]["episodes_per_second"]
    # The same learner over the pure-Python TreeMaze, stepped through PyO3.
    py_env = PyTreeMaze()
    learner = ooi.Learner(ooi.OptionSet.builtin("treemaze-14"), py_env.observation_space, py_env.action_space, seed=1)
    n = max(episodes // 5, 100)
    t = timed(lambda: learner.learn(py_env, episodes=n, progress=False))
    out["python_env_learn_episodes_per_s"] = n / t
    return out


def overhead(steps: int, repeats: int = 5) -> dict:
    env = PyTreeMaze()
    rng = np.random.default_rng(0)
    actions = rng.integers(0, 3, size=steps).tolist()

    def python_loop():
        env.reset(seed=1)
        step, reset = env.step, env.reset
        for a in actions:
            _, _, term, trunc, _ = step(a)
            if term or trunc:
                reset()

    t_py, t_rust = [], []
    for _ in range(repeats):  # interleaved, best of each
        t_py.append(timed(python_loop))
        t_rust.append(_core.step_python_env(env, 3, steps, 1, n_observations=env.observation_space.n))
    best_py, best_rust = min(t_py), min(t_rust)
    return {
        "steps": steps,
        "python_loop_us_per_step": best_py / steps * 1e6,
        "from_rust_us_per_step": best_rust / steps * 1e6,
        "overhead_us_per_step": (best_rust - best_py) / steps * 1e6,
    }


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--quick", action="store_true", help="small budgets (CI smoke test)")
    p.add_argument("--ooi", default=None, help="the ooi binary, to time `ooi run` (default: none)")
    args = p.parse_args()
    q = args.quick
    results = {
        "vector": [vector(64, 200 if q else 5000)] + ([] if q else [vector(1024, 500)]),
        "learning": learning(500 if q else 20000, args.ooi),
        "overhead": overhead(20_000 if q else 300_000),
        "python": sys.version.split()[0],
        "ooi": ooi.__version__,
    }
    print(json.dumps(results, indent=2))


if __name__ == "__main__":
    main()

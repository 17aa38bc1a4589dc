"""ooi's learners against stable-baselines3 PPO on POPGym's continuous pendulums.

    python python/bench/popgym_pendulum.py [--envs E,...] [--seeds 1,2,3]
        [--steps N] [--agents A,...] [--csv PATH] [--append] [--monitor DIR] [--full-state]
    python python/bench/popgym_pendulum.py --summary [--csv PATH]

Not part of CI: it needs popgym, torch, stable-baselines3 and sb3-contrib
(see README-pendulum.md). Every (env, agent, seed) trains a fresh learner on a
fresh ``gym.make("popgym-<ENV>-v0")`` for the same budget of env steps, one
training at a time, one thread each, and writes a CSV row as soon as it ends.

Envs (``--envs``, names without ``popgym-`` and ``-v0``): by default
``PositionOnlyPendulumEasy`` (Gymnasium's Pendulum without the angular
velocity: the observation is (cos θ, sin θ)) and
``NoisyPositionOnlyPendulumEasy`` (the same with N(0, 0.1) noise on the
observation). Episodes are exactly 200 steps (truncated, never terminated);
the action is a Box(-2, 2, (1,)) torque; POPGym rescales the reward so that a
step earns in [-1/200, 1/200] and an episode in [-1, 1] (Gymnasium's return G
is 1627.36 * (R - 1)).

Agents (``--agents``):

- ``ooi-one``: ``ooi.Learner`` over one learned Gaussian option acting every
  step (``ends="always"``): a memoryless Gaussian policy, PPO, MLP;
- ``ooi-two``: two learned Gaussian options with learned terminations
  (memory through which option runs), PPO, MLP;
- ``ooi-lstm``: ``ooi-one`` with ``network="lstm"`` (recurrent PPO);
- ``sb3-ppo``: stable-baselines3 ``PPO("MlpPolicy")``, its defaults;
- ``sb3-rppo``: sb3-contrib ``RecurrentPPO("MlpLstmPolicy")``, its defaults
  (slow: about 90 steps/s on one thread; not in the default list).

All with ``gamma=0.9``; ooi with ``algorithm="ppo"`` and its defaults
otherwise (rollouts of 2048 steps, minibatches of 64, 10 epochs, clip 0.2,
GAE lambda 0.95, one hidden layer of 100 tanh units, LSTM of 20 units,
learning rate 0.001, initial sigma 0.5 of the half-width = 1.0, as sb3's
``log_std_init=0``).

Budget: ``--steps`` env steps (200,000 = 1,000 episodes). ooi's ``learn``
takes episodes: it trains ceil(steps / 200) episodes. sb3 learns
``total_timesteps=steps`` and, as it always does, finishes the rollout that
reaches it (200,704 steps for 200,000). The CSV's ``steps`` is the count of
``env.step`` calls, by a wrapper under each learner.

Measured: ``first`` and ``last`` are the mean returns (POPGym's scale) of the
first and last 10% of the completed episodes (sb3's from a ``Monitor``);
``steps_per_second`` is steps / wall seconds of the ``learn`` call alone
(construction excluded), training included.

``--full-state`` is a control: the same reward and episodes, but the
observation is the pendulum's Markov state (cos θ, sin θ, angular velocity),
through POPGym's ``Markovian`` wrapper (noise-free; rows named
``<ENV>+state``). ``--monitor DIR`` keeps sb3's episode returns in ``Monitor`` files as they
end (to read a run cut short). ``--summary`` prints the Markdown table of a CSV, means (and min..max) over
the seeds of each (env, agent).
"""

from __future__ import annotations

import os

# One thread for torch (and any BLAS under numpy), set before they load.
for _v in ("OMP_NUM_THREADS", "MKL_NUM_THREADS", "OPENBLAS_NUM_THREADS", "RAYON_NUM_THREADS"):
    os.environ.setdefault(_v, "1")

import argparse  # noqa: E402
import csv  # noqa: E402
import math  # noqa: E402
import sys  # noqa: E402
import time  # noqa: E402
import traceback  # noqa: E402
from collections import defaultdict  # noqa: E402
from pathlib import Path  # noqa: E402

import gymnasium as gym  # noqa: E402
import numpy as np  # noqa: E402

import popgym  # noqa: E402,F401  (registers the popgym-* ids)

ENVS = ["PositionOnlyPendulumEasy", "NoisyPositionOnlyPendulumEasy"]
AGENTS = ["ooi-one", "ooi-two", "ooi-lstm", "sb3-ppo"]
ALL_AGENTS = AGENTS + ["sb3-rppo"]
GAMMA = 0.9
EPISODE = 200  # POPGym's Easy pendulums: max_episode_length
FIELDS = ["env", "agent", "seed", "steps", "first", "last", "steps_per_second"]
DEFAULT_CSV = Path(__file__).with_name("pendulum-results.csv")


class CountSteps(gym.Wrapper):
    """Counts ``step`` calls (the same thin wrapper under every learner)."""

    def __init__(self, env: gym.Env) -> None:
        super().__init__(env)
        self.steps = 0

    def step(self, action):
        self.steps += 1
        return self.env.step(action)


def make_env(name: str, full_state: bool = False) -> CountSteps:
    env = gym.make(f"popgym-{name}-v0")
    length = getattr(env.unwrapped, "max_episode_length", EPISODE)
    if length != EPISODE:
        raise SystemExit(f"{name}: episodes of {length} steps, this script assumes {EPISODE}")
    if full_state:
        from popgym.core.observability import Observability
        from popgym.wrappers import Markovian

        # Markovian takes the POPGymEnv itself, not gym.make's checker around it.
        env = Markovian(env.unwrapped, Observability.FULL)  # (cos, sin, velocity), noise-free
    return CountSteps(env)


def ends(returns) -> tuple[float, float]:
    r = np.asarray(returns, dtype=np.float64)
    k = max(1, len(r) // 10)
    return float(r[:k].mean()), float(r[-k:].mean())


def run_ooi(agent: str, env: CountSteps, seed: int, steps: int):
    import ooi

    if agent == "ooi-two":
        options = ooi.OptionSet([
            ooi.Option("swing", policy="learned", ends="learned"),
            ooi.Option("hold", policy="learned", ends="learned"),
        ])
    else:
        options = ooi.OptionSet([ooi.Option("g", policy="learned", ends="always")])
    config = {"network": "lstm"} if agent == "ooi-lstm" else {}
    learner = ooi.Learner(options, env.observation_space, env.action_space, seed=seed,
                          algorithm="ppo", gamma=GAMMA, **config)
    episodes = math.ceil(steps / EPISODE)
    t = time.perf_counter()
    returns = learner.learn(env, episodes, progress=False)
    return returns, time.perf_counter() - t


def run_sb3(agent: str, env: CountSteps, seed: int, steps: int, monitor: Path | None = None):
    import torch
    from stable_baselines3.common.monitor import Monitor

    torch.set_num_threads(1)
    log = None
    if monitor is not None:
        monitor.mkdir(parents=True, exist_ok=True)
        log = str(monitor / f"{env.spec.id if env.spec else 'env'}-{agent}-{seed}")
    monitored = Monitor(env, filename=log)
    if agent == "sb3-rppo":
        from sb3_contrib import RecurrentPPO

        model = RecurrentPPO("MlpLstmPolicy", monitored, gamma=GAMMA, seed=seed, device="cpu")
    else:
        from stable_baselines3 import PPO

        model = PPO("MlpPolicy", monitored, gamma=GAMMA, seed=seed, device="cpu")
    t = time.perf_counter()
    model.learn(total_timesteps=steps)
    return monitored.get_episode_rewards(), time.perf_counter() - t


def summary(path: Path) -> str:
    rows = list(csv.DictReader(path.open()))
    groups: dict[tuple[str, str], list[dict]] = defaultdict(list)
    for r in rows:
        groups[(r["env"], r["agent"])].append(r)
    order = {a: i for i, a in enumerate(ALL_AGENTS)}
    lines = ["| env | agent | seeds | steps | first 10% | last 10% | gain | steps/s |",
             "|---|---|---|---|---|---|---|---|"]
    for (env, agent), rs in sorted(groups.items(), key=lambda kv: (kv[0][0], order.get(kv[0][1], 99))):
        f = np.array([float(r["first"]) for r in rs])
        last = np.array([float(r["last"]) for r in rs])
        sps = np.array([float(r["steps_per_second"]) for r in rs])
        seeds = ",".join(r["seed"] for r in rs)
        steps = sorted({r["steps"] for r in rs})
        rng = f" ({last.min():.3f}..{last.max():.3f})" if len(rs) > 1 else ""
        lines.append(f"| {env} | {agent} | {seeds} | {'/'.join(steps)} | {f.mean():.3f} | "
                     f"{last.mean():.3f}{rng} | {(last - f).mean():+.3f} | {sps.mean():,.0f} |")
    return "\n".join(lines)


def main() -> int:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--envs", default=",".join(ENVS), help="comma-separated POPGym names (default: %(default)s)")
    p.add_argument("--seeds", default="1,2,3", help="comma-separated seeds (default: %(default)s)")
    p.add_argument("--steps", type=int, default=200_000, help="env steps per run (default: %(default)s)")
    p.add_argument("--agents", default=",".join(AGENTS),
                   help=f"comma-separated, of {','.join(ALL_AGENTS)} (default: %(default)s)")
    p.add_argument("--csv", type=Path, default=DEFAULT_CSV, help="output CSV (default: next to this script)")
    p.add_argument("--append", action="store_true", help="append rows to --csv instead of rewriting it")
    p.add_argument("--monitor", type=Path, default=None,
                   help="sb3: also write each episode's return to DIR/<env>-<agent>-<seed>.monitor.csv as it ends")
    p.add_argument("--full-state", action="store_true",
                   help="control: observe the pendulum's full state (popgym's Markovian wrapper); "
                        "the CSV's env is then <ENV>+state")
    p.add_argument("--summary", action="store_true", help="print the table of --csv and exit")
    a = p.parse_args()

    if a.summary:
        print(summary(a.csv))
        return 0
    envs = [e for e in a.envs.split(",") if e]
    seeds = [int(s) for s in a.seeds.split(",") if s]
    agents = [x for x in a.agents.split(",") if x]
    for x in agents:
        if x not in ALL_AGENTS:
            p.error(f"unknown agent {x!r}; use {','.join(ALL_AGENTS)}")

    new = not (a.append and a.csv.exists())
    out = a.csv.open("w" if new else "a", newline="")
    w = csv.DictWriter(out, fieldnames=FIELDS)
    if new:
        w.writeheader()
    failures = 0
    for env_name in envs:
        for agent in agents:
            for seed in seeds:
                env = make_env(env_name, a.full_state)
                try:
                    if agent.startswith("ooi"):
                        returns, seconds = run_ooi(agent, env, seed, a.steps)
                    else:
                        returns, seconds = run_sb3(agent, env, seed, a.steps, a.monitor)
                except Exception as e:  # report and go on with the others
                    failures += 1
                    print(f"{env_name} {agent} seed {seed}: {type(e).__name__}: {e}", file=sys.stderr)
                    traceback.print_exc()
                    continue
                finally:
                    env.close()
                first, last = ends(returns)
                row = {"env": env_name + ("+state" if a.full_state else ""), "agent": agent, "seed": seed, "steps": env.steps,
                       "first": f"{first:.4f}", "last": f"{last:.4f}",
                       "steps_per_second": f"{env.steps / seconds:.0f}"}
                w.writerow(row)
                out.flush()
                print(f"{env_name:30} {agent:9} seed {seed}: {len(returns)} episodes, {env.steps} steps, "
                      f"{seconds:.1f} s, first {first:.3f} last {last:.3f}, {env.steps / seconds:,.0f} steps/s",
                      flush=True)
    out.close()
    print(summary(a.csv))
    return 1 if failures else 0


if __name__ == "__main__":
    sys.exit(main())

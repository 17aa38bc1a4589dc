"""ooi's PPO over options against sb3-contrib's, on TreeMaze, one thread each, in one run.

    python python/bench/ppo_vs_sb3.py [--decisions N] [--repeats R] [--seed S] [--csv PATH] [--quick]

Not part of CI: it needs torch, stable-baselines3 and sb3-contrib (see
README-ppo.md). Four pairs, each learning the same number of top-level
decisions (option choices) from the same seed:

1. ``ooi.Learner(treemaze-14, algorithm="ppo")`` against sb3-contrib's
   ``MaskablePPO("MlpPolicy")`` over ``ooi.OptionsEnv(TreeMaze, treemaze-14)``,
   whose ``action_masks()`` are the OOIs;
2. the same without OOIs (``OptionSet.without_oois()``; MaskablePPO then
   reads an all-true mask);
3. ``ooi.Learner(..., network="lstm", algorithm="ppo")`` with OOIs against
   sb3-contrib's ``RecurrentPPO("MlpLstmPolicy")`` over the same OptionsEnv:
   RecurrentPPO takes no action masks, so it learns without OOIs (the
   OptionsEnv is not strict: an option outside the OOIs simply runs);
4. ooi's LSTM PPO without OOIs against that same RecurrentPPO (one
   measurement serves rows 3 and 4: without masks both sets give it the
   same env).

Both sides use PPO's usual settings: rollouts of ``--rollout`` decisions
(sb3's ``n_steps``), minibatches of 64, 10 epochs, clip 0.2, GAE λ 0.95,
max gradient norm 0.5, no entropy bonus. ooi runs with
``fixed_steps="skip"``, so that its rollouts hold only the top-level
decisions, as sb3 over OptionsEnv sees only option choices. The rest are each
library's defaults (listed in README-ppo.md): they change what is learned,
not the work per decision.

Decisions. sb3 learns ``total_timesteps = --decisions`` and, as it always
does, finishes the rollout that reaches it: D = ceil(N / n_steps) * n_steps
decisions. ooi's ``learn`` takes a number of episodes, so this script first
counts decisions: an untimed run of the same learner (same seed, same
settings) over a copy of treemaze-14 whose terminations are Python callables
that count the option starts, one ``learn(env, episodes=1)`` at a time until
D decisions are reached; that gives E episodes. The timed run is then one
``learn(env, episodes=E)`` on the built-in set, trained in Rust alone, and
its returns are checked to be those of the counting run, episode for episode
(the decisions are then exactly the counted ones; a mismatch is reported).

Timing: ``Learner.learn`` and ``model.learn`` only (construction excluded).
Every repeat is a fresh learner or model from the same seed (the same work
each time); the two sides alternate (ooi, sb3, ooi, sb3, ...) so that both
see the same machine, and each figure is the best of ``--repeats``.
Episodes/s = episodes completed in the timed call (sb3: counted by a
``Monitor``) / seconds. Final level = mean return, in TreeMaze's own reward,
of the last 10% of those episodes (OptionsEnv sums an option's rewards, so
an sb3 episode's return is the primitive return too).
"""

from __future__ import annotations

import os

# One thread for torch (and any BLAS under numpy), set before they load.
for _v in ("OMP_NUM_THREADS", "MKL_NUM_THREADS", "OPENBLAS_NUM_THREADS"):
    os.environ.setdefault(_v, "1")

import argparse  # noqa: E402
import csv  # noqa: E402
import math  # noqa: E402
import platform  # noqa: E402
import sys  # noqa: E402
import time  # noqa: E402

import gymnasium as gym  # noqa: E402
import numpy as np  # noqa: E402

import ooi  # noqa: E402

ENV_ID = "ooi/TreeMaze-v0"
SET = "treemaze-14"
CORRIDOR, HEIGHT = 5, 3  # TreeMaze's defaults, which gym.make(ENV_ID) uses
UP, DOWN, RIGHT = 0, 1, 2


# --------------------------------------------------------------------------
# Counting decisions on ooi's side


class StartCounter:
    """Counts option starts (top-level decisions) from the options' termination callables.

    treemaze-14's partial options run one step and end: each call of their
    ``ends`` is one decision. Its full options never end (the episode ends at
    their leaf): the first call of a full option's ``ends`` in an episode, or
    the first after a partial option's, is one decision.
    """

    def __init__(self) -> None:
        self.decisions = 0
        self.in_full = False

    def new_episode(self) -> None:
        self.in_full = False

    def partial(self, obs: int) -> bool:
        self.decisions += 1
        self.in_full = False
        return True

    def full(self, obs: int) -> bool:
        if not self.in_full:
            self.decisions += 1
            self.in_full = True
        return False


def _label(bits: int, known: int) -> str:
    return "".join(str((bits >> (known - 1 - i)) & 1) if i < known else "-" for i in range(HEIGHT))


def counting_set(counter: StartCounter, oois: bool) -> ooi.OptionSet:
    """treemaze-14 as src/option_sets/treemaze.rs builds it (same order, tables and OOIs), with counting terminations."""
    n_obs = (HEIGHT + 1) * CORRIDOR * 2
    states = [(known, bits) for known in range(1, HEIGHT + 1) for bits in range(1 << known)]
    options, after = [], {}
    for known, bits in states:
        name = _label(bits, known)
        if known < HEIGHT:
            options.append(ooi.Option(name, policy={"*": RIGHT}, ends=counter.partial))
            after[name] = [_label(bits * 2 + b, known + 1) for b in (0, 1)]
        else:
            table = {}
            for x in range(n_obs):
                cell = x // 2
                depth, distance = cell // CORRIDOR, cell % CORRIDOR
                if distance > 0 or depth == HEIGHT:
                    table[x] = RIGHT
                else:
                    table[x] = DOWN if (bits >> (HEIGHT - 1 - depth)) & 1 else UP
            options.append(ooi.Option(name, policy=table, ends=counter.full))
            after[name] = [name]
    s = ooi.OptionSet(options, after=after)
    builtin = ooi.OptionSet.builtin(SET)
    assert s.names == builtin.names, (s.names, builtin.names)
    return s if oois else s.without_oois()


def builtin_set(oois: bool) -> ooi.OptionSet:
    s = ooi.OptionSet.builtin(SET)
    return s if oois else s.without_oois()


def ooi_config(network: str, rollout: int) -> dict:
    return dict(algorithm="ppo", fixed_steps="skip", rollout=rollout, minibatch=64, epochs=10, network=network)


def count_episodes(oois: bool, network: str, seed: int, target: int, rollout: int) -> tuple[int, np.ndarray, np.ndarray]:
    """(E, per-episode decisions, returns) of the first E episodes, E the first at which the decisions reach ``target``."""
    env = gym.make(ENV_ID)
    counter = StartCounter()
    learner = ooi.Learner(counting_set(counter, oois), env.observation_space, env.action_space, seed=seed,
                          **ooi_config(network, rollout))
    decisions, returns = [], []
    while sum(decisions) < target:
        before = counter.decisions
        counter.new_episode()
        returns.append(float(learner.learn(env, episodes=1, progress=False)[0]))
        decisions.append(counter.decisions - before)
    return len(decisions), np.array(decisions), np.array(returns, dtype=np.float32)


def run_ooi(oois: bool, network: str, seed: int, episodes: int, rollout: int) -> tuple[float, np.ndarray]:
    env = gym.make(ENV_ID)
    learner = ooi.Learner(builtin_set(oois), env.observation_space, env.action_space, seed=seed,
                          **ooi_config(network, rollout))
    t = time.perf_counter()
    returns = learner.learn(env, episodes=episodes, progress=False)
    return time.perf_counter() - t, returns


# --------------------------------------------------------------------------
# sb3-contrib's side


def run_sb3(kind: str, oois: bool, seed: int, decisions: int, rollout: int) -> tuple[float, np.ndarray, int]:
    """(seconds of ``learn``, returns of the episodes completed, decisions taken)."""
    import torch
    from stable_baselines3.common.monitor import Monitor

    torch.set_num_threads(1)
    env = Monitor(ooi.OptionsEnv(gym.make(ENV_ID), builtin_set(oois)))
    common = dict(n_steps=rollout, batch_size=64, n_epochs=10, seed=seed, device="cpu", verbose=0)
    if kind == "maskable":
        from sb3_contrib import MaskablePPO

        model = MaskablePPO("MlpPolicy", env, **common)
    else:
        from sb3_contrib import RecurrentPPO

        model = RecurrentPPO("MlpLstmPolicy", env, **common)
    t = time.perf_counter()
    model.learn(total_timesteps=decisions)
    seconds = time.perf_counter() - t
    return seconds, np.array(env.get_episode_rewards(), dtype=np.float64), int(model.num_timesteps)


# --------------------------------------------------------------------------


def level(returns: np.ndarray) -> float:
    n = max(1, len(returns) // 10)
    return float(np.mean(returns[-n:]))


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--decisions", type=int, default=30000, help="top-level decisions to learn (default 30000)")
    p.add_argument("--repeats", type=int, default=3, help="timings of each side, best taken (default 3)")
    p.add_argument("--seed", type=int, default=1)
    p.add_argument("--rollout", type=int, default=2048, help="decisions per PPO update (sb3's n_steps; default 2048)")
    p.add_argument("--csv", default=None, help="also write the table here")
    p.add_argument("--only", default=None, help="comma-separated subset of: ppo-ooi,ppo-none,lstm-ooi,lstm-none")
    p.add_argument("--quick", action="store_true", help="tiny budgets: a smoke test (1024 decisions, rollout 256, 1 repeat)")
    args = p.parse_args()
    if args.quick:
        args.decisions, args.repeats, args.rollout = 1024, 1, 256

    import torch
    import sb3_contrib
    import stable_baselines3

    torch.set_num_threads(1)
    torch.set_num_interop_threads(1)
    target = math.ceil(args.decisions / args.rollout) * args.rollout  # what sb3 will take

    # (row key, network, OOIs, sb3 measurement key)
    pairs = [("ppo-ooi", "mlp", True, ("maskable", True)), ("ppo-none", "mlp", False, ("maskable", False)),
             ("lstm-ooi", "lstm", True, ("recurrent", None)), ("lstm-none", "lstm", False, ("recurrent", None))]
    if args.only:
        keep = set(args.only.split(","))
        pairs = [x for x in pairs if x[0] in keep]

    log = lambda *a: print(*a, file=sys.stderr, flush=True)  # noqa: E731
    log(f"python {platform.python_version()}, ooi {ooi.__version__}, torch {torch.__version__} "
        f"({torch.get_num_threads()} thread), stable-baselines3 {stable_baselines3.__version__}, "
        f"sb3-contrib {sb3_contrib.__version__}; {os.cpu_count()} cores; load {os.getloadavg()[0]:.1f}")
    log(f"decisions: {args.decisions} asked, {target} taken by sb3 (whole rollouts of {args.rollout})")

    plan = {}
    for key, network, oois, _ in pairs:
        t = time.perf_counter()
        e, d, r = count_episodes(oois, network, args.seed, target, args.rollout)
        plan[key] = (e, int(d.sum()), r)
        log(f"counted {key}: {e} episodes hold {d.sum()} decisions ({time.perf_counter() - t:.1f} s, untimed)")

    ooi_t = {k: [] for k, *_ in pairs}
    ooi_levels, checks = {}, {}
    sb3_t, sb3_levels, sb3_eps, sb3_dec = {}, {}, {}, {}
    for rep in range(args.repeats):
        done_sb3 = set()
        for key, network, oois, skey in pairs:
            e, _, counted = plan[key]
            s, returns = run_ooi(oois, network, args.seed, e, args.rollout)
            ooi_t[key].append(s)
            ooi_levels[key] = level(returns)
            checks[key] = bool(np.array_equal(returns, counted))
            log(f"[{rep + 1}/{args.repeats}] ooi {key}: {e} episodes in {s:.2f} s ({e / s:.0f}/s), "
                f"level {ooi_levels[key]:.2f}, same returns as the counting run: {checks[key]}")
            if skey in done_sb3:
                continue
            done_sb3.add(skey)
            s, returns, taken = run_sb3(skey[0], bool(skey[1]), args.seed, args.decisions, args.rollout)
            sb3_t.setdefault(skey, []).append((s, len(returns)))
            sb3_levels.setdefault(skey, []).append(level(returns))
            sb3_eps[skey], sb3_dec[skey] = len(returns), taken
            log(f"[{rep + 1}/{args.repeats}] sb3 {skey[0]} (masks {skey[1]}): {len(returns)} episodes, {taken} decisions "
                f"in {s:.2f} s ({len(returns) / s:.0f}/s), level {sb3_levels[skey][-1]:.2f}")

    rows = []
    sb3_done = set()
    for key, network, oois, skey in pairs:
        e, dec, _ = plan[key]
        best = min(ooi_t[key])
        sb3_best_eps = max(n / s for s, n in sb3_t[skey])
        ooi_eps = e / best
        rows.append({
            "method": "ooi PPO" + (" (lstm)" if network == "lstm" else ""), "oois": "yes" if oois else "no",
            "decisions": dec, "episodes": e, "seconds_best": round(best, 3), "episodes_per_s": round(ooi_eps, 1),
            "decisions_per_s": round(dec / best, 1), "final_level": round(ooi_levels[key], 3),
            "ratio_episodes_per_s": round(ooi_eps / sb3_best_eps, 1),
            "ratio_time": round(min(s for s, _ in sb3_t[skey]) / best, 1),
            "vs": "RecurrentPPO" if skey[0] == "recurrent" else "MaskablePPO",
            "same_returns_as_counted": checks[key],
        })
        if skey not in sb3_done:
            sb3_done.add(skey)
            s_best = min(s for s, _ in sb3_t[skey])
            rows.append({
                "method": "sb3-contrib MaskablePPO" if skey[0] == "maskable" else "sb3-contrib RecurrentPPO",
                "oois": ("yes (masks)" if skey[1] else "no (all-true mask)") if skey[0] == "maskable"
                else "no (takes no masks)",
                "decisions": sb3_dec[skey], "episodes": sb3_eps[skey], "seconds_best": round(s_best, 3),
                "episodes_per_s": round(sb3_best_eps, 1), "decisions_per_s": round(sb3_dec[skey] / s_best, 1),
                "final_level": round(float(np.mean(sb3_levels[skey])), 3), "ratio_episodes_per_s": "",
                "ratio_time": "", "vs": "", "same_returns_as_counted": "",
            })

    cols = [("method", 26), ("oois", 20), ("decisions", 9), ("episodes", 8), ("episodes_per_s", 14),
            ("decisions_per_s", 15), ("final_level", 11), ("ratio_episodes_per_s", 20), ("ratio_time", 10)]
    print("  ".join(f"{c:<{w}}" for c, w in cols))
    for r in rows:
        print("  ".join(f"{str(r[c]):<{w}}" for c, w in cols))
    bad = [r["method"] + "/" + r["oois"] for r in rows if r["same_returns_as_counted"] is False]
    if bad:
        print(f"warning: the timed run's returns differ from the counting run's for {bad}: "
              "its decisions are only approximately the counted ones", file=sys.stderr)
    if args.csv:
        with open(args.csv, "w", newline="") as f:
            w = csv.DictWriter(f, fieldnames=list(rows[0]))
            w.writeheader()
            w.writerows(rows)


if __name__ == "__main__":
    main()

"""The sweep that chose the learner's defaults (issue 31): candidate defaults on a suite of POMDPs nobody
designed options for, each candidate exactly as a user would get it by leaving the settings out.

Not part of CI (POPGym comes from PyPI in a venv of its own; see README-memory.md). Three kinds of task:

- ``pomdp:FILE``: a Cassandra ``.pomdp`` file (the shipped ``tiger``, ``abab``, or a path), trained by
  ``ooi run`` on an experiment file this script writes (one agent per candidate, ``gamma`` the file's
  discount); the level is the last 10%'s mean return, as for every task (an LSTM has no exact value), and
  memoryless agents are also valued **exactly** at the file's discount by ``ooi evaluate --agent``; every
  agent, the LSTM too, gets the discounted value of 2,000 replayed episodes (``monte_carlo``; an LSTM's by
  ``ooi evaluate --agent --monte-carlo``), and of its greedy policy (``monte_carlo_greedy``: ``--greedy``).
- ``paper:NAME``: a built-in paper task (``treemaze``, ``object-gathering``, ``duplicated-input``) with the
  default agent's options (no option set), trained by ``ooi run``; the level is the mean return of the last
  10% of episodes.
- ``popgym:NAME``: a POPGym Easy env (``RepeatPreviousEasy``…) through ``ooi.Learner``, as
  ``popgym`` gives it; the levels are the last 10%'s mean return and POPGym's MMER (the best mean return
  of consecutive episodes holding ``--batch`` env steps, 65,536 in POPGym's paper).

Each candidate is an option set (none: the default agent; ``learned-N``: N one-step options with learned
OOIs; ``primitive``: one learned one-step option, the policy acting on primitive actions) and ``[learner]``
settings. A task's score
of a candidate is its level rescaled so that 0 is the task's random level (or the worst candidate's) and 1
the best known level (the optimum, a published one, or the best candidate's); the winner has the best mean
score over the suite. Writes ``OUT/sweep.csv`` (one row per task, candidate and seed: pandas reads it) and
``OUT/sweep.md`` (the table, the winner first); a POPGym run also writes its learning curve,
``OUT/curve-NAME-CANDIDATE-seed-S.csv`` (``episode,steps,return``), and says where it is on stderr once a minute.

    python python/bench/defaults_sweep.py --ooi target/ci/ooi --out /tmp/sweep \\
        --tasks pomdp:tiger,pomdp:abab,popgym:RepeatPreviousEasy --seeds 1,2 --episodes 4000
"""

from __future__ import annotations

import argparse
import csv
import json
import math
import os
import re
import subprocess
import sys
import time
from pathlib import Path

# The candidates: (name, option set, [learner] settings beside the file's gamma). `default` writes no options
# (the default agent: `primitive` under recurrent PPO, DEFAULT_AGENT_LEARNER); `learned-4` is learned OOIs as
# they train by default (PPO, LearnerConfig::apply_learned_oois_defaults); the others change one thing.
CANDIDATES: dict[str, tuple[str | None, dict]] = {
    "default": (None, {}),
    "learned-4": ("learned-4", {}),
    "learned-5": ("learned-5", {}),
    "learned-8": ("learned-8", {}),
    "learned-4-rs": ("learned-4", {"reward_scaling": "returns"}),
    "learned-4-entropy": ("learned-4", {"algorithm": "ppo", "entropy": 0.01}),
    "learned-4-paper-rule": ("learned-4", {"algorithm": "reinforce"}),
    "lstm-ppo": ("primitive", {"algorithm": "ppo", "network": "lstm"}),  # the default agent, written out
    "lstm-ppo-entropy": ("primitive", {"algorithm": "ppo", "network": "lstm", "entropy": 0.01}),
    # The default agent with larger minibatches: fewer, less noisy Adam steps per rollout (session 13, Tiger).
    "lstm-mb256": (None, {"minibatch": 256}),
    "lstm-mb512": (None, {"minibatch": 512}),
    # The default agent at a third of its Adam rate: CountRecall rose and then collapsed at 1e-3 (session 13).
    "lstm-lr3e-4": (None, {"learning_rate": 0.0003}),
    "lstm-lr1e-4": (None, {"learning_rate": 0.0001}),
    # The default agent with a larger LSTM (20 units is the paper's LSTM-over-options size; POPGym's are 128+).
    "lstm-64": (None, {"lstm_units": 64}),
    "lstm-64-lr3e-4": (None, {"lstm_units": 64, "learning_rate": 0.0003}),
    # The default agent seeing its own last action beside the observation (ooi.History(env, 1); `[environment]
    # history = 1`), as POPGym's baselines see it (its ppo.py wraps every env in PreviousAction): a recurrent
    # policy samples its actions, so without this it cannot tell which cell MineSweeper's count is of.
    "lstm-last-action": (None, {"history": 1}),
    "lstm-last-action-lr3e-4": (None, {"history": 1, "learning_rate": 0.0003}),
    # Memory without recurrence: a memoryless MLP under PPO over the last 8 steps (`[environment] history = 8`;
    # on POPGym, ooi.History(env, 8)).
    "window-8": ("primitive", {"history": 8, "network": "mlp", "algorithm": "ppo"}),
    "window-8-mb512": ("primitive", {"history": 8, "network": "mlp", "algorithm": "ppo", "minibatch": 512}),
    "window-8-mb512-lr3e-4": ("primitive", {"history": 8, "network": "mlp", "algorithm": "ppo", "minibatch": 512,
                                            "learning_rate": 0.0003}),
    # A window as long as MineSweeperEasy's episodes (16 cells): the whole episode seen, memory made Markov.
    "window-16-mb512": ("primitive", {"history": 16, "network": "mlp", "algorithm": "ppo", "minibatch": 512}),
    # The paper's turnkey agent and its control, at their defaults (the paper's rule): 4 learned options
    # with random OOIs drawn by the run's seed, and the same options without OOIs.
    "random-4": ("random-4", {}),
    "none-4": ("none-4", {}),
}

# Best known levels of the sweep's level (the last 10% of training, undiscounted), for the score's 1:
# TreeMaze's 8.2; POPGym's Table 3 best MMER (Morad et al. 2023; RLlib PPO, 15M steps). Elsewhere the best
# candidate's. (`.pomdp` tasks also get the exact discounted value of memoryless agents, column `exact`:
# tiger.95's optimum after the first observation is 21.44, ooi bounds' lower-x0.)
BEST_KNOWN = {
    "paper:treemaze": 8.2,
    "popgym:RepeatPreviousEasy": 1.0, "popgym:PositionOnlyCartPoleEasy": 1.0, "popgym:CountRecallEasy": 0.509,
    "popgym:MineSweeperEasy": 0.693, "popgym:AutoencodeEasy": -0.312, "popgym:ConcentrationEasy": -0.039,
}

FIELDS = ["task", "candidate", "seed", "episodes", "steps", "level", "mmer", "exact", "monte_carlo",
          "monte_carlo_greedy", "random",
          "seconds", "steps_per_s", "random_steps_per_s", "valued_by", "note"]


def gamma_of(path: Path) -> float:
    m = re.search(r"^\s*discount\s*:\s*([0-9.eE+-]+)", path.read_text(errors="replace"), re.M)
    return float(m.group(1)) if m else 1.0


def pomdp_path(repo: Path, name: str) -> Path:
    shipped = repo / "pomdps" / f"{name}.pomdp"
    return shipped if shipped.exists() else Path(name).resolve()


def options_toml(options: str | None) -> str:
    if options is None:
        return ""
    if options.startswith("none-"):  # random-N's options without their OOIs
        return f'options = "random-{options[5:]}"\noois = "none"\n'
    return f'options = "{options}"\n'


def learner_toml(settings: dict) -> str:
    return "".join(f"{k} = {json.dumps(v)}\n" for k, v in settings.items())


def run_file_task(args, task: str, candidates: list[str], seeds: list[int], rows: list[dict]) -> None:
    repo = Path(__file__).resolve().parents[2]
    kind, name = task.split(":", 1)
    work = Path(args.out) / re.sub(r"[^A-Za-z0-9_.-]", "-", task)
    work.mkdir(parents=True, exist_ok=True)
    if kind == "pomdp":
        path = pomdp_path(repo, name)
        gamma = gamma_of(path)
        steps = min(100, max(10, math.ceil(math.log(0.05) / math.log(gamma)))) if 0 < gamma < 1 else 10
        env = f'[environment]\nkind = "pomdp"\nfile = "{path}"\nmax_steps = {steps}\n'
        learner = f"[learner]\ngamma = {gamma}\n"
    else:
        env = f'[environment]\nkind = "{name}"\n'
        learner = "[learner]\n"
    # A candidate's `history` is the environment's (`[environment] history`): one file per history.
    groups: dict[int | None, list[str]] = {}
    for c in candidates:
        groups.setdefault(CANDIDATES[c][1].get("history"), []).append(c)
    for seed, (history, group) in ((s, g) for s in seeds for g in groups.items()):
        suffix = "" if history is None else f"-history-{history}"
        text = f'name = "sweep"\nruns = 1\nepisodes = {args.episodes}\nseed = {seed}\n{env}'
        text += ("" if history is None else f"history = {history}\n") + learner
        for c in group:
            options, settings = CANDIDATES[c]
            settings = {k: v for k, v in settings.items() if k != "history"}
            text += f'[[agents]]\nname = "{c}"\n{options_toml(options)}[agents.learner]\n{learner_toml(settings)}'
        exp = work / f"seed-{seed}{suffix}.toml"
        exp.write_text(text)
        out = work / f"seed-{seed}{suffix}"
        start = time.perf_counter()
        cmd = [args.ooi, "run", str(exp), "--out", str(out), "--jobs", str(args.jobs), "--quiet", "--resume"]
        r = subprocess.run(cmd, capture_output=True, text=True)
        if r.returncode != 0:
            for c in group:
                rows.append({"task": task, "candidate": c, "seed": seed, "note": f"ooi run: {r.stderr.strip()[-300:]}"})
            continue
        summary = json.loads((out / "summary.json").read_text())
        speed = {a["name"]: a["episodes_per_second"] for a in summary["agents"]}
        finals = {a["name"]: a["final_mean"] for a in summary["agents"]}
        for c in group:
            csv_rows = (out / "runs" / c / "run-0.csv").read_text().splitlines()[1:]
            lengths = [int(line.split(",")[2]) for line in csv_rows]
            row = {"task": task, "candidate": c, "seed": seed, "episodes": args.episodes, "steps": sum(lengths),
                   "level": finals[c], "seconds": time.perf_counter() - start,
                   "steps_per_s": speed[c] * sum(lengths) / max(1, len(lengths)), "valued_by": "last 10%"}
            if kind == "pomdp":
                cmd = [args.ooi, "evaluate", "--pomdp", str(path), "--agent", str(out), "--agent-name", c,
                       "--episodes", "2000"]
                e = subprocess.run(cmd, capture_output=True, text=True)
                if "give --monte-carlo" in e.stderr:
                    # An LSTM, or a window of the history, has no exact value: its value by replayed episodes alone.
                    e = subprocess.run(cmd + ["--monte-carlo"], capture_output=True, text=True)
                # The greedy policy (the most probable choice at every decision), by replay too.
                g = subprocess.run(cmd + ["--monte-carlo", "--greedy"], capture_output=True, text=True)
                greedy = re.search(r"^monte-carlo: (\S+)", g.stdout, re.M)
                if greedy:
                    row["monte_carlo_greedy"] = float(greedy.group(1))
                exact = re.search(r"^exact: (\S+)", e.stdout, re.M)
                mc = re.search(r"^monte-carlo: (\S+)", e.stdout, re.M)
                if exact:
                    row["exact"] = float(exact.group(1))
                if mc:
                    row["monte_carlo"] = float(mc.group(1))
                if not exact:
                    row["note"] = f"not valued exactly: {e.stderr.strip()[-200:]}"
            rows.append(row)
            print_row(row)


def group_means(returns: list[float], lengths: list[int], batch: int) -> list[tuple[int, float]]:
    """POPGym's groups: consecutive episodes, one group closed by the episode that brings it to `batch` steps;
    each filled group's last env step and mean return (a last, unfilled group is left out)."""
    out, acc, total, group = [], 0, 0, []
    for r, n in zip(returns, lengths):
        group.append(r)
        acc += n
        total += n
        if acc >= batch:
            out.append((total, sum(group) / len(group)))
            acc, group = 0, []
    return out


def mmer(returns: list[float], lengths: list[int], batch: int) -> float:
    """POPGym's max-mean episodic return: the best mean return over consecutive episodes holding `batch` steps
    (a run shorter than one group: its mean return)."""
    means = [m for _, m in group_means(returns, lengths, batch)]
    if means:
        return max(means)
    return sum(returns) / len(returns) if returns else math.nan


def popgym_options(options: str | None, action_space, seed: int):
    """A candidate's option set over a POPGym env's (flattened) actions; None for the default agent."""
    import numpy as np

    import ooi

    if options is None:
        return None
    if options == "primitive":
        return ooi.OptionSet([ooi.Option("act", policy="learned", ends="always")])
    kind, n = options.split("-")
    if kind == "learned":
        return ooi.OptionSet.learned(int(n))
    n_actions = int(np.prod(action_space.nvec)) if hasattr(action_space, "nvec") else int(action_space.n)
    drawn = ooi.OptionSet.random(int(n), n_actions, seed)
    return drawn if kind == "random" else drawn.without_oois()


def run_popgym_task(args, task: str, candidates: list[str], seeds: list[int], rows: list[dict]) -> None:
    import gymnasium as gym
    import numpy as np
    import popgym.envs as pe

    import ooi

    name = task.split(":", 1)[1]
    cls = next((c for c, spec in pe.ALL_EASY.items() if spec["id"] == f"popgym-{name}-v0"), None)
    if cls is None:
        known = ", ".join(sorted(spec["id"][len("popgym-"):-len("-v0")] for spec in pe.ALL_EASY.values()))
        raise SystemExit(f"--tasks: {task}: not a POPGym Easy env this popgym has (the Labyrinth envs need "
                         f"mazelib installed, python/bench/README-memory.md); known: {known}")

    class Count(gym.Wrapper):
        """Counts each episode's steps (POPGym's MMER groups episodes by steps)."""

        def reset(self, **kw):
            self.lengths.append(0)
            return self.env.reset(**kw)

        def step(self, a):
            self.lengths[-1] += 1
            return self.env.step(a)

    env = cls()
    env.action_space.seed(0)
    rand, steps, start = [], 0, time.perf_counter()
    for k in range(100):
        env.reset(seed=k)
        done, ret = False, 0.0
        while not done:
            _, r, term, trunc, _ = env.step(env.action_space.sample())
            ret += float(r)
            steps += 1
            done = term or trunc
        rand.append(ret)
    # The env's own pace with random actions, the limit of any learner's env steps/s.
    random_rate = steps / (time.perf_counter() - start)
    for seed in seeds:
        for c in candidates:
            options, settings = CANDIDATES[c]
            counted = Count(cls())
            counted.lengths = []
            # A candidate's `history` is ooi.History over the env (the file tasks' `[environment] history`).
            settings = dict(settings)
            history = settings.pop("history", None)
            env = counted if history is None else ooi.History(counted, history)
            opts = popgym_options(options, env.action_space, seed)
            start = time.perf_counter()
            try:
                learner = ooi.Learner(opts, env.observation_space, env.action_space, seed=seed, **settings)
                returns: list[float] = []
                shown = time.perf_counter()
                # In chunks until the budget: --steps env steps, or --episodes episodes.
                while (sum(counted.lengths) < args.steps) if args.steps else (len(returns) < args.episodes):
                    chunk = 100 if args.steps else min(1000, args.episodes - len(returns))
                    got = [float(x) for x in learner.learn(env, episodes=chunk, progress=False)]
                    returns += got
                    if time.perf_counter() - shown > 60:  # a long run says where it is, once a minute
                        shown = time.perf_counter()
                        done = f"{sum(counted.lengths):,} of {args.steps:,} steps" if args.steps else \
                            f"{len(returns):,} of {args.episodes:,} episodes"
                        print(f"{task} {c} seed {seed}: {done}, last {len(got)} episodes' mean return "
                              f"{np.mean(got):.3f}", file=sys.stderr, flush=True)
            except Exception as e:  # reported; the sweep goes on
                rows.append({"task": task, "candidate": c, "seed": seed, "note": f"failed: {type(e).__name__}: {e}"})
                print(rows[-1], flush=True)
                continue
            seconds = time.perf_counter() - start
            lengths = counted.lengths[:len(returns)]
            # The learning curve, an episode a row (pandas reads it), for MMER's groups or a plot.
            curve = Path(args.out) / f"curve-{name}-{c}-seed-{seed}.csv"
            with open(curve, "w", newline="") as f:
                w = csv.writer(f)
                w.writerow(["episode", "steps", "return"])
                w.writerows((i, n, f"{r:.6g}") for i, (n, r) in enumerate(zip(lengths, returns)))
            tail = returns[-max(1, len(returns) // 10):]
            row = {"task": task, "candidate": c, "seed": seed, "episodes": len(returns), "steps": sum(lengths),
                   "level": float(np.mean(tail)), "mmer": mmer(returns, lengths, args.batch),
                   "random": float(np.mean(rand)), "seconds": seconds, "steps_per_s": sum(lengths) / seconds,
                   "random_steps_per_s": random_rate, "valued_by": "last 10%"}
            rows.append(row)
            print_row(row)


def print_row(row: dict) -> None:
    def fmt(v):
        return f"{v:.3f}" if isinstance(v, float) else str(v)
    print("  ".join(f"{k}={fmt(row.get(k, ''))}" for k in ("task", "candidate", "seed", "level", "mmer",
                                                           "steps_per_s", "valued_by")), flush=True)


def table(rows: list[dict], candidates: list[str]) -> str:
    """The Markdown table: a task a row, a candidate a column (mean over seeds), then each candidate's mean
    score over the tasks, the winner first."""
    tasks = sorted({r["task"] for r in rows})
    level = {}
    for t in tasks:
        for c in candidates:
            xs = [r["level"] for r in rows if r["task"] == t and r["candidate"] == c and "level" in r]
            level[t, c] = sum(xs) / len(xs) if xs else math.nan
    score = {c: [] for c in candidates}
    for t in tasks:
        known = [level[t, c] for c in candidates if not math.isnan(level[t, c])]
        if not known:
            continue
        rand = [r["random"] for r in rows if r["task"] == t and r.get("random") not in (None, "")]
        lo = min(rand[0], min(known)) if rand else min(known)
        hi = max(BEST_KNOWN.get(t, max(known)), max(known))
        for c in candidates:
            if not math.isnan(level[t, c]) and hi > lo:
                score[c].append((level[t, c] - lo) / (hi - lo))
    mean_score = {c: (sum(s) / len(s) if s else math.nan) for c, s in score.items()}
    order = sorted(candidates, key=lambda c: -mean_score[c] if not math.isnan(mean_score[c]) else math.inf)
    head = "| task | " + " | ".join(f"`{c}`" for c in order) + " | best known |\n"
    head += "|---" * (len(order) + 2) + "|\n"
    body = "".join(f"| {t} | " + " | ".join(f"{level[t, c]:.3f}" for c in order)
                   + f" | {BEST_KNOWN.get(t, '–')} |\n" for t in tasks)
    body += "| **mean score** | " + " | ".join(f"**{mean_score[c]:.3f}**" for c in order) + " | 1 |\n"
    return head + body + f"\nWinner: `{order[0]}`; runners-up: " + ", ".join(f"`{c}`" for c in order[1:3]) + "\n"


def main() -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--ooi", default="target/ci/ooi", help="the ooi binary (for pomdp: and paper: tasks)")
    p.add_argument("--out", required=True, help="directory for the runs, sweep.csv and sweep.md")
    p.add_argument("--tasks", required=True, help="comma-separated pomdp:FILE, paper:NAME, popgym:NAME")
    p.add_argument("--candidates", default=",".join(CANDIDATES), help=f"of: {', '.join(CANDIDATES)}")
    p.add_argument("--seeds", default="1,2")
    p.add_argument("--episodes", type=int, default=4000, help="episodes per run (file tasks; popgym without --steps)")
    p.add_argument("--steps", type=int, default=0, help="popgym: env steps per run instead of episodes")
    p.add_argument("--batch", type=int, default=65536, help="popgym: steps per MMER group")
    p.add_argument("--jobs", type=int, default=1)
    args = p.parse_args()
    candidates = args.candidates.split(",")
    unknown = [c for c in candidates if c not in CANDIDATES]
    if unknown:
        p.error(f"--candidates: unknown {unknown[0]!r}; the candidates are: {', '.join(CANDIDATES)}")
    seeds = [int(s) for s in args.seeds.split(",")]
    os.makedirs(args.out, exist_ok=True)
    rows: list[dict] = []
    path = Path(args.out) / "sweep.csv"
    for task in args.tasks.split(","):
        kind = task.split(":", 1)[0]
        if kind in ("pomdp", "paper"):
            run_file_task(args, task, candidates, seeds, rows)
        elif kind == "popgym":
            run_popgym_task(args, task, candidates, seeds, rows)
        else:
            p.error(f"--tasks: {task!r}: expected pomdp:FILE, paper:NAME or popgym:NAME")
        with open(path, "w", newline="") as f:  # after every task: a stopped sweep keeps what it measured
            w = csv.DictWriter(f, FIELDS)
            w.writeheader()
            for r in rows:
                w.writerow({k: (f"{v:.4f}" if isinstance(v, float) else v) for k, v in r.items()})
    (Path(args.out) / "sweep.md").write_text(table(rows, candidates))
    print(table(rows, candidates))
    return 0


if __name__ == "__main__":
    sys.exit(main())

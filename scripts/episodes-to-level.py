#!/usr/bin/env python3
"""Final level and episodes to a level, per agent, from an `ooi run` results directory.

    scripts/episodes-to-level.py RESULTS-DIR LEVEL [--window W]

For each agent of `summary.json`: the final level (`final_mean` ± `final_std`,
the mean over runs of each run's mean return over its last 10% of episodes)
and the first episode at which the mean curve over runs, smoothed by a
trailing moving average of W episodes (default: 1% of the episodes), reaches
LEVEL (for "90% of the optimum", pass 0.9 × the optimum). Prints a Markdown
table. Standard library only.
"""

import argparse
import csv
import json
from pathlib import Path


def mean_curve(agent_dir: Path) -> list[float]:
    runs = []
    for path in sorted(agent_dir.glob("run-*.csv")):
        with path.open() as f:
            runs.append([float(row["return"]) for row in csv.DictReader(f)])
    n = min(len(r) for r in runs)
    return [sum(r[e] for r in runs) / len(runs) for e in range(n)]


def first_reaching(curve: list[float], level: float, window: int) -> int | None:
    total = 0.0
    for e, x in enumerate(curve):
        total += x
        if e >= window:
            total -= curve[e - window]
        if e + 1 >= window and total / window >= level:
            return e + 1
    return None


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("results", type=Path)
    p.add_argument("level", type=float)
    p.add_argument("--window", type=int, default=0)
    a = p.parse_args()
    summary = json.loads((a.results / "summary.json").read_text())
    print(f"| agent | final level | episodes to {a.level:g} |")
    print("|---|---|---|")
    for agent in summary["agents"]:
        curve = mean_curve(a.results / "runs" / agent["name"])
        window = a.window or max(1, len(curve) // 100)
        reached = first_reaching(curve, a.level, window)
        at = f"{reached:,}" if reached is not None else f"not by {len(curve):,}"
        print(f"| `{agent['name']}` | {agent['final_mean']:.2f} ± {agent['final_std']:.2f} | {at} |")


if __name__ == "__main__":
    main()

"""POPGym learning curves as POPGym scores them: the mean return of each group of consecutive episodes holding
``--batch`` env steps (MMER is the best of these), from the curve files ``defaults_sweep.py`` writes.

Not part of CI (pandas and matplotlib, in the bench venv). Writes one CSV row per group (``task,candidate,
seed,steps,mean_return``: pandas reads it) and, with ``--plot``, one panel per task, a line per run:

    python python/bench/mmer_curves.py /tmp/p15m/curve-*.csv --out docs/sweep/popgym-15m-curves.csv \\
        --plot docs/popgym-15m.png
"""

from __future__ import annotations

import argparse
import re
import sys
from pathlib import Path

import pandas as pd

# The script's folder is on sys.path when it runs as `python python/bench/mmer_curves.py`.
from defaults_sweep import group_means


def groups(curve: pd.DataFrame, batch: int) -> pd.DataFrame:
    """Each group's last step and mean return, as ``defaults_sweep.mmer`` groups them."""
    rows = group_means(list(curve["return"]), list(curve["steps"]), batch)
    return pd.DataFrame(rows, columns=["steps", "mean_return"])


def main() -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("curves", nargs="+", help="curve-NAME-CANDIDATE-seed-S.csv files")
    p.add_argument("--out", required=True, help="the groups' CSV")
    p.add_argument("--batch", type=int, default=65536, help="env steps a group (POPGym's 65,536)")
    p.add_argument("--plot", help="a PNG: one panel per task")
    args = p.parse_args()
    parts = []
    for f in args.curves:
        m = re.fullmatch(r"curve-(.+?)-(.+)-seed-(\d+)\.csv", Path(f).name)
        if not m:
            p.error(f"{f}: expected a name curve-NAME-CANDIDATE-seed-S.csv, as defaults_sweep.py writes")
        g = groups(pd.read_csv(f), args.batch)
        g.insert(0, "seed", int(m.group(3)))
        g.insert(0, "candidate", m.group(2))
        g.insert(0, "task", m.group(1))
        parts.append(g)
        print(f"{m.group(1)} {m.group(2)} seed {m.group(3)}: MMER {g['mean_return'].max():.4f} over "
              f"{len(g)} groups", flush=True)
    table = pd.concat(parts, ignore_index=True)
    table.to_csv(args.out, index=False, float_format="%.4f")
    if args.plot:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt

        tasks = sorted(table["task"].unique())
        fig, axes = plt.subplots(1, len(tasks), figsize=(4.2 * len(tasks), 3.4), squeeze=False)
        for ax, task in zip(axes[0], tasks):
            for (c, s), g in table[table["task"] == task].groupby(["candidate", "seed"]):
                ax.plot(g["steps"] / 1e6, g["mean_return"], label=f"{c} (seed {s})", lw=1)
            ax.set_title(task)
            ax.set_xlabel("env steps (millions)")
            ax.set_ylabel(f"mean return of {args.batch:,} steps")
            ax.legend(fontsize=7)
        fig.tight_layout()
        fig.savefig(args.plot, dpi=110)
    return 0


if __name__ == "__main__":
    sys.exit(main())

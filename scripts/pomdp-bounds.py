#!/usr/bin/env python3
"""The bounds-and-solve table of docs/pomdp-table.md from what
scripts/pomdp-bounds.sh left in OUT, beside the trained agents of
docs/pomdp-table.csv.

    scripts/pomdp-bounds.py OUT [docs/pomdp-table.csv] > table.md

A K-node controller "reaches the lower bound" when its exact value (episodes
begin with an observation, as `ooi solve` and `ooi evaluate --fsc` value
them) is at least `lower-x0` less 0.1% of |lower-x0| (at least 1e-3): the
lower bound is Perseus's and HSVI's, itself a policy's value. Only the
standard library: the script runs where the tables are made.
"""

import csv
import sys


def num(s):
    try:
        return float(s)
    except (TypeError, ValueError):
        return None


def fmt(v, digits=3):
    return "–" if v is None else f"{v:.{digits}f}"


def main() -> int:
    if len(sys.argv) < 2:
        print(__doc__, file=sys.stderr)
        return 2
    out = sys.argv[1]
    agents_csv = sys.argv[2] if len(sys.argv) > 2 else "docs/pomdp-table.csv"
    rows = list(csv.DictReader(open(f"{out}/pomdp-bounds.csv", newline="")))
    agents = {r["problem"]: r for r in csv.DictReader(open(agents_csv, newline=""))}
    ks = [c.split("_")[1] for c in rows[0].keys() if c.startswith("solve_")] if rows else []
    head = ["problem", "\\|S\\|", "lower", "upper (least)", "gap", "points", "lower-x0", "upper-x0", "s"]
    head += [f"solve K={k}" for k in ks] + ["nodes to reach lower-x0", "random OOIs (`random-4`)"]
    print("| " + " | ".join(head) + " |")
    print("|" + "---|" * len(head))
    reached = {k: 0 for k in ks}
    counted = 0
    for r in rows:
        if num(r["lower"]) is None:
            continue
        counted += 1
        lx = num(r["lower_x0"])
        tol = max(1e-3, 1e-3 * abs(lx)) if lx is not None else None
        cells = [r["problem"], r["states"], fmt(num(r["lower"])), fmt(num(r["upper"])), fmt(num(r["gap"]), 4)]
        cells += [r["points"] or "–", fmt(lx), fmt(num(r["upper_x0"])), fmt(num(r["bounds_seconds"]), 1)]
        first, ran = None, []
        for k in ks:
            v = num(r[f"solve_{k}"])
            if v is not None:
                ran.append(k)
            hit = v is not None and lx is not None and v >= lx - tol
            if hit:
                reached[k] += 1
                first = first or k
            cells.append(("**" + fmt(v) + "**") if hit else fmt(v))
        cells.append(first if first else f"more than {ran[-1]}" if ran else "–")
        a = agents.get(r["problem"], {})
        cells.append(fmt(num(a.get("random_oois"))))
        print("| " + " | ".join(cells) + " |")
    print()
    print(
        f"{counted} problems with bounds; a K-node controller reaches `lower-x0` (bold) on "
        + ", ".join(f"{reached[k]} at K={k}" for k in ks)
        + "."
    )
    noted = [r for r in rows if num(r["lower"]) is not None and r["note"]]
    if noted:
        print()
        print("Notes: " + "; ".join(f"`{r['problem']}`: {r['note']}" for r in noted) + ".")
    left = [r for r in rows if num(r["lower"]) is None]
    undiscounted = [r["problem"] for r in left if r["note"].startswith("discount 1")]
    if undiscounted:
        print()
        print(f"Left out for their discount of 1 (an infinite-horizon bound needs a discount below 1), {len(undiscounted)}: "
              + ", ".join(f"`{p}`" for p in sorted(undiscounted)) + ".")
    others = [r for r in left if r["problem"] not in undiscounted]
    if others:
        print()
        print("Left out: " + "; ".join(f"`{r['problem']}` ({r['note']})" for r in others) + ".")
    return 0


if __name__ == "__main__":
    sys.exit(main())

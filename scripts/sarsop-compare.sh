#!/usr/bin/env bash
# `ooi bounds` against SARSOP's `pomdpsol` on the same files (issue 32).
#
#     scripts/sarsop-compare.sh POMDPSOL DIR BOUNDS_CSV [OUT]
#
# POMDPSOL: a `pomdpsol` built from SARSOP's public source (AdaCompNUS/sarsop,
# `src/`: `make pomdpsol`; with gcc 10 or later link it with
# LDFLAGS="-L. -Wl,--allow-multiple-definition", as its parser defines two
# globals twice). Not a dependency of ooi: nothing of it is in this
# repository. DIR: the `.pomdp` files. BOUNDS_CSV: what scripts/pomdp-bounds.sh
# wrote (ooi's lower and upper bounds at b₀ and their time). Runs
# `pomdpsol --timeout TIMEOUT` (default 20 s, the issue's) on each problem of
# PROBLEMS and writes OUT/sarsop.csv (default results/sarsop): SARSOP's last
# lower and upper bounds beside ooi's, and whether ooi's lower is at least
# SARSOP's lower − 1% and ooi's upper at most SARSOP's upper + 1% (of |SARSOP's|).
set -uo pipefail
repo=$(cd "$(dirname "$0")/.." && pwd)
pomdpsol=$(realpath "${1:?usage: scripts/sarsop-compare.sh POMDPSOL DIR BOUNDS_CSV [OUT]}")
dir=$(realpath "${2:?usage: scripts/sarsop-compare.sh POMDPSOL DIR BOUNDS_CSV [OUT]}")
bounds=$(realpath "${3:?usage: scripts/sarsop-compare.sh POMDPSOL DIR BOUNDS_CSV [OUT]}")
out=$(realpath -m "${4:-$repo/results/sarsop}")
timeout=${TIMEOUT:-20}
problems=${PROBLEMS:-"tiger.95 4x3.95 cheese.95 shuttle.95 paint.95 parr95.95 stand-tiger.95 4x5x2.95 network hallway hallway2 tiger-grid"}
mkdir -p "$out"
rows="$out/sarsop.tsv"
: >"$rows"
for p in $problems; do
  file=$(find "$dir" -maxdepth 1 -type f \( -name "$p.pomdp" -o -name "$p.POMDP" \) | head -1)
  if [[ -z $file ]]; then
    echo "$p: no $p.pomdp or $p.POMDP in $dir" >&2
    continue
  fi
  start=$(date +%s.%N)
  (cd "$out" && nice "$pomdpsol" --timeout "$timeout" -o "$p.policy" "$file") >"$out/$p.log" 2>&1
  end=$(date +%s.%N)
  # The last row of SARSOP's progress table: time, trials, backups, lower, upper, …
  read -r lower upper < <(awk '/^ *[0-9.]+ +[0-9]+ +[0-9]+ +[-0-9.e+]+ +[-0-9.e+]+ / {l = $4; u = $5} END {print l, u}' "$out/$p.log")
  printf '%s\t%s\t%s\t%s\n' "$p" "$lower" "$upper" "$(python3 -c "print(round($end - $start, 2))")" >>"$rows"
  echo "$p: SARSOP lower $lower upper $upper" >&2
done
python3 - "$rows" "$bounds" "$out/sarsop.csv" "$timeout" <<'EOF'
import csv, sys
rows, bounds, path, timeout = sys.argv[1:]
ooi = {r["problem"]: r for r in csv.DictReader(open(bounds))}
with open(path, "w", newline="") as f:
    w = csv.writer(f)
    w.writerow(["problem", "sarsop_lower", "sarsop_upper", "sarsop_seconds", "sarsop_timeout", "ooi_lower",
                "ooi_upper", "ooi_seconds", "lower_within_1pct", "upper_within_1pct"])
    for line in open(rows):
        p, sl, su, ss = line.rstrip("\n").split("\t")
        o = ooi.get(p, {})
        ol, ou = o.get("lower", ""), o.get("upper", "")
        ok_l = ok_u = ""
        if sl and ol:
            ok_l = float(ol) >= float(sl) - 0.01 * abs(float(sl))
        if su and ou:
            ok_u = float(ou) <= float(su) + 0.01 * abs(float(su))
        w.writerow([p, sl, su, ss, timeout, ol, ou, o.get("bounds_seconds", ""), ok_l, ok_u])
print(open(path).read(), end="")
EOF

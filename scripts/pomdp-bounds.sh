#!/usr/bin/env bash
# The bounds-and-solve columns of docs/pomdp-table.md (issue 32): for every
# `.pomdp`/`.POMDP` file of DIR with a discount below 1 and at most
# MAX_STATES states, `ooi bounds` (the sawtooth upper bound, the lower bound
# and their gap, within SECONDS) and `ooi solve` at each K of NODES (the
# K-node controller's exact value, within SOLVE_SECONDS each).
#
#     scripts/pomdp-bounds.sh DIR [OUT]     # OUT defaults to results/pomdp-bounds
#
# Writes OUT/pomdp-bounds.csv (one row per file; a file left out has its
# reason in `note`) and OUT/<problem>/ (bounds.txt, bounds.err, and
# solve-K/ with the controller and its experiment file).
# scripts/pomdp-bounds.py OUT docs/pomdp-table.csv then prints the Markdown
# table of docs/pomdp-table.md's bounds section.
# Settings, by environment variable (defaults in brackets):
#   OOI [target/ci/ooi]  MAX_STATES [2000]  BOUNDS_SECONDS [30]  SOLVE_SECONDS [10]
#   NODES ["2 4 8"]  ONLY: a regular expression on the file's name
set -uo pipefail
repo=$(cd "$(dirname "$0")/.." && pwd)
dir=$(realpath "${1:?usage: scripts/pomdp-bounds.sh DIR [OUT]}")
out=$(realpath -m "${2:-$repo/results/pomdp-bounds}")
ooi=$(realpath "${OOI:-$repo/target/ci/ooi}")
max_states=${MAX_STATES:-2000} seconds=${BOUNDS_SECONDS:-30}
solve_seconds=${SOLVE_SECONDS:-10} nodes=${NODES:-"2 4 8"} only=${ONLY:-.}
mkdir -p "$out"
csv="$out/pomdp-bounds.csv"
{
  printf 'problem,states,actions,observations,gamma,lower,upper,gap,points,lower_x0,upper_x0,bounds_seconds'
  for k in $nodes; do printf ',solve_%s' "$k"; done
  printf ',note\n'
} >"$csv"

# states actions observations discount of a Cassandra file.
header() { python3 "$repo/scripts/pomdp-header.py" "$1"; }

# A CSV field: quoted, its quotes doubled.
q() { local s=${1//\"/\"\"}; printf '"%s"' "$s"; }

mapfile -t files < <(find "$dir" -maxdepth 1 -type f \( -name '*.pomdp' -o -name '*.POMDP' \) -printf '%s %p\n' |
  sort -n | cut -d' ' -f2- | grep -E "/[^/]*($only)[^/]*$")
for file in "${files[@]}"; do
  base=$(basename "$file")
  problem=${base%.*}
  read -r ns na no gamma < <(header "$file")
  work="$out/$problem"
  mkdir -p "$work"
  note=""
  if ! python3 -c "import sys; sys.exit(0 if float('$gamma') < 1 else 1)" 2>/dev/null; then
    note="discount $gamma: an infinite-horizon bound needs a discount below 1"
  elif [[ $ns -gt $max_states ]]; then
    note="$ns states, above the limit of $max_states"
  fi
  if [[ -n $note ]]; then
    echo "$base: left out: $note" >&2
    printf '%s,%s,%s,%s,%s,,,,,,,,' "$problem" "$ns" "$na" "$no" "$gamma" >>"$csv"
    for _ in $nodes; do printf ',' >>"$csv"; done
    printf '%s\n' "$(q "$note")" >>"$csv"
    continue
  fi
  t0=$(date +%s.%N)
  nice "$ooi" bounds --pomdp "$file" --seconds "$seconds" >"$work/bounds.txt" 2>"$work/bounds.err"
  status=$?
  t1=$(date +%s.%N)
  if [[ $status -ne 0 ]]; then
    note="ooi bounds: $(tail -1 "$work/bounds.err")"
    echo "$base: left out: $note" >&2
    printf '%s,%s,%s,%s,%s,,,,,,,,' "$problem" "$ns" "$na" "$no" "$gamma" >>"$csv"
    for _ in $nodes; do printf ',' >>"$csv"; done
    printf '%s\n' "$(q "$note")" >>"$csv"
    continue
  fi
  # upper: the least of the sawtooth, FIB and QMDP lines (the sawtooth one
  # when it is there); points: the sawtooth's.
  read -r lower upper gap points lower_x0 upper_x0 < <(awk '
    function least(a, b) { return a == "" || b + 0 < a + 0 ? b : a }
    /^upper: / {u = least(u, $2)} /^upper-x0: / {ux = least(ux, $2)}
    /^upper: .*sawtooth/ {match($0, /[0-9]+ points/); p = substr($0, RSTART, RLENGTH - 7)}
    /^lower: / {l = $2} /^lower-x0: / {lx = $2} /^gap: / {g = $2}
    function or_na(v) { return v == "" ? "NA" : v }
    END {print or_na(l), or_na(u), or_na(g), or_na(p), or_na(lx), or_na(ux)}' "$work/bounds.txt")
  values=()
  for k in $nodes; do
    rm -rf "$work/solve-$k"
    if v=$(nice "$ooi" solve --pomdp "$file" --nodes "$k" --seconds "$solve_seconds" --out "$work/solve-$k" \
      2>"$work/solve-$k.err" | awk '/^value: / {print $2}') && [[ -n $v ]]; then
      values+=("$v")
    else
      values+=("")
      why=$(tail -1 "$work/solve-$k.err")
      why=${why#error: }
      why=${why#"$file: --nodes $k: "}
      note="${note:+$note; }K=$k: $why"
    fi
  done
  fields=()
  for v in "$lower" "$upper" "$gap" "$points" "$lower_x0" "$upper_x0"; do fields+=("${v/#NA/}"); done
  secs=$(python3 -c "print(round($t1 - $t0, 2))")
  line="$problem,$ns,$na,$no,$gamma,$(IFS=,; echo "${fields[*]}"),$secs,$(IFS=,; echo "${values[*]}"),$(q "$note")"
  echo "$line" >>"$csv"
  echo "$base: lower $lower upper $upper gap $gap (${secs} s); solve ${values[*]}" >&2
done
echo "wrote $csv" >&2

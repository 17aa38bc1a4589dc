#!/usr/bin/env bash
# The table of docs/pomdp-table.md: for every `.pomdp`/`.POMDP` file of DIR
# with a discount below 1 and at most MAX_STATES states, the bounds on the
# optimum (`ooi bounds`) and the exact value (`ooi evaluate --agent`) of three
# agents trained by `ooi run` at the file's discount: random OOIs over
# learned options, the same options without OOIs, and `alternate-2`.
#
#     scripts/pomdp-table.sh DIR [OUT]      # OUT defaults to results/pomdp-table
#
# Writes OUT/pomdp-table.csv (one row per file, skipped files with their
# reason), OUT/pomdp-table-runs.csv (one row per agent and run),
# OUT/pomdp-table.md (the Markdown table; both by scripts/pomdp-table.py, which
# also checks the figures) and OUT/<problem>/ (the experiment file, the results
# of `ooi run`, the outputs of `ooi bounds` and `ooi evaluate`). Published
# values come from docs/pomdp-published.csv. Files run smallest first.
# Settings, by environment variable (defaults in brackets):
#   OOI [target/ci/ooi]  MAX_STATES [2000]  RUNS [3]  EPISODES [4000]
#   OPTIONS [4]: options of the random-OOI agents (random-OPTIONS)
#   BELIEFS [500]: Perseus's belief set
#   MC [2000]: episodes of the Monte-Carlo check (fewer where γ is near 1: at
#     most 2·10⁶ steps, episodes run until γ^t < 1e-9)
#   LIMIT [600]: seconds `ooi bounds` or `ooi run` may take before it is stopped
#   EVAL_LIMIT [120]: seconds one `ooi evaluate --agent` may take; past it the
#     problem's agents are left unvalued (noted in the table)
#   ONLY: a regular expression; only the files whose name matches
set -uo pipefail
repo=$(cd "$(dirname "$0")/.." && pwd)
dir=$(realpath "${1:?usage: scripts/pomdp-table.sh DIR [OUT]}")
out=$(realpath -m "${2:-$repo/results/pomdp-table}")
ooi=$(realpath "${OOI:-$repo/target/ci/ooi}")
max_states=${MAX_STATES:-2000} runs=${RUNS:-3} episodes=${EPISODES:-4000}
n_options=${OPTIONS:-4} beliefs=${BELIEFS:-500} mc=${MC:-2000} limit=${LIMIT:-600}
eval_limit=${EVAL_LIMIT:-120}
only=${ONLY:-.}
mkdir -p "$out"
rows="$out/rows.tsv" per_run="$out/pomdp-table-runs.csv"
: >"$rows"
echo "problem,agent,run,exact,monte_carlo,monte_carlo_se" >"$per_run"

# states actions observations discount of a Cassandra file.
header() { python3 "$repo/scripts/pomdp-header.py" "$1"; }

# Runs "$@" niced under the time limit, stdout to $1.log's caller.
timed() { timeout "$limit" nice "$@"; }

row() { printf '%s\n' "$(IFS=$'\t'; echo "$*")" >>"$rows"; }

mapfile -t files < <(find "$dir" -maxdepth 1 -type f \( -name '*.pomdp' -o -name '*.POMDP' \) -printf '%s %p\n' |
  sort -n | cut -d' ' -f2- | grep -E "/[^/]*($only)[^/]*$")
for file in "${files[@]}"; do
  base=$(basename "$file")
  problem=${base%.*}
  read -r ns na no gamma < <(header "$file")
  work="$out/$problem"
  mkdir -p "$work"
  start=$SECONDS
  # Why a file is left out, or empty.
  skip=""
  if python3 -c "import sys; sys.exit(0 if float('$gamma') < 1 else 1)" 2>/dev/null; then :; else
    skip="discount $gamma: ooi bounds needs a horizon, ooi evaluate --agent a discount below 1"
  fi
  [[ -z $skip && $ns -gt $max_states ]] && skip="$ns states, above the limit of $max_states"
  if [[ -z $skip ]]; then
    timed "$ooi" bounds --pomdp "$file" --beliefs "$beliefs" >"$work/bounds.txt" 2>"$work/bounds.err"
    status=$?
    if [[ $status -eq 124 ]]; then
      skip="ooi bounds took more than ${limit} s"
    elif [[ $status -ne 0 ]]; then
      skip="ooi bounds: $(tail -1 "$work/bounds.err" | tr '\t' ' ')"
    fi
  fi
  if [[ -n $skip ]]; then
    echo "$base: left out: $skip" >&2
    row "$problem" "$ns" "$na" "$no" "$gamma" "skip" "$skip"
    continue
  fi
  b=() # qmdp fib lower qmdp_x0 fib_x0 lower_x0
  # By key: `ooi bounds` also prints the sawtooth lines and the gap.
  while read -r v; do b+=("$v"); done < <(awk '
    /^upper: .*\(qmdp\)/ {q = $2} /^upper: .*\(fib\)/ {f = $2} /^lower:/ {l = $2}
    /^upper-x0: .*\(qmdp\)/ {qx = $2} /^upper-x0: .*\(fib\)/ {fx = $2} /^lower-x0:/ {lx = $2}
    END {print q; print f; print l; print qx; print fx; print lx}' "$work/bounds.txt")
  # Episodes long enough for γ^t to fall to 5%, between 10 and 100 steps.
  max_steps=$(python3 -c "import math; g=float('$gamma'); print(min(100, max(10, math.ceil(math.log(0.05)/math.log(g)))) if g > 0 else 10)")
  cat >"$work/experiment.toml" <<EOT
name = "${problem//[^A-Za-z0-9_-]/-}"
runs = $runs
episodes = $episodes
seed = 1
[environment]
kind = "pomdp"
file = "$file"
max_steps = $max_steps
[learner]
gamma = $gamma
[[agents]]
name = "random-oois"
options = "random-$n_options"
[[agents]]
name = "no-oois"
options = "random-$n_options"
oois = "none"
[[agents]]
name = "alternate-2"
options = "alternate-2"
EOT
  rm -rf "$work/results"
  timed "$ooi" run "$work/experiment.toml" --out "$work/results" --quiet >"$work/run.log" 2>&1
  status=$?
  if [[ $status -ne 0 ]]; then
    reason="ooi run: $(tail -1 "$work/run.log")"
    [[ $status -eq 124 ]] && reason="ooi run took more than ${limit} s"
    echo "$base: $reason" >&2
    row "$problem" "$ns" "$na" "$no" "$gamma" "skip" "$reason"
    continue
  fi
  train=$((SECONDS - start))
  # Fewer Monte-Carlo episodes where they are long (γ^t < 1e-9, as evaluate
  # runs them): at most 2·10⁶ steps per check.
  mc_episodes=$(python3 -c "import math; g=float('$gamma'); h=math.ceil(math.log(1e-9)/math.log(g)) if g > 0 else 1; print(max(100, min($mc, 2000000 // h)))")
  note=""
  for agent in random-oois no-oois alternate-2; do
    for ((k = 0; k < runs; k++)); do
      log="$work/evaluate-$agent-$k"
      exact="" mean="" se=""
      if [[ -z $note ]]; then
        timeout "$eval_limit" nice "$ooi" evaluate --pomdp "$file" --agent "$work/results" --agent-name "$agent" \
          --run "$k" --episodes "$mc_episodes" >"$log.txt" 2>"$log.err"
        status=$?
        if [[ $status -eq 0 ]]; then
          exact=$(awk '$1 == "exact:" {print $2; exit}' "$log.txt")
          read -r mean se < <(awk '$1 == "monte-carlo:" {print $2, $4}' "$log.txt")
        elif [[ $status -eq 124 ]]; then
          # One exact value slower than the limit: the others would be too.
          note="ooi evaluate --agent took more than ${eval_limit} s ($agent, run $k): not valued"
          echo "$base: $note" >&2
        else
          echo "$base: ooi evaluate $agent run $k: $(tail -1 "$log.err")" >&2
        fi
      fi
      echo "$problem,$agent,$k,$exact,$mean,$se" >>"$per_run"
    done
  done
  row "$problem" "$ns" "$na" "$no" "$gamma" "ok" "$note" "${b[@]}" "$max_steps" "$train" "$((SECONDS - start))"
  echo "$base: done in $((SECONDS - start)) s" >&2
done

python3 "$repo/scripts/pomdp-table.py" "$out"

#!/usr/bin/env bash
# Training speed of two ooi binaries on the same agents, in one run of this
# script, alternating so that both see the same machine:
#
#     scripts/bench-compare.sh OLD-ooi NEW-ooi [EPISODES] [REPEATS] [EXPERIMENT:AGENT ...]
#
# For each (experiment, agent) below, each binary trains one run of EPISODES
# episodes on one thread, REPEATS times (alternating old, new); the best CPU
# time (user + system, from /usr/bin/time) of each is kept, and the ratio
# old / new printed. Same seed, so both train the same kind of episodes (an
# LSTM's episodes change once the numbers do, so its lengths are printed).
# EXPERIMENT is a built-in name or a file both binaries can read; by default
# the agents below. Khepera runs a tenth of EPISODES.
set -euo pipefail
old=$1 new=$2 episodes=${3:-3000} repeats=${4:-3}
agents=(
  "treemaze lstm-14" "object-gathering lstm" "duplicated-input lstm" "khepera lstm"
  "treemaze ooi-14" "object-gathering ooi" "duplicated-input ooi"
)
if [ $# -gt 4 ]; then
  agents=()
  for spec in "${@:5}"; do agents+=("${spec%%:*} ${spec#*:}"); done
fi
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
cpu() { # binary experiment agent episodes -> "seconds mean-length"
  rm -rf "$tmp/out"
  /usr/bin/time -f "%U %S" -o "$tmp/time" "$1" run "$2" --agents "$3" --runs 1 --episodes "$4" \
    --jobs 1 --quiet --out "$tmp/out" >/dev/null 2>&1
  read -r u s <"$tmp/time"
  len=$(awk -F, 'NR > 1 { n++; l += $3 } END { printf "%.1f", l / n }' "$tmp/out/runs/$3/run-0.csv")
  awk -v u="$u" -v s="$s" -v l="$len" 'BEGIN { printf "%.2f %s\n", u + s, l }'
}
printf '%-18s %-9s %9s %9s %7s %9s %9s\n' experiment agent "old s" "new s" ratio "old len" "new len"
for spec in "${agents[@]}"; do
  set -- $spec
  n=$episodes
  case $1 in *khepera*) n=$((episodes / 10)) ;; esac
  best_old=1e9 best_new=1e9
  for _ in $(seq "$repeats"); do
    read -r t lo < <(cpu "$old" "$1" "$2" "$n")
    best_old=$(awk -v a="$t" -v b="$best_old" 'BEGIN { print (a < b ? a : b) }')
    read -r t ln < <(cpu "$new" "$1" "$2" "$n")
    best_new=$(awk -v a="$t" -v b="$best_new" 'BEGIN { print (a < b ? a : b) }')
  done
  printf '%-18s %-9s %9.2f %9.2f %6.2fx %9s %9s\n' "$1" "$2" "$best_old" "$best_new" \
    "$(awk -v a="$best_old" -v b="$best_new" 'BEGIN { print a / b }')" "$lo" "$ln"
done

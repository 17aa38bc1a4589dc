#!/usr/bin/env bash
# The paper's experiment files keep their bytes: short runs of every agent of
# the built-in experiments (the continuous ones too), the LSTM variant files
# and a `.pomdp` experiment,
# by two ooi binaries, then `diff -r` of their results (run CSVs, weights,
# behaviour files; not the run-time JSON, whose seconds differ).
#
#     scripts/bytes-check.sh OLD-ooi NEW-ooi [OUT-DIR]
#
# Prints one line per experiment and "identical: N files" at the end, or the
# files that differ (exit 1). Takes about 5 minutes on two cores.
set -euo pipefail
old=$(realpath "$1") new=$(realpath "$2")
out=${3:-$(mktemp -d)}
mkdir -p "$out"
cd "$(dirname "$0")/.."
# name|experiment|runs|episodes
runs=(
  "treemaze|treemaze|2|1500"
  "object-gathering|object-gathering|2|800"
  "duplicated-input|duplicated-input|2|3000"
  "abab|abab|2|1500"
  "khepera|khepera|1|60"
  "dial|dial|2|1500"
  "khepera-continuous|khepera-continuous|1|40"
  "treemaze-lstm|experiments/lstm/treemaze-lstm.toml|1|600"
  "object-gathering-lstm|experiments/lstm/object-gathering-lstm.toml|1|600"
  "duplicated-input-lstm|experiments/lstm/duplicated-input-lstm.toml|1|1500"
  "tiger-random|$out/tiger-random.toml|2|800"
  "cue-corridor|$out/cue-corridor.toml|2|600"
  "ppo-lanes|$out/ppo-lanes.toml|2|1500"
)
# The two user files run with the published quirks set, which were the
# defaults before they learned a user's problem (docs/learner.md).
quirks=$'[learner]\nnormalisation = "batch"\nsingle_option = "train"\n'
sed '/^\[\[options\]\]/,$d' tests/data/cue-corridor.toml >"$out/cue-corridor.toml"
printf '%s\n' "$quirks" >>"$out/cue-corridor.toml"
sed -n '/^\[\[options\]\]/,$p' tests/data/cue-corridor.toml >>"$out/cue-corridor.toml"
# A `.pomdp` file with random OOIs and learned options, with and without OOIs.
cat >"$out/tiger-random.toml" <<EOT
name = "tiger-random"
runs = 2
episodes = 800
[environment]
kind = "pomdp"
file = "$PWD/pomdps/tiger.pomdp"
max_steps = 20
$quirks
[[agents]]
name = "random-ooi-4"
options = "random-4"
[[agents]]
name = "no-ooi-4"
options = "random-4"
oois = "none"
EOT
# PPO with four environments side by side (lanes), memoryless and LSTM.
cat >"$out/ppo-lanes.toml" <<EOT
name = "ppo-lanes"
runs = 2
episodes = 1500
seed = 3
[environment]
kind = "treemaze"
[learner]
algorithm = "ppo"
envs = 4
[[agents]]
name = "ooi-14"
options = "treemaze-14"
[[agents]]
name = "lstm"
options = "treemaze-14"
network = "lstm"
EOT
for bin in old new; do
  b=${!bin}
  for spec in "${runs[@]}"; do
    IFS='|' read -r name exp n eps <<<"$spec"
    exp=${exp//\$out/$out}
    rm -rf "$out/$bin/$name"
    "$b" run "$exp" --runs "$n" --episodes "$eps" --seed 7 --jobs 2 --quiet --out "$out/$bin/$name" \
      >"$out/$bin-$name.log" 2>&1 || { echo "$bin $name failed:"; tail -5 "$out/$bin-$name.log"; exit 1; }
  done
done
status=0 total=0
for spec in "${runs[@]}"; do
  IFS='|' read -r name _ <<<"$spec"
  files=$(cd "$out/old/$name" && find runs -type f ! -regex '.*/run-[0-9]*\.json' | sort)
  count=0
  for f in $files; do
    if cmp -s "$out/old/$name/$f" "$out/new/$name/$f"; then
      count=$((count + 1))
    else
      echo "DIFFERS: $name/$f"
      status=1
    fi
  done
  [ -z "$files" ] && { echo "no result files for $name"; status=1; }
  echo "$name: $count identical"
  total=$((total + count))
done
echo "identical: $total files"
exit $status

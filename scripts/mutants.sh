#!/usr/bin/env bash
# Mutation testing of some modules with cargo-mutants: each mutant (an
# operator swapped, a function body replaced by a default) is built and the
# module's unit tests run against it; a mutant the tests do not catch is a
# behaviour no test pins (or an equivalent mutant: name it with its reason
# in docs/tests-and-ci.md).
#
#     scripts/mutants.sh src/experiment/claim.rs [src/evaluate.rs ...]
#
# One cargo-mutants run per file, one job at a time, in the `mutants`
# profile (incremental, opt-level 1, debug assertions on); the tests run
# are the library's unit tests under the file's module path
# (`experiment::claim` for src/experiment/claim.rs, `agent::` for any file
# of src/agent/, whose tests are in agent/tests.rs); set OOI_MUTANTS_TESTS
# to another test-name filter. OOI_MUTANTS_SKIP leaves out the tests whose
# names contain any of its space-separated words (the test binary's
# `--skip`: a slow learning test that does not exercise the file);
# OOI_MUTANTS_ARGS adds arguments for cargo-mutants itself, split on spaces
# (`--re REGEX` or `--exclude-re REGEX` runs a subset of the file's
# mutants, as `cargo mutants --list -f FILE` names them). A mutant whose
# tests run past OOI_MUTANTS_TIMEOUT seconds (default 120) counts as a
# timeout. Results go to target/mutants/<module>/mutants.out (caught.txt, missed.txt, unviable.txt,
# timeout.txt); the last line per file is the count. Needs
# `cargo install cargo-mutants`. Not run in CI: a module takes minutes to
# an hour on two cores.
set -euo pipefail
cd "$(dirname "$0")/.."
if [[ $# -eq 0 ]]; then
    echo "usage: scripts/mutants.sh src/<module>.rs ..." >&2
    exit 2
fi
command -v cargo-mutants >/dev/null || { echo "error: cargo-mutants missing: cargo install cargo-mutants" >&2; exit 1; }
timeout=${OOI_MUTANTS_TIMEOUT:-120}
# One target directory for every copy cargo-mutants makes, so that the
# dependencies are built once for all files and runs, not once per file
# (the first build of a copy took 13–25 minutes here; mutants build one at
# a time, so they do not collide).
export CARGO_TARGET_DIR=${OOI_MUTANTS_TARGET:-$PWD/target/mutants-build}
for file in "$@"; do
    [[ -f $file ]] || { echo "error: $file: no such file" >&2; exit 2; }
    module=${file#src/}
    module=${module%.rs}
    module=${module%/mod}
    module=${module//\//::}
    filter=${OOI_MUTANTS_TESTS:-$module}
    [[ $module == agent::* && -z ${OOI_MUTANTS_TESTS:-} ]] && filter="agent::"
    out="target/mutants/${module//::/-}"
    mkdir -p "$out"
    skip=()
    for word in ${OOI_MUTANTS_SKIP:-}; do skip+=(--skip "$word"); done
    echo "== $file: tests matching '$filter'${OOI_MUTANTS_SKIP:+, skipping $OOI_MUTANTS_SKIP}" >&2
    status=0
    # shellcheck disable=SC2086 # the extra arguments are split on purpose
    cargo mutants -p ooi -f "$file" --profile mutants --jobs 1 --timeout "$timeout" --output "$out" \
        --cargo-arg=--lib ${OOI_MUTANTS_ARGS:-} -- "$filter" ${skip[@]:+--} "${skip[@]}" || status=$?
    # cargo-mutants exits 2 when mutants were missed, 3 on timeouts: the
    # counts are the result, not a failure of this script.
    [[ $status -le 3 ]] || exit "$status"
    m="$out/mutants.out"
    printf '%s: caught %d, missed %d, unviable %d, timeout %d\n' "$file" \
        "$(wc -l <"$m/caught.txt")" "$(wc -l <"$m/missed.txt")" "$(wc -l <"$m/unviable.txt")" "$(wc -l <"$m/timeout.txt")"
done

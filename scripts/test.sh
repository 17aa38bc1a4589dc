#!/usr/bin/env bash
# Every test, Rust and Python: the README's test command.
#
#   scripts/test.sh           # Rust (cargo test, profile `ci`), then Python (pytest)
#   scripts/test.sh --rust    # the Rust tests only
#
# The Python part (scripts/ci/python.sh) makes a venv in target/ci-venv with
# maturin, gymnasium, numpy, pandas and pytest from PyPI, builds the `ooi`
# wheel from python/ and runs python/tests.
set -euo pipefail
cd "$(dirname "$0")/.."
cargo test --profile ci --locked
if [ "${1:-}" != "--rust" ]; then
    # The wheel builds with its own `wheel` profile (python/pyproject.toml).
    scripts/ci/python.sh
fi

#!/usr/bin/env bash
# The Python part of CI: a venv with what pytest needs, the package built and
# installed from python/ (maturin, as `pip install ./python` does), pytest,
# and the benchmark's quick mode as a smoke test. A few minutes on 2 cores.
#
#   scripts/ci/python.sh            # venv in target/ci-venv (or $OOI_CI_VENV)
#
# Uses the usual cargo environment (CARGO_TARGET_DIR, CARGO_PROFILE_WHEEL_*
# are honoured).
set -euo pipefail
root="$(cd "$(dirname "$0")/../.." && pwd)"
venv="${OOI_CI_VENV:-$root/target/ci-venv}"
python="${PYTHON:-python3}"

if [ ! -x "$venv/bin/python" ]; then
    "$python" -m venv "$venv"
fi
# shellcheck disable=SC1091
. "$venv/bin/activate"
python -m pip install -q --upgrade pip
python -m pip install -q "maturin>=1.16,<2" "gymnasium>=1.0" pytest numpy pandas

# Build the abi3 wheel and install it (with its dependencies) into the venv,
# with the wheel's own profile (`wheel`, set in python/pyproject.toml), as
# `pip install ./python` builds it.
wheels="$(mktemp -d)"
trap 'rm -rf "$wheels"' EXIT
(cd "$root/python" && maturin build --out "$wheels" --interpreter "$venv/bin/python")
python -m pip install -q --force-reinstall --no-deps "$wheels"/ooi-*.whl

# Run from the tests' directory so that `import ooi` is the installed wheel.
cd "$root/python/tests"
python -m pytest -q -p no:cacheprovider .
python "$root/python/bench/bench.py" --quick > /dev/null
echo "python: ok"

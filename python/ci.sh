#!/usr/bin/env bash
# The Python package's CI: a fresh virtual environment, `pip install .` (maturin builds the
# extension into the workspace's target/, so a prior release build is reused), the test
# requirements, then pytest on python/tests against the `undulate` command line, then
# examples/paper.ipynb executed headless (nbclient), failing on any error.
#
#   bash python/ci.sh            # from anywhere; VENV=/path keeps the environment elsewhere
set -euo pipefail
repo="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
venv="${VENV:-$repo/target/py-ci-venv}"
python="${PYTHON:-python3}"

cd "$repo"
rm -rf "$venv"
"$python" -m venv "$venv"
"$venv/bin/python" -m pip install --quiet --upgrade pip
"$venv/bin/python" -m pip install --quiet -r python/requirements-test.txt
# The package itself, built from this checkout as a user would (pip install .).
CARGO_TARGET_DIR="${CARGO_TARGET_DIR:-$repo/target}" "$venv/bin/python" -m pip install --quiet .
# The command line the tests compare against: $UNDULATE_BIN where given (CI passes the one its
# workspace tests built), else a release build of this checkout.
if [ -z "${UNDULATE_BIN:-}" ]; then
  cargo build --release --quiet -p undulate
  export UNDULATE_BIN="$repo/target/release/undulate"
fi
# Run from outside the source tree so that the installed package, not python/undulate, is tested.
cd "$venv"
"$venv/bin/python" -m pytest -q -p no:cacheprovider "$repo/python/tests" "$@"
"$venv/bin/python" "$repo/python/run_notebook.py" "$repo/examples/paper.ipynb"

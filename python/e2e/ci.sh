#!/usr/bin/env bash
# The browser end-to-end test of `undulate serve`: builds the binary (a release build, reused
# when up to date), then runs python/e2e/test_serve.py with pytest against it in Debian's
# headless Chromium through Playwright. Installs nothing: it needs `chromium` (apt) and the
# Python packages `playwright` and `pytest` (pip; Playwright's own browser download is not used).
#
#   bash python/e2e/ci.sh                       # from anywhere
#   UNDULATE_SCREENSHOTS=docs bash python/e2e/ci.sh   # also refresh docs/serve*.png
set -euo pipefail
repo="$(cd "$(dirname "${BASH_SOURCE[0]}")/../.." && pwd)"
cd "$repo"
# The binary under test: $UNDULATE_BIN where given (CI passes the one its workspace tests built),
# else a release build of this checkout.
if [ -z "${UNDULATE_BIN:-}" ]; then
  cargo build --release --quiet -p undulate
  export UNDULATE_BIN="$repo/target/release/undulate"
fi
export CHROMIUM="${CHROMIUM:-/usr/bin/chromium}"
if [ -n "${UNDULATE_SCREENSHOTS:-}" ]; then
  UNDULATE_SCREENSHOTS="$(cd "$UNDULATE_SCREENSHOTS" && pwd)"
  export UNDULATE_SCREENSHOTS
fi
python3 -m pytest -q -s -p no:cacheprovider "$repo/python/e2e" "$@"

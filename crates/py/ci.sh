#!/usr/bin/env bash
# CI for the Python package: a fresh virtual environment in a temporary folder, `pip install` of this
# package (maturin builds the extension from the workspace crates), the test dependencies from PyPI
# (pytest, hypothesis, gym-pusht; gymnasium and numpy come with the package), then pytest. The CLI parity test uses
# the `xtask` binary ($TVBID_XTASK, else built here). Python: $PYTHON, else python3 from PATH.
set -euo pipefail
here="$(cd "$(dirname "$0")" && pwd)"
root="$(cd "$here/../.." && pwd)"
python="${PYTHON:-python3}"
start=$(date +%s)
venv="$(mktemp -d "${TMPDIR:-/tmp}/tvbid-ci.XXXXXX")"
trap 'rm -rf "$venv"' EXIT
"$python" -m venv "$venv"
"$venv/bin/python" -m pip install -q --upgrade pip
"$venv/bin/python" -m pip install -q "$here"
"$venv/bin/python" -m pip install -q pytest hypothesis gym-pusht
echo "py-ci: installed in $(( $(date +%s) - start )) s"
if [ -z "${TVBID_XTASK:-}" ]; then
  (cd "$root" && cargo build --release -q -p xtask)
  export TVBID_XTASK="$root/target/release/xtask"
fi
export PYGAME_HIDE_SUPPORT_PROMPT=1
# From the tests folder, so `import tvbid` is the installed wheel, not the source tree.
(cd "$here/tests" && "$venv/bin/python" -m pytest -q -p no:cacheprovider "$@" .)
echo "py-ci: done in $(( $(date +%s) - start )) s"

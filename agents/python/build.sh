#!/usr/bin/env bash
# Builds a Python agent into a WebAssembly component with the pinned componentize-py
# (requirements.txt), installed once into a virtual environment under the cargo target dir.
#
#   agents/python/build.sh [APP_DIR [OUT.wasm]]
#
# APP_DIR holds `app.py` (default: agents/python/example); `sds_sdk.py` is found there first,
# then beside this script. OUT defaults to <target>/python/py-walker.wasm. The last line printed
# is the component's path. Needs python3 and PyPI (or a pip cache holding the pinned wheel).
set -euo pipefail

here="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
repo="$(cd "$here/../.." && pwd)"
target="${CARGO_TARGET_DIR:-$repo/target}"
mkdir -p "$target"
target="$(cd "$target" && pwd)"
venv="$target/python-venv"
app_dir="$(cd "${1:-$here/example}" && pwd)"
out="${2:-$target/python/py-walker.wasm}"
pin="$(grep -E '^componentize-py==' "$here/requirements.txt")"

# Tests build in parallel; one of them sets the venv up while the others wait.
exec 9>"$target/python-venv.lock"
flock 9
if ! "$venv/bin/componentize-py" --version 2>/dev/null | grep -qxF "componentize-py ${pin#*==}"; then
  python3 -m venv --clear "$venv"
  "$venv/bin/pip" install --quiet --disable-pip-version-check -r "$here/requirements.txt"
fi
flock -u 9

# An active venv would add its site-packages to what the component bundles.
unset VIRTUAL_ENV
mkdir -p "$(dirname "$out")"
# Written beside and renamed, so a reader never sees half a component.
"$venv/bin/componentize-py" -q -d "$repo/agents/wit" -w agent componentize \
  -p "$app_dir" -p "$here" app -o "$out.$$.tmp"
mv "$out.$$.tmp" "$out"
echo "$out"

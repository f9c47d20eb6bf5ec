#!/usr/bin/env bash
# Set up everything motiontune needs on a fresh machine: a local venv with the project installed,
# and every numba kernel compiled into numba's on-disk cache (motioncore/warm.py: minutes on a fresh
# clone, a few seconds once cached), so no first command, server request, job or Dask worker waits
# for a compile.  With --test also the test tools, the optional jsbsim extra and Debian's chromium.
set -euo pipefail
cd "$(dirname "$0")/.."
want_test=0
[ "${1:-}" = "--test" ] && want_test=1

PY=${PYTHON:-python3}
if [ ! -x .venv/bin/python ]; then
  "$PY" -m venv .venv
fi
# exact versions with hashes (refresh: .venv/bin/python scripts/lock.py); the project itself on top
lock="requirements.lock.txt"
[ "$want_test" = 1 ] && lock="requirements-test.lock.txt"
stamp=".venv/.motiontune-installed-$(cat pyproject.toml "$lock" | sha1sum | cut -c1-12)-$want_test"
if [ ! -f "$stamp" ]; then
  .venv/bin/python -m pip install -q --require-hashes -r "$lock"
  .venv/bin/python -m pip install -q --no-deps -e .
  touch "$stamp"
fi
if [ "$want_test" = 1 ] && [ ! -x /usr/bin/chromium ]; then
  if [ "$(id -u)" = 0 ]; then
    apt-get update -qq && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq chromium >/dev/null
  else
    echo "browser tests need /usr/bin/chromium: run 'sudo apt-get update && sudo apt-get install -y chromium'" >&2
    exit 1
  fi
fi
# the cache is numba's default (__pycache__ beside the kernels' sources, or NUMBA_CACHE_DIR if set),
# which every process started from this checkout uses: the CLI, the server, its job workers, Dask workers
.venv/bin/python -m motioncore.warm

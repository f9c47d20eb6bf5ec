#!/usr/bin/env bash
# The test suite: lint, types, then pytest (core, CLI, API on a real server, real Chromium).
#   scripts/test.sh            everything (what .ci/run runs)
#   scripts/test.sh --fast     the fast tier: lint, types and the tests not marked `slow` (core, CLI,
#                              the API in-process through httpx.ASGITransport with a thread job runner;
#                              no server process, no Chromium, no Dask cluster; Hypothesis's ``fast``
#                              profile: a quarter of each property test's examples)
# Further arguments go to pytest.  MOTIONTUNE_TEST_TIMEOUT_FACTOR scales the browser tests' wait
# ceilings (default: the load average per core, tests/browser/mt_browser.py).
set -euo pipefail
cd "$(dirname "$0")/.."
fast=0
if [ "${1:-}" = "--fast" ]; then
  fast=1
  shift
fi
scripts/setup.sh --test
.venv/bin/ruff check motioncore server tests bench examples sample_trajectories
.venv/bin/mypy motioncore server
# the numba kernels were compiled into numba's default cache by setup.sh (motioncore/warm.py), the one
# this process, the servers, their job workers and the Dask workers the tests start all load from
if [ "$fast" = 1 ]; then
  export MOTIONTUNE_HYPOTHESIS=fast   # a quarter of each property test's examples (tests/conftest.py)
  .venv/bin/python -m pytest -q -p no:cacheprovider -m "not slow" "$@"
else
  .venv/bin/python -m pytest -q -p no:cacheprovider "$@"
fi

#!/usr/bin/env bash
# The whole test suite: lint, types, then pytest (core, CLI, API on a real server, real Chromium).
set -euo pipefail
cd "$(dirname "$0")/.."
scripts/setup.sh --test
.venv/bin/ruff check motioncore server tests bench examples sample_trajectories
.venv/bin/mypy motioncore server
.venv/bin/python -m pytest -q -p no:cacheprovider "$@"

#!/usr/bin/env bash
# The main job: the dashboard with the sample data loaded, on the embedded SQLite store in ./data.
set -euo pipefail
cd "$(dirname "$0")/.."
scripts/setup.sh
exec .venv/bin/motiontune serve --data-dir data "$@"

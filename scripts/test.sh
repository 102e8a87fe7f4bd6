#!/usr/bin/env bash
# Runs the whole test suite (creates .venv on first use). Extra arguments go to pytest.
source "$(dirname "${BASH_SOURCE[0]}")/_env.sh"
cd "$UWV_ROOT"
# Lint first (ruff, configured in pyproject.toml): a finding fails the suite like a test.
ruff check . || { echo "uwv: ruff found problems (ruff check . --fix fixes the simple ones)" >&2; exit 1; }
exec python -m pytest "$@"

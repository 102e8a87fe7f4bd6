#!/usr/bin/env bash
# Runs the whole test suite (creates .venv on first use). Extra arguments go to pytest.
source "$(dirname "${BASH_SOURCE[0]}")/_env.sh"
cd "$UWV_ROOT"
exec python -m pytest "$@"

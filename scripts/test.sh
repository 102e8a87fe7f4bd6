#!/usr/bin/env bash
# Runs the whole test suite (creates .venv on first use). Extra arguments go to pytest.
#
# Without arguments the suite runs in two parts: first every test marked neither `alone` nor
# `background`, spread over one pytest worker per core (pytest-xdist; each test has a ROS
# domain of its own, so tests side by side never hear each other), then the `alone` tests one
# after another, with no other test of the normal CPU priority beside them: those that measure
# the wall clock (realtime pacing, latencies, silences) and those that read or change the
# host's /dev/shm as a whole. They leave about 0.8 of the two cores idle, and the `background`
# tests (computation only: no ROS, no clock) use it meanwhile, in one more pytest process at
# the idle CPU priority (SCHED_IDLE: any runnable task of normal priority takes the core from
# it at once); their report follows the alone tests'.
# With arguments it is one plain pytest run, e.g. `./scripts/test.sh -m "not process"` or
# `./scripts/test.sh test/uwv_sim -x`. UWV_TEST_WORKERS=N chooses the workers (1: the whole
# suite in one process, one test after another).
source "$(dirname "${BASH_SOURCE[0]}")/_env.sh"
cd "$UWV_ROOT"
# Lint first (ruff, configured in pyproject.toml): a finding fails the suite like a test.
ruff check . || { echo "uwv: ruff found problems (ruff check . --fix fixes the simple ones)" >&2; exit 1; }
if [ "$#" -gt 0 ]; then
  exec python -m pytest "$@"
fi
workers="${UWV_TEST_WORKERS:-$(python -c 'import os; print(min(os.cpu_count() or 1, 4))')}"
if ! [[ "$workers" =~ ^[1-9][0-9]*$ ]]; then
  echo "uwv: UWV_TEST_WORKERS: expected an integer >= 1, got '$workers'" >&2
  exit 2
fi
if [ "$workers" = 1 ]; then
  exec python -m pytest
fi
set +e
python -m pytest -n "$workers" --dist worksteal -m "not alone and not background"
first=$?
echo "uwv: the tests marked alone (wall-clock timing, /dev/shm as a whole), one after another;" \
  "beside them the tests marked background, at the idle CPU priority (their report after)" >&2
bg_log="$(mktemp "${TMPDIR:-/tmp}/uwv-test-background.XXXXXX")"
# (no pytest cache from this one: two pytest processes at once would write it over each other)
python -c '
import os, sys
try:
    os.sched_setscheduler(0, os.SCHED_IDLE, os.sched_param(0))
except (AttributeError, OSError):  # no SCHED_IDLE here: the lowest nice level instead
    os.nice(19)
os.execv(sys.executable, [sys.executable, "-m", "pytest", *sys.argv[1:]])
' -p no:cacheprovider -m "background and not alone" >"$bg_log" 2>&1 &
bg=$!
trap 'kill "$bg" 2>/dev/null; rm -f "$bg_log"' EXIT
python -m pytest -m alone
second=$?
wait "$bg"
third=$?
echo "uwv: the tests marked background (run beside the alone tests, at the idle CPU priority)" >&2
cat "$bg_log"
# pytest's exit 5 is "no test collected": not a failure of a part that has none
[ "$first" = 5 ] && first=0
[ "$second" = 5 ] && second=0
[ "$third" = 5 ] && third=0
if [ "$first" != 0 ] || [ "$second" != 0 ] || [ "$third" != 0 ]; then
  echo "uwv: the suite failed (side by side: exit $first; alone: exit $second; background: exit $third)" >&2
  for code in "$first" "$second" "$third"; do
    [ "$code" != 0 ] && exit "$code"
  done
fi

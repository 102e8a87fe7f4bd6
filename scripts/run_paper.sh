#!/usr/bin/env bash
# Run the paper's 12 cases (3 scenarios x 4 controllers) through the ROS 2 pipeline into
# bags/, one progress line per case.
#
#   scripts/run_paper.sh [--out DIR] [--seed N] [--duration S] [--composed] [--jobs N]
#
# Each case is a full scripts/run_scenario.sh run (lockstep), on a ROS domain and DDS
# partition of its own. --composed runs each case's six loop nodes in one process;
# --jobs N runs N cases at once (default 1). Lockstep runs give the same numbers either way.
# Creates .venv on first use.
source "$(dirname "${BASH_SOURCE[0]}")/_env.sh"
cd "$UWV_ROOT"
out="bags/paper_$(date -u +%Y%m%dT%H%M%SZ)"; extra=(); jobs=1
while [ $# -gt 0 ]; do
  case "$1" in
    --out|--seed|--duration|--jobs)
      [ $# -ge 2 ] || { echo "run_paper: $1: expected a value" >&2; exit 2; };;&
    --out) out="$2"; shift 2;;
    --seed) extra+=(--seed "$2"); shift 2;;
    --duration) extra+=(--duration "$2"); shift 2;;
    --composed) extra+=(--composed); shift;;
    --jobs)
      [[ "${2:-}" =~ ^[1-9][0-9]*$ ]] || { echo "run_paper: --jobs: expected an integer >= 1, got '${2:-}'" >&2; exit 2; }
      jobs="$2"; shift 2;;
    *) echo "run_paper: unknown argument $1" >&2; exit 2;;
  esac
done
mkdir -p "$out"

one_case() {  # i scenario controller: runs it, prints its line, exit status 0 or 1
  local i="$1" scenario="$2" controller="$3" t0=$EPOCHREALTIME summary rmse
  local bag="$out/${scenario}_${controller}"
  if summary=$(scripts/run_scenario.sh "$scenario" "$controller" --bag "$bag" "${extra[@]}" 2>"$bag.stderr"); then
    rm -f "$bag.stderr"
    rmse=$(echo "$summary" | awk '/RMSE_z/ {z=$2} /RMSE_psi/ {p=$2} END {printf "RMSE_z %s m  RMSE_psi %s deg", z, p}')
    printf '[%2d/12] %-10s %-5s %5.1f s  %s\n' "$i" "$scenario" "$controller" \
      "$(awk -v a="$t0" -v b="$EPOCHREALTIME" 'BEGIN {print b - a}')" "$rmse"
  else
    printf '[%2d/12] %-10s %-5s FAILED (see %s.stderr)\n' "$i" "$scenario" "$controller" "$bag"
    return 1
  fi
}

on_signal() {  # Ctrl-C: every running case's supervisor stops its nodes
  trap - INT TERM
  kill -INT $(jobs -p) 2>/dev/null; wait; exit 130
}
trap on_signal INT TERM

i=0; failed=0; t_start=$(date +%s); running=0
for scenario in nominal parametric load_drop; do
  for controller in bs abs nlpd anlpd; do
    i=$((i + 1))
    if [ "$running" -ge "$jobs" ]; then
      wait -n || failed=$((failed + 1)); running=$((running - 1))
    fi
    one_case "$i" "$scenario" "$controller" &
    running=$((running + 1))
  done
done
while [ "$running" -gt 0 ]; do
  wait -n || failed=$((failed + 1)); running=$((running - 1))
done
echo "run_paper: 12 cases in $(( $(date +%s) - t_start )) s, $failed failed; bags in $out"
[ "$failed" = 0 ]

#!/usr/bin/env bash
# Run the paper's 12 cases (3 scenarios x 4 controllers) through the ROS 2 pipeline into
# bags/, one progress line per case.   scripts/run_paper.sh [--out DIR] [--seed N]
# Creates .venv on first use. Each case is a full scripts/run_scenario.sh run (lockstep).
source "$(dirname "${BASH_SOURCE[0]}")/_env.sh"
cd "$UWV_ROOT"
out="bags/paper_$(date -u +%Y%m%dT%H%M%SZ)"; extra=()
while [ $# -gt 0 ]; do
  case "$1" in
    --out) out="$2"; shift 2;;
    --seed) extra+=(--seed "$2"); shift 2;;
    *) echo "run_paper: unknown argument $1" >&2; exit 2;;
  esac
done
mkdir -p "$out"
i=0; failed=0; t_start=$(date +%s)
for scenario in nominal parametric load_drop; do
  for controller in bs abs nlpd anlpd; do
    i=$((i + 1)); t0=$EPOCHREALTIME
    bag="$out/${scenario}_${controller}"
    if summary=$(scripts/run_scenario.sh "$scenario" "$controller" --bag "$bag" "${extra[@]}" 2>"$bag.stderr"); then
      rm -f "$bag.stderr"
      rmse=$(echo "$summary" | awk '/RMSE_z/ {z=$2} /RMSE_psi/ {p=$2} END {printf "RMSE_z %s m  RMSE_psi %s deg", z, p}')
      printf '[%2d/12] %-10s %-5s %5.1f s  %s\n' "$i" "$scenario" "$controller" "$(awk -v a="$t0" -v b="$EPOCHREALTIME" 'BEGIN {print b - a}')" "$rmse"
    else
      failed=$((failed + 1))
      printf '[%2d/12] %-10s %-5s FAILED (see %s.stderr)\n' "$i" "$scenario" "$controller" "$bag"
    fi
  done
done
echo "run_paper: 12 cases in $(( $(date +%s) - t_start )) s, $failed failed; bags in $out"
[ "$failed" = 0 ]

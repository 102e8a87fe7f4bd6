#!/usr/bin/env bash
# Run one scenario through the six ROS 2 nodes, record it, print its metrics.
#
#   scripts/run_scenario.sh [SCENARIO] [CONTROLLER] [--duration S] [--seed N] [--realtime]
#                           [--bag DIR] [--timeout S]
#
# SCENARIO: nominal (default) | parametric | load_drop | path/to/scenario.yaml
# CONTROLLER: anlpd (default) | nlpd | abs | bs
# The bag goes to bags/<scenario>_<controller>_<UTC time>/ (or --bag DIR); node logs beside it
# in <bag>.logs/. Each node is its own process; DDS stays on this host on a domain of its own.
# Ctrl-C or SIGTERM stops every process and keeps a readable bag. If a node dies, the others
# are stopped and the script exits non-zero, naming it. Creates .venv on first use.
source "$(dirname "${BASH_SOURCE[0]}")/_env.sh"
cd "$UWV_ROOT"

scenario=nominal; controller=anlpd; mode=lockstep; bag=""; extra=(); timeout=5.0
positional=()
while [ $# -gt 0 ]; do
  case "$1" in
    --duration) extra+=(-p "scenario.duration:=$(printf '%.6f' "$2")"); shift 2;;
    --seed) extra+=(-p "scenario.seed:=$2"); shift 2;;
    --realtime) mode=realtime; shift;;
    --bag) bag="$2"; shift 2;;
    --timeout) timeout="$(printf '%.3f' "$2")"; shift 2;;
    -h|--help) sed -n '2,14p' "$0"; exit 0;;
    --*) echo "run_scenario: unknown option $1" >&2; exit 2;;
    *) positional+=("$1"); shift;;
  esac
done
[ ${#positional[@]} -ge 1 ] && scenario="${positional[0]}"
[ ${#positional[@]} -ge 2 ] && controller="${positional[1]}"
case "$controller" in bs|abs|nlpd|anlpd) ;; *)
  echo "run_scenario: unknown controller '$controller'; expected one of bs, abs, nlpd, anlpd" >&2; exit 2;;
esac
if [ -f "$scenario" ]; then scen_file="$scenario"; scen_name="$(basename "$scenario" .yaml)"
elif [ -f "params/$scenario.yaml" ] && [ "$scenario" != vehicle ] && [ "$scenario" != gains ]; then
  scen_file="params/$scenario.yaml"; scen_name="$scenario"
else echo "run_scenario: unknown scenario '$scenario'; expected nominal, parametric, load_drop or a params file" >&2; exit 2
fi
[ -n "$bag" ] || bag="bags/${scen_name}_${controller}_$(date -u +%Y%m%dT%H%M%SZ)"
if [ -e "$bag" ]; then echo "run_scenario: $bag exists already" >&2; exit 2; fi
logs="$bag.logs"; mkdir -p "$logs"

ros_args=(--ros-args --params-file params/vehicle.yaml --params-file params/gains.yaml
          --params-file "$scen_file" -p use_sim_time:=true -p "controller:=$controller" "${extra[@]}")

set -m   # children get process groups of their own: a terminal Ctrl-C reaches only this script
declare -A PID=() NAME=()
start() {  # start NAME [nice -n N] EXECUTABLE [NODE ROS ARGS...]
  local name=$1; shift
  local pre=()
  if [ "$1" = nice ]; then pre=(nice -n "$3"); shift 3; fi
  local exe=$1; shift
  "${pre[@]}" "$exe" "${ros_args[@]}" "$@" >"$logs/$name.log" 2>&1 &
  PID[$name]=$!; NAME[$!]=$name
}
alive() { local n; for n in "${!PID[@]}"; do kill -0 "${PID[$n]}" 2>/dev/null && return 0; done; return 1; }
stop_all() {  # SIGTERM, then SIGKILL after 4 s
  local n
  for n in "${!PID[@]}"; do kill -TERM "${PID[$n]}" 2>/dev/null || true; done
  for _ in $(seq 40); do alive || return 0; sleep 0.1; done
  for n in "${!PID[@]}"; do kill -KILL "${PID[$n]}" 2>/dev/null || true; done
}
interrupted=0
on_signal() { interrupted=1; echo "run_scenario: interrupted, stopping every node" >&2; stop_all; }
trap on_signal INT TERM

echo "run_scenario: $scen_name / $controller ($mode), ROS_DOMAIN_ID=$ROS_DOMAIN_ID, bag $bag" >&2
# The recorder is off the critical path and buffers (QoS depth 200): it yields the CPU to the
# pipeline (nice), which keeps lockstep runs fast on a 2-core machine.
start uwv_recorder nice -n 19 uwv-recorder -p "output:=$bag"
start uwv_allocator uwv-allocator
start uwv_controller uwv-controller
start uwv_observer uwv-observer
start uwv_trajectory uwv-trajectory
start uwv_sim uwv-sim -p "mode:=$mode" -p "timeout:=$timeout"
for n in "${!PID[@]}"; do echo "$n ${PID[$n]}"; done > "$logs/pids"

failed=""; status=0
declare -A RC=()
while [ ${#RC[@]} -lt ${#PID[@]} ]; do
  if wait -n -p done_pid; then rc=0; else rc=$?; fi
  [ -n "${done_pid:-}" ] || { [ $interrupted = 1 ] && break; continue; }
  name=${NAME[$done_pid]}; RC[$name]=$rc
  if [ "$rc" != 0 ] && [ -z "$failed" ] && [ $interrupted = 0 ]; then
    failed=$name
    if [ "$rc" -gt 128 ]; then why="killed by signal $((rc - 128))"; else why="exit code $rc"; fi
    echo "run_scenario: $name died ($why); stopping the other nodes" >&2
    tail -n 3 "$logs/$name.log" | sed "s/^/  $name: /" >&2
    stop_all
  fi
  if [ "$name" = uwv_sim ] && [ "$rc" = 0 ]; then  # the run is over: give the others 15 s
    ( sleep 15; for n in "${!PID[@]}"; do kill -TERM "${PID[$n]}" 2>/dev/null || true; done ) &
    guard=$!
  fi
done
[ -n "${guard:-}" ] && kill "$guard" 2>/dev/null || true
wait 2>/dev/null || true
for n in "${!PID[@]}"; do echo "$n ${RC[$n]:-none}"; done > "$logs/exit_codes"
# Fast DDS shared-memory segments of processes that are gone (a node killed hard leaves its
# own behind); segments still in use by any live process are left alone.
timeout 20 fastdds shm clean >/dev/null 2>&1 || true

if [ $interrupted = 1 ]; then echo "run_scenario: stopped; bag $bag" >&2; exit 130; fi
if [ -n "$failed" ]; then
  echo "run_scenario: FAILED: $failed died; bag up to that point in $bag" >&2; exit 1
fi
for n in "${!RC[@]}"; do
  if [ "${RC[$n]}" != 0 ]; then echo "run_scenario: FAILED: $n exit code ${RC[$n]}" >&2; exit 1; fi
done
grep -h '^uwv_sim: {' "$logs/uwv_sim.log" | sed 's/^uwv_sim: /run: /' >&2 || true
python -m uwv_sim.bagio "$bag"

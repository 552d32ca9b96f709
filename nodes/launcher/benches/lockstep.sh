#!/usr/bin/env bash
# The lock-step experiment's speed: runs the whole task (every node a process over DDS,
# localhost only, the recorder on) N times (default 3) and prints each run's wall time and
# CPU split, then the median wall time and real-time factor.
#
#   bash nodes/launcher/benches/lockstep.sh [RUNS] [-- launcher options, e.g. --duration 30]
set -euo pipefail
cd "$(dirname "$0")/../../.."
runs="${1:-3}"
shift || true
[ "${1:-}" = "--" ] && shift
target="${CARGO_TARGET_DIR:-target}"
cargo build --release --locked --quiet \
  -p pneumarm_ros -p pneumarm_recorder -p pneumarm_report -p pneumarm_launch --bins
export ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST
out="$(mktemp -d)"
trap 'rm -rf "$out"' EXIT
walls=()
for i in $(seq 1 "$runs"); do
  log="$out/run$i.txt"
  "$target/release/pneumarm_launch" --no-report --run-dir "$out/run$i" "$@" >"$log" 2>/dev/null
  line="$(grep '^run finished' "$log")"
  wall="$(sed -E 's/.* in ([0-9.]+) s wall.*/\1/' <<<"$line")"
  sim="$(sed -E 's/run finished: ([0-9.]+) s simulated.*/\1/' <<<"$line")"
  walls+=("$wall")
  echo "run $i: $sim s simulated in $wall s wall"
  grep '^CPU per process' "$log" | sed 's/^/  /'
done
median="$(printf '%s\n' "${walls[@]}" | sort -n | awk '{a[NR]=$1} END {print a[int((NR+1)/2)]}')"
echo "median wall ${median} s over ${runs} runs; real-time factor $(awk -v s="$sim" -v w="$median" 'BEGIN {printf "%.2f", s/w}')"

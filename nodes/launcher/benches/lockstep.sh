#!/usr/bin/env bash
# The lock-step experiment's speed: runs the whole task (every node a process over DDS,
# localhost only, the recorder on) N times (default 3) and prints each run's wall time,
# real-time factor and CPU split (from the launcher's RUN/cpu.json), then the medians: wall
# time, real-time factor (simulated s / wall s) and each process's user and system seconds.
#
#   bash nodes/launcher/benches/lockstep.sh [RUNS] [-- launcher options, e.g. --no-pin]
#
# Builds the nodes with the same line as launch_scripts/ball_handling.sh (nothing to do after
# a release build). Needs python3 (or $PNEUMARM_PYTHON) for the JSON. Run it alone on the
# machine: anything else running skews the wall times.
set -euo pipefail
cd "$(dirname "$0")/../../.."
runs="${1:-3}"
shift || true
[ "${1:-}" = "--" ] && shift
target="${CARGO_TARGET_DIR:-target}"
python="${PNEUMARM_PYTHON:-python3}"
echo "building the nodes (release) ..." >&2
cargo build --release --locked --quiet \
  -p pneumarm_ros -p pneumarm_recorder -p pneumarm_report -p pneumarm_launch -p pneumarm_foxglove --bins
export ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST
out="$(mktemp -d)"
trap 'rm -rf "$out"' EXIT
for i in $(seq 1 "$runs"); do
  if ! "$target/release/pneumarm_launch" --no-report --run-dir "$out/run$i" "$@" \
    >"$out/run$i.txt" 2>&1; then
    echo "run $i failed; its output:" >&2
    tail -n 20 "$out/run$i.txt" >&2
    exit 1
  fi
done
"$python" - "$out" "$runs" <<'PY'
import json, statistics, sys
out, runs = sys.argv[1], int(sys.argv[2])
cpu = [json.load(open(f"{out}/run{i}/cpu.json")) for i in range(1, runs + 1)]
for i, c in enumerate(cpu, 1):
    split = ", ".join(f"{p['name']} {p['user_s']:.2f}+{p['system_s']:.2f}" for p in c["processes"])
    print(f"run {i}: {c['simulated_s']:.2f} s simulated in {c['wall_s']:.2f} s wall "
          f"(real-time factor {c['real_time_factor']:.2f}); CPU user+system s: {split}")
med = lambda xs: statistics.median(xs)
wall = med([c["wall_s"] for c in cpu])
sim = med([c["simulated_s"] for c in cpu])
print(f"median over {runs} runs: {wall:.2f} s wall for {sim:.2f} s simulated, "
      f"real-time factor {sim / wall:.2f}")
print(f"median CPU: user {med([c['user_s'] for c in cpu]):.2f} s, "
      f"system {med([c['system_s'] for c in cpu]):.2f} s")
print(f"{'process':<18}{'user s':>8}{'system s':>10}")
for p in cpu[0]["processes"]:
    n = p["name"]
    of = lambda k: med([q[k] for c in cpu for q in c["processes"] if q["name"] == n])
    print(f"{n:<18}{of('user_s'):>8.2f}{of('system_s'):>10.2f}")
PY

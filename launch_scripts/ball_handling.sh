#!/usr/bin/env bash
# The paper's ball-handling experiment on the simulated plant, every node a separate process,
# DDS confined to this host. Builds what it needs (release), then runs pneumarm_launch:
#
#   bash launch_scripts/ball_handling.sh                 lock-step, the whole 92 s task
#   bash launch_scripts/ball_handling.sh --real-time     the plant paced by the wall clock
#   bash launch_scripts/ball_handling.sh --paper-structure
#                                the paper's controller exactly, every addition of ours off
#   bash launch_scripts/ball_handling.sh --plant-params FILE
#                                the plant (and the task's ball, the report's radius) from
#                                FILE instead of the built-in params/plant.yaml
#   bash launch_scripts/ball_handling.sh --real-time --two-hosts [--loss PERCENT]
#                                the plant and the bridge on one "host", the task and the
#                                controllers on another: two network namespaces joined by a
#                                veth pair, optionally losing PERCENT of the packets
#   bash launch_scripts/ball_handling.sh --help          all options
#
# Outputs (logs, the bag, plots, summary.json) go to one run folder, runs/<UTC time> unless
# --run-dir says otherwise.
set -euo pipefail
cd "$(dirname "$0")/.."
target="${CARGO_TARGET_DIR:-target}"
echo "building the nodes (release) ..." >&2
cargo build --release --locked --quiet \
  -p pneumarm_ros -p pneumarm_recorder -p pneumarm_report -p pneumarm_launch -p pneumarm_foxglove --bins
export ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST
exec "$target/release/pneumarm_launch" "$@"

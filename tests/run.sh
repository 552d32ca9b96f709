#!/usr/bin/env bash
# The test command: installs the outside references if missing (tests/setup.sh), then checks
# formatting and lints, builds the node binaries, and runs every test of the workspace. A missing tool fails the run.
set -euo pipefail
cd "$(dirname "$0")/.."
bash tests/setup.sh
export PNEUMARM_PYTHON="$PWD/.venv/bin/python"
cargo fmt --all -- --check
cargo clippy --workspace --all-targets --locked -- -D warnings
# The end-to-end tests (tests/ball_handling.rs) run the node binaries as separate processes,
# built in release as the README's main command builds them.
cargo build --release --locked --bins \
  -p pneumarm_ros -p pneumarm_recorder -p pneumarm_report -p pneumarm_launch -p pneumarm_foxglove
export ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST
cargo test --workspace --locked

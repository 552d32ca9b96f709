#!/usr/bin/env bash
# The test command: installs the outside references if missing (tests/setup.sh), then checks
# formatting and lints, and runs every test of the workspace. A missing tool fails the run.
set -euo pipefail
cd "$(dirname "$0")/.."
bash tests/setup.sh
export PNEUMARM_PYTHON="$PWD/.venv/bin/python"
cargo fmt --all -- --check
cargo clippy --workspace --all-targets --locked -- -D warnings
cargo test --workspace --locked

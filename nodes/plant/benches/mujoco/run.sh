#!/usr/bin/env bash
# MuJoCo speed anchor for the pneumarm plant: build the MJCF model from the URDF, then time
# mj_step on it (one core). Installs nothing.
#
#   run.sh [--json] [bench.py options: --steps N --runs R --py-runs P --integrators a,b ...]
#
# With --json, stdout is bench.py's JSON only (build_model.py's summary goes to stderr).
# Environment: PYTHON (interpreter with `mujoco`, default python3),
# MUJOCO_BENCH_DIR (where the generated model goes, default <repo>/target/mujoco_bench).
set -euo pipefail

die() { echo "run.sh: error: $*" >&2; exit 1; }

here="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
repo="$(cd "$here/../../../.." && pwd)"
PYTHON="${PYTHON:-python3}"
outdir="${MUJOCO_BENCH_DIR:-$repo/target/mujoco_bench}"

command -v "$PYTHON" >/dev/null || die "'$PYTHON' not found (set PYTHON)"
if ! err="$("$PYTHON" -c 'import mujoco, mujoco.rollout' 2>&1)"; then
  echo "$err" >&2
  die "cannot import mujoco with $PYTHON: pip install mujoco (or pip install -r $here/requirements.txt)"
fi
[[ -f "$repo/urdf/pneumarm.urdf" ]] || die "$repo/urdf/pneumarm.urdf missing"

json=0
for a in "$@"; do [[ "$a" == "--json" ]] && json=1; done

mkdir -p "$outdir"
model="$outdir/pneumarm_ball.xml"
if [[ $json == 1 ]]; then
  "$PYTHON" "$here/build_model.py" --urdf "$repo/urdf/pneumarm.urdf" --out "$model" >&2
else
  "$PYTHON" "$here/build_model.py" --urdf "$repo/urdf/pneumarm.urdf" --out "$model"
  echo
fi
exec "$PYTHON" "$here/bench.py" --model "$model" "$@"

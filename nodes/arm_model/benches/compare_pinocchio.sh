#!/usr/bin/env bash
# pneumarm_model against Pinocchio on the same URDF, arm and machine, back to back:
# Pinocchio's C++ bench (build O3, see pinocchio/README.md), then this crate's criterion
# bench, then Pinocchio again (so drift of the machine shows), and a table of medians and
# ratios (Pinocchio / ours: above 1 means ours is faster).
#   compare_pinocchio.sh [URDF] [left|right]
set -euo pipefail
here="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
repo="$(cd "$here/../../.." && pwd)"
urdf="${1:-$repo/urdf/pneumarm.urdf}"
arm="${2:-left}"
py="${PYTHON:-$repo/.venv/bin/python}"
[[ -x "$py" ]] || py=python3
out="$repo/target/compare_pinocchio"
mkdir -p "$out"
cd "$repo"
BUILDS=O3 bash "$here/pinocchio/run.sh" "$urdf" --arm "$arm" --json > "$out/pin_before.json"
cargo bench -q -p pneumarm_model --bench arm_model -- --noplot > "$out/criterion.txt" 2>&1
BUILDS=O3 bash "$here/pinocchio/run.sh" "$urdf" --arm "$arm" --json > "$out/pin_after.json"
"$py" - "$out" "$repo/target/criterion/left_arm" <<'PY'
import json, sys, os
out, crit = sys.argv[1], sys.argv[2]
pairs = [("tool pose", "fk_tool_pose", "tool_pose"), ("Jacobian", "jacobian_tool_lwa", "jacobian"),
         ("M (CRBA)", "crba", "mass_matrix"), ("g", "gravity", "gravity"), ("RNEA", "rnea", "rnea"),
         ("h + g", "nle", "nonlinear_effects")]
pin = [json.load(open(os.path.join(out, f)))["builds"][0]["results"] for f in ("pin_before.json", "pin_after.json")]
print(f"{'quantity':<10} {'Pinocchio ns (before/after)':>28} {'pneumarm ns':>12} {'ratio':>6}")
for name, pk, rk in pairs:
    ours = json.load(open(os.path.join(crit, rk, "new", "estimates.json")))["median"]["point_estimate"]
    a, b = pin[0][pk]["median_ns"], pin[1][pk]["median_ns"]
    ref = min(a, b)
    print(f"{name:<10} {a:>13.0f} / {b:<12.0f} {ours:>12.0f} {ref / ours:>6.2f}")
PY

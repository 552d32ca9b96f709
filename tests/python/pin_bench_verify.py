#!/usr/bin/env python3
"""Check pin_bench --verify output against Pinocchio's Python bindings.

Reads the JSON lines that ``pin_bench URDF --arm ARM --verify N`` prints (stdin or
--input) and recomputes every quantity with the Python bindings on the same model
(the URDF reduced to the arm with buildReducedModel, as pin_bench does). Exits non-zero
when anything differs by more than --tol. Used by nodes/arm_model/benches/pinocchio/run.sh
to catch a C++ build whose Eigen/ABI settings do not match the wheel's libraries.

Usage: pin_bench_verify.py --urdf PATH --arm left|right [--input FILE] [--tol 1e-9]
"""

from __future__ import annotations

import argparse
import json
import os
import sys

import numpy as np
import pinocchio as pin

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import pin_reference  # noqa: E402


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--urdf", required=True)
    p.add_argument("--arm", required=True, choices=pin_reference.ARMS)
    p.add_argument("--input", help="file with pin_bench --verify output (default stdin)")
    p.add_argument("--tol", type=float, default=1e-9)
    args = p.parse_args(argv)

    full = pin.buildModelFromUrdf(args.urdf)
    model = pin_reference.reduced_arm_model(full, args.arm, pin_reference.base_configuration(full, args.arm))
    model.gravity.linear = pin_reference.GRAVITY.copy()
    data = model.createData()
    fid = pin_reference.find_body_frame(model, pin_reference.tool_frame_name(args.arm))

    text = open(args.input).read() if args.input else sys.stdin.read()
    rows = [json.loads(line) for line in text.splitlines() if line.strip()]
    if not rows:
        print("pin_bench_verify: error: no states to verify", file=sys.stderr)
        return 1
    worst = 0.0
    for n, r in enumerate(rows):
        q, v, a = (np.array(r[k]) for k in ("q", "v", "a"))
        pin.forwardKinematics(model, data, q)
        pin.updateFramePlacement(model, data, fid)
        m = np.array(pin.crba(model, data, q))
        ref = {
            "tool_translation": data.oMf[fid].translation.copy(),
            "tool_rotation": data.oMf[fid].rotation.copy(),
            "jacobian": pin.computeFrameJacobian(model, data, q, fid, pin.LOCAL_WORLD_ALIGNED),
            "mass_matrix": np.triu(m) + np.triu(m, 1).T,
            "gravity_torque": pin.computeGeneralizedGravity(model, data, q),
            "rnea": pin.rnea(model, data, q, v, a),
            "nle": pin.nonLinearEffects(model, data, q, v),
        }
        for key, want in ref.items():
            got = np.array(r[key])
            if got.shape != np.shape(want):
                print(f"pin_bench_verify: error: state {n} {key}: shape {got.shape} != {np.shape(want)}",
                      file=sys.stderr)
                return 1
            diff = float(np.max(np.abs(got - want)))
            worst = max(worst, diff)
            if not diff <= args.tol * (1.0 + float(np.max(np.abs(want)))):
                print(f"pin_bench_verify: error: state {n} {key} differs from the Python "
                      f"bindings by {diff:.3e}", file=sys.stderr)
                return 1
    print(f"pin_bench_verify: {len(rows)} states agree with the Python bindings "
          f"(max |diff| {worst:.2e})", file=sys.stderr)
    return 0


if __name__ == "__main__":
    sys.exit(main())

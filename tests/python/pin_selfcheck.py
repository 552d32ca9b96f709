#!/usr/bin/env python3
"""Physics checks of pin_reference.py's output, independent of how Pinocchio computes it.

For seeded states of each arm, the reference must satisfy, within tolerances that allow
for central differences (step 1e-6):

* rnea = M a + h + g                          (the three are computed separately)
* kinetic_energy = 1/2 v^T M v
* M symmetric positive definite
* Jacobian columns = central differences of the tool pose (linear: d p / d q_k; angular:
  the axial vector of (d R / d q_k) R^T), in base axes (LOCAL_WORLD_ALIGNED)
* gravity_torque = d potential_energy / d q   (per-arm energy from the reduced model)
* v^T h = 1/2 v^T (dM/dt) v                    (dM/dt by central differences along v;
  the skew-symmetry of dM/dt - 2C makes this hold for any Coriolis convention)

Usage: pin_selfcheck.py --urdf PATH [--states N] [--seed S]
Prints one line per arm with the worst error of each check; exits 1 if any is too big.
"""

from __future__ import annotations

import argparse
import os
import sys

import numpy as np
import pinocchio as pin

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import pin_reference as pr  # noqa: E402

STEP = 1e-6
TOLERANCES = {  # absolute, on quantities of order 1..100
    "rnea - (M a + h + g)": 1e-10,
    "KE - v'Mv/2": 1e-10,
    "jacobian linear - FD": 1e-7,
    "jacobian angular - FD": 1e-7,
    "gravity - dPE/dq": 1e-6,
    "v'h - v'Mdot v/2": 1e-6,
}


def check_arm(urdf: str, arm: str, n_states: int, seed: int) -> dict[str, float]:
    ref = pr.compute(urdf, arm, n_states, seed)
    model = pin.buildModelFromUrdf(urdf)
    model.gravity.linear = pr.GRAVITY.copy()
    data = model.createData()
    idx = pr.ArmIndex(model, arm)
    q_base = pr.base_configuration(model, arm)
    red = pr.reduced_arm_model(model, arm, q_base)
    red.gravity.linear = pr.GRAVITY.copy()
    rdata = red.createData()
    ridx = pr.ArmIndex(red, arm)
    rq_base = pin.neutral(red)

    def pose(q):
        pin.framesForwardKinematics(model, data, idx.config(model, q, q_base))
        t = data.oMf[idx.tool_frame]
        return t.translation.copy(), t.rotation.copy()

    def potential(q):
        return pin.computePotentialEnergy(red, rdata, ridx.config(red, q, rq_base))

    def mass(q):
        m = np.array(pin.crba(model, data, idx.config(model, q, q_base)))
        m = np.triu(m) + np.triu(m, 1).T
        return m[np.ix_(idx.idx_v, idx.idx_v)]

    worst = {k: 0.0 for k in TOLERANCES}

    def note(key, err):
        worst[key] = max(worst[key], float(np.max(np.abs(err))))

    for s in ref["states"]:
        q, v, a = (np.array(s[k]) for k in ("q", "v", "a"))
        m = np.array(s["mass_matrix"])
        jac = np.array(s["jacobian"])
        h = np.array(s["coriolis_centrifugal"])
        g = np.array(s["gravity_torque"])
        note("rnea - (M a + h + g)", np.array(s["rnea"]) - (m @ a + h + g))
        note("KE - v'Mv/2", s["kinetic_energy"] - 0.5 * v @ m @ v)
        if not (np.allclose(m, m.T, atol=0, rtol=0) and np.all(np.linalg.eigvalsh(m) > 0)):
            raise SystemExit(f"pin_selfcheck: {arm}: mass matrix not symmetric positive definite")
        _, r0 = pose(q)
        for k in range(7):
            e = np.zeros(7)
            e[k] = STEP
            pp, rp = pose(q + e)
            pm, rm = pose(q - e)
            w = (rp - rm) / (2 * STEP) @ r0.T
            note("jacobian linear - FD", jac[:3, k] - (pp - pm) / (2 * STEP))
            note("jacobian angular - FD", jac[3:, k] - np.array([w[2, 1], w[0, 2], w[1, 0]]))
            note("gravity - dPE/dq", g[k] - (potential(q + e) - potential(q - e)) / (2 * STEP))
        mdot = (mass(q + STEP * v) - mass(q - STEP * v)) / (2 * STEP)
        note("v'h - v'Mdot v/2", v @ h - 0.5 * v @ mdot @ v)
    return worst


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--urdf", required=True)
    p.add_argument("--states", type=int, default=20)
    p.add_argument("--seed", type=int, default=1)
    args = p.parse_args(argv)
    failed = 0
    for arm in pr.ARMS:
        try:
            worst = check_arm(args.urdf, arm, args.states, args.seed)
        except pr.PinReferenceError as exc:
            print(f"pin_selfcheck: error: {exc}", file=sys.stderr)
            return 2
        bad = [k for k, x in worst.items() if not x <= TOLERANCES[k]]
        failed += len(bad)
        print(f"{arm}: " + ", ".join(f"{k} {x:.1e}" for k, x in worst.items())
              + ("" if not bad else f"  TOO BIG: {', '.join(bad)}"))
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())

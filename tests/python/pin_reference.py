#!/usr/bin/env python3
"""Pinocchio reference values for one arm of the pneumarm URDF.

Loads the URDF with ``pinocchio.buildModelFromUrdf`` (fixed base), maps the
arm's seven joints by name onto Pinocchio's q/v indices, draws N seeded random
states and writes, for each, the tool pose, the tool-frame Jacobian
(LOCAL_WORLD_ALIGNED), the joint-space mass matrix (CRBA), the gravity torque,
the Coriolis/centrifugal torque h(q, v), the RNEA torque and the arm's kinetic
and potential energy, as JSON.

Conventions, as in the Rust crate ``pneumarm_model``::

    tau = M(q) qdd + h(q, v) + g(q)

* ``gravity_torque``       g(q)    = computeGeneralizedGravity(q)
* ``coriolis_centrifugal`` h(q, v) = nonLinearEffects(q, v) - g(q)
* ``rnea``                 tau     = rnea(q, v, a)

All dynamics come from the full two-arm model with the other arm's joints at
zero (and zero velocity / acceleration) and any other joints at neutral, then
restricted to the arm's seven joints. Because the other arm is at rest the
restricted quantities equal those of a model reduced to this arm; the script
checks that equality for every state (see ``--no-check``).

The energies are per arm: they come from a model reduced to this arm with
``pinocchio.buildReducedModel`` (every joint that is not one of the arm's seven
is locked at its reference value). In the reduced model the locked links are
merged into the fixed base, whose inertia Pinocchio leaves out of the potential
energy, so ``potential_energy`` is -sum_i m_i g . c_i over the arm's own links
(those after its first joint, including the fixed hand links), and
``kinetic_energy`` = 1/2 v^T M v of the arm.

Usage::

    pin_reference.py --urdf PATH --arm left|right --states N --seed S [--out FILE]
"""

from __future__ import annotations

import argparse
import json
import sys

import numpy as np

try:
    import pinocchio as pin
except ImportError as exc:  # pragma: no cover - environment problem
    sys.exit(f"pin_reference: cannot import pinocchio ({exc}); pip install -r requirements.txt")

JOINT_SUFFIXES = (
    "shoulder_rot",
    "shoulder_bend",
    "shoulder_roll",
    "elbow_bend",
    "elbow_roll",
    "wrist_bend",
    "wrist_roll",
)
ARMS = ("left", "right")
GRAVITY = np.array([0.0, 0.0, -9.81])
V_MAX = 2.0  # rad/s
A_MAX = 5.0  # rad/s^2


class PinReferenceError(Exception):
    """A problem with the URDF that makes the reference meaningless."""


def arm_joint_names(arm: str) -> list[str]:
    return [f"{arm}_{s}" for s in JOINT_SUFFIXES]


def tool_frame_name(arm: str) -> str:
    return f"{arm}_tool"


def find_joint(model: "pin.Model", name: str) -> int:
    if not model.existJointName(name):
        raise PinReferenceError(f"joint '{name}' is not in the URDF model")
    jid = model.getJointId(name)
    joint = model.joints[jid]
    if joint.nv != 1:
        raise PinReferenceError(
            f"joint '{name}' has {joint.nv} degrees of freedom in Pinocchio "
            f"({joint.shortname()}); expected a 1-dof revolute joint"
        )
    return jid


def find_body_frame(model: "pin.Model", name: str) -> int:
    # getFrameId returns len(model.frames) (no exception) for an unknown name;
    # ask for the BODY frame (the link), not the fixed joint that carries it.
    if not model.existFrame(name, pin.FrameType.BODY):
        raise PinReferenceError(f"link/frame '{name}' is not in the URDF model")
    return model.getFrameId(name, pin.FrameType.BODY)


class ArmIndex:
    """Where one arm's seven joints live in a Pinocchio model."""

    def __init__(self, model: "pin.Model", arm: str):
        self.names = arm_joint_names(arm)
        self.joint_ids = [find_joint(model, n) for n in self.names]
        joints = [model.joints[j] for j in self.joint_ids]
        self.idx_v = np.array([j.idx_v for j in joints], dtype=int)
        # A URDF "continuous" joint is a 1-dof joint with nq == 2 (cos, sin).
        self.nq = [j.nq for j in joints]
        self.idx_q = [j.idx_q for j in joints]
        self.shortnames = [j.shortname() for j in joints]
        self.tool_frame = find_body_frame(model, tool_frame_name(arm))

    def limits(self, model: "pin.Model") -> tuple[np.ndarray, np.ndarray]:
        lo, hi = [], []
        for name, iq, nq in zip(self.names, self.idx_q, self.nq):
            if nq != 1:
                # continuous joint: no URDF limits, draw on a full turn
                lo.append(-np.pi)
                hi.append(np.pi)
                continue
            l, h = float(model.lowerPositionLimit[iq]), float(model.upperPositionLimit[iq])
            if not (np.isfinite(l) and np.isfinite(h) and l < h):
                raise PinReferenceError(f"joint '{name}' has no usable position limits ({l}, {h})")
            lo.append(l)
            hi.append(h)
        return np.array(lo), np.array(hi)

    def config(self, model: "pin.Model", q_arm: np.ndarray, base: np.ndarray) -> np.ndarray:
        q = base.copy()
        for angle, iq, nq in zip(q_arm, self.idx_q, self.nq):
            if nq == 1:
                q[iq] = angle
            else:
                q[iq], q[iq + 1] = np.cos(angle), np.sin(angle)
        return q

    def tangent(self, model: "pin.Model", x_arm: np.ndarray) -> np.ndarray:
        x = np.zeros(model.nv)
        x[self.idx_v] = x_arm
        return x


def base_configuration(model: "pin.Model", arm: str) -> np.ndarray:
    """Neutral everywhere; the other arm's joints at exactly zero angle."""
    q = pin.neutral(model)
    other = ARMS[1 - ARMS.index(arm)]
    for name in arm_joint_names(other):
        if model.existJointName(name):
            j = model.joints[model.getJointId(name)]
            if j.nq == 1:
                q[j.idx_q] = 0.0
            elif j.nq == 2:
                q[j.idx_q], q[j.idx_q + 1] = 1.0, 0.0
    return q


def reduced_arm_model(model: "pin.Model", arm: str, q_ref: np.ndarray) -> "pin.Model":
    keep = set(arm_joint_names(arm))
    lock = [jid for jid in range(1, model.njoints) if model.names[jid] not in keep]
    return pin.buildReducedModel(model, lock, q_ref)


def matrix(a: np.ndarray) -> list:
    return [[float(x) for x in row] for row in np.asarray(a)]


def vector(a: np.ndarray) -> list:
    return [float(x) for x in np.asarray(a).ravel()]


def compute(urdf: str, arm: str, n_states: int, seed: int, check: bool = True) -> dict:
    model = pin.buildModelFromUrdf(urdf)
    model.gravity.linear = GRAVITY.copy()
    data = model.createData()
    idx = ArmIndex(model, arm)
    q_base = base_configuration(model, arm)
    lo, hi = idx.limits(model)

    red = reduced_arm_model(model, arm, q_base)
    red.gravity.linear = GRAVITY.copy()
    rdata = red.createData()
    ridx = ArmIndex(red, arm)
    if red.nv != 7:
        raise PinReferenceError(f"model reduced to the {arm} arm has nv={red.nv}, expected 7")
    rq_base = pin.neutral(red)

    rng = np.random.default_rng(seed)
    iv = idx.idx_v
    states = []
    for _ in range(n_states):
        q_arm = rng.uniform(lo, hi)
        v_arm = rng.uniform(-V_MAX, V_MAX, size=7)
        a_arm = rng.uniform(-A_MAX, A_MAX, size=7)
        q = idx.config(model, q_arm, q_base)
        v = idx.tangent(model, v_arm)
        a = idx.tangent(model, a_arm)

        pin.forwardKinematics(model, data, q)
        pin.updateFramePlacement(model, data, idx.tool_frame)
        oMt = data.oMf[idx.tool_frame]
        jac = pin.computeFrameJacobian(model, data, q, idx.tool_frame, pin.LOCAL_WORLD_ALIGNED)
        mass = np.array(pin.crba(model, data, q))
        mass = np.triu(mass) + np.triu(mass, 1).T  # crba fills the upper triangle only
        grav = np.array(pin.computeGeneralizedGravity(model, data, q))
        nle = np.array(pin.nonLinearEffects(model, data, q, v))
        tau = np.array(pin.rnea(model, data, q, v, a))

        jac_a = jac[:, iv]
        mass_a = mass[np.ix_(iv, iv)]
        grav_a, cor_a, tau_a = grav[iv], (nle - grav)[iv], tau[iv]

        # Per-arm energies from the reduced model.
        rq = ridx.config(red, q_arm, rq_base)
        rv = ridx.tangent(red, v_arm)
        ke = float(pin.computeKineticEnergy(red, rdata, rq, rv))
        pe = float(pin.computePotentialEnergy(red, rdata, rq))

        if check:
            check_reduced(red, rdata, ridx, rq, rv, ridx.tangent(red, a_arm),
                          oMt, jac_a, mass_a, grav_a, nle[iv], tau_a, ke)

        states.append({
            "q": vector(q_arm),
            "v": vector(v_arm),
            "a": vector(a_arm),
            "tool_translation": vector(oMt.translation),
            "tool_rotation": matrix(oMt.rotation),
            "jacobian": matrix(jac_a),
            "mass_matrix": matrix(mass_a),
            "gravity_torque": vector(grav_a),
            "coriolis_centrifugal": vector(cor_a),
            "rnea": vector(tau_a),
            "kinetic_energy": ke,
            "potential_energy": pe,
        })

    return {
        "arm": arm,
        "joint_names": idx.names,
        "tool_frame": tool_frame_name(arm),
        "gravity": vector(model.gravity.linear),
        "pinocchio_version": pin.__version__,
        "seed": seed,
        "velocity_range": [-V_MAX, V_MAX],
        "acceleration_range": [-A_MAX, A_MAX],
        "pinocchio_joint_types": idx.shortnames,
        "energy_model": "buildReducedModel: all joints but the arm's 7 locked; "
                        "potential energy excludes the fixed base and the locked links",
        "states": states,
    }


def check_reduced(red, rdata, ridx, rq, rv, ra, oMt, jac, mass, grav, nle, tau, ke):
    """The full model restricted to the arm must match the arm-only model."""
    tol = dict(rtol=1e-9, atol=1e-9)
    iv = ridx.idx_v
    pin.forwardKinematics(red, rdata, rq)
    pin.updateFramePlacement(red, rdata, ridx.tool_frame)
    r_oMt = rdata.oMf[ridx.tool_frame]
    r_jac = pin.computeFrameJacobian(red, rdata, rq, ridx.tool_frame, pin.LOCAL_WORLD_ALIGNED)[:, iv]
    r_mass = np.array(pin.crba(red, rdata, rq))
    r_mass = (np.triu(r_mass) + np.triu(r_mass, 1).T)[np.ix_(iv, iv)]
    pairs = {
        "tool translation": (oMt.translation, r_oMt.translation),
        "tool rotation": (oMt.rotation, r_oMt.rotation),
        "jacobian": (jac, r_jac),
        "mass matrix": (mass, r_mass),
        "gravity": (grav, pin.computeGeneralizedGravity(red, rdata, rq)[iv]),
        "nonlinear effects": (nle, pin.nonLinearEffects(red, rdata, rq, rv)[iv]),
        "rnea": (tau, pin.rnea(red, rdata, rq, rv, ra)[iv]),
        "kinetic energy": (ke, 0.5 * rv[iv] @ r_mass @ rv[iv]),
    }
    for what, (x, y) in pairs.items():
        if not np.allclose(x, y, **tol):
            raise PinReferenceError(
                f"self-check failed: {what} of the full model differs from the arm-only model "
                f"(max |diff| {np.max(np.abs(np.asarray(x) - np.asarray(y))):.3e})"
            )


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--urdf", required=True, help="path of the URDF file")
    p.add_argument("--arm", required=True, choices=ARMS)
    p.add_argument("--states", type=int, required=True, help="number of random states")
    p.add_argument("--seed", type=int, required=True, help="numpy default_rng seed")
    p.add_argument("--out", help="write the JSON here instead of stdout")
    p.add_argument("--no-check", action="store_true",
                   help="skip the full-vs-reduced model self-check")
    args = p.parse_args(argv)
    if args.states < 0:
        p.error("--states must be >= 0")

    try:
        result = compute(args.urdf, args.arm, args.states, args.seed, check=not args.no_check)
    except PinReferenceError as exc:
        print(f"pin_reference: error: {exc}", file=sys.stderr)
        return 2
    except (ValueError, RuntimeError, OSError) as exc:
        # Pinocchio raises ValueError/RuntimeError for unreadable or malformed URDFs.
        print(f"pin_reference: error: cannot build model from '{args.urdf}': {exc}", file=sys.stderr)
        return 2

    text = json.dumps(result, indent=1)
    if args.out:
        with open(args.out, "w", encoding="utf-8") as f:
            f.write(text + "\n")
    else:
        sys.stdout.write(text + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())

#!/usr/bin/env python3
"""Build the MuJoCo speed-anchor model: both pneumarm arms gripping the ball on its stand.

The model is made from urdf/pneumarm.urdf by MuJoCo's own URDF importer (through MjSpec):
  * the 14 revolute joints, their limits and effort limits, the URDF mass properties;
  * the fixed frames kept as bodies (fusestatic off), so `{arm}_tool` and `{arm}_pad` exist;
  * the URDF visual boxes/cylinders kept as non-colliding geoms (group 1), for viewing only;
  * the URDF collision box of each `{arm}_pad` (0.10 x 0.10 x 0.012 m) as the pad collider.
Added to it (the scene of params/plant.yaml: ball, stand pins, floor):
  * a position servo on each joint: kp = URDF effort / 0.05 rad, kv from damping ratio 1 at
    qpos0, force limited to the URDF effort;
  * a free ball: sphere r = 0.11 m, 3.7 kg, solid-sphere inertia (0.4 m r^2);
  * the stand: three pins (spheres r = 0.01 m) on a horizontal circle of radius 0.06 m centred
    at (0.70, 0, 0.296), the ball resting on them with its centre at z = 0.40 m; a floor plane;
  * contact filtering: only the ball touches anything (pads, pins, floor: contype 1 /
    conaffinity 0; ball: contype 0 / conaffinity 1; all other geoms 0 / 0);
  * friction 0.7 (params/plant.yaml), otherwise MuJoCo's default contact (condim 3, solref
    0.02 1, solimp 0.9 0.95 0.001) and default solver settings (Newton, pyramidal cone,
    100 iterations, tolerance 1e-8); timestep 1 ms, integrator implicitfast (bench.py can
    switch it).
The grasp pose comes from a small damped-least-squares IK on MuJoCo's own kinematics: the
left tool frame on the ball surface at +y with its z axis (the pad normal) along -y; the right
arm takes the same joint angles (the URDF mirrors it in the XZ plane). The servo targets are
the IK solution for the tool pushed SQUEEZE metres into the ball; SQUEEZE is calibrated (a few
settling runs) until each pad presses on the ball with GRIP newtons (default 90 N, the plant's
grip). The settled state is saved as keyframe "grasp" (qpos, qvel, ctrl).

Why the ball's weight is on the stand, not on the pads: MuJoCo's friction is a soft
constraint, so a ball held by friction alone creeps, at roughly (tangential/normal force) x
penetration / timeconst; with the default contact it slides out of a 90 N grip in ~2 s.

Usage: build_model.py [--urdf PATH] [--out PATH] [--grip N] [--json]
Defaults: URDF <repo>/urdf/pneumarm.urdf, output <repo>/target/mujoco_bench/pneumarm_ball.xml.
"""
import argparse
import json
import os
import sys

import numpy as np

try:
    import mujoco
except ImportError as e:  # pragma: no cover
    sys.exit(f"build_model.py: cannot import mujoco ({e}); pip install -r requirements.txt")

HERE = os.path.dirname(os.path.abspath(__file__))
REPO = os.path.abspath(os.path.join(HERE, "..", "..", "..", ".."))

ARMS = ("left", "right")
JOINTS = ("shoulder_rot", "shoulder_bend", "shoulder_roll", "elbow_bend", "elbow_roll",
          "wrist_bend", "wrist_roll")
SERVO_FULL_EFFORT_ERROR_RAD = 0.05   # kp = effort / this
SERVO_DAMPRATIO = 1.0

# Scene values, copied from params/plant.yaml (ball, stand_pins, floor, contact friction).
BALL_RADIUS = 0.11
BALL_MASS = 3.7
BALL_INERTIA_FACTOR = 0.4
PIN_CIRCLE_CENTRE = (0.70, 0.0, 0.296)
PIN_CIRCLE_RADIUS = 0.06
PIN_RADIUS = 0.01
FLOOR_Z = 0.0
FRICTION = 0.7

# <mujoco> extension inside <robot>: keep visuals and the fixed frames; masses from the URDF
# inertials only (the pad has none: its mass is part of the hand's).
MJ_URDF_EXT = ('<mujoco><compiler discardvisual="false" fusestatic="false" '
               'inertiafromgeom="false" angle="radian"/></mujoco>')


def load_urdf_spec(urdf_path):
    with open(urdf_path) as f:
        text = f.read()
    i = text.find("<robot")
    j = text.find(">", i)
    if i < 0 or j < 0:
        raise SystemExit(f"build_model.py: no <robot> element in {urdf_path}")
    text = text[:j + 1] + "\n" + MJ_URDF_EXT + text[j + 1:]
    return mujoco.MjSpec.from_string(text)


def joint_ids(m, arm):
    return [mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, f"{arm}_{j}") for j in JOINTS]


def tool_pose(m, d, arm):
    b = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, f"{arm}_tool")
    return b, d.xpos[b].copy(), d.xmat[b].reshape(3, 3).copy()


def solve_ik(m, arm, p_des, z_des, q_seed, iters=500):
    """Damped least squares on position + pad normal (5 constraints); for the first half of
    the iterations a pull towards the seed in the null space; joints kept 0.05 rad inside
    their limits. Returns (q, residual norm)."""
    d = mujoco.MjData(m)
    jids = joint_ids(m, arm)
    qadr = np.array([m.jnt_qposadr[j] for j in jids])
    vadr = np.array([m.jnt_dofadr[j] for j in jids])
    lo = m.jnt_range[jids, 0] + 0.05
    hi = m.jnt_range[jids, 1] - 0.05
    q_seed = np.asarray(q_seed, float)
    q = np.clip(q_seed, lo, hi)
    jacp = np.zeros((3, m.nv))
    jacr = np.zeros((3, m.nv))
    err = np.inf
    for it in range(iters):
        d.qpos[:] = m.qpos0
        d.qpos[qadr] = q
        mujoco.mj_kinematics(m, d)
        mujoco.mj_comPos(m, d)
        b, p, R = tool_pose(m, d, arm)
        e = np.concatenate([p_des - p, np.cross(R[:, 2], z_des)])
        err = np.linalg.norm(e)
        if err < 1e-10:
            break
        mujoco.mj_jacBody(m, d, jacp, jacr, b)
        J = np.vstack([jacp[:, vadr], jacr[:, vadr]])
        Jp = J.T @ np.linalg.inv(J @ J.T + 1e-4 * np.eye(6))
        w = 0.1 if it < iters // 2 else 0.0
        dq = Jp @ e + w * (np.eye(7) - Jp @ J) @ (q_seed - q)
        q = np.clip(q + np.clip(dq, -0.2, 0.2), lo, hi)
    return q, err


def make_spec(urdf):
    spec = load_urdf_spec(urdf)
    spec.modelname = "pneumarm_ball_speed_anchor"
    spec.option.timestep = 0.001
    spec.option.integrator = mujoco.mjtIntegrator.mjINT_IMPLICITFAST

    for g in spec.geoms:            # nothing collides ...
        g.contype = 0
        g.conaffinity = 0
    for arm in ARMS:                # ... but the pads,
        colliders = [g for g in spec.body(f"{arm}_pad").geoms if g.group == 0]
        if len(colliders) != 1:
            raise SystemExit(f"build_model.py: expected one collision geom on {arm}_pad, "
                             f"found {len(colliders)}")
        g = colliders[0]
        if not np.allclose(g.size, [0.05, 0.05, 0.006]):
            raise SystemExit(f"build_model.py: unexpected pad size {g.size}")
        g.name = f"{arm}_pad_collision"
        g.contype, g.conaffinity = 1, 0
        g.friction = [FRICTION, 0.005, 0.0001]
        g.rgba = [0.1, 0.1, 0.1, 1]

    wb = spec.worldbody             # ... the pins and the floor (with the ball only)
    wb.add_geom(name="floor", type=mujoco.mjtGeom.mjGEOM_PLANE, size=[2, 2, 0.1],
                pos=[0, 0, FLOOR_Z], contype=1, conaffinity=0,
                friction=[FRICTION, 0.005, 0.0001], rgba=[0.6, 0.6, 0.55, 1])
    cx, cy, cz = PIN_CIRCLE_CENTRE
    for k in range(3):
        a = 2 * np.pi * k / 3
        wb.add_geom(name=f"stand_pin{k}", type=mujoco.mjtGeom.mjGEOM_SPHERE,
                    size=[PIN_RADIUS, 0, 0],
                    pos=[cx + PIN_CIRCLE_RADIUS * np.cos(a), cy + PIN_CIRCLE_RADIUS * np.sin(a), cz],
                    contype=1, conaffinity=0, friction=[FRICTION, 0.005, 0.0001],
                    rgba=[0.3, 0.3, 0.3, 1])
    # the stand's post, for viewing only
    wb.add_geom(name="stand_post", type=mujoco.mjtGeom.mjGEOM_CYLINDER,
                size=[0.015, (cz - FLOOR_Z) / 2, 0], pos=[cx, cy, (cz + FLOOR_Z) / 2],
                contype=0, conaffinity=0, group=1, rgba=[0.3, 0.3, 0.3, 1])

    for arm in ARMS:                # position servos
        for jn in JOINTS:
            jname = f"{arm}_{jn}"
            jnt = spec.joint(jname)
            effort = float(jnt.actfrcrange[1])
            if not effort > 0:
                raise SystemExit(f"build_model.py: {jname} has no effort limit in the URDF")
            a = spec.add_actuator()
            a.name = f"{jname}_servo"
            a.trntype = mujoco.mjtTrn.mjTRN_JOINT
            a.target = jname
            # what <position kp=.. dampratio=..> makes: force = kp (ctrl - q) - kv qdot; a
            # positive biasprm[2] is a damping ratio, turned into kv by the compiler
            kp = effort / SERVO_FULL_EFFORT_ERROR_RAD
            a.gaintype = mujoco.mjtGain.mjGAIN_FIXED
            a.biastype = mujoco.mjtBias.mjBIAS_AFFINE
            a.gainprm[0] = kp
            a.biasprm[:3] = [0.0, -kp, SERVO_DAMPRATIO]
            a.ctrllimited = mujoco.mjtLimited.mjLIMITED_TRUE
            a.ctrlrange = np.array(jnt.range)
            a.forcelimited = mujoco.mjtLimited.mjLIMITED_TRUE
            a.forcerange = [-effort, effort]

    rest_h = np.sqrt((BALL_RADIUS + PIN_RADIUS) ** 2 - PIN_CIRCLE_RADIUS ** 2)
    c = np.array([cx, cy, cz + rest_h])   # ball centre resting on the pins
    ball = wb.add_body(name="ball", pos=c)
    ball.explicitinertial = True
    ball.mass = BALL_MASS
    ball.ipos = [0, 0, 0]
    ball.inertia = [BALL_INERTIA_FACTOR * BALL_MASS * BALL_RADIUS ** 2] * 3
    ball.add_freejoint(name="ball_free")
    ball.add_geom(name="ball_geom", type=mujoco.mjtGeom.mjGEOM_SPHERE, size=[BALL_RADIUS, 0, 0],
                  contype=0, conaffinity=1, friction=[FRICTION, 0.005, 0.0001],
                  rgba=[0.9, 0.4, 0.1, 1])
    return spec, c


def contact_summary(m, d):
    """Contacts of the current state: count, pads touched, penetration, normal force."""
    names = {mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_GEOM, n): n
             for n in ["left_pad_collision", "right_pad_collision", "floor",
                       "stand_pin0", "stand_pin1", "stand_pin2"]}
    f6 = np.zeros(6)
    per = {}
    for i in range(d.ncon):
        con = d.contact[i]
        n = names.get(con.geom1) or names.get(con.geom2) or "other"
        key = n.replace("_collision", "")
        mujoco.mj_contactForce(m, d, i, f6)
        e = per.setdefault(key, {"n": 0, "pen_mm": 0.0, "fn_N": 0.0})
        e["n"] += 1
        e["pen_mm"] = max(e["pen_mm"], -1e3 * con.dist)
        e["fn_N"] += f6[0]
    bid = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, "ball")
    return {
        "ncon": int(d.ncon),
        "pads_in_contact": sum(1 for a in ARMS if f"{a}_pad" in per),
        "pins_in_contact": sum(1 for k in range(3) if f"stand_pin{k}" in per),
        "contacts": per,
        "ball_pos": d.xpos[bid].tolist(),
        "ball_speed": float(np.linalg.norm(d.cvel[bid][3:])),
    }


def settle(m, c, q_touch, q_cmd, seconds):
    d = mujoco.MjData(m)
    for arm in ARMS:
        d.qpos[[m.jnt_qposadr[j] for j in joint_ids(m, arm)]] = q_touch
        for k, jn in enumerate(JOINTS):
            d.ctrl[mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_ACTUATOR, f"{arm}_{jn}_servo")] = q_cmd[k]
    adr = m.jnt_qposadr[mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, "ball_free")]
    d.qpos[adr:adr + 3] = c
    d.qpos[adr + 3:adr + 7] = [1, 0, 0, 0]
    mujoco.mj_forward(m, d)
    _, pl, Rl = tool_pose(m, d, "left")
    _, pr, Rr = tool_pose(m, d, "right")
    S = np.diag([1.0, -1.0, 1.0])      # the right arm is the left one mirrored in XZ
    if not (np.allclose(pr, S @ pl, atol=1e-9) and np.allclose(Rr[:, 2], S @ Rl[:, 2], atol=1e-9)):
        raise SystemExit("build_model.py: right arm is not the mirror of the left one")
    mujoco.mj_step(m, d, nstep=int(round(seconds / m.opt.timestep)))
    return d


def build(args):
    spec, c = make_spec(args.urdf)
    m = spec.compile()

    # grasp pose: left tool on the ball at +y, pad normal along -y; right arm mirrors it.
    # Seed chosen so that every joint ends well inside its limits.
    seed = np.array([0.5, 0.2, 0.8, -1.2, 0.3, -0.8, 0.0])
    z_left = np.array([0.0, -1.0, 0.0])
    jl = joint_ids(m, "left")

    def ik(depth, q0):
        q, e = solve_ik(m, "left", c + np.array([0.0, BALL_RADIUS - depth, 0.0]), z_left, q0)
        if e > 1e-6:
            raise SystemExit(f"build_model.py: IK did not converge (residual {e:.2e})")
        margin = min(np.min(q - m.jnt_range[jl, 0]), np.min(m.jnt_range[jl, 1] - q))
        if margin < 0.1:
            raise SystemExit(f"build_model.py: grasp pose within {margin:.3f} rad of a limit")
        return q

    q_touch = ik(0.0, seed)
    # calibrate the squeeze depth of the servo targets to the grip force (secant steps)
    squeeze, hist = args.squeeze0, []
    for _ in range(8):
        q_cmd = ik(squeeze, q_touch)
        d = settle(m, c, q_touch, q_cmd, args.settle)
        info = contact_summary(m, d)
        fn = np.mean([info["contacts"].get(f"{a}_pad", {"fn_N": 0.0})["fn_N"] for a in ARMS])
        hist.append((squeeze, fn))
        if abs(fn - args.grip) < 0.02 * args.grip:
            break
        if len(hist) >= 2 and hist[-1][1] != hist[-2][1]:
            (s0, f0), (s1, f1) = hist[-2], hist[-1]
            squeeze = s1 + (args.grip - f1) * (s1 - s0) / (f1 - f0)
        else:
            squeeze *= args.grip / fn if fn > 1.0 else 2.0
        squeeze = float(np.clip(squeeze, 1e-4, 0.1))
    else:
        raise SystemExit(f"build_model.py: grip calibration failed: {hist}")

    if info["pads_in_contact"] != 2 or info["pins_in_contact"] != 3 or info["ball_speed"] > 1e-3:
        raise SystemExit(f"build_model.py: after settling the ball is not held as intended: "
                         f"{json.dumps(info)}")
    spec.add_key(name="grasp", qpos=d.qpos.tolist(), qvel=d.qvel.tolist(), ctrl=d.ctrl.tolist())
    m = spec.compile()
    info.update(ball_start=c.tolist(), q_touch=q_touch.tolist(), q_cmd=q_cmd.tolist(),
                squeeze_m=squeeze, grip_calibration=hist, settle_s=args.settle)
    return spec, m, info


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--urdf", default=os.path.join(REPO, "urdf", "pneumarm.urdf"))
    ap.add_argument("--out", default=os.path.join(REPO, "target", "mujoco_bench",
                                                  "pneumarm_ball.xml"))
    ap.add_argument("--grip", type=float, default=90.0, help="normal force of each pad (N)")
    ap.add_argument("--squeeze0", type=float, default=0.02,
                    help="first guess of the servo targets' depth into the ball (m)")
    ap.add_argument("--settle", type=float, default=2.0, help="settling time (s)")
    ap.add_argument("--json", action="store_true", help="print the summary as JSON")
    args = ap.parse_args()

    spec, m, info = build(args)
    os.makedirs(os.path.dirname(os.path.abspath(args.out)), exist_ok=True)
    with open(args.out, "w") as f:
        f.write(spec.to_xml())
    m2 = mujoco.MjModel.from_xml_path(args.out)      # reload, as bench.py will
    assert (m2.nq, m2.nv, m2.nu, m2.nkey) == (m.nq, m.nv, m.nu, 1)
    info.update(out=args.out, mujoco=mujoco.__version__, nq=m.nq, nv=m.nv, nu=m.nu,
                nbody=m.nbody, ngeom=m.ngeom)
    if args.json:
        print(json.dumps(info, indent=1))
        return
    print(f"mujoco {mujoco.__version__}: wrote {args.out} "
          f"(nq={m.nq} nv={m.nv} nu={m.nu} nbody={m.nbody} ngeom={m.ngeom})")
    print(f"ball on the stand at {np.round(info['ball_start'], 4).tolist()}; after "
          f"{args.settle:g} s settling {np.round(info['ball_pos'], 4).tolist()}, "
          f"speed {info['ball_speed']:.1e} m/s")
    print("q_touch (left = right) " + " ".join(f"{v:+.4f}" for v in info["q_touch"]))
    print("q_cmd   (left = right) " + " ".join(f"{v:+.4f}" for v in info["q_cmd"]))
    print(f"servo targets {1e3 * info['squeeze_m']:.1f} mm into the ball "
          f"({len(info['grip_calibration'])} calibration runs)")
    for k, e in sorted(info["contacts"].items()):
        print(f"  {k}: {e['n']} contact(s), penetration {e['pen_mm']:.2f} mm, "
              f"normal force {e['fn_N']:.1f} N")


if __name__ == "__main__":
    main()

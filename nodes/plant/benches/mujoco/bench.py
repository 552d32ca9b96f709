#!/usr/bin/env python3
"""Time MuJoCo's mj_step on the pneumarm speed-anchor model (build_model.py), one core.

For each integrator (default: implicitfast and Euler) the model starts from keyframe "grasp"
(servo targets = the grasp pose), runs WARMUP steps, and that state (with the solver's warm
start) is the start of every timed run. Timed, each RUNS times over STEPS steps:
  nstep    mujoco.mj_step(m, d, nstep=STEPS): one Python call, the loop in C  (the anchor)
  rollout  mujoco.rollout.rollout(...): the loop in C on the calling thread, also copying the
           state out after every step
  python   a Python for-loop calling mujoco.mj_step(m, d) once per step   (PY_RUNS times;
           --py-runs 0 skips it)
All runs start from the same state and MuJoCo is deterministic, so they all compute the same
trajectory; the script checks that (bitwise equal final states). One more, untimed pass steps
that trajectory one step at a time and records the contacts of every step (ball-pad,
ball-pin, total), which checks that the ball is held during the timed steps.

Usage: bench.py [--model XML] [--steps N] [--runs R] [--py-runs P] [--warmup W]
                [--integrators implicitfast,euler] [--cpu K | --no-pin] [--json]
"""
import argparse
import json
import os
import platform
import statistics
import sys
import time

import numpy as np

try:
    import mujoco
    import mujoco.rollout
except ImportError as e:  # pragma: no cover
    sys.exit(f"bench.py: cannot import mujoco ({e}); pip install -r requirements.txt")

HERE = os.path.dirname(os.path.abspath(__file__))
REPO = os.path.abspath(os.path.join(HERE, "..", "..", "..", ".."))
INTEGRATORS = {
    "implicitfast": mujoco.mjtIntegrator.mjINT_IMPLICITFAST,
    "euler": mujoco.mjtIntegrator.mjINT_EULER,
    "implicit": mujoco.mjtIntegrator.mjINT_IMPLICIT,
    "rk4": mujoco.mjtIntegrator.mjINT_RK4,
}
SIG_INTEGRATION = mujoco.mjtState.mjSTATE_INTEGRATION   # everything mj_step depends on
SIG_FULL = mujoco.mjtState.mjSTATE_FULLPHYSICS          # what rollout takes and returns


def cpu_name():
    try:
        with open("/proc/cpuinfo") as f:
            for line in f:
                if line.startswith("model name"):
                    return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or platform.machine()


def stats(samples, n):
    """samples: (wall s, thread CPU s) per run of n steps -> steps/s from both clocks."""
    out = {}
    for k, col in (("wall", 0), ("cpu", 1)):
        rates = [n / s[col] for s in samples]
        out[k] = {"median": statistics.median(rates), "min": min(rates), "max": max(rates),
                  "runs": rates}
    return out


class Timer:
    """Wall time and this thread's CPU time; on a loaded machine the CPU-time rate is the
    steadier one (it leaves out the time the thread waited for a core)."""

    def __enter__(self):
        self.w, self.c = time.perf_counter(), time.thread_time()
        return self

    def __exit__(self, *exc):
        self.sample = (time.perf_counter() - self.w, time.thread_time() - self.c)


def get_state(m, d, sig):
    s = np.empty(mujoco.mj_stateSize(m, sig))
    mujoco.mj_getState(m, d, s, sig)
    return s


def bench_integrator(m, name, args):
    m.opt.integrator = INTEGRATORS[name]
    d = mujoco.MjData(m)
    key = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_KEY, "grasp")
    if key < 0:
        raise SystemExit("bench.py: the model has no keyframe 'grasp' (run build_model.py)")
    mujoco.mj_resetDataKeyframe(m, d, key)     # qpos, qvel and the servo targets (ctrl)
    mujoco.mj_forward(m, d)
    mujoco.mj_step(m, d, nstep=args.warmup)
    start = get_state(m, d, SIG_INTEGRATION)
    start_full = get_state(m, d, SIG_FULL)
    warm = d.qacc_warmstart.copy()
    ctrl = d.ctrl.copy()
    n = args.steps
    finals = {}

    def restart():
        mujoco.mj_setState(m, d, start, SIG_INTEGRATION)

    # nstep: the loop in C
    samples = []
    for r in range(args.runs):
        restart()
        with Timer() as t:
            mujoco.mj_step(m, d, nstep=n)
        samples.append(t.sample)
        f = get_state(m, d, SIG_FULL)
        if r == 0:
            finals["nstep"] = f
        elif not np.array_equal(f, finals["nstep"]):
            raise SystemExit("bench.py: nstep runs from the same state differ (not deterministic?)")
    res = {"nstep": stats(samples, n)}

    # rollout: the loop in C, plus the state copied out every step (output preallocated)
    if not args.no_rollout:
        out = np.empty((1, n, start_full.size))
        samples = []
        with mujoco.rollout.Rollout(nthread=0) as ro:      # 0: on the calling thread
            for r in range(args.runs):
                restart()
                with Timer() as t:
                    ro.rollout(m, d, initial_state=start_full[None, :],
                               control=ctrl[None, None, :], nstep=n,
                               initial_warmstart=warm[None, :], state=out)
                samples.append(t.sample)
        finals["rollout"] = out[0, -1].copy()
        res["rollout"] = stats(samples, n)

    # python: one mj_step call per step
    samples = []
    step = mujoco.mj_step
    for r in range(args.py_runs):
        restart()
        with Timer() as t:
            for _ in range(n):
                step(m, d)
        samples.append(t.sample)
    if samples:
        finals["python"] = get_state(m, d, SIG_FULL)
        res["python"] = stats(samples, n)

    # untimed pass over the same trajectory: contacts per step
    restart()
    geom = lambda s: mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_GEOM, s)
    pads = {geom("left_pad_collision"), geom("right_pad_collision")}
    pins = {geom(f"stand_pin{k}") for k in range(3)}
    ball = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, "ball")
    ball0 = d.xpos[ball].copy()
    ncon = np.empty(n, int)
    npad = np.empty(n, int)
    npin = np.empty(n, int)
    both = np.empty(n, bool)
    niter = np.empty(n, int)
    nefc = np.empty(n, int)
    for i in range(n):
        step(m, d)
        g1 = d.contact.geom1[:d.ncon]
        g2 = d.contact.geom2[:d.ncon]
        ncon[i] = d.ncon
        npad[i] = sum(1 for a, b in zip(g1, g2) if a in pads or b in pads)
        both[i] = pads <= set(g1) | set(g2)
        npin[i] = sum(1 for a, b in zip(g1, g2) if a in pins or b in pins)
        niter[i] = d.solver_niter[0]
        nefc[i] = d.nefc
    if not np.array_equal(get_state(m, d, SIG_FULL), finals["nstep"]):
        raise SystemExit("bench.py: the contact pass did not reproduce the timed trajectory")
    for k, f in finals.items():
        if not np.array_equal(f, finals["nstep"]):
            raise SystemExit(f"bench.py: the {k} runs ended in another state than nstep")
    res["contacts"] = {
        "mean_ncon": float(ncon.mean()), "min_ncon": int(ncon.min()), "max_ncon": int(ncon.max()),
        "frac_steps_ncon_gt_0": float((ncon > 0).mean()),
        "frac_steps_both_pads": float(both.mean()),
        "mean_pad_contacts": float(npad.mean()), "mean_pin_contacts": float(npin.mean()),
        "mean_solver_iterations": float(niter.mean()), "mean_nefc": float(nefc.mean()),
        "ball_displacement_mm": float(1e3 * np.linalg.norm(d.xpos[ball] - ball0)),
    }
    res["same_trajectory_all_methods"] = True
    return res


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--model", default=os.path.join(REPO, "target", "mujoco_bench",
                                                    "pneumarm_ball.xml"))
    ap.add_argument("--steps", type=int, default=20000)
    ap.add_argument("--runs", type=int, default=11)
    ap.add_argument("--py-runs", type=int, default=3)
    ap.add_argument("--warmup", type=int, default=1000)
    ap.add_argument("--integrators", default="implicitfast,euler")
    ap.add_argument("--no-rollout", action="store_true")
    ap.add_argument("--cpu", type=int, default=None,
                    help="CPU to pin to (default: the last one this process may use)")
    ap.add_argument("--no-pin", action="store_true")
    ap.add_argument("--json", action="store_true")
    args = ap.parse_args()
    names = [s.strip().lower() for s in args.integrators.split(",") if s.strip()]
    for s in names:
        if s not in INTEGRATORS:
            ap.error(f"unknown integrator {s!r} (one of {', '.join(INTEGRATORS)})")
    if not os.path.isfile(args.model):
        sys.exit(f"bench.py: {args.model} not found; run build_model.py first")

    pinned = None
    if not args.no_pin and hasattr(os, "sched_setaffinity"):
        pinned = args.cpu if args.cpu is not None else max(os.sched_getaffinity(0))
        os.sched_setaffinity(0, {pinned})

    m = mujoco.MjModel.from_xml_path(args.model)
    sleep_bit = getattr(mujoco.mjtEnableBit, "mjENBL_SLEEP", 0)   # MuJoCo >= 3.4 can sleep
    if m.opt.enableflags & int(sleep_bit):
        sys.exit("bench.py: the model enables sleeping; the anchor needs every step computed")
    report = {
        "mujoco": mujoco.__version__, "python": platform.python_version(), "cpu": cpu_name(),
        "pinned_cpu": pinned, "model": os.path.basename(args.model),
        "nq": m.nq, "nv": m.nv, "nu": m.nu, "nbody": m.nbody, "ngeom": m.ngeom,
        "timestep": m.opt.timestep, "solver": mujoco.mjtSolver(m.opt.solver).name,
        "cone": mujoco.mjtCone(m.opt.cone).name, "iterations": m.opt.iterations,
        "tolerance": m.opt.tolerance, "steps": args.steps, "runs": args.runs,
        "py_runs": args.py_runs, "warmup": args.warmup,
        "loadavg_before": list(os.getloadavg()), "integrators": {},
    }
    for s in names:
        report["integrators"][s] = bench_integrator(m, s, args)
    report["loadavg_after"] = list(os.getloadavg())

    if args.json:
        print(json.dumps(report, indent=1))
        return
    print(f"MuJoCo {report['mujoco']} (Python {report['python']}) on {report['cpu']}, "
          + (f"pinned to CPU {pinned}" if pinned is not None else "not pinned")
          + f"; load average {report['loadavg_before'][0]:.2f} before, "
          f"{report['loadavg_after'][0]:.2f} after")
    print(f"model {report['model']}: nq={m.nq} nv={m.nv} nu={m.nu} nbody={m.nbody} "
          f"ngeom={m.ngeom}, dt={m.opt.timestep:g} s, solver {report['solver']}, "
          f"cone {report['cone']}")
    print(f"{args.runs} runs x {args.steps} steps (python loop: {args.py_runs} runs), "
          f"after {args.warmup} warm-up steps from keyframe 'grasp'")
    for s, r in report["integrators"].items():
        print(f"[{s}]")
        for k in ("nstep", "rollout", "python"):
            if k in r:
                for clock in ("cpu", "wall"):
                    v = r[k][clock]
                    print(f"  {k:8s} {clock:4s} steps/s median {v['median']:8.0f}  "
                          f"min {v['min']:8.0f}  max {v['max']:8.0f}  "
                          f"({1e6 / v['median']:.1f} us/step)")
        c = r["contacts"]
        print(f"  contacts per step: mean {c['mean_ncon']:.2f} (min {c['min_ncon']}, "
              f"max {c['max_ncon']}); ball-pad {c['mean_pad_contacts']:.2f}, ball-pin "
              f"{c['mean_pin_contacts']:.2f}; steps with ncon>0 "
              f"{100 * c['frac_steps_ncon_gt_0']:.1f} %, with both pads "
              f"{100 * c['frac_steps_both_pads']:.1f} %")
        print(f"  constraint rows mean {c['mean_nefc']:.1f}, solver iterations mean "
              f"{c['mean_solver_iterations']:.2f}, ball moved {c['ball_displacement_mm']:.3f} mm "
              f"over the run; all methods computed the same trajectory")


if __name__ == "__main__":
    main()

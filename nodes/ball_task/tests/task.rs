//! The task core with the shipped parameters, started from the plant's initial pose: the
//! timeline, the forces, the grasp geometry, C2 continuity, and that both arms can follow
//! the whole trajectory within their joint limits.

use nalgebra::{Matrix3, Vector3};
use pneumarm_model::{ArmModel, IkOptions, JointVector, Pose};
use pneumarm_plant::{Plant, PlantParams};
use pneumarm_task::params::ParamError;
use pneumarm_task::{Ball, BallOnStand, BallTask, Phase, Side, TaskParams, TaskSample};

fn start_joints() -> JointVector {
    JointVector::from(PlantParams::shipped().initial_joint_positions_rad)
}

fn start_poses() -> (Pose, Pose) {
    let q = start_joints();
    let l = ArmModel::from_description(Side::Left)
        .unwrap()
        .tool_pose(&q);
    let r = ArmModel::from_description(Side::Right)
        .unwrap()
        .tool_pose(&q);
    (l, r)
}

fn shipped_task() -> BallTask {
    let (l, r) = start_poses();
    let ball = Ball::shipped();
    BallTask::new(TaskParams::shipped(), ball, &l, &r).unwrap()
}

fn times(task: &BallTask, dt: f64) -> impl Iterator<Item = f64> {
    let n = (task.duration_s() / dt).ceil() as usize;
    (0..=n + 10).map(move |k| k as f64 * dt)
}

fn position(s: &TaskSample, side: Side) -> Vector3<f64> {
    s.hand(side).pose.translation.vector
}

/// The task reads the ball from the plant's parameter file itself (it does not depend on
/// the plant crate): where it puts the ball is where the plant does, for the shipped file
/// and for one with another ball, stand and gravity.
#[test]
fn the_ball_is_the_plants() {
    let other = pneumarm_task::PLANT_YAML
        .replacen("radius_m: 0.11 ", "radius_m: 0.125 ", 1)
        .replacen("mass_kg: 3.7 ", "mass_kg: 4.1 ", 1)
        .replacen(
            "circle_centre_m: [0.70, 0.0, 0.296]",
            "circle_centre_m: [0.66, 0.02, 0.31]",
            1,
        )
        .replacen("pin_radius_m: 0.01", "pin_radius_m: 0.015", 1)
        .replacen("gravity_m_per_s2: 9.80665", "gravity_m_per_s2: 9.81", 1);
    assert_eq!(other.matches("0.125").count(), 1, "the radius was replaced");
    for (what, yaml) in [("shipped", pneumarm_task::PLANT_YAML), ("other", &other)] {
        let params = PlantParams::from_yaml(yaml).unwrap();
        let ball = Ball::resting(&BallOnStand::from_plant_yaml(yaml).unwrap());
        let plant = Plant::new(params.clone()).unwrap();
        let diff = (plant.ball_pose().translation.vector - ball.centre).amax();
        assert!(
            diff < 1e-12,
            "{what}: task ball {:?} vs plant {:?}",
            ball.centre,
            plant.ball_pose()
        );
        assert_eq!(ball.radius_m, params.ball.radius_m, "{what}");
        assert_eq!(
            ball.weight_n,
            params.ball.mass_kg * params.gravity_m_per_s2,
            "{what}"
        );
    }
    assert_eq!(Ball::shipped(), Ball::resting(&BallOnStand::shipped()));
    // The paper's 22 cm ball.
    assert!((2.0 * Ball::shipped().radius_m - 0.22).abs() < 1e-12);
    // Values the plant would refuse, the task refuses too, naming the key.
    for (from, to, key) in [
        ("radius_m: 0.11 ", "radius_m: -0.11 ", "ball.radius_m"),
        ("mass_kg: 3.7 ", "mass_kg: .nan ", "ball.mass_kg"),
        (
            "circle_radius_m: 0.06",
            "circle_radius_m: 0.2",
            "ball.stand_pins.circle_radius_m",
        ),
    ] {
        let yaml = pneumarm_task::PLANT_YAML.replacen(from, to, 1);
        assert_ne!(yaml, pneumarm_task::PLANT_YAML, "{from}");
        let e = BallOnStand::from_plant_yaml(&yaml).unwrap_err().to_string();
        assert!(e.contains(key), "{e}");
        assert!(PlantParams::from_yaml(&yaml).is_err(), "{from}");
    }
    assert!(BallOnStand::from_plant_yaml("/**: {ros__parameters: {ball: {}}}").is_err());
}

#[test]
fn shipped_parameters_load_and_bad_ones_name_the_key() {
    let p = TaskParams::shipped();
    assert_eq!(p.grip_force_n, 90.0);
    let bad = |from: &str, to: &str| {
        let yaml = pneumarm_task::params::DEFAULT_YAML.replacen(from, to, 1);
        assert_ne!(
            yaml,
            pneumarm_task::params::DEFAULT_YAML,
            "{from} not in the file"
        );
        TaskParams::from_yaml(&yaml).unwrap_err()
    };
    let key = |e: ParamError| match e {
        ParamError::Invalid(e) => e.parameter().to_string(),
        other => panic!("expected an invalid value, got {other}"),
    };
    assert_eq!(
        key(bad("move_s: [10.0, 8.0, 8.0]", "move_s: [10.0, 8.0]")),
        "lift.move_s"
    );
    assert_eq!(
        key(bad("grip_force_n: 90.0", "grip_force_n: -90.0")),
        "grip_force_n"
    );
    assert_eq!(key(bad("close_s: 6.0", "close_s: 0.0")), "grasp.close_s");
    assert_eq!(
        key(bad(
            "left_tool_x_axis: [",
            "left_tool_x_axis: [0.0, 1.0, 0.0] #"
        )),
        "left_tool_x_axis"
    );
    let e = bad("grasp_squeeze_m:", "grasp_squeez_m:");
    assert!(e.to_string().contains("grasp_squeez_m"), "{e}");
    let e = bad("open_s: 3.0", "open_s: fast");
    assert!(e.to_string().contains("fast"), "{e}");
}

/// As the node reads them: through pneumarm_node's parameters, errors name the file, the
/// node and the key.
#[test]
fn node_parameter_errors_name_file_node_and_key() {
    use pneumarm_node::{NodeIdentity, Parameters};
    use pneumarm_task::params::{DEFAULT_YAML, SHELL_KEYS};
    let node = NodeIdentity::new("ball_task", "/").unwrap();
    let load = |yaml: &str| {
        let mut p = Parameters::new(&node);
        p.add_file_text("params/ball_task.yaml", yaml).unwrap();
        let task: TaskParams = p.typed_except(SHELL_KEYS)?;
        task.validated()
            .map_err(|e| p.error_at(e.parameter(), e.element_reason()))
    };
    assert_eq!(load(DEFAULT_YAML).unwrap(), TaskParams::shipped());
    let e = load(&DEFAULT_YAML.replacen("open_s: 3.0", "open_s: fast", 1)).unwrap_err();
    assert_eq!(
        (e.origin.as_str(), e.node.as_deref(), e.key.as_deref()),
        (
            "params/ball_task.yaml",
            Some("ball_task"),
            Some("release.open_s")
        ),
        "{e}"
    );
    let e = load(&DEFAULT_YAML.replacen("hold_s: [4.0, 3.0, 5.0]", "hold_s: [4.0, -3.0, 5.0]", 1))
        .unwrap_err();
    assert_eq!(e.key.as_deref(), Some("lift.hold_s"), "{e}");
    assert!(e
        .to_string()
        .starts_with("params/ball_task.yaml: node ball_task: key lift.hold_s"));
    let e = load(&DEFAULT_YAML.replacen("    lower:", "    lowr:", 1)).unwrap_err();
    assert!(e.to_string().contains("lowr"), "{e}");
}

#[test]
fn phase_timeline_is_the_papers() {
    let task = shipped_task();
    let order = [
        Phase::Approach,
        Phase::Grasp,
        Phase::Lift,
        Phase::Lower,
        Phase::Release,
        Phase::Retract,
    ];
    let spans = task.phases();
    assert_eq!(spans.iter().map(|s| s.phase).collect::<Vec<_>>(), order);
    assert_eq!(spans[0].t0, 0.0);
    for w in spans.windows(2) {
        assert_eq!(w[0].t1, w[1].t0, "{w:?}");
        assert!(w[0].t1 > w[0].t0);
    }
    let total = task.duration_s();
    assert_eq!(spans.last().unwrap().t1, total);
    assert!((85.0..=95.0).contains(&total), "total {total} s");
    // The grip is let go (F* back to 0) near 85 s, in RELEASE.
    let last_grip = times(&task, 0.01)
        .filter(|&t| task.grip_force(t).0 > 1e-9)
        .last()
        .unwrap();
    assert!(
        (83.0..=87.0).contains(&last_grip),
        "grip ends at {last_grip} s"
    );
    assert_eq!(task.sample(last_grip).phase, Phase::Release);
    eprintln!(
        "phases: {}; grip ends {last_grip:.2} s; total {total} s",
        spans
            .iter()
            .map(|s| format!("{} {}-{}", s.phase.label(), s.t0, s.t1))
            .collect::<Vec<_>>()
            .join(", ")
    );
    // Sampled phases: the same sequence, phase_start and progress consistent.
    let mut seen = vec![Phase::Idle];
    assert_eq!(task.sample(-0.5).phase, Phase::Idle);
    let mut last_progress = 0.0;
    for t in times(&task, 0.01) {
        let s = task.sample(t);
        if *seen.last().unwrap() != s.phase {
            seen.push(s.phase);
            last_progress = 0.0;
            assert!((s.phase_start_s - t).abs() < 0.01 + 1e-9, "{t}: {s:?}");
        }
        assert!(
            s.progress >= last_progress && s.progress <= 1.0,
            "{t}: {s:?}"
        );
        assert!(s.phase_start_s <= t + 1e-12);
        last_progress = s.progress;
    }
    let mut expected = vec![Phase::Idle];
    expected.extend(order);
    expected.push(Phase::Done);
    assert_eq!(seen, expected);
    let done = task.sample(total + 5.0);
    assert_eq!(
        (done.phase, done.phase_start_s, done.progress),
        (Phase::Done, total, 1.0)
    );
    assert_eq!(
        [Phase::Idle, Phase::Approach, Phase::Release, Phase::Done].map(Phase::code),
        [0, 1, 5, 7]
    );
}

#[test]
fn forces_are_plus_minus_90_n_along_y_while_carrying_and_zero_outside_the_grasp() {
    let task = shipped_task();
    let span = |p| task.phase_span(p).unwrap();
    let (grasp, lift, lower, release) = (
        span(Phase::Grasp),
        span(Phase::Lift),
        span(Phase::Lower),
        span(Phase::Release),
    );
    let p = task.params();
    let full_from = grasp.t0 + p.grasp.close_s + p.grasp.force_ramp_s;
    let full_to = release.t0;
    let zero_from = release.t0 + p.release.force_ramp_s;
    let zero_to = grasp.t0 + p.grasp.close_s;
    for t in times(&task, 0.01) {
        let s = task.sample(t);
        for side in Side::BOTH {
            let f = s.hand(side).force_ref;
            assert_eq!([f[0], f[2], f[3], f[4], f[5]], [0.0; 5], "{t}: {f:?}");
            let sign = match side {
                Side::Right => 1.0,
                Side::Left => -1.0,
            };
            assert!(
                f[1] * sign >= 0.0 && f[1].abs() <= 90.0 + 1e-9,
                "{t}: {f:?}"
            );
            if t >= full_from && t <= full_to {
                assert!((f[1] - sign * 90.0).abs() < 1e-9, "{t} {side:?}: {f:?}");
            }
            if t <= zero_to || t >= zero_from {
                assert_eq!(f[1], 0.0, "{t} {side:?}: {f:?}");
            }
        }
        if (lift.t0..=lower.t1).contains(&t) {
            assert!((s.right.force_ref[1] - 90.0).abs() < 1e-9);
            assert!((s.left.force_ref[1] + 90.0).abs() < 1e-9);
        }
        if t < grasp.t0 || t >= release.t1 {
            assert_eq!(s.left.force_ref.amax(), 0.0);
            assert_eq!(s.right.force_ref.amax(), 0.0);
        }
    }
}

#[test]
fn pads_meet_the_ball_surface_at_grasp_and_never_come_closer_than_its_diameter() {
    let task = shipped_task();
    let ball = *task.ball();
    let p = task.params();
    let grasp = task.phase_span(Phase::Grasp).unwrap();
    let closed = grasp.t0 + p.grasp.close_s;
    let s = task.sample(closed);
    for side in Side::BOTH {
        let h = s.hand(side);
        let to_centre = ball.centre - h.pose.translation.vector;
        let gap = to_centre.norm() - ball.radius_m;
        assert!(gap.abs() < 1e-12, "{side:?}: pad {gap} m off the surface");
        // The pad's normal (tool z) points at the centre.
        let z = h.pose.rotation.matrix().column(2).into_owned();
        assert!(
            (z.dot(&to_centre.normalize()) - 1.0).abs() < 1e-12,
            "{side:?}"
        );
        // At the equator, on y.
        assert!(to_centre.x.abs() < 1e-12 && to_centre.z.abs() < 1e-12);
    }
    assert_eq!(p.grasp_squeeze_m, 0.0);
    // Pre-grasp: a few cm off.
    let pre = task.sample(grasp.t0);
    for side in Side::BOTH {
        let gap = (ball.centre - position(&pre, side)).norm() - ball.radius_m;
        assert!((0.02..=0.08).contains(&gap), "{side:?}: {gap}");
    }
    // While the ball is held (full grip through the lift and lower), the hands keep the
    // grasp geometry about a ball centre carried straight up and down.
    let lift = task.phase_span(Phase::Lift).unwrap();
    let lower = task.phase_span(Phase::Lower).unwrap();
    let mut min_sep = f64::INFINITY;
    for t in times(&task, 0.01) {
        let s = task.sample(t);
        let d = position(&s, Side::Left) - position(&s, Side::Right);
        min_sep = min_sep.min(d.norm());
        if (lift.t0..=lower.t1).contains(&t) {
            let mid = 0.5 * (position(&s, Side::Left) + position(&s, Side::Right));
            assert!((mid.x - ball.centre.x).abs() < 1e-12 && mid.y.abs() < 1e-12);
            // At the end of LOWER the hands go the set-down depth below the grasp height.
            let below = p.lower.set_down_m;
            assert!(mid.z >= ball.centre.z - below - 1e-12 && mid.z <= ball.centre.z + 0.15);
            assert!((d.norm() - 2.0 * ball.radius_m).abs() < 1e-12, "{t}: {d:?}");
        }
    }
    let squeeze = 2.0 * p.grasp_squeeze_m;
    assert!(
        min_sep >= 2.0 * ball.radius_m - squeeze - 1e-12,
        "min separation {min_sep}"
    );
    eprintln!(
        "min hand separation {min_sep:.4} m (ball diameter {})",
        2.0 * ball.radius_m
    );
}

#[test]
fn orientation_is_constant_after_the_approach_with_pads_facing_the_ball() {
    let task = shipped_task();
    let from = task.phase_span(Phase::Approach).unwrap().t1;
    let to = task.phase_span(Phase::Retract).unwrap().t0;
    for side in Side::BOTH {
        let r = task.task_orientation(side);
        let z = r.matrix().column(2).into_owned();
        let expected = match side {
            Side::Left => Vector3::new(0.0, -1.0, 0.0),
            Side::Right => Vector3::new(0.0, 1.0, 0.0),
        };
        assert!((z - expected).amax() < 1e-15, "{side:?}: {z:?}");
        assert!((r.matrix().determinant() - 1.0).abs() < 1e-12);
    }
    // Mirror images.
    let s = Matrix3::from_diagonal(&Vector3::new(1.0, -1.0, 1.0));
    let l = task.task_orientation(Side::Left);
    let r = task.task_orientation(Side::Right);
    assert!((s * l.matrix() * s - r.matrix()).amax() < 1e-15);
    for t in times(&task, 0.05).filter(|t| (from..=to).contains(t)) {
        let smp = task.sample(t);
        for side in Side::BOTH {
            let h = smp.hand(side);
            let r = task.task_orientation(side);
            assert!(
                (h.pose.rotation.matrix() - r.matrix()).amax() < 1e-12,
                "{t}"
            );
            assert_eq!(h.twist.fixed_rows::<3>(3).amax(), 0.0);
            assert_eq!(h.accel.fixed_rows::<3>(3).amax(), 0.0);
        }
    }
}

/// Position, velocity and force of both hands as one vector, for continuity checks.
fn state(s: &TaskSample) -> Vec<f64> {
    let mut v = Vec::new();
    for h in [&s.left, &s.right] {
        v.extend(h.pose.translation.vector.iter());
        v.extend(h.pose.rotation.matrix().iter());
        v.extend(h.twist.iter());
        v.extend(h.accel.iter());
        v.extend(h.force_ref.iter());
    }
    v
}

#[test]
fn references_are_c2_with_analytic_rates() {
    let (l, r) = start_poses();
    let ball = Ball::shipped();
    // Also from a start orientation well off the task's, so that APPROACH slerps.
    let tilted = Pose::from_parts(
        (r.translation.vector + Vector3::new(-0.05, -0.03, 0.04)).into(),
        r.rotation * nalgebra::Rotation3::from_euler_angles(0.4, -0.3, 0.6),
    );
    for task in [
        shipped_task(),
        BallTask::new(TaskParams::shipped(), ball, &l, &tilted).unwrap(),
    ] {
        let s0 = task.sample(0.0);
        assert!((s0.right.pose.translation.vector - task_start(&task, Side::Right)).amax() < 1e-15);
        let h = 1e-4;
        let (mut vmax, mut amax, mut wmax) = (0.0f64, 0.0f64, 0.0f64);
        let mut worst = [0.0f64; 4];
        for t in times(&task, 0.01) {
            let (a, s, b) = (task.sample(t - h), task.sample(t), task.sample(t + h));
            for side in Side::BOTH {
                let (ha, hs, hb) = (a.hand(side), s.hand(side), b.hand(side));
                let v_fd = (hb.pose.translation.vector - ha.pose.translation.vector) / (2.0 * h);
                let w_fd = small_rotation_vector(&(hb.pose.rotation * ha.pose.rotation.inverse()))
                    / (2.0 * h);
                let a_fd = (hb.twist - ha.twist) / (2.0 * h);
                let ev = (v_fd - hs.twist.fixed_rows::<3>(0)).amax();
                let ew = (w_fd - hs.twist.fixed_rows::<3>(3)).amax();
                let ea = (a_fd - hs.accel).amax();
                let ef = (hb.force_ref - ha.force_ref).amax();
                worst = [
                    worst[0].max(ev),
                    worst[1].max(ew),
                    worst[2].max(ea),
                    worst[3].max(ef),
                ];
                vmax = vmax.max(hs.twist.fixed_rows::<3>(0).norm());
                wmax = wmax.max(hs.twist.fixed_rows::<3>(3).norm());
                amax = amax.max(hs.accel.fixed_rows::<3>(0).norm());
            }
        }
        eprintln!(
            "max |v| {vmax:.4} m/s, |a| {amax:.4} m/s^2, |w| {wmax:.4} rad/s; \
             worst FD mismatch v {:.1e}, w {:.1e}, acc {:.1e}; force step over 2h {:.1e} N",
            worst[0], worst[1], worst[2], worst[3]
        );
        // Min-jerk is C2, not C3: where a segment starts or ends the jerk steps, and there
        // the central difference of the velocity is off by up to jerk·h/4 (< 1e-4 here).
        assert!(
            worst[0] < 1e-6 && worst[1] < 1e-6 && worst[2] < 1e-4,
            "{worst:?}"
        );
        // The force ramps are min-jerk too: no steps (max rate 1.875*90/4 s ~ 42 N/s).
        assert!(worst[3] < 0.02, "{worst:?}");
        assert!(vmax < 0.1 && amax < 0.2 && wmax < 0.5);
        // No jumps at the segment boundaries: pose, twist, accel and force agree on either
        // side.
        for tb in task.segment_boundaries() {
            let (a, b) = (
                state(&task.sample(tb - 1e-9)),
                state(&task.sample(tb + 1e-9)),
            );
            let jump = a
                .iter()
                .zip(&b)
                .map(|(x, y)| (x - y).abs())
                .fold(0.0, f64::max);
            assert!(jump < 1e-6, "jump {jump} at {tb} s");
        }
    }
}

/// The rotation vector of a rotation by a small angle, from its skew part (sin θ ≈ θ to
/// θ²/6; acos-based logs lose precision at such angles).
fn small_rotation_vector(r: &nalgebra::Rotation3<f64>) -> Vector3<f64> {
    let m = r.matrix();
    Vector3::new(
        m[(2, 1)] - m[(1, 2)],
        m[(0, 2)] - m[(2, 0)],
        m[(1, 0)] - m[(0, 1)],
    ) / 2.0
}

fn task_start(task: &BallTask, side: Side) -> Vector3<f64> {
    task.waypoints(side)[0].pose.translation.vector
}

/// Joint angles along a pose path, each IK solve seeded with the last solution.
struct Follow {
    model: ArmModel,
    q: JointVector,
    min_margin: [f64; 7],
    max_step: f64,
}

impl Follow {
    fn new(side: Side) -> Follow {
        Follow {
            model: ArmModel::from_description(side).unwrap(),
            q: start_joints(),
            min_margin: [f64::INFINITY; 7],
            max_step: 0.0,
        }
    }

    fn go(&mut self, target: &Pose, what: &str) -> JointVector {
        let opts = IkOptions {
            max_iterations: 500,
            tolerance_m: 1e-7,
            tolerance_rad: 1e-7,
            ..IkOptions::default()
        };
        let sol = self
            .model
            .inverse_kinematics(target, &self.q, &opts)
            .unwrap_or_else(|e| panic!("{what}: not reachable: {e:?}"));
        let step = (sol.q - self.q).amax();
        self.max_step = self.max_step.max(step);
        for (i, l) in self.model.limits().iter().enumerate() {
            let m = (sol.q[i] - l.lower).min(l.upper - sol.q[i]);
            self.min_margin[i] = self.min_margin[i].min(m);
        }
        self.q = sol.q;
        sol.q
    }
}

#[test]
fn both_arms_reach_every_waypoint_and_follow_the_whole_path_within_limits() {
    let task = shipped_task();
    for side in Side::BOTH {
        // The waypoints one after the other, seeded from the start joints.
        let mut f = Follow::new(side);
        for w in task.waypoints(side) {
            let q = f.go(
                &w.pose,
                &format!("{side:?} waypoint {} at {} s", w.phase.label(), w.t_s),
            );
            assert!(f.model.within_limits(&q));
        }
        let waypoint_margin = f.min_margin;
        // Every 0.1 s, seeded continuously: a continuous joint path with margin.
        let mut f = Follow::new(side);
        let mut q_first = None;
        for t in times(&task, 0.1) {
            let pose = task.sample(t).hand(side).pose;
            let q = f.go(&pose, &format!("{side:?} at {t:.1} s"));
            q_first.get_or_insert(q);
        }
        // At t = 0 the reference is the measured start: the start joints solve it.
        assert!((q_first.unwrap() - start_joints()).amax() < 1e-5);
        let ranges: Vec<f64> = f.model.limits().iter().map(|l| l.upper - l.lower).collect();
        let rel: Vec<f64> = f
            .min_margin
            .iter()
            .zip(&ranges)
            .map(|(m, r)| m / r)
            .collect();
        eprintln!(
            "{side:?}: min joint margin (rad) waypoints {:?}, path {:?} ({:?} of range); \
             largest joint step per 0.1 s {:.4} rad",
            waypoint_margin.map(|m| (m * 1000.0).round() / 1000.0),
            f.min_margin.map(|m| (m * 1000.0).round() / 1000.0),
            rel.iter()
                .map(|m| (m * 100.0).round() / 100.0)
                .collect::<Vec<_>>(),
            f.max_step
        );
        for (i, m) in f.min_margin.iter().enumerate() {
            assert!(
                *m >= 0.1 && rel[i] >= 0.05,
                "{side:?} joint {i}: margin {m} rad ({} of its range)",
                rel[i]
            );
        }
        // No branch flips: the hand moves at most ~1 cm per 0.1 s, the joints accordingly.
        assert!(f.max_step < 0.05, "{side:?}: joint step {} rad", f.max_step);
    }
}

/// The load feedforward is zero until `ramp_s + settle_s` before the lift, half the ball's
/// weight (+z) at each hand from `settle_s` before the lift until the ball is back on its
/// stand (LOWER's hold), zero after `ramp_s` more; in between it is a minimum-jerk ramp,
/// continuous like F*.
#[test]
fn load_feedforward_carries_half_the_ball_from_the_lift_until_it_is_set_down() {
    // Taken on in GRASP's hold, full from settle_s before the lift's start.
    let task = shipped_task();
    let p = TaskParams::shipped();
    let weight = 3.7 * 9.80665;
    let lift = task.phase_span(Phase::Lift).unwrap();
    let lower = task.phase_span(Phase::Lower).unwrap();
    let ramp = p.load_feedforward.ramp_s;
    let settle = p.load_feedforward.settle_s;
    assert!(
        settle > 0.0,
        "the shipped task settles the load before the lift"
    );
    let set_down = lower.t0 + p.lower.move_s;
    let mut last: Option<f64> = None;
    for t in times(&task, 0.01) {
        let s = task.sample(t);
        for side in Side::BOTH {
            let l = s.hand(side).load_wrench;
            assert!(l.iter().enumerate().all(|(i, v)| i == 2 || *v == 0.0));
            let z = l[2];
            if t < lift.t0 - settle - ramp || t > set_down + ramp + 1e-9 {
                assert_eq!(z, 0.0, "t = {t}");
            } else if t >= lift.t0 - settle && t <= set_down {
                assert!((z - 0.5 * weight).abs() < 1e-9, "t = {t}: {z}");
            } else {
                assert!((0.0..=0.5 * weight + 1e-9).contains(&z), "t = {t}: {z}");
            }
        }
        let z = s.left.load_wrench[2];
        if let Some(prev) = last {
            // Minimum jerk over ramp_s: the steepest slope is 1.875 · (W/2) / ramp_s.
            assert!(
                (z - prev).abs() <= 1.875 * 0.5 * weight / ramp * 0.01 + 1e-9,
                "t = {t}"
            );
        }
        last = Some(z);
    }
    // The ramp lies in GRASP's hold, after the grip is full.
    let grasp = task.phase_span(Phase::Grasp).unwrap();
    assert!(lift.t0 - ramp >= grasp.t0 + p.grasp.close_s + p.grasp.force_ramp_s - 1e-9);
    let mut long = TaskParams::shipped();
    long.load_feedforward.ramp_s = long.grasp.hold_s + 0.5;
    assert!(long.validated().is_err());
}

/// The paper's structure (`TaskParams::paper_structure`, what `pneumarm_launch
/// --paper-structure` gives the node): no load is announced at any time, so the lift starts
/// with nothing taken on before it; the timeline and the grip are the shipped task's.
#[test]
fn paper_structure_announces_no_load_and_keeps_the_timeline() {
    let (l, r) = start_poses();
    let ball = Ball::shipped();
    let ours = shipped_task();
    let paper = BallTask::new(TaskParams::shipped().paper_structure(), ball, &l, &r).unwrap();
    assert_eq!(paper.duration_s(), ours.duration_s());
    let mut loaded = 0usize;
    for t in times(&paper, 0.01) {
        let (a, b) = (paper.sample(t), ours.sample(t));
        for side in Side::BOTH {
            assert!(
                a.hand(side).load_wrench.iter().all(|v| *v == 0.0),
                "t = {t}: {:?}",
                a.hand(side).load_wrench
            );
            assert_eq!(a.hand(side).force_ref, b.hand(side).force_ref, "t = {t}");
            assert_eq!(a.hand(side).pose, b.hand(side).pose, "t = {t}");
            loaded += usize::from(b.hand(side).load_wrench[2] > 0.0);
        }
    }
    assert!(loaded > 0, "the shipped task announces the load");
}

/// The declarations are the parameters: params/ball_task.yaml holds exactly the declared
/// defaults (the task's and the node's own), and a refusal holds the values involved.
#[test]
fn the_shipped_file_holds_the_declared_defaults() {
    use pneumarm_task::params::{CheckError, NodeParams, DEFAULT_YAML, SHELL_KEYS};
    assert_eq!(TaskParams::shipped(), TaskParams::declared_defaults());
    assert_eq!(
        NodeParams::PARAMS
            .iter()
            .map(|p| p.name)
            .collect::<Vec<_>>(),
        SHELL_KEYS
    );
    // The node's own values in the file are their declared defaults too.
    let node = pneumarm_node::NodeIdentity::new("ball_task", "/").unwrap();
    let mut p = pneumarm_node::Parameters::new(&node);
    p.add_file_text("params/ball_task.yaml", DEFAULT_YAML)
        .unwrap();
    let own: NodeParams = p.typed_only(SHELL_KEYS).unwrap();
    assert_eq!(own, NodeParams::declared_defaults());
    let names: Vec<&str> = TaskParams::TABLES
        .iter()
        .flat_map(|t| t.iter().map(|p| p.name))
        .collect();
    assert_eq!(names.len(), 22, "{names:?}");
    assert!(names.contains(&"lift.heights_m") && names.contains(&"load_feedforward.settle_s"));
    assert!(TaskParams::TABLES
        .iter()
        .flat_map(|t| t.iter())
        .all(|p| p.read_only));

    let mut t = TaskParams::shipped();
    t.lift.hold_s[1] = -3.0;
    let e = t.clone().validated().unwrap_err();
    assert!(
        matches!(&e, CheckError::OutOfRange { name, value, .. }
            if name == "lift.hold_s[1]" && *value == -3.0),
        "{e:?}"
    );
    t.lift.hold_s = vec![4.0];
    assert_eq!(
        t.clone().validated().unwrap_err(),
        CheckError::WrongCount {
            name: "lift.hold_s".into(),
            count: 1,
            min: 3,
            max: 3
        }
    );
    let mut t = TaskParams::shipped();
    t.load_feedforward.ramp_s = 2.5;
    match t.validated().unwrap_err() {
        CheckError::Inconsistent { name, values, .. } => {
            assert_eq!(name, "load_feedforward.ramp_s");
            assert_eq!(values, [2.5, 1.0, 3.0]);
        }
        other => panic!("{other:?}"),
    }
}

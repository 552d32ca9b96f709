//! The impedance core against its equations.

use nalgebra::{Matrix3, Rotation3, Translation3, Vector3};
use pneumarm_impedance::pinv::weighted_damped;
use pneumarm_impedance::{
    compose, pose_error, ImpedanceController, ImpedanceParams, Reference, SensorWrench, TaskVector,
};
use pneumarm_model::{ArmModel, IkOptions, JointVector, Pose, Side};

fn controller(arm: Side) -> (ImpedanceController, ArmModel, Side) {
    let side = arm;
    let model = ArmModel::from_description(side).unwrap();
    let c = ImpedanceController::new(
        ImpedanceParams::shipped(arm),
        model.clone(),
        &side.sensor_frame(),
    )
    .unwrap();
    (c, model, side)
}

/// The hand pose beside the ball (pad facing its centre) at centre (x, 0, z).
fn beside_ball(side: Side, x: f64, z: f64) -> Pose {
    let s = if side == Side::Left { 1.0 } else { -1.0 };
    let n = Vector3::new(0.0, -s, 0.0);
    let rot = Rotation3::from_matrix_unchecked(Matrix3::from_columns(&[
        Vector3::x(),
        n.cross(&Vector3::x()),
        n,
    ]));
    Pose::from_parts(Translation3::new(x, s * 0.2, z), rot)
}

fn ik(model: &ArmModel, pose: &Pose) -> JointVector {
    let seed =
        JointVector::from_column_slice(&[1.308, 0.534, -1.048, -1.495, -0.652, -0.788, 1.042]);
    model
        .inverse_kinematics(pose, &seed, &IkOptions::default())
        .expect("IK")
        .q
}

/// The sensor reading that means the tool-centre wrench `w` (base frame) at joint angles q.
fn sensor_reading(model: &ArmModel, side: Side, q: &JointVector, w: &TaskVector) -> SensorWrench {
    let s = model.frame_pose(q, model.frame_id(&side.sensor_frame()).unwrap());
    let t = model.tool_pose(q);
    let f = Vector3::new(w[0], w[1], w[2]);
    let m_tool = Vector3::new(w[3], w[4], w[5]);
    let m_sensor = m_tool - (s.translation.vector - t.translation.vector).cross(&f);
    SensorWrench {
        force: s.rotation.inverse() * f,
        torque: s.rotation.inverse() * m_sensor,
    }
}

/// A smooth reference: the hand moving on a 5 cm circle in the y-z plane in 4 s.
fn moving_reference(start: &Pose, t: f64, force_ref: TaskVector) -> Reference {
    let w = 2.0 * std::f64::consts::PI / 4.0;
    let a = 0.05;
    let off = Vector3::new(0.0, a * (w * t).sin(), a * (1.0 - (w * t).cos()));
    let vel = Vector3::new(0.0, a * w * (w * t).cos(), a * w * (w * t).sin());
    let acc = Vector3::new(0.0, -a * w * w * (w * t).sin(), a * w * w * (w * t).cos());
    Reference {
        pose: Pose::from_parts(
            Translation3::from(start.translation.vector + off),
            start.rotation,
        ),
        twist: TaskVector::new(vel.x, vel.y, vel.z, 0.0, 0.0, 0.0),
        accel: TaskVector::new(acc.x, acc.y, acc.z, 0.0, 0.0, 0.0),
        force_ref: Some(force_ref),
        load_wrench: TaskVector::zeros(),
    }
}

/// With the measured force equal to F*, the impedance model follows y_d exactly (to rounding)
/// on every axis, also along a moving reference: y_e stays zero.
#[test]
fn with_f_equal_f_star_the_model_follows_the_reference_exactly() {
    for arm in [Side::Left, Side::Right] {
        let (mut c, model, side) = controller(arm);
        let q = ik(&model, &beside_ball(side, 0.7, 0.4));
        let start = model.tool_pose(&q);
        let f_star = TaskVector::new(
            5.0,
            if side == Side::Left { -90.0 } else { 90.0 },
            -10.0,
            0.0,
            0.0,
            0.0,
        );
        let reading = sensor_reading(&model, side, &q, &f_star);
        let dt = c.params().control_period_s;
        for k in 0..400 {
            let r = moving_reference(&start, k as f64 * dt, f_star);
            let out = c.step(&r, &reading, &q, dt);
            assert!(
                out.y_e.amax() < 1e-9,
                "{arm:?} step {k}: y_e = {:?}",
                out.y_e
            );
        }
    }
}

/// A force step on an impedance axis gives the second-order response of M, D, K: the model's
/// error follows the analytic solution of M·ë + D·ė + K·e = ΔF from rest to 1e-9 m.
#[test]
fn a_force_step_gives_the_second_order_response() {
    let (mut c, model, side) = controller(Side::Right);
    let q = ik(&model, &beside_ball(side, 0.7, 0.4));
    let start = model.tool_pose(&q);
    let p = c.params().clone();
    // No contact (F = 0) against F* = 90 N along y: a 90 N step on the y axis.
    let reading = SensorWrench::default();
    let (m, d, k) = (p.mass[1], p.damping[1], p.stiffness[1]);
    let df = p.force_ref[1];
    // Roots of m s² + d s + k (overdamped for the shipped values: ζ ≈ 1.004).
    let disc = d * d - 4.0 * m * k;
    assert!(disc > 0.0);
    let (s1, s2) = (
        (-d + disc.sqrt()) / (2.0 * m),
        (-d - disc.sqrt()) / (2.0 * m),
    );
    let e_ss = df / k;
    let analytic = |t: f64| e_ss * (1.0 + (s2 * (s1 * t).exp() - s1 * (s2 * t).exp()) / (s1 - s2));
    let dt = p.control_period_s;
    let r = Reference {
        pose: start,
        twist: TaskVector::zeros(),
        accel: TaskVector::zeros(),
        force_ref: None,
        load_wrench: TaskVector::zeros(),
    };
    let mut worst: f64 = 0.0;
    for n in 1..=1000 {
        let out = c.step(&r, &reading, &q, dt);
        worst = worst.max((out.y_e[1] - analytic(n as f64 * dt)).abs());
    }
    assert!(
        worst < 1e-9,
        "max deviation from the analytic response {worst:e} m"
    );
    assert!(
        (analytic(10.0) - e_ss).abs() < 1e-3 * e_ss,
        "settled by 10 s"
    );
}

/// J·J⁺ = I away from singularities, and J⁺ gives the joint rates of least Q-weighted norm:
/// adding any null-space motion makes θ̇ᵀQθ̇ larger.
#[test]
fn pseudo_inverse_is_a_right_inverse_of_least_weighted_norm() {
    let model = ArmModel::from_description(Side::Left).unwrap();
    let q_w = [2.0, 1.0, 1.0, 0.5, 0.5, 0.5, 0.5];
    let w = JointVector::from_fn(|i, _| 1.0 / q_w[i]);
    let qm = nalgebra::SMatrix::<f64, 7, 7>::from_diagonal(&JointVector::from_column_slice(&q_w));
    let mut s: u64 = 11;
    let mut rnd = move || {
        s = s
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        (s >> 11) as f64 / (1u64 << 53) as f64
    };
    let mut checked = 0;
    for _ in 0..300 {
        let q = JointVector::from_fn(|i, _| {
            let l = model.limits()[i];
            l.lower + (l.upper - l.lower) * rnd()
        });
        let j = model.jacobian(&q);
        let p = weighted_damped(&j, &w, 0.05, 0.01);
        if p.damping > 0.0 {
            continue;
        }
        checked += 1;
        assert!((j * p.matrix - nalgebra::Matrix6::identity()).amax() < 1e-9);
        let ydot = TaskVector::from_fn(|_, _| rnd() - 0.5);
        let x = p.matrix * ydot;
        // A null-space direction: (I − J⁺J)·r.
        let r = JointVector::from_fn(|_, _| rnd() - 0.5);
        let n = (nalgebra::SMatrix::<f64, 7, 7>::identity() - p.matrix * j) * r;
        assert!((j * n).amax() < 1e-9);
        for scale in [-1.0, -0.1, 0.1, 1.0] {
            let y = x + n * scale;
            assert!(y.dot(&(qm * y)) >= x.dot(&(qm * x)) - 1e-12);
        }
    }
    assert!(checked > 200, "most random poses are regular ({checked})");
}

/// Near and at a singular pose (the arm hanging straight: the three roll axes in line) the
/// damping switches on, it is reported, and J⁺ stays bounded by 1/(2·√λ²).
#[test]
fn output_stays_bounded_near_singular_poses() {
    let model = ArmModel::from_description(Side::Left).unwrap();
    let w = JointVector::from_column_slice(&[0.5, 1.0, 1.0, 2.0, 2.0, 2.0, 2.0]);
    for eps in [0.0, 1e-6, 1e-3, 1e-2] {
        let q = JointVector::from_element(eps);
        let j = model.jacobian(&q);
        let p = weighted_damped(&j, &w, 0.05, 0.01);
        assert!(p.damping > 0.0, "damped at eps = {eps}");
        assert!(p.matrix.iter().all(|v| v.is_finite()));
        // ‖W Jᵀ (J W Jᵀ + λ²)⁻¹‖ ≤ max(w)^½ · max σ/(σ² + λ²) ≤ max(w)^½ / (2λ).
        let bound = 2.0f64.sqrt() / (2.0 * p.damping.sqrt());
        assert!(
            p.matrix.norm() / 7.0f64.sqrt() <= bound * 6.0,
            "eps {eps}: {}",
            p.matrix.norm()
        );
    }
    // The controller through the singular pose: finite, bounded targets.
    let (mut c, _, _) = controller(Side::Left);
    let q = JointVector::zeros();
    let start = model.tool_pose(&q);
    let dt = c.params().control_period_s;
    for k in 0..200 {
        let r = moving_reference(&start, k as f64 * dt, TaskVector::zeros());
        let out = c.step(&r, &SensorWrench::default(), &q, dt);
        assert!(
            out.theta_m_dot
                .iter()
                .all(|v| v.is_finite() && v.abs() < 50.0),
            "{:?}",
            out.theta_m_dot
        );
    }
}

/// The joint targets stay on the model: fk(θ_m) follows y_m to within 1 mm and 0.01 rad along
/// a moving reference, and θ_m stays inside the joint limits.
#[test]
fn joint_targets_follow_the_model_without_drift() {
    for arm in [Side::Left, Side::Right] {
        let (mut c, model, side) = controller(arm);
        let start = beside_ball(side, 0.7, 0.4);
        let q = ik(&model, &start);
        let dt = c.params().control_period_s;
        let mut worst: f64 = 0.0;
        for k in 0..800 {
            let r = moving_reference(&start, k as f64 * dt, TaskVector::zeros());
            let out = c.step(&r, &SensorWrench::default(), &q, dt);
            let ym = compose(&r.pose, &out.y_e);
            let e = pose_error(&ym, &model.tool_pose(&out.theta_m));
            if k > 20 {
                worst = worst
                    .max(e.fixed_rows::<3>(0).norm())
                    .max(e.fixed_rows::<3>(3).norm() / 10.0);
            }
            assert!(model.within_limits(&out.theta_m));
        }
        assert!(worst < 1e-3, "{arm:?}: fk(θ_m) off y_m by {worst}");
    }
}

/// Bad input never reaches the output: NaN in the wrench or the joints holds the targets.
#[test]
fn non_finite_input_holds_the_targets() {
    let (mut c, model, side) = controller(Side::Left);
    let start = beside_ball(side, 0.7, 0.4);
    let q = ik(&model, &start);
    let r = Reference {
        pose: start,
        twist: TaskVector::zeros(),
        accel: TaskVector::zeros(),
        force_ref: None,
        load_wrench: TaskVector::zeros(),
    };
    let good = c.step(&r, &SensorWrench::default(), &q, 0.01);
    let bad = SensorWrench {
        force: Vector3::new(f64::NAN, 0.0, 0.0),
        torque: Vector3::zeros(),
    };
    let out = c.step(&r, &bad, &q, 0.01);
    assert_eq!(out.theta_m, good.theta_m);
    assert!(out.theta_m_dot.iter().all(|v| *v == 0.0));
    assert!(out.y_m.iter().all(|v| v.is_finite()));
}

/// The shipped parameters load for both arms, with the paper's values in SI (the M_m read as
/// N/(mm/s²)): y and z critically damped (ζ = 1.00 ± 0.01).
#[test]
fn shipped_parameters_are_the_papers_critically_damped() {
    for arm in [Side::Left, Side::Right] {
        let p = ImpedanceParams::shipped(arm);
        for i in [1, 2] {
            let zeta = p.damping[i] / (2.0 * (p.stiffness[i] * p.mass[i]).sqrt());
            assert!((zeta - 1.0).abs() < 0.01, "{arm:?} axis {i}: ζ = {zeta}");
        }
    }
    let bad = pneumarm_impedance::params::DEFAULT_YAML.replacen(
        "clik_gain_per_s: 20.0",
        "clik_gain_per_s: 500.0",
        1,
    );
    let err = ImpedanceParams::from_yaml(&bad, "/left_arm/impedance_controller").unwrap_err();
    assert!(err.to_string().contains("clik_gain_per_s"), "{err}");
}

/// The loop's factored J⁺ (warm-started inverse iteration for σ_min, Cholesky solves) gives
/// the same σ_min, damping and J⁺·v as the eigen-decomposition reference, along a path that
/// passes close to the elbow-straight singularity.
#[test]
fn factored_pinv_matches_the_reference() {
    use pneumarm_impedance::pinv::{weighted_damped, PinvSolver};
    let model =
        pneumarm_model::ArmModel::from_description(pneumarm_description::Side::Left).unwrap();
    let w = pneumarm_model::JointVector::from_column_slice(&[0.5, 1.0, 1.0, 2.0, 2.0, 2.0, 2.0]);
    let mut solver = PinvSolver::default();
    let (mut worst_sigma, mut worst_apply, mut damped) = (0.0f64, 0.0f64, 0);
    for k in 0..400 {
        let s = k as f64 / 400.0;
        let q = pneumarm_model::JointVector::from_column_slice(&[
            0.3 + 0.5 * s,
            0.4 - 0.3 * s,
            0.2,
            0.8 * (1.0 - 2.0 * s).abs(),
            0.1,
            0.3 - 0.6 * s,
            0.2,
        ]);
        let j = model.jacobian(&q);
        let exact = weighted_damped(&j, &w, 0.05, 0.01);
        let fast = solver.factor(&j, &w, 0.05, 0.01);
        worst_sigma = worst_sigma.max((fast.sigma_min - exact.sigma_min).abs());
        assert!((fast.damping - exact.damping).abs() < 1e-9, "{k}");
        damped += usize::from(exact.damping > 0.0);
        let v = nalgebra::Vector6::new(0.1, -0.2, 0.05, 0.3, 0.0, -0.1);
        let d = (fast.apply(&v) - exact.matrix * v).amax();
        worst_apply = worst_apply.max(d / (exact.matrix * v).amax());
    }
    println!("σ_min |Δ| {worst_sigma:.1e}, J⁺v relative {worst_apply:.1e}, damped {damped}/400");
    assert!(worst_sigma < 1e-8, "{worst_sigma}");
    assert!(worst_apply < 1e-9, "{worst_apply}");
    assert!(damped > 0, "the path must reach the damped zone");
}

/// τ_ff is the joint torque that makes the hand exert F* (on the impedance axes only) plus the
/// load wrench: by virtual work, τ_ff·δθ = (F*_a + load)·(J δθ) for every joint motion δθ,
/// with J at the joint targets θ_m. F* on a '*' axis (the left hand's x) contributes nothing.
/// With `gravity_feedforward` it also carries the change of the arm's own gravity load since
/// the start, g(θ_m) − g(θ_m at start), and nothing of it at the start itself (bumpless).
#[test]
fn torque_feedforward_is_the_virtual_work_of_f_star_and_the_load() {
    let model = ArmModel::from_description(Side::Left).unwrap();
    let side = Side::Left;
    let with_gravity = |on: bool| {
        let mut p = ImpedanceParams::shipped(Side::Left);
        p.gravity_feedforward = on;
        ImpedanceController::new(p, model.clone(), &side.sensor_frame()).unwrap()
    };
    let (mut plain, mut heavy) = (with_gravity(false), with_gravity(true));
    let q = ik(&model, &beside_ball(side, 0.45, 0.1));
    let start = model.tool_pose(&q);
    let force_ref = TaskVector::new(40.0, -90.0, 5.0, 0.0, 0.0, 0.0);
    let load = TaskVector::new(0.0, 0.0, 18.1, 0.0, 0.0, 0.5);
    // The reference 3 cm above the hand: θ_m moves, so gravity's part is not zero.
    let mut r = moving_reference(&start, 0.5, force_ref);
    r.load_wrench = load;
    let w = sensor_reading(&model, side, &q, &force_ref);
    let first = heavy.step(&r, &w, &q, 0.01);
    assert!(
        first.joint_torque_feedforward == plain.step(&r, &w, &q, 0.01).joint_torque_feedforward,
        "no gravity part at the start"
    );
    let mut theta_m = first.theta_m;
    for _ in 0..20 {
        let a = plain.step(&r, &w, &q, 0.01);
        let b = heavy.step(&r, &w, &q, 0.01);
        assert_eq!(a.theta_m, b.theta_m);
        // J and g at the targets this step started from.
        let jac = model.jacobian(&theta_m);
        let axes = ImpedanceParams::shipped(Side::Left).impedance_axis;
        assert!(!axes[0], "the left hand's x is a '*' axis");
        let pushed = TaskVector::from_fn(|i, _| if axes[i] { force_ref[i] } else { 0.0 } + load[i]);
        for k in 0..7 {
            let dq = JointVector::from_fn(|i, _| if i == k { 1.0 } else { 0.0 });
            let work = pushed.dot(&(jac * dq));
            let got = a.joint_torque_feedforward[k];
            assert!(
                (got - work).abs() <= 1e-9 * (1.0 + work.abs()),
                "joint {k}: {got} vs {work}"
            );
        }
        let gravity = model.gravity(&theta_m) - model.gravity(&q);
        let diff = b.joint_torque_feedforward - a.joint_torque_feedforward;
        assert!((diff - gravity).amax() < 1e-9, "{diff:?} vs {gravity:?}");
        theta_m = a.theta_m;
    }
    assert!((theta_m - q).amax() > 1e-3, "θ_m moved");
    // Without F* on impedance axes and without a load, no feedforward.
    let quiet = moving_reference(&start, 0.0, TaskVector::new(40.0, 0.0, 0.0, 0.0, 0.0, 0.0));
    let mut fresh = with_gravity(false);
    let o = fresh.step(&quiet, &w, &q, 0.01);
    assert!(o.joint_torque_feedforward.iter().all(|v| *v == 0.0));
}

/// Changing M, D and K while the model is in motion (mid-way through a force step's response)
/// is bumpless: the model's error state carries over, so θ_m and y_e change over the period of
/// the switch by no more than the largest per-period change before it. The new impedance acts
/// afterwards: the error settles to ΔF/K_new, not ΔF/K. A bad set is refused whole.
#[test]
fn impedance_changes_while_running_are_bumpless() {
    let (mut c, model, side) = controller(Side::Right);
    let q = ik(&model, &beside_ball(side, 0.7, 0.4));
    let start = model.tool_pose(&q);
    let p = c.params().clone();
    let reading = SensorWrench::default(); // F = 0 against F* = 90 N on y: a force step
    let r = Reference {
        pose: start,
        twist: TaskVector::zeros(),
        accel: TaskVector::zeros(),
        force_ref: None,
        load_wrench: TaskVector::zeros(),
    };
    let dt = p.control_period_s;
    let mut theta_m = Vec::new();
    let mut y_e = Vec::new();
    let switch = 100;
    let mut new = p.clone();
    new.stiffness[1] *= 2.0;
    new.damping[1] *= 1.5;
    new.mass[1] *= 0.5;
    for n in 0..4000 {
        if n == switch {
            c.set_params(new.clone()).unwrap();
        }
        let out = c.step(&r, &reading, &q, dt);
        theta_m.push(out.theta_m);
        y_e.push(out.y_e[1]);
    }
    let change = |v: &[f64], k: usize| (v[k] - v[k - 1]).abs();
    let theta_change = |k: usize| (theta_m[k] - theta_m[k - 1]).amax();
    let normal_y = (2..switch).map(|k| change(&y_e, k)).fold(0.0, f64::max);
    let normal_th = (2..switch).map(theta_change).fold(0.0, f64::max);
    let (at_y, at_th) = (change(&y_e, switch), theta_change(switch));
    println!(
        "over the switch: |Δy_e| {at_y:.3e} m (before ≤ {normal_y:.3e}), |Δθ_m| {at_th:.3e} rad \
         (before ≤ {normal_th:.3e})"
    );
    assert!(at_y <= normal_y, "{at_y} vs {normal_y}");
    assert!(at_th <= 1.2 * normal_th, "{at_th} vs {normal_th}");
    let e_new = p.force_ref[1] / new.stiffness[1];
    let settled = *y_e.last().unwrap();
    assert!(
        (settled - e_new).abs() < 1e-3 * e_new.abs(),
        "{settled} vs {e_new}"
    );
    let before = c.params().clone();
    let mut bad = new;
    bad.mass[1] = -1.0;
    assert!(c.set_params(bad).is_err());
    assert_eq!(c.params(), &before);
}

/// The declarations are the parameters: each arm's section of params/impedance.yaml holds
/// exactly the declared defaults of that arm, and a refusal holds the values involved.
#[test]
fn the_shipped_file_holds_the_declared_defaults() {
    use pneumarm_impedance::params::CheckError;
    assert_eq!(
        ImpedanceParams::shipped(Side::Left),
        ImpedanceParams::declared_defaults_of(false)
    );
    assert_eq!(
        ImpedanceParams::shipped(Side::Right),
        ImpedanceParams::declared_defaults_of(true)
    );
    let names: Vec<&str> = ImpedanceParams::PARAMS.iter().map(|p| p.name).collect();
    assert_eq!(names.len(), 15, "{names:?}");
    let read_only: Vec<&str> = ImpedanceParams::PARAMS
        .iter()
        .filter(|p| p.read_only)
        .map(|p| p.name)
        .collect();
    assert_eq!(read_only, ["arm", "control_period_s"]);

    let mut p = ImpedanceParams::shipped(Side::Right);
    p.damping[3] = -1.0;
    assert!(
        matches!(p.clone().validated().unwrap_err(),
            CheckError::OutOfRange { ref name, value, .. } if name == "damping[3]" && value == -1.0),
        "{:?}",
        p.validated()
    );
    let mut p = ImpedanceParams::shipped(Side::Left);
    p.clik_gain_per_s = 500.0;
    assert_eq!(
        p.validated().unwrap_err(),
        CheckError::Inconsistent {
            name: "clik_gain_per_s".into(),
            values: vec![500.0, 0.01],
            rule: "clik_gain_per_s must be below 1/control_period_s",
        }
    );
}

//! Position-based impedance control of one hand (the paper's eq. 2), a pure core: no DDS, no
//! clock. Each control period it takes the reference pose y_d (with its rate and
//! acceleration), the wrench measured at the wrist and the measured joint angles, and returns
//! the joint targets θ_m, θ̇_m for the joint-space loop (SAC).
//!
//! **Impedance model**, per axis i of the 6-D hand pose (x, y, z, then orientation as the
//! rotation vector of R_m·R_dᵀ), with e = y_m − y_d:
//!
//! ```text
//! M_i·ë_i + D_i·ė_i + K_i·e_i = F*_i − F_i        (acceleration_of_error = true)
//! M_i·ÿ_m,i + D_i·ė_i + K_i·e_i = F*_i − F_i      (false: the paper's printed form)
//! ```
//!
//! discretised exactly (zero-order hold of F* − F and ÿ_d over the period). Axes marked as
//! pure position (the paper's '*') keep e_i = 0: y_m = y_d there.
//!
//! **Joint targets**: θ̇_m = J⁺(θ_m)·(ẏ_m + k_c·(y_m ⊖ fk(θ_m))) + (I − J⁺J)·θ̇_0, integrated over the
//! period: the correction term keeps θ_m on y_m (no drift), θ̇_0 pushes θ_m away from the joint
//! limits in the arm's one-dimensional null space, and θ_m is kept `joint_limit_margin_rad`
//! inside the limits. J⁺ = Q⁻¹Jᵀ(J·Q⁻¹Jᵀ + λ²I)⁻¹ is the Q-weighted pseudo-inverse, damped
//! (λ² > 0) only near singularities; the damping used is reported.
#![warn(missing_docs)]

pub mod params;
pub mod pinv;

use nalgebra::{Matrix2, Matrix3, SMatrix, Vector2, Vector3, Vector6};
pub use params::ImpedanceParams;
use pneumarm_model::{rotation_vector, ArmModel, FrameId, JointVector, Pose};

/// A 6-vector of the hand's task space: (x, y, z, rx, ry, rz).
pub type TaskVector = Vector6<f64>;

/// Errors from building a controller.
#[derive(Debug, thiserror::Error)]
pub enum ImpedanceError {
    /// Bad parameters.
    #[error(transparent)]
    Params(#[from] params::ParamError),
    /// The arm model lacks a frame.
    #[error("arm model: {0}")]
    Model(#[from] pneumarm_model::ModelError),
}

/// The reference trajectory at one instant, base frame.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Reference {
    /// y_d: the reference hand (tool-centre) pose.
    pub pose: Pose,
    /// ẏ_d: linear then angular velocity, m/s and rad/s.
    pub twist: TaskVector,
    /// ÿ_d: linear then angular acceleration.
    pub accel: TaskVector,
    /// F*: the force and torque the hand should exert on its environment, N and N·m; `None`
    /// uses the `force_ref` parameter.
    pub force_ref: Option<TaskVector>,
    /// The wrench an expected load adds to what the hand exerts on its environment, N and
    /// N·m, base axes at the tool centre: e.g. +z half the weight of a ball carried by two
    /// hands. Not part of the impedance law (eq. 2); only fed forward to the joints, with F*,
    /// as [`ImpedanceOutput::joint_torque_feedforward`]. Zero for none.
    pub load_wrench: TaskVector,
}

/// A wrench measured by the wrist sensor: the hand's push on its environment, in the sensor
/// frame, torque about the sensor's origin.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct SensorWrench {
    /// Force, N.
    pub force: Vector3<f64>,
    /// Torque, N·m.
    pub torque: Vector3<f64>,
}

/// What the controller reports each period (the content of `ImpedanceState`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ImpedanceOutput {
    /// Joint targets θ_m, rad.
    pub theta_m: JointVector,
    /// Joint target rates θ̇_m, rad/s.
    pub theta_m_dot: JointVector,
    /// y_d as (position, rotation vector), base frame.
    pub y_d: TaskVector,
    /// y_m, the impedance model's pose.
    pub y_m: TaskVector,
    /// y_e = y_m ⊖ y_d.
    pub y_e: TaskVector,
    /// y, the measured hand pose.
    pub y: TaskVector,
    /// F, the measured wrench at the tool centre, base frame.
    pub force: TaskVector,
    /// F*, the reference wrench.
    pub force_ref: TaskVector,
    /// λ² used in J⁺ (0 when undamped).
    pub pinv_damping: f64,
    /// Whether θ_m was held at a limit margin this period.
    pub limit_held: bool,
    /// τ_ff = Jᵀ(F*_a + load), N·m: the joint torques that make the hand exert F* on its
    /// impedance axes (F*_a, zero on '*' axes) and carry the reference's load wrench, with J at
    /// the joint targets θ_m. The joint loop may feed them forward.
    pub joint_torque_feedforward: JointVector,
}

/// Exact discretisation of one axis: x = (e, ė), inputs (F* − F, ÿ_d).
#[derive(Debug, Clone, Copy, PartialEq)]
struct AxisStep {
    phi: Matrix2<f64>,
    gamma: SMatrix<f64, 2, 2>,
}

impl AxisStep {
    fn new(m: f64, d: f64, k: f64, error_form: bool, dt: f64) -> AxisStep {
        // ẋ = A x + B [u, ÿ_d]: ë = (u − d ė − k e)/m − (error_form ? 0 : ÿ_d).
        let mut aug = SMatrix::<f64, 4, 4>::zeros();
        aug[(0, 1)] = 1.0;
        aug[(1, 0)] = -k / m;
        aug[(1, 1)] = -d / m;
        aug[(1, 2)] = 1.0 / m;
        aug[(1, 3)] = if error_form { 0.0 } else { -1.0 };
        let e = (aug * dt).exp();
        AxisStep {
            phi: e.fixed_view::<2, 2>(0, 0).into_owned(),
            gamma: e.fixed_view::<2, 2>(0, 2).into_owned(),
        }
    }
}

/// A pose as (position, rotation vector).
pub fn pose_vector(p: &Pose) -> TaskVector {
    let r = rotation_vector(p.rotation.matrix());
    let t = p.translation.vector;
    TaskVector::new(t.x, t.y, t.z, r.x, r.y, r.z)
}

/// The impedance controller of one arm.
#[derive(Debug, Clone)]
pub struct ImpedanceController {
    params: ImpedanceParams,
    model: ArmModel,
    sensor: FrameId,
    steps: [AxisStep; 6],
    step_dt: f64,
    /// Per axis (e, ė).
    error: [Vector2<f64>; 6],
    theta_m: JointVector,
    /// g(θ_m) when the controller started: the gravity load the joint loop was holding then.
    gravity_at_start: JointVector,
    started: bool,
    pinv: pinv::PinvSolver,
    lower: JointVector,
    upper: JointVector,
}

/// The joint limits less `margin`, lower and upper: where θ_m is held.
fn joint_bounds(model: &ArmModel, margin: f64) -> (JointVector, JointVector) {
    (
        JointVector::from_fn(|i, _| model.limits()[i].lower + margin),
        JointVector::from_fn(|i, _| model.limits()[i].upper - margin),
    )
}

impl ImpedanceController {
    /// A controller for the arm of `model` (its tool frame is the hand, its `{side}_ft_sensor`
    /// frame the wrist sensor).
    pub fn new(
        params: ImpedanceParams,
        model: ArmModel,
        sensor_frame: &str,
    ) -> Result<Self, ImpedanceError> {
        let params = params.validated().map_err(params::ParamError::from)?;
        let sensor = model.frame_id(sensor_frame)?;
        let (lower, upper) = joint_bounds(&model, params.joint_limit_margin_rad);
        let dt = params.control_period_s;
        let steps = Self::axis_steps(&params, dt);
        Ok(ImpedanceController {
            steps,
            step_dt: dt,
            error: [Vector2::zeros(); 6],
            theta_m: JointVector::zeros(),
            gravity_at_start: JointVector::zeros(),
            started: false,
            pinv: pinv::PinvSolver::default(),
            lower,
            upper,
            sensor,
            model,
            params,
        })
    }

    fn axis_steps(p: &ImpedanceParams, dt: f64) -> [AxisStep; 6] {
        std::array::from_fn(|i| {
            AxisStep::new(
                p.mass[i],
                p.damping[i],
                p.stiffness[i],
                p.acceleration_of_error,
                dt,
            )
        })
    }

    /// The parameters in force.
    pub fn params(&self) -> &ImpedanceParams {
        &self.params
    }

    /// The arm model.
    pub fn model(&self) -> &ArmModel {
        &self.model
    }

    /// Whether [`ImpedanceController::start`] has run.
    pub fn started(&self) -> bool {
        self.started
    }

    /// Starts from where the arm is: θ_m = θ (clamped inside the margins), and y_m = fk(θ_m),
    /// so the model's error y_m ⊖ y_d starts at the arm's offset from the reference and decays
    /// by the impedance dynamics instead of jumping.
    pub fn start(&mut self, theta: &JointVector, reference: &Reference) {
        self.theta_m = clamp(theta, &self.lower, &self.upper);
        self.gravity_at_start = self.model.gravity(&self.theta_m);
        let pose = self.model.tool_pose(&self.theta_m);
        let e = pose_error(&pose, &reference.pose);
        for i in 0..6 {
            self.error[i] = Vector2::new(
                if self.params.impedance_axis[i] {
                    e[i]
                } else {
                    0.0
                },
                0.0,
            );
        }
        self.started = true;
    }

    /// Replaces the parameters online, validated as at start. The model's error state is kept,
    /// so y_m, θ_m and the output do not jump (bumpless).
    pub fn set_params(&mut self, params: ImpedanceParams) -> Result<(), ImpedanceError> {
        let params = params.validated().map_err(params::ParamError::from)?;
        self.steps = Self::axis_steps(&params, self.step_dt);
        for i in 0..6 {
            if !params.impedance_axis[i] {
                self.error[i] = Vector2::zeros();
            }
        }
        (self.lower, self.upper) = joint_bounds(&self.model, params.joint_limit_margin_rad);
        self.params = params;
        Ok(())
    }

    /// The measured wrench at the tool centre, base frame, from the wrist sensor's reading and
    /// the measured joint angles.
    pub fn tool_wrench(&self, theta: &JointVector, w: &SensorWrench) -> TaskVector {
        let sensor = self.model.frame_pose(theta, self.sensor);
        let tool = self.model.tool_pose(theta);
        wrench_at_tool(&sensor, &tool, w)
    }

    /// One control period of length `dt`, s. Starts from `theta` if not started yet. Inputs
    /// that are not finite leave the model unchanged and return the last targets at rest.
    pub fn step(
        &mut self,
        reference: &Reference,
        wrench: &SensorWrench,
        theta: &JointVector,
        dt: f64,
    ) -> ImpedanceOutput {
        if !self.started {
            self.start(theta, reference);
        }
        let finite = theta.iter().all(|v| v.is_finite())
            && wrench
                .force
                .iter()
                .chain(wrench.torque.iter())
                .all(|v| v.is_finite())
            && reference
                .twist
                .iter()
                .chain(reference.accel.iter())
                .chain(reference.force_ref.iter().flatten())
                .chain(reference.load_wrench.iter())
                .all(|v| v.is_finite())
            && reference
                .pose
                .translation
                .vector
                .iter()
                .all(|v| v.is_finite())
            && reference
                .pose
                .rotation
                .matrix()
                .iter()
                .all(|v| v.is_finite())
            && dt.is_finite()
            && dt > 0.0;
        // The measured hand and sensor poses, computed once for the wrench and for y.
        let measured = theta.iter().all(|v| v.is_finite()).then(|| {
            (
                self.model.tool_pose(theta),
                self.model.frame_pose(theta, self.sensor),
            )
        });
        let force = if let (true, Some((tool, sensor))) = (finite, &measured) {
            wrench_at_tool(sensor, tool, wrench)
        } else {
            TaskVector::zeros()
        };
        if finite && (dt - self.step_dt).abs() > 1e-12 {
            self.steps = Self::axis_steps(&self.params, dt);
            self.step_dt = dt;
        }
        let p = &self.params;
        let force_ref = reference
            .force_ref
            .unwrap_or_else(|| TaskVector::from_column_slice(&p.force_ref));
        if finite {
            for i in 0..6 {
                if p.impedance_axis[i] {
                    let s = &self.steps[i];
                    let u = Vector2::new(force_ref[i] - force[i], reference.accel[i]);
                    self.error[i] = s.phi * self.error[i] + s.gamma * u;
                } else {
                    self.error[i] = Vector2::zeros();
                }
            }
        }
        // y_m = y_d ⊕ e, ẏ_m = ẏ_d + ė.
        let e = TaskVector::from_fn(|i, _| self.error[i].x);
        let e_dot = TaskVector::from_fn(|i, _| self.error[i].y);
        let y_m_pose = compose(&reference.pose, &e);
        let y_m_dot = if finite {
            reference.twist + e_dot
        } else {
            TaskVector::zeros()
        };
        // Closed-loop inverse kinematics towards y_m.
        let (pose_m, jac) = self.model.tool_pose_and_jacobian(&self.theta_m);
        let joint_torque_feedforward = if finite {
            let pushed = TaskVector::from_fn(|i, _| {
                let f = if p.impedance_axis[i] {
                    force_ref[i]
                } else {
                    0.0
                };
                f + reference.load_wrench[i]
            });
            let gravity = if p.gravity_feedforward {
                self.model.gravity(&self.theta_m) - self.gravity_at_start
            } else {
                JointVector::zeros()
            };
            jac.transpose() * pushed + gravity
        } else {
            JointVector::zeros()
        };
        let correction = pose_error(&y_m_pose, &pose_m);
        let cmd = y_m_dot + correction * p.clik_gain_per_s;
        let q_inv = JointVector::from_fn(|i, _| 1.0 / p.joint_weights[i]);
        let pinv = self
            .pinv
            .factor(&jac, &q_inv, p.pinv_singular_threshold, p.pinv_max_damping);
        let mut theta_dot = pinv.apply(&cmd);
        // Null space: away from the joint limits (gradient of −Σ((θ − mid)/range)²),
        // projected by (I − J⁺J).
        let grad = JointVector::from_fn(|i, _| {
            let (lo, hi) = (self.lower[i], self.upper[i]);
            -2.0 * (self.theta_m[i] - 0.5 * (lo + hi)) / ((hi - lo) * (hi - lo))
        });
        let null = grad - pinv.apply(&(jac * grad));
        theta_dot += null * p.null_space_gain_per_s;
        let step_dt = if finite { dt } else { 0.0 };
        let next = self.theta_m + theta_dot * step_dt;
        let clamped = clamp(&next, &self.lower, &self.upper);
        let limit_held = clamped != next;
        if limit_held {
            theta_dot = (clamped - self.theta_m) / step_dt.max(f64::MIN_POSITIVE);
        }
        if finite {
            self.theta_m = clamped;
        } else {
            theta_dot = JointVector::zeros();
        }
        let y = measured.map_or(TaskVector::zeros(), |(tool, _)| pose_vector(&tool));
        ImpedanceOutput {
            theta_m: self.theta_m,
            theta_m_dot: theta_dot,
            y_d: pose_vector(&reference.pose),
            y_m: pose_vector(&y_m_pose),
            y_e: pose_error(&y_m_pose, &reference.pose),
            y,
            force,
            force_ref,
            pinv_damping: pinv.damping,
            limit_held,
            joint_torque_feedforward,
        }
    }
}

/// The sensor's reading as a wrench at the tool centre in base axes, given both poses.
fn wrench_at_tool(sensor: &Pose, tool: &Pose, w: &SensorWrench) -> TaskVector {
    let f = sensor.rotation * w.force;
    // Moving the reference point from the sensor to the tool centre.
    let m = sensor.rotation * w.torque
        + (sensor.translation.vector - tool.translation.vector).cross(&f);
    TaskVector::new(f.x, f.y, f.z, m.x, m.y, m.z)
}

/// a ⊖ b: position difference and the rotation vector of R_a·R_bᵀ.
pub fn pose_error(a: &Pose, b: &Pose) -> TaskVector {
    let dp = a.translation.vector - b.translation.vector;
    let dr = rotation_vector(&(a.rotation.matrix() * b.rotation.matrix().transpose()));
    TaskVector::new(dp.x, dp.y, dp.z, dr.x, dr.y, dr.z)
}

/// b ⊕ e: translation by e's first three entries, rotation by exp(e's last three)·R_b.
pub fn compose(b: &Pose, e: &TaskVector) -> Pose {
    let r = nalgebra::Rotation3::from_scaled_axis(Vector3::new(e[3], e[4], e[5]));
    let rot: Matrix3<f64> = r.matrix() * b.rotation.matrix();
    Pose::from_parts(
        nalgebra::Translation3::from(b.translation.vector + Vector3::new(e[0], e[1], e[2])),
        nalgebra::Rotation3::from_matrix_unchecked(rot),
    )
}

fn clamp(v: &JointVector, lo: &JointVector, hi: &JointVector) -> JointVector {
    JointVector::from_fn(|i, _| v[i].clamp(lo[i], hi[i]))
}

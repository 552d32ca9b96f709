//! Kinematics and rigid-body dynamics of one 7-DOF pneumarm arm, built from the URDF.
//!
//! Each arm of the dual manipulator is a serial chain of seven revolute joints from
//! `base_link` to the hand. [`ArmModel`] computes, for joint angles θ (and rates θ̇, θ̈):
//!
//! - the pose of the tool centre and of every link rigidly attached to the arm
//!   ([`ArmModel::tool_pose`], [`ArmModel::frame_pose`]);
//! - the geometric Jacobian at the tool centre, 6×7, rows (v_x, v_y, v_z, ω_x, ω_y, ω_z) in
//!   base axes ([`ArmModel::jacobian`]);
//! - inverse dynamics by the recursive Newton–Euler algorithm ([`ArmModel::inverse_dynamics`]),
//!   the joint-space inertia M(θ) by the composite-rigid-body algorithm
//!   ([`ArmModel::mass_matrix`]), the gravity vector g(θ) and the centrifugal/Coriolis vector
//!   h(θ, θ̇) of the paper's eq. (1), τ = M(θ)θ̈ + h(θ, θ̇) + g(θ).
//!
//! Joints are found in the URDF by name, not by file order. Links hanging off the chain through
//! fixed joints (sensor flange, pad, tool frame) are merged into their moving body, as URDF
//! parsers for dynamics do. All per-call work uses fixed-size arrays on the stack: no heap
//! allocation after construction.
//!
//! Internally each body frame is the URDF link frame turned so that its joint axis is z; the
//! public API speaks only of URDF frames and base axes.
//!
//! ```
//! use pneumarm_model::{ArmModel, JointVector};
//! use pneumarm_description::Side;
//! let arm = ArmModel::from_description(Side::Left).unwrap();
//! let q = JointVector::zeros();
//! let pose = arm.tool_pose(&q);
//! assert!(pose.translation.vector.z < 0.81); // the arm hangs below the shoulder
//! let m = arm.mass_matrix(&q);
//! assert!(m.cholesky().is_some());
//! ```
#![warn(missing_docs)]

mod chain;
mod dynamics;
mod ik;
mod kinematics;
pub mod plausible;

pub use ik::{IkOptions, IkSolution};
pub use kinematics::{rotation_vector, Pose};
pub use pneumarm_description::Side;

use nalgebra::{Matrix3, SMatrix, SVector, Vector3};

/// Degrees of freedom of one arm.
pub const DOF: usize = pneumarm_description::ARM_JOINTS;

/// A vector of the seven joint quantities of one arm, in chain order.
pub type JointVector = SVector<f64, DOF>;
/// The 7×7 joint-space inertia matrix.
pub type MassMatrix = SMatrix<f64, DOF, DOF>;
/// The 6×7 geometric Jacobian: rows v_x, v_y, v_z, ω_x, ω_y, ω_z.
pub type Jacobian = SMatrix<f64, 6, DOF>;

/// Errors from building an arm model.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ModelError {
    /// The URDF did not parse.
    #[error("URDF: {0}")]
    Urdf(String),
    /// A joint named for the arm is not in the URDF.
    #[error("joint `{0}` is not in the URDF")]
    MissingJoint(String),
    /// A link is referenced but not defined.
    #[error("link `{0}` is not in the URDF")]
    MissingLink(String),
    /// A joint of the arm is not revolute.
    #[error("joint `{joint}` is {kind}, not revolute")]
    NotRevolute {
        /// The joint.
        joint: String,
        /// Its URDF type.
        kind: String,
    },
    /// A joint axis is zero or not finite.
    #[error("joint `{0}` has no usable axis")]
    BadAxis(String),
    /// The joints do not form one serial chain from the base.
    #[error("the arm's joints do not form a serial chain: {detail}")]
    NotAChain {
        /// What is wrong.
        detail: String,
    },
    /// A moving body has no mass.
    #[error("body of link `{0}` has no mass")]
    NoMass(String),
    /// A frame asked for by name is not attached to the arm.
    #[error("frame `{0}` is not attached to the arm")]
    UnknownFrame(String),
}

/// Limits of one joint, as in the URDF.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct JointLimit {
    /// Lower position limit, rad.
    pub lower: f64,
    /// Upper position limit, rad.
    pub upper: f64,
    /// Velocity limit, rad/s.
    pub velocity: f64,
    /// Effort limit, N·m.
    pub effort: f64,
}

/// A link frame rigidly attached to one moving body of the arm.
#[derive(Debug, Clone)]
pub(crate) struct Frame {
    name: String,
    /// Index of the body (= of its joint).
    body: usize,
    /// The frame's rotation and origin in the body's internal frame.
    rot: Matrix3<f64>,
    pos: Vector3<f64>,
}

/// A handle to a frame attached to the arm, from [`ArmModel::frame_id`].
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct FrameId(usize);

/// The kinematic and dynamic model of one arm.
#[derive(Debug, Clone)]
pub struct ArmModel {
    joint_names: [String; DOF],
    base: String,
    /// Rotation F_i of joint i's zero frame in body i−1's internal frame (body −1: the base).
    placement_rot: [kinematics::FixedRot; DOF],
    /// Origin of joint i in body i−1's internal frame.
    placement_pos: [Vector3<f64>; DOF],
    /// Mass of body i (with its fixed attachments), kg.
    mass: [f64; DOF],
    /// Centre of mass of body i in its internal frame.
    com: [Vector3<f64>; DOF],
    /// Inertia of body i about its centre of mass, internal axes.
    inertia_com: [Matrix3<f64>; DOF],
    /// Inertia of body i about its frame's origin, internal axes (for CRBA).
    inertia_origin: [Matrix3<f64>; DOF],
    /// First moment of mass m_i·c_i of body i, internal axes.
    first_moment: [Vector3<f64>; DOF],
    /// A_i: the internal frame of body i is its URDF link frame times A_i.
    link_align: [Matrix3<f64>; DOF],
    limits: [JointLimit; DOF],
    frames: Vec<Frame>,
    /// Index into `frames` of the tool-centre frame.
    tool: usize,
    /// Gravity in base axes, m/s².
    gravity: Vector3<f64>,
}

impl ArmModel {
    /// Builds the chain of the seven joints `joint_names` (in chain order) from `base` in the
    /// URDF text; `tool` names the link frame used as the tool centre.
    pub fn from_urdf_str(
        urdf: &str,
        joint_names: &[&str; DOF],
        base: &str,
        tool: &str,
    ) -> Result<Self, ModelError> {
        chain::build(urdf, joint_names, base, tool)
    }

    /// One pneumarm arm from a pneumarm URDF (`base_link`, the `left_`/`right_` joint names).
    pub fn from_urdf_for_side(urdf: &str, side: Side) -> Result<Self, ModelError> {
        let names = side.joint_names();
        let refs: [&str; DOF] = std::array::from_fn(|i| names[i].as_str());
        Self::from_urdf_str(
            urdf,
            &refs,
            pneumarm_description::BASE_LINK,
            &side.tool_frame(),
        )
    }

    /// One arm of the URDF shipped with pneumarm (`urdf/pneumarm.urdf`).
    pub fn from_description(side: Side) -> Result<Self, ModelError> {
        Self::from_urdf_for_side(pneumarm_description::URDF, side)
    }

    /// The joint names, in chain order.
    pub fn joint_names(&self) -> &[String; DOF] {
        &self.joint_names
    }

    /// The base link the chain starts from.
    pub fn base_link(&self) -> &str {
        &self.base
    }

    /// The joint limits, in chain order.
    pub fn limits(&self) -> &[JointLimit; DOF] {
        &self.limits
    }

    /// Gravity in base axes, m/s² (default (0, 0, −9.80665)).
    pub fn gravity_vector(&self) -> Vector3<f64> {
        self.gravity
    }

    /// Sets gravity in base axes, m/s².
    pub fn set_gravity_vector(&mut self, g: Vector3<f64>) {
        self.gravity = g;
    }

    /// Mass of each moving body (with the links rigidly attached to it), kg.
    pub fn body_masses(&self) -> [f64; DOF] {
        self.mass
    }

    /// Whether every joint of `q` lies within its limits.
    pub fn within_limits(&self, q: &JointVector) -> bool {
        (0..DOF).all(|i| q[i] >= self.limits[i].lower && q[i] <= self.limits[i].upper)
    }

    /// `q` with each joint clamped into its limits.
    pub fn clamp_to_limits(&self, q: &JointVector) -> JointVector {
        JointVector::from_fn(|i, _| q[i].clamp(self.limits[i].lower, self.limits[i].upper))
    }

    /// The handle of a link frame attached to the arm (any link of a moving body, e.g. the
    /// tool, the sensor flange, the pad, or the link of a joint).
    pub fn frame_id(&self, name: &str) -> Result<FrameId, ModelError> {
        self.frames
            .iter()
            .position(|f| f.name == name)
            .map(FrameId)
            .ok_or_else(|| ModelError::UnknownFrame(name.to_string()))
    }

    /// The tool-centre frame.
    pub fn tool_frame(&self) -> FrameId {
        FrameId(self.tool)
    }

    /// The name of a frame.
    pub fn frame_name(&self, id: FrameId) -> &str {
        &self.frames[id.0].name
    }

    /// Names of every link frame attached to the arm, with the index of the joint that moves it.
    pub fn frames(&self) -> impl Iterator<Item = (&str, usize)> {
        self.frames.iter().map(|f| (f.name.as_str(), f.body))
    }
}

#[cfg(test)]
mod tests;

//! Forward kinematics and the geometric Jacobian.

use crate::{ArmModel, FrameId, Jacobian, JointVector, DOF};
use nalgebra::{IsometryMatrix3, Matrix3, Rotation3, Translation3, Vector3};

/// A pose: rotation matrix and translation (x_base = R·x_frame + p).
pub type Pose = IsometryMatrix3<f64>;

/// Base-frame rotation and origin of each body's internal frame.
#[derive(Debug, Clone, Copy)]
pub(crate) struct BodyPoses {
    pub r: [Matrix3<f64>; DOF],
    pub p: [Vector3<f64>; DOF],
}

/// `a · Rz(q)` given cos q and sin q: only the first two columns change.
#[inline(always)]
pub(crate) fn mul_rot_z(a: &Matrix3<f64>, c: f64, s: f64) -> Matrix3<f64> {
    let x = a.column(0).into_owned();
    let y = a.column(1).into_owned();
    Matrix3::from_columns(&[x * c + y * s, y * c - x * s, a.column(2).into_owned()])
}

/// The rotation of body i's internal frame in body i−1's: F_i · Rz(q_i).
#[inline(always)]
pub(crate) fn relative_rotation(model: &ArmModel, i: usize, q: f64) -> Matrix3<f64> {
    let (s, c) = q.sin_cos();
    mul_rot_z(&model.placement_rot[i], c, s)
}

fn pose(r: Matrix3<f64>, p: Vector3<f64>) -> Pose {
    IsometryMatrix3::from_parts(Translation3::from(p), Rotation3::from_matrix_unchecked(r))
}

impl ArmModel {
    pub(crate) fn body_poses(&self, q: &JointVector) -> BodyPoses {
        let mut r = [Matrix3::identity(); DOF];
        let mut p = [Vector3::zeros(); DOF];
        let mut r_prev = Matrix3::identity();
        let mut p_prev = Vector3::zeros();
        for i in 0..DOF {
            let (s, c) = q[i].sin_cos();
            p[i] = p_prev + r_prev * self.placement_pos[i];
            r[i] = mul_rot_z(&(r_prev * self.placement_rot[i]), c, s);
            r_prev = r[i];
            p_prev = p[i];
        }
        BodyPoses { r, p }
    }

    fn frame_pose_from(&self, poses: &BodyPoses, id: FrameId) -> (Matrix3<f64>, Vector3<f64>) {
        let f = &self.frames[id.0];
        let (r, p) = (&poses.r[f.body], &poses.p[f.body]);
        (r * f.rot, p + r * f.pos)
    }

    /// Pose of the tool-centre frame in the base frame.
    pub fn tool_pose(&self, q: &JointVector) -> Pose {
        self.frame_pose(q, FrameId(self.tool))
    }

    /// Pose of an attached frame in the base frame.
    pub fn frame_pose(&self, q: &JointVector, id: FrameId) -> Pose {
        // Only the bodies up to the frame's own are needed.
        let body = self.frames[id.0].body;
        let mut r = Matrix3::identity();
        let mut p = Vector3::zeros();
        for i in 0..=body {
            let (s, c) = q[i].sin_cos();
            p += r * self.placement_pos[i];
            r = mul_rot_z(&(r * self.placement_rot[i]), c, s);
        }
        let f = &self.frames[id.0];
        pose(r * f.rot, p + r * f.pos)
    }

    /// Poses, in the base frame, of every frame attached to the arm (see [`ArmModel::frames`]),
    /// from one forward pass.
    pub fn frame_poses(&self, q: &JointVector) -> impl Iterator<Item = (&str, Pose)> + '_ {
        let poses = self.body_poses(q);
        (0..self.frames.len()).map(move |k| {
            let (r, p) = self.frame_pose_from(&poses, FrameId(k));
            (self.frames[k].name.as_str(), pose(r, p))
        })
    }

    /// The geometric Jacobian at the tool centre, in base axes: ẋ = J(θ)·θ̇ with
    /// ẋ = (v, ω), v the velocity of the tool-centre point.
    pub fn jacobian(&self, q: &JointVector) -> Jacobian {
        self.frame_jacobian(q, FrameId(self.tool))
    }

    /// The geometric Jacobian at the origin of an attached frame, in base axes.
    pub fn frame_jacobian(&self, q: &JointVector, id: FrameId) -> Jacobian {
        self.pose_and_jacobian(q, id).1
    }

    /// The tool-centre pose and its Jacobian from one forward pass.
    pub fn tool_pose_and_jacobian(&self, q: &JointVector) -> (Pose, Jacobian) {
        self.pose_and_jacobian(q, FrameId(self.tool))
    }

    fn pose_and_jacobian(&self, q: &JointVector, id: FrameId) -> (Pose, Jacobian) {
        let poses = self.body_poses(q);
        let (r, p) = self.frame_pose_from(&poses, id);
        let body = self.frames[id.0].body;
        let mut j = Jacobian::zeros();
        for i in 0..=body {
            let z = poses.r[i].column(2).into_owned();
            let v = z.cross(&(p - poses.p[i]));
            j.fixed_view_mut::<3, 1>(0, i).copy_from(&v);
            j.fixed_view_mut::<3, 1>(3, i).copy_from(&z);
        }
        (pose(r, p), j)
    }
}

/// The rotation vector (axis × angle, angle in [0, π]) of a rotation matrix: the logarithm of
/// SO(3), accurate for small angles as for angles near π (nalgebra's `scaled_axis` goes
/// through `acos`, which loses half the digits near zero).
pub fn rotation_vector(r: &Matrix3<f64>) -> Vector3<f64> {
    // 2·sin θ·axis from the skew part, 2·cos θ + 1 from the trace.
    let s = Vector3::new(
        r[(2, 1)] - r[(1, 2)],
        r[(0, 2)] - r[(2, 0)],
        r[(1, 0)] - r[(0, 1)],
    );
    let sin2 = s.norm();
    let cos2 = r.trace() - 1.0;
    let angle = sin2.atan2(cos2);
    if angle < 1e-6 {
        // θ/(2 sin θ) → 1/2 (1 + θ²/6)
        return s * (0.5 + angle * angle / 12.0);
    }
    if angle < std::f64::consts::PI - 1e-6 {
        return s * (angle / sin2);
    }
    // Near π: the axis from the symmetric part, R + Rᵀ = 2 cos θ I + 2 (1 − cos θ) a aᵀ;
    // the sign from the skew part where it still carries one.
    let b = (r + r.transpose()) * 0.5 - Matrix3::identity() * (0.5 * cos2);
    let k = (0..3)
        .max_by(|&i, &j| b[(i, i)].total_cmp(&b[(j, j)]))
        .unwrap_or(0);
    let mut axis = b.column(k).into_owned() / b[(k, k)].max(f64::MIN_POSITIVE).sqrt();
    axis.normalize_mut();
    if axis.dot(&s) < 0.0 {
        axis = -axis;
    }
    axis * angle
}

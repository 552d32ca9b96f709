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

/// A constant rotation of the chain (a joint placement F_i). Most robot descriptions place
/// joints with axis-aligned frames, which after aligning the joint axes with z leaves F_i a
/// signed permutation; that case costs no multiplications, any other is a full matrix.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) enum FixedRot {
    /// Column j of the matrix is `sign[j]·e_perm[j]`.
    Perm { perm: [usize; 3], sign: [f64; 3] },
    /// Any other rotation.
    General(Matrix3<f64>),
}

impl FixedRot {
    /// Classifies `m`; entries within 1e-14 of −1, 0 or 1 count as exact.
    pub(crate) fn from_matrix(m: &Matrix3<f64>) -> FixedRot {
        let mut perm = [0usize; 3];
        let mut sign = [0.0; 3];
        let mut rows_used = [false; 3];
        for j in 0..3 {
            let mut found = None;
            for i in 0..3 {
                let v = m[(i, j)];
                if (v.abs() - 1.0).abs() < 1e-14 {
                    if found.is_some() {
                        return FixedRot::General(*m);
                    }
                    found = Some((i, v.signum()));
                } else if v.abs() >= 1e-14 {
                    return FixedRot::General(*m);
                }
            }
            match found {
                Some((i, sg)) if !rows_used[i] => {
                    rows_used[i] = true;
                    perm[j] = i;
                    sign[j] = sg;
                }
                _ => return FixedRot::General(*m),
            }
        }
        FixedRot::Perm { perm, sign }
    }

    /// The rotation as a matrix.
    #[allow(dead_code)]
    pub(crate) fn matrix(&self) -> Matrix3<f64> {
        match self {
            FixedRot::General(m) => *m,
            FixedRot::Perm { perm, sign } => {
                let mut m = Matrix3::zeros();
                for j in 0..3 {
                    m[(perm[j], j)] = sign[j];
                }
                m
            }
        }
    }

    /// F·v
    #[inline(always)]
    pub(crate) fn mul_vec(&self, v: &Vector3<f64>) -> Vector3<f64> {
        match self {
            FixedRot::General(m) => m * v,
            FixedRot::Perm { perm, sign } => {
                let mut out = Vector3::zeros();
                for j in 0..3 {
                    out[perm[j]] = sign[j] * v[j];
                }
                out
            }
        }
    }

    /// Fᵀ·v
    #[inline(always)]
    pub(crate) fn tr_mul_vec(&self, v: &Vector3<f64>) -> Vector3<f64> {
        match self {
            FixedRot::General(m) => m.tr_mul(v),
            FixedRot::Perm { perm, sign } => Vector3::new(
                sign[0] * v[perm[0]],
                sign[1] * v[perm[1]],
                sign[2] * v[perm[2]],
            ),
        }
    }

    /// A·F
    #[inline(always)]
    pub(crate) fn right_mul(&self, a: &Matrix3<f64>) -> Matrix3<f64> {
        match self {
            FixedRot::General(m) => a * m,
            FixedRot::Perm { perm, sign } => Matrix3::from_columns(&[
                a.column(perm[0]) * sign[0],
                a.column(perm[1]) * sign[1],
                a.column(perm[2]) * sign[2],
            ]),
        }
    }

    /// F·X·Fᵀ
    #[inline(always)]
    pub(crate) fn congruence(&self, x: &Matrix3<f64>) -> Matrix3<f64> {
        match self {
            FixedRot::General(m) => m * x * m.transpose(),
            FixedRot::Perm { perm, sign } => {
                let mut out = Matrix3::zeros();
                for i in 0..3 {
                    for j in 0..3 {
                        out[(perm[i], perm[j])] = sign[i] * sign[j] * x[(i, j)];
                    }
                }
                out
            }
        }
    }
}

/// The rotation Q_i = F_i·Rz(θ_i) of body i's internal frame in body i−1's.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Rel {
    f: FixedRot,
    c: f64,
    s: f64,
}

impl Rel {
    /// Q·v
    #[inline(always)]
    pub(crate) fn mul(&self, v: &Vector3<f64>) -> Vector3<f64> {
        let (c, s) = (self.c, self.s);
        self.f
            .mul_vec(&Vector3::new(c * v.x - s * v.y, s * v.x + c * v.y, v.z))
    }

    /// Qᵀ·v
    #[inline(always)]
    pub(crate) fn tr_mul(&self, v: &Vector3<f64>) -> Vector3<f64> {
        let w = self.f.tr_mul_vec(v);
        let (c, s) = (self.c, self.s);
        Vector3::new(c * w.x + s * w.y, c * w.y - s * w.x, w.z)
    }

    /// Q·X·Qᵀ
    #[inline(always)]
    pub(crate) fn congruence(&self, x: &Matrix3<f64>) -> Matrix3<f64> {
        let (c, s) = (self.c, self.s);
        // Rz·X: rows 0 and 1 mix.
        let r0 = x.row(0) * c - x.row(1) * s;
        let r1 = x.row(0) * s + x.row(1) * c;
        let rx = Matrix3::from_rows(&[r0, r1, x.row(2).into_owned()]);
        // (Rz·X)·Rzᵀ: columns 0 and 1 mix.
        let c0 = rx.column(0) * c - rx.column(1) * s;
        let c1 = rx.column(0) * s + rx.column(1) * c;
        let y = Matrix3::from_columns(&[c0, c1, rx.column(2).into_owned()]);
        self.f.congruence(&y)
    }
}

/// Q_i for joint angle `q`.
#[inline(always)]
pub(crate) fn relative_rotation(model: &ArmModel, i: usize, q: f64) -> Rel {
    let (s, c) = q.sin_cos();
    Rel {
        f: model.placement_rot[i],
        c,
        s,
    }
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
            r[i] = mul_rot_z(&self.placement_rot[i].right_mul(&r_prev), c, s);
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

    /// The origin of joint `j` (0-based, chain order) in the base frame.
    pub(crate) fn joint_origin(&self, q: &JointVector, j: usize) -> Vector3<f64> {
        let mut r = Matrix3::identity();
        let mut p = Vector3::zeros();
        for i in 0..=j {
            p += r * self.placement_pos[i];
            let (s, c) = q[i].sin_cos();
            r = mul_rot_z(&self.placement_rot[i].right_mul(&r), c, s);
        }
        p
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
            r = mul_rot_z(&self.placement_rot[i].right_mul(&r), c, s);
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

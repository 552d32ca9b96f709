//! Rigid-body dynamics: RNEA, CRBA, gravity, Coriolis/centrifugal terms and energies.
//!
//! Everything runs in the bodies' internal frames (joint axis = z), with Q_i = F_i·Rz(θ_i) the
//! rotation of body i in body i−1 and p_i the origin of joint i in body i−1.

use crate::kinematics::{relative_rotation, Rel};
use crate::{ArmModel, JointVector, MassMatrix, DOF};
use nalgebra::{Matrix3, Vector3};

/// `w × (0, 0, k)`.
#[inline(always)]
fn cross_z(w: &Vector3<f64>, k: f64) -> Vector3<f64> {
    Vector3::new(w.y * k, -w.x * k, 0.0)
}

impl ArmModel {
    fn relative_rotations(&self, q: &JointVector) -> [Rel; DOF] {
        std::array::from_fn(|i| relative_rotation(self, i, q[i]))
    }

    /// Recursive Newton–Euler with base acceleration `a0` (−g for gravity, 0 without).
    fn rnea_with(
        &self,
        q: &JointVector,
        qd: &JointVector,
        qdd: &JointVector,
        a0: Vector3<f64>,
    ) -> JointVector {
        self.rnea_rel(&self.relative_rotations(q), qd, qdd, a0)
    }

    fn rnea_rel(
        &self,
        rel: &[Rel; DOF],
        qd: &JointVector,
        qdd: &JointVector,
        a0: Vector3<f64>,
    ) -> JointVector {
        let mut force = [Vector3::zeros(); DOF];
        let mut torque = [Vector3::zeros(); DOF];
        let mut w = Vector3::zeros();
        let mut wd = Vector3::zeros();
        let mut a = a0;
        for i in 0..DOF {
            let e = &rel[i];
            let p = &self.placement_pos[i];
            // Acceleration of this joint's origin, from the parent's motion.
            a = e.tr_mul(&(a + wd.cross(p) + w.cross(&w.cross(p))));
            let w_in = e.tr_mul(&w);
            w = w_in + Vector3::new(0.0, 0.0, qd[i]);
            wd = e.tr_mul(&wd) + Vector3::new(0.0, 0.0, qdd[i]) + cross_z(&w_in, qd[i]);
            let c = &self.com[i];
            let ac = a + wd.cross(c) + w.cross(&w.cross(c));
            let inertia = &self.inertia_com[i];
            force[i] = ac * self.mass[i];
            torque[i] = inertia * wd + w.cross(&(inertia * w)) + c.cross(&force[i]);
        }
        let mut tau = JointVector::zeros();
        let mut f = Vector3::zeros();
        let mut n = Vector3::zeros();
        for i in (0..DOF).rev() {
            if i + 1 < DOF {
                let f_child = rel[i + 1].mul(&f);
                n = rel[i + 1].mul(&n) + self.placement_pos[i + 1].cross(&f_child);
                f = f_child;
            }
            f += force[i];
            n += torque[i];
            tau[i] = n.z;
        }
        tau
    }

    /// Inverse dynamics by RNEA: τ = M(θ)θ̈ + h(θ, θ̇) + g(θ), N·m.
    pub fn inverse_dynamics(
        &self,
        q: &JointVector,
        qd: &JointVector,
        qdd: &JointVector,
    ) -> JointVector {
        self.rnea_with(q, qd, qdd, -self.gravity)
    }

    /// The centrifugal and Coriolis vector h(θ, θ̇) of eq. (1), N·m.
    pub fn coriolis_centrifugal(&self, q: &JointVector, qd: &JointVector) -> JointVector {
        self.rnea_with(q, qd, &JointVector::zeros(), Vector3::zeros())
    }

    /// h(θ, θ̇) + g(θ): the torque that holds the arm at θ̈ = 0, N·m.
    pub fn nonlinear_effects(&self, q: &JointVector, qd: &JointVector) -> JointVector {
        self.rnea_with(q, qd, &JointVector::zeros(), -self.gravity)
    }

    /// The gravity vector g(θ) of eq. (1): the joint torques that balance gravity, N·m.
    pub fn gravity(&self, q: &JointVector) -> JointVector {
        let rel = self.relative_rotations(q);
        // Gravity in each body's frame.
        let mut g = [Vector3::zeros(); DOF];
        let mut gi = self.gravity;
        for i in 0..DOF {
            gi = rel[i].tr_mul(&gi);
            g[i] = gi;
        }
        // First moment of mass of the subtree below each joint, about its origin, in its frame.
        let mut tau = JointVector::zeros();
        let mut h = Vector3::zeros();
        let mut m = 0.0;
        for i in (0..DOF).rev() {
            if i + 1 < DOF {
                h = rel[i + 1].mul(&h) + self.placement_pos[i + 1] * m;
            }
            h += self.com[i] * self.mass[i];
            m += self.mass[i];
            // τ_i = −z·(h × g) = z·(g × h)
            tau[i] = g[i].x * h.y - g[i].y * h.x;
        }
        tau
    }

    /// The joint-space inertia matrix M(θ) by the composite-rigid-body algorithm, kg·m².
    pub fn mass_matrix(&self, q: &JointVector) -> MassMatrix {
        self.crba_rel(&self.relative_rotations(q))
    }

    /// M(θ) and h(θ, θ̇) + g(θ) together, sharing the joint rotations: what a forward-dynamics
    /// step needs.
    pub fn mass_matrix_and_nonlinear_effects(
        &self,
        q: &JointVector,
        qd: &JointVector,
    ) -> (MassMatrix, JointVector) {
        let rel = self.relative_rotations(q);
        (
            self.crba_rel(&rel),
            self.rnea_rel(&rel, qd, &JointVector::zeros(), -self.gravity),
        )
    }

    fn crba_rel(&self, rel: &[Rel; DOF]) -> MassMatrix {
        let mut out = MassMatrix::zeros();
        // Composite body below joint i in frame i: mass, first moment, inertia about the origin.
        let mut m = 0.0;
        let mut h = Vector3::zeros();
        let mut io = Matrix3::zeros();
        for i in (0..DOF).rev() {
            if i + 1 < DOF {
                // Move the composite of body i+1 into frame i.
                let r = &rel[i + 1];
                let p = &self.placement_pos[i + 1];
                let rh = r.mul(&h);
                // Parallel axis from origin i+1 to origin i (offset p), with m·c = rh:
                // I_i = R·I·Rᵀ + (2 rh·p + m|p|²)·I − (rh pᵀ + p rhᵀ + m p pᵀ).
                let s = 2.0 * rh.dot(p) + m * p.norm_squared();
                let mp = p * m;
                let outer = rh * p.transpose() + p * rh.transpose() + mp * p.transpose();
                io = r.congruence(&io) + Matrix3::from_diagonal_element(s) - outer;
                h = rh + mp;
            }
            io += self.inertia_origin[i];
            h += self.first_moment[i];
            m += self.mass[i];
            // Spatial force of the composite for unit θ̈_i: n = Io·z, f = z × h.
            let mut n = io.column(2).into_owned();
            let mut f = Vector3::new(-h.y, h.x, 0.0);
            out[(i, i)] = n.z;
            for j in (0..i).rev() {
                let r = &rel[j + 1];
                f = r.mul(&f);
                n = r.mul(&n) + self.placement_pos[j + 1].cross(&f);
                out[(j, i)] = n.z;
                out[(i, j)] = n.z;
            }
        }
        out
    }

    /// Kinetic energy ½·θ̇ᵀM(θ)θ̇, J.
    pub fn kinetic_energy(&self, q: &JointVector, qd: &JointVector) -> f64 {
        0.5 * qd.dot(&(self.mass_matrix(q) * qd))
    }

    /// Potential energy of gravity, −Σ m_k·g·c_k with c_k the base-frame centre of mass, J
    /// (zero at the base origin).
    pub fn potential_energy(&self, q: &JointVector) -> f64 {
        let poses = self.body_poses(q);
        (0..DOF)
            .map(|i| -self.mass[i] * self.gravity.dot(&(poses.p[i] + poses.r[i] * self.com[i])))
            .sum()
    }

    /// Forward dynamics: θ̈ = M(θ)⁻¹(τ − h(θ, θ̇) − g(θ)); `None` if M is not positive definite.
    pub fn forward_dynamics(
        &self,
        q: &JointVector,
        qd: &JointVector,
        tau: &JointVector,
    ) -> Option<JointVector> {
        let rhs = tau - self.nonlinear_effects(q, qd);
        self.mass_matrix(q).cholesky().map(|ch| ch.solve(&rhs))
    }
}

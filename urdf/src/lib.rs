//! The pneumarm robot description: the URDF of the 14-DOF pneumatic dual manipulator and the
//! generator that writes it from `params/arm_description.yaml`, the one place where Table 1 of
//! the paper (the link lengths L11…L18) and the chosen mass properties are written down.
//!
//! The left arm is built from the parameters; the right arm is its mirror image in the XZ
//! plane of `base_link` (y → −y). A mirrored revolute joint turns about −M·a (M the mirror,
//! a the left axis), so that equal joint angles give mirrored poses. See the parameter file for
//! the joint-by-joint layout and the mapping of L11…L18.
//!
//! ```
//! let desc = pneumarm_description::Description::from_yaml(pneumarm_description::PARAMS_YAML).unwrap();
//! assert_eq!(desc.to_urdf(), pneumarm_description::URDF);
//! ```
#![warn(missing_docs)]

use serde::Deserialize;
use std::fmt::Write as _;

/// The generated URDF, as committed in `urdf/pneumarm.urdf`.
pub const URDF: &str = include_str!("../pneumarm.urdf");

/// The parameter file the URDF is generated from, `params/arm_description.yaml`.
pub const PARAMS_YAML: &str = include_str!("../../params/arm_description.yaml");

/// Name of the root link (the torso, fixed to the world).
pub const BASE_LINK: &str = "base_link";

pub mod vocab;
pub use vocab::{
    arm_delta_p, chamber_names, chamber_pressures_of, cylinder_names, delta_p_of, joint_names,
    pick_by_name, subsystem_indices, Column, PickError, Side, ARM_CHAMBERS, ARM_CYLINDERS,
    ARM_JOINTS, CHAMBERS, CYLINDERS, CYLINDER_SUBSYSTEM, JOINTS, JOINT_SUBSYSTEM, JOINT_SUFFIXES,
    SUBSYSTEMS, SUBSYSTEM_CHAMBERS,
};

/// Errors from reading or checking the description parameters.
#[derive(Debug, thiserror::Error)]
pub enum DescriptionError {
    /// The YAML did not parse into the expected keys and types.
    #[error("arm description parameters: {0}")]
    Yaml(#[from] serde_norway::Error),
    /// A value is out of its physical range.
    #[error("arm description parameter `{key}` = {value}: {reason}")]
    Invalid {
        /// The parameter's key path.
        key: String,
        /// The offending value, printed.
        value: String,
        /// Why it is refused.
        reason: &'static str,
    },
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct File {
    #[serde(rename = "/**")]
    all: Node,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct Node {
    #[serde(rename = "ros__parameters")]
    params: Description,
}

/// Table 1 of the paper: the lengths of the left arm, in mm.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
#[allow(missing_docs)]
pub struct Table1Mm {
    pub l11: f64,
    pub l12: f64,
    pub l13: f64,
    pub l14: f64,
    pub l15: f64,
    pub l16: f64,
    pub l17: f64,
    pub l18: f64,
}

/// Joint limits.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Limits {
    /// Lower and upper limit of the shoulder rotation θ11, rad.
    pub shoulder_rot_rad: [f64; 2],
    /// Lower and upper limit of each bending joint θ_b, rad.
    pub bend_rad: [f64; 2],
    /// Lower and upper limit of each rotation θ_r about a link axis, rad.
    pub roll_rad: [f64; 2],
    /// Half the turning range of a 2-DOF actuator's sprockets about mid-stroke, rad; the bend
    /// and roll limits must satisfy max|θ_b| + max|θ_r| ≤ this.
    pub sprocket_half_range_rad: f64,
    /// Velocity limit of every joint, rad/s.
    pub velocity_rad_per_s: f64,
    /// Effort limit per joint in chain order, N·m.
    pub effort_nm: [f64; 7],
}

/// The shape of a body, which fixes its inertia tensor for a given mass.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Shape {
    /// A solid box, size [x, y, z] m.
    Box,
    /// A solid cylinder along the body's z axis, size [radius, length] m.
    Cylinder,
}

/// One rigid body of the arm.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Body {
    /// Mass, kg.
    pub mass_kg: f64,
    /// Shape of the body (solid, uniform density, centred at the centre of mass).
    pub shape: Shape,
    /// Box: [x, y, z]; cylinder: [radius, length]; m.
    pub size_m: Vec<f64>,
    /// Centre of mass in the body frame, m.
    pub com_m: [f64; 3],
}

impl Body {
    /// The inertia tensor about the centre of mass, in the body frame: (ixx, iyy, izz), kg·m²;
    /// the shapes are aligned with the body axes, so the products of inertia are zero.
    pub fn principal_inertia(&self) -> [f64; 3] {
        let m = self.mass_kg;
        match self.shape {
            Shape::Box => {
                let (a, b, c) = (self.size_m[0], self.size_m[1], self.size_m[2]);
                [
                    m * (b * b + c * c) / 12.0,
                    m * (a * a + c * c) / 12.0,
                    m * (a * a + b * b) / 12.0,
                ]
            }
            Shape::Cylinder => {
                let (r, l) = (self.size_m[0], self.size_m[1]);
                let t = m * (3.0 * r * r + l * l) / 12.0;
                [t, t, m * r * r / 2.0]
            }
        }
    }
}

/// The bodies of one arm, in chain order.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
#[allow(missing_docs)]
pub struct Bodies {
    pub shoulder: Body,
    pub shoulder_gear: Body,
    pub upper_arm: Body,
    pub elbow_gear: Body,
    pub forearm: Body,
    pub wrist_gear: Body,
    pub hand: Body,
}

impl Bodies {
    /// (link suffix, body) in chain order: the child link of joint i is entry i.
    pub fn in_order(&self) -> [(&'static str, &Body); 7] {
        [
            ("shoulder", &self.shoulder),
            ("shoulder_gear", &self.shoulder_gear),
            ("upper_arm", &self.upper_arm),
            ("elbow_gear", &self.elbow_gear),
            ("forearm", &self.forearm),
            ("wrist_gear", &self.wrist_gear),
            ("hand", &self.hand),
        ]
    }
}

/// The contact pad on the end face of each hand.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Pad {
    /// Side of the square pad, m.
    pub side_m: f64,
    /// Thickness of the pad, m.
    pub thickness_m: f64,
}

/// The torso (visual only).
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Torso {
    /// Box size [x, y, z], m; it stands on base_link.
    pub size_m: [f64; 3],
}

/// Everything the URDF is generated from.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Description {
    /// Table 1, mm.
    pub table1_mm: Table1Mm,
    /// Joint limits.
    pub limits: Limits,
    /// Mass properties of the bodies.
    pub bodies: Bodies,
    /// The contact pad.
    pub pad: Pad,
    /// The torso.
    pub torso: Torso,
}

/// A joint of the left arm as the generator lays it out (frames aligned with base_link at
/// zero angles, so every origin has zero rotation except the fixed tool and sensor frames).
struct JointSpec {
    name: &'static str,
    parent: &'static str,
    child: &'static str,
    xyz: [f64; 3],
    rpy: [f64; 3],
    /// `None` for a fixed joint.
    axis: Option<[f64; 3]>,
    limit: [f64; 2],
    effort: f64,
}

fn invalid(
    key: impl Into<String>,
    value: impl std::fmt::Debug,
    reason: &'static str,
) -> DescriptionError {
    DescriptionError::Invalid {
        key: key.into(),
        value: format!("{value:?}"),
        reason,
    }
}

impl Description {
    /// Reads and checks the parameters from the YAML text of `params/arm_description.yaml`.
    pub fn from_yaml(yaml: &str) -> Result<Self, DescriptionError> {
        let file: File = serde_norway::from_str(yaml)?;
        let d = file.all.params;
        d.validate()?;
        Ok(d)
    }

    fn validate(&self) -> Result<(), DescriptionError> {
        let t = &self.table1_mm;
        for (k, v) in [
            ("l11", t.l11),
            ("l12", t.l12),
            ("l13", t.l13),
            ("l14", t.l14),
            ("l15", t.l15),
            ("l16", t.l16),
            ("l17", t.l17),
            ("l18", t.l18),
        ] {
            if !(v.is_finite() && v > 0.0) {
                return Err(invalid(
                    format!("table1_mm.{k}"),
                    v,
                    "must be a positive length",
                ));
            }
        }
        let l = &self.limits;
        for (k, r) in [
            ("shoulder_rot_rad", l.shoulder_rot_rad),
            ("bend_rad", l.bend_rad),
            ("roll_rad", l.roll_rad),
        ] {
            if !(r[0].is_finite() && r[1].is_finite() && r[0] < 0.0 && r[1] > 0.0) {
                return Err(invalid(
                    format!("limits.{k}"),
                    r,
                    "must be [lower < 0, upper > 0]",
                ));
            }
        }
        let sprocket =
            l.bend_rad[0].abs().max(l.bend_rad[1]) + l.roll_rad[0].abs().max(l.roll_rad[1]);
        if !(l.sprocket_half_range_rad.is_finite() && sprocket <= l.sprocket_half_range_rad) {
            return Err(invalid(
                "limits.bend_rad + limits.roll_rad",
                sprocket,
                "the sprockets of a 2-DOF actuator turn theta_b +- theta_r: the sum must stay within sprocket_half_range_rad",
            ));
        }
        if !(l.velocity_rad_per_s.is_finite() && l.velocity_rad_per_s > 0.0) {
            return Err(invalid(
                "limits.velocity_rad_per_s",
                l.velocity_rad_per_s,
                "must be positive",
            ));
        }
        if l.effort_nm.iter().any(|e| !(e.is_finite() && *e > 0.0)) {
            return Err(invalid(
                "limits.effort_nm",
                l.effort_nm,
                "each must be positive",
            ));
        }
        for (name, b) in self.bodies.in_order() {
            let key = format!("bodies.{name}");
            if !(b.mass_kg.is_finite() && b.mass_kg > 0.0) {
                return Err(invalid(
                    format!("{key}.mass_kg"),
                    b.mass_kg,
                    "must be positive",
                ));
            }
            let want = match b.shape {
                Shape::Box => 3,
                Shape::Cylinder => 2,
            };
            if b.size_m.len() != want || b.size_m.iter().any(|s| !(s.is_finite() && *s > 0.0)) {
                return Err(invalid(
                    format!("{key}.size_m"),
                    &b.size_m,
                    "box: [x, y, z], cylinder: [radius, length], all positive",
                ));
            }
            if b.com_m.iter().any(|c| !c.is_finite()) {
                return Err(invalid(format!("{key}.com_m"), b.com_m, "must be finite"));
            }
        }
        if !(self.pad.side_m > 0.0
            && self.pad.thickness_m > 0.0
            && self.pad.thickness_m < t.l18 * 1e-3)
        {
            return Err(invalid(
                "pad",
                &self.pad,
                "side and thickness positive, thickness below L18",
            ));
        }
        if self
            .torso
            .size_m
            .iter()
            .any(|s| !(s.is_finite() && *s > 0.0))
        {
            return Err(invalid(
                "torso.size_m",
                self.torso.size_m,
                "must be positive",
            ));
        }
        Ok(())
    }

    /// The seven revolute joints and the two fixed frames of the left arm.
    fn left_joints(&self) -> Vec<JointSpec> {
        let t = &self.table1_mm;
        let mm = |v: f64| v * 1e-3;
        let l = &self.limits;
        let e = l.effort_nm;
        // Tool and sensor frames: z along the hand, pointing away from the wrist (the pad's
        // outward normal): a half turn about x from the hand frame.
        let flip = [std::f64::consts::PI, 0.0, 0.0];
        let zero = [0.0; 3];
        let down = [0.0, 0.0, -1.0];
        let fwd_lift = [0.0, -1.0, 0.0];
        let spec = |name, parent, child, xyz, rpy, axis, limit, effort| JointSpec {
            name,
            parent,
            child,
            xyz,
            rpy,
            axis,
            limit,
            effort,
        };
        vec![
            spec(
                "shoulder_rot",
                "@base",
                "shoulder",
                [0.0, mm(t.l11), mm(t.l13)],
                zero,
                Some(fwd_lift),
                l.shoulder_rot_rad,
                e[0],
            ),
            spec(
                "shoulder_bend",
                "shoulder",
                "shoulder_gear",
                [0.0, mm(t.l12), 0.0],
                zero,
                Some([1.0, 0.0, 0.0]),
                l.bend_rad,
                e[1],
            ),
            spec(
                "shoulder_roll",
                "shoulder_gear",
                "upper_arm",
                zero,
                zero,
                Some(down),
                l.roll_rad,
                e[2],
            ),
            spec(
                "elbow_bend",
                "upper_arm",
                "elbow_gear",
                [0.0, 0.0, -mm(t.l14 + t.l15)],
                zero,
                Some(fwd_lift),
                l.bend_rad,
                e[3],
            ),
            spec(
                "elbow_roll",
                "elbow_gear",
                "forearm",
                zero,
                zero,
                Some(down),
                l.roll_rad,
                e[4],
            ),
            spec(
                "wrist_bend",
                "forearm",
                "wrist_gear",
                [0.0, 0.0, -mm(t.l16)],
                zero,
                Some(fwd_lift),
                l.bend_rad,
                e[5],
            ),
            spec(
                "wrist_roll",
                "wrist_gear",
                "hand",
                zero,
                zero,
                Some(down),
                l.roll_rad,
                e[6],
            ),
            spec(
                "ft_sensor_joint",
                "hand",
                "ft_sensor",
                [0.0, 0.0, -mm(t.l17)],
                flip,
                None,
                [0.0; 2],
                0.0,
            ),
            spec(
                "tool_joint",
                "ft_sensor",
                "tool",
                [0.0, 0.0, mm(t.l18)],
                zero,
                None,
                [0.0; 2],
                0.0,
            ),
            spec(
                "pad_joint",
                "tool",
                "pad",
                [0.0, 0.0, -self.pad.thickness_m / 2.0],
                zero,
                None,
                [0.0; 2],
                0.0,
            ),
        ]
    }

    /// The URDF of both arms. Deterministic: the same parameters give the same text.
    pub fn to_urdf(&self) -> String {
        let mut s = String::new();
        s.push_str("<?xml version=\"1.0\"?>\n");
        s.push_str("<!-- Generated by gen_urdf (crate pneumarm_description) from\n");
        s.push_str("     params/arm_description.yaml. Do not edit: change the parameters and regenerate. -->\n");
        s.push_str("<robot name=\"pneumarm\">\n");
        s.push_str(
            "  <material name=\"torso_grey\"><color rgba=\"0.55 0.57 0.6 1\"/></material>\n",
        );
        s.push_str("  <material name=\"alu\"><color rgba=\"0.78 0.8 0.82 1\"/></material>\n");
        s.push_str("  <material name=\"gear\"><color rgba=\"0.25 0.25 0.28 1\"/></material>\n");
        s.push_str(
            "  <material name=\"pad_rubber\"><color rgba=\"0.1 0.1 0.1 1\"/></material>\n\n",
        );
        let [tx, ty, tz] = self.torso.size_m;
        let _ = writeln!(s, "  <link name=\"{BASE_LINK}\">");
        let _ = writeln!(
            s,
            "    <visual>\n      <origin xyz=\"{} 0 {}\" rpy=\"0 0 0\"/>\n      <geometry><box size=\"{tx} {ty} {tz}\"/></geometry>\n      <material name=\"torso_grey\"/>\n    </visual>",
            -tx / 2.0,
            tz / 2.0
        );
        s.push_str("  </link>\n");
        for side in Side::BOTH {
            let _ = writeln!(s, "\n  <!-- {} arm -->", side.name());
            self.write_arm(&mut s, side);
        }
        s.push_str("</robot>\n");
        s
    }

    fn write_arm(&self, s: &mut String, side: Side) {
        let p = side.prefix();
        let mirror = side == Side::Right;
        let link_name = |suffix: &str| {
            if suffix == "@base" {
                BASE_LINK.to_string()
            } else {
                format!("{p}{suffix}")
            }
        };
        let bodies = self.bodies.in_order();
        for j in self.left_joints() {
            // The child link first, then the joint that holds it.
            let child = link_name(j.child);
            let _ = writeln!(s, "  <link name=\"{child}\">");
            if let Some((_, body)) = bodies.iter().find(|(n, _)| *n == j.child) {
                write_body(s, body, mirror);
            } else if j.child == "pad" {
                let (a, t) = (self.pad.side_m, self.pad.thickness_m);
                for tag in ["visual", "collision"] {
                    let _ = writeln!(
                        s,
                        "    <{tag}>\n      <origin xyz=\"0 0 0\" rpy=\"0 0 0\"/>\n      <geometry><box size=\"{a} {a} {t}\"/></geometry>{}\n    </{tag}>",
                        if tag == "visual" { "\n      <material name=\"pad_rubber\"/>" } else { "" }
                    );
                }
            }
            s.push_str("  </link>\n");
            let kind = if j.axis.is_some() {
                "revolute"
            } else {
                "fixed"
            };
            let _ = writeln!(s, "  <joint name=\"{p}{}\" type=\"{kind}\">", j.name);
            let _ = writeln!(
                s,
                "    <parent link=\"{}\"/>\n    <child link=\"{child}\"/>",
                link_name(j.parent)
            );
            let (xyz, rpy) = if mirror {
                (mirror_point(j.xyz), mirror_rpy(j.rpy))
            } else {
                (j.xyz, j.rpy)
            };
            let _ = writeln!(s, "    <origin xyz=\"{}\" rpy=\"{}\"/>", v3(xyz), v3(rpy));
            if let Some(axis) = j.axis {
                let axis = if mirror { mirror_axis(axis) } else { axis };
                let _ = writeln!(s, "    <axis xyz=\"{}\"/>", v3(axis));
                let _ = writeln!(
                    s,
                    "    <limit lower=\"{}\" upper=\"{}\" effort=\"{}\" velocity=\"{}\"/>",
                    num(j.limit[0]),
                    num(j.limit[1]),
                    num(j.effort),
                    num(self.limits.velocity_rad_per_s)
                );
            }
            s.push_str("  </joint>\n");
        }
    }
}

fn write_body(s: &mut String, b: &Body, mirror: bool) {
    let com = if mirror {
        mirror_point(b.com_m)
    } else {
        b.com_m
    };
    // Principal axes along the body axes: the mirror leaves the diagonal unchanged and the
    // products of inertia, zero here, stay zero.
    let [ixx, iyy, izz] = b.principal_inertia();
    let _ = writeln!(
        s,
        "    <inertial>\n      <origin xyz=\"{}\" rpy=\"0 0 0\"/>\n      <mass value=\"{}\"/>\n      <inertia ixx=\"{}\" ixy=\"0\" ixz=\"0\" iyy=\"{}\" iyz=\"0\" izz=\"{}\"/>\n    </inertial>",
        v3(com),
        num(b.mass_kg),
        num(ixx),
        num(iyy),
        num(izz)
    );
    let (geometry, material) = match b.shape {
        Shape::Box => (
            format!(
                "<box size=\"{} {} {}\"/>",
                num(b.size_m[0]),
                num(b.size_m[1]),
                num(b.size_m[2])
            ),
            "alu",
        ),
        Shape::Cylinder => (
            format!(
                "<cylinder radius=\"{}\" length=\"{}\"/>",
                num(b.size_m[0]),
                num(b.size_m[1])
            ),
            if b.size_m[1] < 0.1 { "gear" } else { "alu" },
        ),
    };
    let _ = writeln!(
        s,
        "    <visual>\n      <origin xyz=\"{}\" rpy=\"0 0 0\"/>\n      <geometry>{geometry}</geometry>\n      <material name=\"{material}\"/>\n    </visual>",
        v3(com)
    );
}

/// Mirror of a point in the XZ plane.
fn mirror_point([x, y, z]: [f64; 3]) -> [f64; 3] {
    [x, -y, z]
}

/// Axis of the mirrored revolute joint: −M·a, so that the same angle turns the mirrored way.
fn mirror_axis([x, y, z]: [f64; 3]) -> [f64; 3] {
    [-x, y, -z]
}

/// Mirror of a frame rotation, M·R·M, for R = Rz(yaw)·Ry(pitch)·Rx(roll): each elementary
/// rotation about x or z changes sign, about y it stays.
fn mirror_rpy([r, p, y]: [f64; 3]) -> [f64; 3] {
    [-r, p, -y]
}

/// A number as the shortest text that reads back to the same f64 (no `-0`).
fn num(v: f64) -> String {
    if v == 0.0 {
        "0".to_string()
    } else {
        format!("{v}")
    }
}

fn v3(v: [f64; 3]) -> String {
    format!("{} {} {}", num(v[0]), num(v[1]), num(v[2]))
}
